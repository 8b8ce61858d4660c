"""
Controller O: the adaptive PID + adaptive sliding surface of (22)-(23) and (30).

The law computes the Earth-frame generalized force ``tau_n`` and sends the body-frame
command ``tau = R^T(psi) tau_n`` (the paper's (3): ``tau_n = R tau``).

Discrete time
-------------
A ROS node runs the law at a fixed rate and holds its command between samples.
The literal law (22) with ``sign(s) ~ s / (||s|| + 0.001)`` then diverges: the
adaptive gain ``G = sum_i K_i theta^i`` grows into the hundreds within a fraction
of a second, so the effective gain ``G / 0.001`` near ``s = 0`` is far beyond what
one sample can carry. The default ``discretization="implicit"`` replaces the
switching and proportional terms of (22) by their backward-Euler (implicit)
discretisation, after Acary & Brogliato (2010) and Huber, Acary & Brogliato (2016):

    s_+ + A (k_p [s_+]^rho + G Sign(s_+)) = s_k,     A = diag(h / m_i)
    tau_n = -A^-1 (s_k - s_+) - k_I sigma[z]

``Sign`` is the set-valued vector sign (the unit ball at 0), ``h`` the control
period and ``m_i`` a rough lower estimate of the inertia seen by each Earth-frame
axis (``nominal_inertia``, default (1, 1, 0.1) for the paper's vessel). The only
role of ``m_i`` is to bound how much the switching term may correct in one
sample: far from the surface (``||A^-1 s_k|| > G``) the command is the paper's
``-k_p [s]^rho - G s/||s||`` evaluated at the predicted ``s_+``; near it the
switching term becomes the linear ``-A^-1 s_k``, which brings ``s`` to zero in
about one sample, without chattering, whatever the size of ``G``. The loop stays
stable for any true inertia ``J_i`` with ``m_i < 2 J_i``. As ``h -> 0`` the form
tends to the continuous law with the exact (set-valued) sign. The integrator
state and the gains are updated implicitly in their leakage terms:
``z_+ = (z + h s_k) / (1 + h kappa)``, ``K_i+ = (K_i + h ||s_k|| theta^i) / (1 + h beta_i)``.

``discretization="explicit"`` keeps the paper's literal form (22)-(23) with the
smooth sign and forward-Euler updates, for comparison. :meth:`AdaptiveController.start_from`
solves (22) for the z whose first command is the one the vessel already gets
(:mod:`vessel_control.core.laws.start`); ``gains.braking`` bends the surface far from
the reference (:mod:`vessel_control.core.laws.surface`).
"""

from collections import deque
import math

import numpy as np

from vessel_control.core.errors import ParameterError
from vessel_control.core.laws.base import (ControlOutput, delivered, signed_power,
                                           three_floats, tracking_errors, unit_saturation)
from vessel_control.core.laws.gains import AdaptiveGains, AdaptiveState
from vessel_control.core.laws.implicit import implicit_surface, implicit_surface_linear
from vessel_control.core.laws.lead import LagCompensator
from vessel_control.core.laws.observer import DisturbanceObserver
from vessel_control.core.laws.prediction import predicted_surface
from vessel_control.core.laws.start import start_law_from
from vessel_control.core.laws.surface import sample_drift, surface_term, surface_terms
from vessel_control.core.validate import as_vector, positive
from vessel_control.core.vessel.model import wrap_angle

__all__ = ["AdaptiveController", "DELIVERY_TOLERANCE", "ELAPSED_BOUNDS", "PERIOD_TOLERANCE"]

