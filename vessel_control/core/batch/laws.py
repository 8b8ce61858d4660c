"""
The control laws of many trials at once: O's implicit step and L, on arrays.

Each trial brings its own law object (its gains, its nominal inertia, its bis units); the
trials whose laws take the same form (law, discretisation, sigma, theta) form a group whose
gains and states are arrays with one element per trial. A group's step is
:meth:`AdaptiveController.step_values` or :meth:`LinearizingController.step_values`
operation for operation, the implicit per-axis solve (Newton on ``||s_+||``) included, each
trial iterating until its own test stops it: each trial gets the floats of its scalar run.
On the sampled loop's grid the elapsed time between steps is always the nominal period, so
the law's constants are those of its ``dt``.
"""

import math

import numpy as np

from vessel_control.core.laws.adaptive import AdaptiveController
from vessel_control.core.laws.linearizing import LinearizingController
from vessel_control.core.laws.scaling import ScaledController
from vessel_control.core.laws.surface import surface_terms

__all__ = ["BatchLaws", "law_signature", "wrap_angles"]

_TWO_PI = 2.0 * math.pi


def wrap_angles(angle):
    """:func:`~vessel_control.core.vessel.model.wrap_angle`'s scalar arithmetic on an array."""
    wrapped = np.fmod(angle + math.pi, _TWO_PI)
    wrapped = np.where(wrapped <= 0.0, wrapped + _TWO_PI, wrapped)
    return wrapped - math.pi


def _inner(controller):
    return controller.law if isinstance(controller, ScaledController) else controller


def law_signature(controller):
    """
    Return the form of a law: what the trials of one group share.

    Raises
    ------
    TypeError
        For what the batch does not compute (the reason is the message): such a trial
        takes the scalar path.

    """
    law = _inner(controller)
    if type(law) is LinearizingController:
        return ("linearizing",)
    if type(law) is not AdaptiveController:
        raise TypeError(f"a law of type {type(law).__name__}")
    g = law.gains
    if g.loop_delay > 0.0:
        raise TypeError("gains.loop_delay > 0 (the prediction over the commands in flight)")
    if g.observer_time > 0.0:
        raise TypeError("gains.observer_time > 0 (the disturbance observer's state)")
    if getattr(g, "actuator_lag", 0.0) > 0.0:
        # A law with a lead on its command (core/laws/lead.py, where it exists): its state.
        raise TypeError("gains.actuator_lag > 0 (the lead on the command)")
    if g.discretization == "implicit" and not (g.proportional == "power" and g.rho == 1.0):
        raise TypeError("the implicit solve with rho != 1 or a saturated proportional term")
    return ("adaptive", g.discretization, g.sigma, g.theta, g.proportional, g.rho,
            g.predict_sample)


def _rows(values):
    """(3, n) from n triples."""
    return np.array(values, dtype=float).T.copy()


def _solve_linear(q, a, c, gain):
    """:func:`~vessel_control.core.laws.implicit.implicit_surface_linear` on (3, m) arrays."""
    w = q / a
    w *= w
    inside = w.sum(axis=0) <= gain * gain       # (w0^2 + w1^2) + w2^2, row by row
    out = np.zeros_like(q)
    free = gain == 0.0
    pick = ~inside & free
    if pick.any():
        out[:, pick] = q[:, pick] / c[:, pick]
    pick = np.flatnonzero(~inside & ~free)
    if not len(pick):
        return out
    s, c, g = q[:, pick], c[:, pick], gain[pick]
    b = a[:, pick] * g
    r = np.zeros(len(pick))
    going = np.ones(len(pick), dtype=bool)
    for _ in range(60):
        # Newton on sum (s_i / (c_i r + b_i))^2 - 1, each trial until its own step is small.
        m = c * r
        m += b
        x = s / m
        x *= x
        value = x.sum(axis=0)
        value -= 1.0
        x *= c
        x /= m
        slope = -2.0 * x.sum(axis=0)
        step = -value / slope
        stepped = r + step
        r = np.where(going, stepped, r)
        going &= ~(step <= 1e-15 * stepped)
        if not going.any():
            break
    out[:, pick] = s * r / (c * r + b)
    return out