#: The elapsed time between two steps that the law uses, as multiples of ``dt``: a shorter
#: one (a burst) counts as the lower bound; a gap longer than the upper bound is an outage,
#: after which the law takes up its nominal period again.
ELAPSED_BOUNDS = (0.25, 5.0)
#: A command counts as delivered when the wrench the vessel got (:meth:`AdaptiveController.
#: achieved`) is within this share of it on every axis (plus a floor of that share of the
#: largest element): a QP allocation that meets a feasible demand does so to 1e-9.
DELIVERY_TOLERANCE = 1e-3
#: An elapsed time within this share of ``dt`` of it is ``dt``: a timer's jitter, not
#: another period. Sizing each command for the jittered interval instead put the jitter
#: into the command (chatter after 20 s 0.016 / 0.020 / 0.005 on X / Y / N with the samples
#: +-0.5 ms off the grid, against 0.003 / 0.005 / 0.003 on it; test_delay_margin.py).
PERIOD_TOLERANCE = 0.25


class AdaptiveController:
    """
    Controller O of the paper, with explicit state and a ``step``.

    Parameters
    ----------
    gains : AdaptiveGains
        Gains and options.
    dt : float, optional
        Control period h (s) for :meth:`step`; required for the discrete forms.

    """

    def __init__(self, gains=None, dt=None):
        self.gains = gains if gains is not None else AdaptiveGains()
        if not isinstance(self.gains, AdaptiveGains):
            raise ParameterError(f"gains must be AdaptiveGains, got {type(self.gains).__name__}")
        g = self.gains
        self._lam = np.array(g.lam)
        self._braking = None if all(map(math.isinf, g.braking)) else g.braking  # None: (19)
        self._beta = np.array(g.beta)
        # Per-axis gains as three floats each (a scalar gain repeated).
        self._k_p, self._k_i = g.axes("k_p"), g.axes("k_i")
        self._kappa, self._z_max = g.axes("kappa"), g.axes("z_max")
        self._knee = g.axes("integral_knee")
        self._k_hat_max = g.axes("k_hat_max")
        self._model_inertia = (g.model_inertia if g.model_inertia is not None
                               else g.nominal_inertia)
        # Plain floats for the pure-Python step (numpy costs ~1 us per call on 3-vectors).
        self._power_law = g.proportional == "power" and g.rho == 1.0
        self._use_tanh = g.sigma == "tanh"
        self._theta_of_error = g.theta == "error"
        self.dt = dt
        self.reset()

    @property
    def dt(self):
        """Control period h (s), or None for continuous-time use only."""
        return self._dt

    @dt.setter
    def dt(self, value):
        self._dt = None if value is None else positive("dt", value)
        g, self._lead, self._observer = self.gains, None, None
        if self._dt is None:
            return
        self._nominal = self._period_constants(self._dt)
        if g.actuator_lag > 0.0:
            self._lead = LagCompensator(g.actuator_lag, g.compensated_lag, self._dt)
        if g.observer_time > 0.0:           # observer.py
            self._observer = DisturbanceObserver(g.observer_time, self._model_inertia,
                                                 g.loop_delay, g.actuator_lag)

    def _period_constants(self, h):
        """``(h, A, 1 + A k_p, z leakage, K_i leakage)`` of the implicit form for period h."""
        g = self.gains
        a = tuple(h / m for m in g.nominal_inertia)                  # A = diag(h / m_i)
        return (h, a, tuple(1.0 + ai * kp for ai, kp in zip(a, self._k_p)),  # 1 + a_i k_p,i
                tuple(1.0 / (1.0 + h * kappa) for kappa in self._kappa),   # leakage of z_i
                tuple(1.0 / (1.0 + h * b) for b in g.beta))         # implicit leakage of K_i

    @property
    def state(self):
        """Get or set the integrator z and gains K_i as an :class:`AdaptiveState` (copies)."""
        return AdaptiveState(np.array(self._z), np.array(self._k))

    @state.setter
    def state(self, value):
        z = as_vector("z", value.z)
        k_hat = as_vector("k_hat", value.k_hat)
        self._z = tuple(z.tolist())
        self._k = tuple(k_hat.tolist())

    def reset(self):
        """Return z to 0 and K_i to K_i(0), adapting, and forget the last step and commands."""
        self._z = (0.0, 0.0, 0.0)
        self._k = tuple(float(k) for k in self.gains.k_hat0)
        for part in (self._lead, self._observer):
            if part is not None:
                part.reset()
        self._last_stamp = None
        self._last_elapsed = None
        #: While False, z and K_i only leak, as while the command is clipped: the command
        #: sent is not the law's (a bumpless start blending its offset out).
        self.adapting = True
        #: (stamp, u) of the commands sent, u = tau_n + k_I sigma[z] in the Earth frame.
        self._sent = deque()
        #: The body-frame command of the last step, and whether the vessel got it
        #: (:meth:`achieved`); an undelivered one freezes z and K_i at the next step.
        self._last_tau = None
        self.undelivered = False
        #: Steps whose z and K_i were frozen because the last command was not delivered.
        self.undelivered_steps = 0

    def achieved(self, tau, commanded=None):
        """
        Tell the law the body-frame wrench (N, N, N m) a command of its actually produced.

        The thrusters may deliver less than asked: their limits, a failed one, an
        allocation that cannot meet the demand. Then the next step integrates neither z nor
        K_i, only their leakage (conditional integration, as while ``tau_max`` clips the
        command): the integral and the adaptation keep to what the vessel can do instead of
        winding up on a demand it cannot meet. ``commanded`` is the command it answers (the
        one sent a loop delay ago, say); by default the last step's. Returns whether the
        command was delivered.
        """
        if commanded is None:
            commanded = self._last_tau
        if commanded is None:
            return True
        self.undelivered = not delivered(tau, commanded, DELIVERY_TOLERANCE)
        return not self.undelivered

    def start_from(self, eta, nu, eta_d, eta_d_dot, tau, stamp=None):
        """Solve (22) for the z whose next step commands ``tau``: :func:`start_law_from`."""
        return start_law_from(self, eta, nu, eta_d, eta_d_dot, tau, stamp=stamp)

    def _periods(self, stamp):
        """
        Return the implicit form's constants for the command and for the state update.

        The states integrate over the time elapsed since the last step. The command is
        sized for the time it will act, estimated by the shorter of the last two elapsed
        times: steady missed ticks (every interval 3 dt) give 3 dt, one late step does not
        weaken the next command. Both are the nominal ``dt`` for an elapsed time within
        :data:`PERIOD_TOLERANCE` of it (a timer's jitter), at the first step, and after an
        outage.
        """
        nominal = self._nominal
        if stamp is None or self._last_stamp is None:
            self._last_elapsed = None
            return nominal, nominal
        h0 = nominal[0]
        low, high = ELAPSED_BOUNDS
        elapsed = stamp - self._last_stamp
        if abs(elapsed - h0) <= PERIOD_TOLERANCE * h0 or elapsed > high * h0:
            self._last_elapsed = None if elapsed > high * h0 else h0
            return nominal, nominal
        elapsed = max(elapsed, low * h0)
        previous, self._last_elapsed = self._last_elapsed, elapsed
        states = self._period_constants(elapsed)
        hold = elapsed if previous is None else min(elapsed, previous)
        command = states if hold == elapsed else self._period_constants(hold)
        return command, states

    # --- pieces of (22)-(23) shared by the continuous and discrete forms -------------
    def surface(self, eta, nu, eta_d, eta_d_dot):
        """``(e, e_dot, s, theta, eta_dot)`` of (19) and (23)."""
        e, e_dot, eta_dot = tracking_errors(eta, nu, eta_d, eta_d_dot)
        s = e_dot + (self._lam * e if self._braking is None
                     else surface_terms(e, self._lam, self._braking))
        if self.gains.theta == "error":
            theta = math.sqrt(float(np.dot(e, e) + np.dot(e_dot, e_dot)))
        else:
            theta = math.sqrt(float(np.dot(eta, eta) + np.dot(eta_dot, eta_dot)))
        return e, e_dot, s, theta, eta_dot

    def _sigma(self, z):
        """``sigma[z / z_k]`` of the integral term, per axis."""
        z = np.asarray(z, dtype=float) / np.array(self._knee)
        return unit_saturation(z) if self.gains.sigma == "saturation" else np.tanh(z)

    def _proportional(self, s):
        g = self.gains
        k_p = np.array(self._k_p)
        if g.proportional == "saturated":
            return k_p * unit_saturation(s)
        return k_p * (s if g.rho == 1.0 else signed_power(s, g.rho))

    def _adaptation_rate(self, s_norm, theta):
        """``||s|| theta^i`` of (23), zero inside the dead zone (15)."""
        if s_norm <= self.gains.dead_zone:
            return np.zeros(3)
        return s_norm * np.array([1.0, theta, theta * theta])

    # --- continuous time -------------------------------------------------------------
    def continuous_law(self, eta, nu, eta_d, eta_d_dot, z, k_hat):
        """Evaluate the literal continuous-time law: ``(tau_n, z_dot, k_hat_dot, s)``."""
        g = self.gains
        _, _, s, theta, _ = self.surface(eta, nu, eta_d, eta_d_dot)
        s_norm = math.sqrt(float(np.dot(s, s)))
        gain = k_hat[0] + k_hat[1] * theta + k_hat[2] * theta * theta
        tau_n = (-self._proportional(s) - (s / (s_norm + g.sign_epsilon)) * gain
                 - np.array(self._k_i) * self._sigma(z))
        z_dot = s - np.array(self._kappa) * z
        k_hat_dot = self._adaptation_rate(s_norm, theta) - self._beta * k_hat
        return tau_n, z_dot, k_hat_dot, s

    # --- discrete time ---------------------------------------------------------------
    def step(self, eta, nu, eta_d, eta_d_dot, eta_d_ddot=None, stamp=None):
        """
        One control step at period ``dt``: compute the command, advance the state.

        ``eta`` [x, y, psi] (m, m, rad) and ``nu`` [u, v, r] are measured, ``eta_d`` and
        ``eta_d_dot`` the reference pose and its Earth-frame rate at the same instant;
        ``eta_d_ddot`` is ignored (controller O does not use it); ``stamp`` (s) is the
        instant the state was measured (see :meth:`step_values`). Pure Python on floats:
        numpy's per-call cost would dominate on 3-vectors (the plain numpy formulation,
        kept as a cross-check, is in the benchmarks). Returns a :class:`ControlOutput`.
        """
        values = self.step_values(eta, nu, eta_d, eta_d_dot, stamp=stamp)
        rows = np.array(values[:7])
        return ControlOutput(tau=rows[0], tau_n=rows[1], e=rows[2], e_dot=rows[3], s=rows[4],
                             z=rows[5], k_hat=rows[6], saturated=values[7])

    def step_values(self, eta, nu, eta_d, eta_d_dot, eta_d_ddot=None, stamp=None):
        """
        Take one :meth:`step`, returning plain tuples instead of a :class:`ControlOutput`.

        They are ``(tau, tau_n, e, e_dot, s, z, k_hat, saturated)``.

        ``stamp`` (s) is the instant the state was measured. Given, the implicit form uses
        the time elapsed since the previous step as its period h (bounded to
        :data:`ELAPSED_BOUNDS` times ``dt``) instead of ``dt``, and, with a
        ``loop_delay``, solves the implicit step for the surface predicted at
        ``stamp + loop_delay`` over the commands already sent (a Smith predictor on s).
        The integrator and the gains integrate the measured s over the elapsed time.
        """
        if self._dt is None:
            raise ParameterError("dt must be set to use the discrete-time step")
        g = self.gains
        command, states = self._periods(stamp)
        a_diag, c_diag = command[1], command[2]
        h, z_keep, k_keep = states[0], states[3], states[4]
        x, y, psi = three_floats(eta)
        u, v, r = three_floats(nu)
        xd, yd, psid = three_floats(eta_d)
        dxd, dyd, dpsid = three_floats(eta_d_dot)
        cos_psi, sin_psi = math.cos(psi), math.sin(psi)
        # (19) with eta_dot = R(psi) nu (2); the yaw error wrapped to (-pi, pi].
        e0, e1, e2 = x - xd, y - yd, wrap_angle(psi - psid)
        d0 = cos_psi * u - sin_psi * v - dxd
        d1 = sin_psi * u + cos_psi * v - dyd
        d2 = r - dpsid
        lam0, lam1, lam2 = g.lam
        if self._braking is None:
            s0, s1, s2 = d0 + lam0 * e0, d1 + lam1 * e1, d2 + lam2 * e2
        else:
            s0, s1, s2 = (d + surface_term(v, lm, b) for d, v, lm, b in zip(
                (d0, d1, d2), (e0, e1, e2), (lam0, lam1, lam2), self._braking))
        if self._theta_of_error:
            theta = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2 + d0 * d0 + d1 * d1 + d2 * d2)
        else:
            dx, dy = d0 + dxd, d1 + dyd
            theta = math.sqrt(x * x + y * y + psi * psi + dx * dx + dy * dy + r * r)
        z0, z1, z2 = self._z
        k0, k1, k2 = self._k
        s_norm = math.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
        gain = k0 + k1 * theta + k2 * theta * theta
        ki0, ki1, ki2 = self._k_i
        knee0, knee1, knee2 = self._knee
        # sigma[z / z_k]; z_k = 1 is (22)'s sigma[z]
        x0, x1, x2 = z0 / knee0, z1 / knee1, z2 / knee2
        if self._use_tanh:
            i0, i1, i2 = ki0 * math.tanh(x0), ki1 * math.tanh(x1), ki2 * math.tanh(x2)
        else:
            i0, i1, i2 = (ki0 * min(1.0, max(-1.0, x0)), ki1 * min(1.0, max(-1.0, x1)),
                          ki2 * min(1.0, max(-1.0, x2)))

        if g.discretization == "implicit":
            a0, a1, a2 = a_diag
            # The surface the command will meet: measured, or predicted over the delay.
            q0, q1, q2 = (s0, s1, s2) if stamp is None or g.loop_delay == 0.0 else \
                predicted_surface(self._sent, g.loop_delay, self._model_inertia,
                                  (s0, s1, s2), stamp)
            if g.predict_sample:            # and on over the period the command holds
                w0, w1, w2 = sample_drift((e0, e1, e2), (d0, d1, d2), command[0], g.lam,
                                          self._braking)
                q0, q1, q2 = q0 + w0, q1 + w1, q2 + w2
            if self._power_law:
                n0, n1, n2 = implicit_surface_linear(q0, q1, q2, a_diag, c_diag, gain)
            else:
                n0, n1, n2 = implicit_surface(np.array([q0, q1, q2]), np.array(a_diag),
                                              np.array(self._k_p), gain, g.rho,
                                              g.proportional).tolist()
            t0 = -(q0 - n0) / a0 - i0
            t1 = -(q1 - n1) / a1 - i1
            t2 = -(q2 - n2) / a2 - i2
        else:
            p0, p1, p2 = self._proportional(np.array([s0, s1, s2])).tolist()
            w = gain / (s_norm + g.sign_epsilon)
            t0, t1, t2 = -p0 - w * s0 - i0, -p1 - w * s1 - i1, -p2 - w * s2 - i2

        if self._observer is not None:      # minus the observed disturbance (observer.py)
            i0, i1, i2 = self._observer.update(stamp, h, (d0 + dxd, d1 + dyd, r), psi,
                                               self.undelivered)
            t0, t1, t2 = t0 - i0, t1 - i1, t2 - i2
        # tau = R^T(psi) tau_n; predict_sample: at the heading of the mid-period the
        # command acts over, psi + r (loop_delay + h / 2), as the vessel turns under it.
        if g.predict_sample:
            self._heading = psi + r * (g.loop_delay + 0.5 * command[0])
            cos_c, sin_c = math.cos(self._heading), math.sin(self._heading)
        else:
            self._heading, cos_c, sin_c = psi, cos_psi, sin_psi
        X, Y, N = cos_c * t0 + sin_c * t1, -sin_c * t0 + cos_c * t1, t2
        # What the commands in flight do to s (the prediction): the command plus what
        # holds the disturbance (the integral term, or the observer's estimate), which
        # the actuators follow through the lead as a lag of compensated_lag.
        f0, f1, f2 = t0 + i0, t1 + i1, t2 + i2
        if self._lead is not None:          # the actuators' lag, compensated (lead.py)
            X, Y, N = self._lead(X, Y, N)
            t0, t1, t2 = cos_c * X - sin_c * Y, sin_c * X + cos_c * Y, N
        saturated = False
        if g.tau_max is not None:
            m0, m1, m2 = g.tau_max
            if abs(X) > m0 or abs(Y) > m1 or abs(N) > m2:
                saturated = True
                X, Y, N = min(m0, max(-m0, X)), min(m1, max(-m1, Y)), min(m2, max(-m2, N))
                t0, t1, t2 = cos_c * X - sin_c * Y, sin_c * X + cos_c * Y, N
                f0, f1, f2 = t0 + i0, t1 + i1, t2 + i2

        # State update (23), implicit in the leakage terms. Anti-windup: while the
        # command is clipped, not the law's (adapting False), or the last one was not
        # delivered (achieved), z and the gains only leak (conditional integration).
        undelivered = self.undelivered
        self.undelivered = False
        if undelivered:
            self.undelivered_steps += 1
        self._last_tau = (X, Y, N)
        if self._observer is not None:
            self._observer.sent(self._last_tau)
        if saturated or not self.adapting or undelivered:
            drive0 = drive1 = drive2 = 0.0
            growth = 0.0
        else:
            drive0, drive1, drive2 = s0, s1, s2
            growth = s_norm if s_norm > g.dead_zone else 0.0
        if stamp is not None:
            self._last_stamp = stamp
            if g.loop_delay > 0.0:
                self._sent.append((stamp, (f0, f1, f2)))
        if g.discretization == "implicit":
            (zk0, zk1, zk2), (q0, q1, q2) = z_keep, k_keep
            nz = ((z0 + h * drive0) * zk0, (z1 + h * drive1) * zk1, (z2 + h * drive2) * zk2)
            nk = ((k0 + h * growth) * q0, (k1 + h * growth * theta) * q1,
                  (k2 + h * growth * theta * theta) * q2)
        else:
            b0, b1, b2 = g.beta
            c0, c1, c2 = self._kappa
            nz = (z0 + h * (drive0 - c0 * z0), z1 + h * (drive1 - c1 * z1),
                  z2 + h * (drive2 - c2 * z2))
            nk = (k0 + h * (growth - b0 * k0), k1 + h * (growth * theta - b1 * k1),
                  k2 + h * (growth * theta * theta - b2 * k2))
        (y0, y1, y2), (w0, w1, w2) = self._z_max, self._k_hat_max
        self._z = (min(y0, max(-y0, nz[0])), min(y1, max(-y1, nz[1])), min(y2, max(-y2, nz[2])))
        self._k = (min(w0, nk[0]), min(w1, nk[1]), min(w2, nk[2]))
        return ((X, Y, N), (t0, t1, t2), (e0, e1, e2), (d0, d1, d2), (s0, s1, s2),
                (z0, z1, z2), (k0, k1, k2), saturated)