class _Adaptive:
    """Controller O of m trials."""

    def __init__(self, laws, signature):
        _, discretization, sigma, theta, proportional, rho, self.ahead = signature
        self.implicit = discretization == "implicit"
        self.tanh, self.theta_error = sigma == "tanh", theta == "error"
        self.saturated_p, self.rho = proportional == "saturated", rho
        nominal = [law._nominal for law in laws]
        self.h = np.array([n[0] for n in nominal])
        self.a, self.c = _rows([n[1] for n in nominal]), _rows([n[2] for n in nominal])
        self.zk, self.kk = _rows([n[3] for n in nominal]), _rows([n[4] for n in nominal])
        self.lam = _rows([law.gains.lam for law in laws])
        self.braking = _rows([law.gains.braking for law in laws])
        self.bent = bool(np.isfinite(self.braking).any())    # some trial's surface bends
        self.k_p, self.k_i = _rows([law._k_p for law in laws]), _rows([law._k_i for law in laws])
        self.knee = _rows([law._knee for law in laws])
        self.kappa = _rows([law._kappa for law in laws])
        self.beta = _rows([law.gains.beta for law in laws])
        self.z_max = _rows([law._z_max for law in laws])
        self.k_max = _rows([law._k_hat_max for law in laws])
        self.tau_max = _rows([law.gains.tau_max or (math.inf,) * 3 for law in laws])
        self.dead_zone = np.array([law.gains.dead_zone for law in laws])
        self.eps = np.array([law.gains.sign_epsilon for law in laws])
        self.z, self.k = _rows([law._z for law in laws]), _rows([law._k for law in laws])

    def take(self, keep):
        for name, value in vars(self).items():
            if isinstance(value, np.ndarray):
                setattr(self, name, value[..., keep])

    def step(self, eta, nu, eta_d, eta_d_dot, eta_d_ddot):
        x, y, psi = eta
        u, v, r = nu
        cp, sp = np.cos(psi), np.sin(psi)
        e = np.array([x - eta_d[0], y - eta_d[1], wrap_angles(psi - eta_d[2])])
        d = np.array([cp * u - sp * v - eta_d_dot[0], sp * u + cp * v - eta_d_dot[1],
                      r - eta_d_dot[2]])
        position = surface_terms(e, self.lam, self.braking) if self.bent else self.lam * e
        s = d + position
        if self.theta_error:
            theta = np.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2] + d[0] * d[0] + d[1] * d[1]
                            + d[2] * d[2])
        else:
            dx, dy = d[0] + eta_d_dot[0], d[1] + eta_d_dot[1]
            theta = np.sqrt(x * x + y * y + psi * psi + dx * dx + dy * dy + r * r)
        z, k = self.z, self.k
        s_norm = np.sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2])
        gain = k[0] + k[1] * theta + k[2] * theta * theta
        ratio = z / self.knee
        if self.tanh:
            ratio = np.array([[math.tanh(w) for w in row] for row in ratio.tolist()]) \
                if ratio.size else ratio
            integral = self.k_i * ratio
        else:
            integral = self.k_i * np.minimum(1.0, np.maximum(-1.0, ratio))
        if self.implicit:
            q = s
            if self.ahead:                  # predict_sample: s one period on
                q = s + (surface_terms(e + self.h * d, self.lam, self.braking) - position
                         if self.bent else self.lam * self.h * d)
            t = -(q - _solve_linear(q, self.a, self.c, gain)) / self.a - integral
        else:
            if self.saturated_p:
                p = self.k_p * np.clip(s, -1.0, 1.0)
            else:
                p = self.k_p * (s if self.rho == 1.0 else np.sign(s) * np.abs(s) ** self.rho)
            t = -p - (gain / (s_norm + self.eps)) * s - integral
        if self.ahead:                      # at the mid-period heading (predict_sample)
            cp, sp = np.cos(psi + 0.5 * self.h * r), np.sin(psi + 0.5 * self.h * r)
        tau = np.array([cp * t[0] + sp * t[1], -sp * t[0] + cp * t[1], t[2]])
        m = self.tau_max
        saturated = (np.abs(tau) > m).any(axis=0)
        tau = np.where(saturated, np.minimum(m, np.maximum(-m, tau)), tau)
        growth = np.where(saturated | ~(s_norm > self.dead_zone), 0.0, s_norm)
        drive = np.where(saturated, 0.0, s)
        h = self.h
        if self.implicit:
            nz = (z + h * drive) * self.zk
            hg = h * growth
            nk = np.array([(k[0] + hg) * self.kk[0], (k[1] + hg * theta) * self.kk[1],
                           (k[2] + hg * theta * theta) * self.kk[2]])
        else:
            nz = z + h * (drive - self.kappa * z)
            b = self.beta
            nk = np.array([k[0] + h * (growth - b[0] * k[0]),
                           k[1] + h * (growth * theta - b[1] * k[1]),
                           k[2] + h * (growth * theta * theta - b[2] * k[2])])
        self.z = np.minimum(self.z_max, np.maximum(-self.z_max, nz))
        self.k = np.minimum(self.k_max, nk)
        return tau, e, d, s, z, k


class _Linearizing:
    """Law L of m trials."""

    def __init__(self, laws, signature):
        self.lam = _rows([law._lam_values for law in laws])
        self.k_p = _rows([law._k_p_values for law in laws])
        self.m = np.array([law._M_rows for law in laws], dtype=float).transpose(1, 2, 0).copy()
        self.d = np.array([law._D_rows for law in laws], dtype=float).transpose(1, 2, 0).copy()
        self.tau_max = _rows([law._tau_max_values or (math.inf,) * 3 for law in laws])

    def take(self, keep):
        for name, value in vars(self).items():
            setattr(self, name, value[..., keep])

    def step(self, eta, nu, eta_d, eta_d_dot, eta_d_ddot):
        # LinearizingController._values, row for row.
        u, v, r = nu
        c, s = np.cos(eta[2]), np.sin(eta[2])
        lam = self.lam
        e = np.array([eta[0] - eta_d[0], eta[1] - eta_d[1], wrap_angles(eta[2] - eta_d[2])])
        d = np.array([c * u - s * v - eta_d_dot[0], s * u + c * v - eta_d_dot[1],
                      r - eta_d_dot[2]])
        sv = d + lam * e
        a = eta_d_dot - lam * e
        b = eta_d_ddot - lam * d
        w0 = (c * b[0] + s * b[1]) + r * (c * a[1] - s * a[0])
        w1 = (c * b[1] - s * b[0]) - r * (c * a[0] + s * a[1])
        m, f = self.m, self.d
        g = self.k_p * sv
        inertial = m[:, 0] * w0 + m[:, 1] * w1 + m[:, 2] * b[2]      # (3, n), row by row
        damping = f[:, 0] * u + f[:, 1] * v + f[:, 2] * r
        tau = inertial + damping
        tau -= np.array([c * g[0] + s * g[1], c * g[1] - s * g[0], g[2]])
        top = self.tau_max
        saturated = (np.abs(tau) > top).any(axis=0)
        tau = np.where(saturated, np.minimum(top, np.maximum(-top, tau)), tau)
        zero = np.zeros_like(tau)
        return tau, e, d, sv, zero, zero


class BatchLaws:
    """
    The laws of n trials, in groups of one form, with their bis units where they run scaled.

    Parameters
    ----------
    controllers : sequence
        One law per trial (:class:`AdaptiveController`, :class:`LinearizingController`, or
        either in a :class:`ScaledController`), its ``dt`` set and its state reset.

    """

    def __init__(self, controllers):
        signatures = [law_signature(c) for c in controllers]
        inner = [_inner(c) for c in controllers]
        self.groups = []
        for signature in dict.fromkeys(signatures):
            index = np.array([i for i, g in enumerate(signatures) if g == signature])
            make = _Linearizing if signature[0] == "linearizing" else _Adaptive
            group = make([inner[i] for i in index], signature)
            self.groups.append([group, None if len(index) == len(controllers) else index])
        self.scaled = any(isinstance(c, ScaledController) for c in controllers)
        if self.scaled:
            units = [c.scaling if isinstance(c, ScaledController) else None for c in controllers]
            one = (1.0, 1.0, 1.0)

            def factor(name):
                return _rows([one if u is None else getattr(u, name) for u in units])
            self.pose, self.rate = factor("pose"), factor("velocity")
            self.accel, self.force = factor("accelerations"), factor("generalized_force")
        self.n = len(controllers)

    def take(self, keep):
        """Keep the trials where ``keep`` (bool, n) is true."""
        position = np.cumsum(keep) - 1
        groups = []
        for group, index in self.groups:
            local = keep if index is None else keep[index]
            if local.any():
                group.take(local)
                groups.append([group, None if index is None else position[index[local]]])
        self.groups = groups
        if len(groups) == 1:
            groups[0][1] = None
        if self.scaled:
            self.pose, self.rate = self.pose[:, keep], self.rate[:, keep]
            self.accel, self.force = self.accel[:, keep], self.force[:, keep]
        self.n = int(np.count_nonzero(keep))

    def step(self, eta, nu, eta_d, eta_d_dot, eta_d_ddot):
        """One step of every law: ``(tau, e, e_dot, s, z, k_hat)``, each (3, n), in SI."""
        if self.scaled:
            eta, nu, eta_d = eta / self.pose, nu / self.rate, eta_d / self.pose
            eta_d_dot, eta_d_ddot = eta_d_dot / self.rate, eta_d_ddot / self.accel
        if len(self.groups) == 1:
            out = self.groups[0][0].step(eta, nu, eta_d, eta_d_dot, eta_d_ddot)
        else:
            out = [np.empty((3, self.n)) for _ in range(6)]
            for group, index in self.groups:
                part = group.step(eta[:, index], nu[:, index], eta_d[:, index],
                                  eta_d_dot[:, index], eta_d_ddot[:, index])
                for whole, piece in zip(out, part):
                    whole[:, index] = piece
        if self.scaled:
            tau, e, e_dot, s, z, k = out
            return (tau * self.force, e * self.pose, e_dot * self.rate, s * self.rate, z, k)
        return tuple(out)
