"""
A tuning rule for controller O: per-axis gains from the vessel, the rate, the delay, the lag.

The rule sizes one loop per Earth-frame axis i, the sliding surface's, and reads its margins
off the same loop; ``docs/tuning.md`` derives it. In short:

1. **The loop.** With ``s = e_dot + lambda e`` and ``J e_ddot = tau`` (the vessel's inertia J
   on the axis, damping and disturbance left out), the law's proportional and integral
   terms close ``L(p) = (k + k_I / p) (p + lambda) / (J p^2) exp(-p theta) / (1 + p T_a)``:
   ``theta = D + h / 2`` (the loop delay and the zero-order hold), ``T_a`` the actuators'
   first-order lag. ``k`` is the implicit law's gain on s: ``1 / (1 / k_p + h / m_i)`` while
   K_hat is small, and at most ``m_i / h`` (the implicit solve's ``-A^-1 s_k``) whatever
   K_hat does. So ``nominal_inertia / h`` caps the gain of the whole law: a bandwidth cap.
   It is also the gain near the surface, where ``||A^-1 s_k|| <= G`` keeps ``s_+ = 0``
   (K_hat > 0 always): the small-signal loop, the one the rule designs.
2. **Gains from one bandwidth omega.** ``m_i = h J_i omega`` and ``k_p,i = J_i omega`` (gain
   ``J_i omega`` near the surface, ``J_i omega / 2`` far from it with K_hat small);
   ``lambda_i = min(lam_max_i, omega / lambda_ratio)``; the integral term
   ``k_I sigma[z / z_k]`` carries up to ``k_I`` (the capacity, or ``integral_reach``) with
   the gain ``k_I / z_k = J_i omega omega_z`` per unit of z, ``omega_z = omega /
   integral_ratio``, so its knee is ``z_k = k_I / (J_i omega omega_z)``; ``kappa = omega_z /
   leakage_ratio``. The rule
   takes the largest ``omega <= 1 / h`` (one sample's correction, the implicit law's own
   limit) whose loop near the surface keeps ``phase_margin``.
3. **The actuators' lag, compensated.** A lag T_a longer than ``lead_periods`` control
   periods goes through the law's lead (:mod:`~vessel_control.core.laws.lead`), which
   makes it look like a lag of ``T_r = lead_periods h``: the rule designs for T_r and sets
   ``actuator_lag = T_a``, ``compensated_lag = T_r``. A shorter lag is designed for as
   it is; ``lead_periods = 0`` never compensates.
4. **Bounds from the capacity.** ``z_max = z_k`` (the knee, past which z only winds up);
   ``k_hat_max`` the smallest axis capacity, in the law's units; ``tau_max`` the
   capacity, where the law clips its command and freezes z and K_hat.
5. **Braking from the capacity.** Given the deceleration a_i the capacity gives each axis,
   ``braking = braking_share a_i``: far from the reference the surface asks for no more
   speed than that share of the deceleration can take off before the reference
   (:mod:`~vessel_control.core.laws.surface`); the rest is left to the disturbance.
6. **The command for its period** (``predict_sample``): the implicit step aims at s one
   period on, where the drift of ``Lambda e`` over a period of 0.1 s is no longer small,
   and the body-frame command is rotated at the heading of the period's middle.
7. **An observer behind a delay.** With a loop delay D > 0 the law subtracts the
   disturbance its observer sees (:mod:`~vessel_control.core.laws.observer`), filtered
   with ``observer_time = 1 / (observer_ratio omega)``: the delay caps omega and with it
   the integral term's stiffness, while the disturbance itself is slow.

:func:`loop_margins` gives, for any gains, each axis's crossover, phase margin and delay
margin (the extra delay that takes the phase margin to zero, ``PM / omega_c``), near the
surface and far from it. No ROS, no files.
"""

from dataclasses import dataclass
import math

import numpy as np

from vessel_control.core.errors import ParameterError, ShapeError
from vessel_control.core.validate import as_vector, NON_NEGATIVE, positive, Range, scalar

__all__ = ["LoopMargins", "loop_margins", "Tuning", "TUNING_DEFAULTS", "tune_adaptive"]

#: The rule's ratios and margin, each a ``tune_adaptive`` keyword.
TUNING_DEFAULTS = {"phase_margin": math.radians(30.0), "lambda_ratio": 4.0,
                   "integral_ratio": 4.0, "leakage_ratio": 40.0, "lead_periods": 5.0,
                   "braking_share": 0.5, "observer_ratio": 5.0}
_SHARE = Range(0.0, 1.0, low_open=True)
_PHASE_MARGIN = Range(0.0, math.pi / 2, low_open=True, high_open=True)
_RATIO = Range(1.0, math.inf, high_open=True)


@dataclass(frozen=True)
class LoopMargins:
    """
    The surface loop of each axis: crossover, phase margin, delay margin (time units).

    ``crossover``, ``phase_margin`` and ``delay_margin`` are per axis (x, y, psi) near the
    surface, where the implicit law's switching term keeps ``s_+ = 0`` and its gain on s is
    the cap ``m_i / h`` (as long as K_hat > 0, as it always is); the ``far_`` ones far from
    it, where the gain falls to ``1 / (1 / k_p + h / m_i)`` (K_hat small). A delay margin
    is the extra delay (beyond the one designed for) at which the phase margin is gone; 0
    when it already is.
    """

    crossover: tuple
    phase_margin: tuple
    delay_margin: tuple
    far_crossover: tuple
    far_phase_margin: tuple
    far_delay_margin: tuple


def _axis_loop(gain, integral, lam, inertia, dead, lag):
    """Crossover (|L| = 1) and phase margin of ``L(p)`` of the module for one axis."""
    def magnitude(w):
        return (math.hypot(gain, integral / w) * math.hypot(w, lam)
                / (inertia * w * w) / math.hypot(1.0, w * lag))

    # |L| falls monotonically in w: bracket the crossover on a log scale, then bisect.
    low, high = 1e-12, 1.0
    while magnitude(high) > 1.0:
        low, high = high, high * 10.0
    while magnitude(low) < 1.0 and low > 1e-300:
        low *= 1e-3
    for _ in range(200):
        middle = math.sqrt(low * high)
        if magnitude(middle) > 1.0:
            low = middle
        else:
            high = middle
        if high - low <= 1e-13 * high:
            break
    w = math.sqrt(low * high)
    phase = (-math.pi + math.atan(w / lam) - math.atan(integral / (gain * w)) - w * dead
             - math.atan(w * lag))
    return w, math.pi + phase


def loop_margins(inertia, period, delay, lag, k_p, nominal_inertia, lam, k_i):
    """
    Return the :class:`LoopMargins` of the surface loop of each axis for these gains.

    Parameters
    ----------
    inertia : array_like, shape (3,)
        J_i of each Earth-frame axis (the law's units).
    period, delay, lag : float
        h, the loop delay D beyond the hold and the actuators' time constant T_a.
    k_p, nominal_inertia, lam, k_i : array_like, shape (3,)
        The law's per-axis gains (as :class:`~vessel_control.core.laws.gains.AdaptiveGains`
        holds them, each repeated for a scalar).

    """
    dead = float(delay) + float(period) / 2
    rows = {"near": [], "far": []}
    for j, kp, m, lm, ki in zip(*(np.broadcast_to(np.asarray(v, dtype=float), (3,)).tolist()
                                  for v in (inertia, k_p, nominal_inertia, lam, k_i))):
        for name, gain in (("near", m / period), ("far", 1.0 / (1.0 / kp + period / m))):
            w, margin = _axis_loop(gain, ki, lm, j, dead, lag)
            rows[name].append((w, margin, max(0.0, margin) / w))
    near, far = (tuple(zip(*rows[name])) for name in ("near", "far"))
    return LoopMargins(*near, *far)


@dataclass(frozen=True)
class Tuning:
    """
    What :func:`tune_adaptive` gives: the gains and the margins of their loop.

    Attributes
    ----------
    gains : dict
        Keyword arguments of :class:`~vessel_control.core.laws.gains.AdaptiveGains`
        (per-axis ``k_p``, ``k_i``, ``lam``, ``nominal_inertia``, ``model_inertia``;
        ``kappa``, ``z_max``, ``k_hat0``, ``k_hat_max``, ``loop_delay``, ``actuator_lag``,
        ``compensated_lag``; ``tau_max`` when the capacity is finite), in the law's units.
    bandwidth : float
        omega, the loop's gain over inertia ``(m_i / h) / J_i`` near the surface (rad per
        unit time).
    margins : LoopMargins
        The loop's crossovers and margins, per axis, K_hat small and at the cap.
    integral_zero : float
        omega_z of the integral term (rad per unit time).

    """

    gains: dict
    bandwidth: float
    margins: LoopMargins
    integral_zero: float

    @property
    def delay_margin(self):
        """Return the smallest axis's delay margin near the surface (time units)."""
        return min(self.margins.delay_margin)

    @property
    def phase_margin(self):
        """Return the smallest axis's phase margin near the surface (rad): as designed."""
        return min(self.margins.phase_margin)


def _three(name, values):
    """Three numbers, inf allowed, NaN and other shapes refused."""
    array = np.asarray(values, dtype=float)
    if array.shape != (3,):
        raise ShapeError(f"{name} must have shape (3,), got shape {array.shape}")
    if np.any(np.isnan(array)):
        raise ParameterError(f"{name} must not be NaN, got {array.tolist()}")
    return array


def _rule_gains(inertia, period, omega, lam_max, reach, settings):
    """Return the rule's gains for the bandwidth ``omega`` (step 2 of the module)."""
    omega_z = omega / settings["integral_ratio"]
    slope = [j * omega * omega_z for j in inertia]     # k_I / z_k: force per unit of z
    return {
        # Near the surface the law's gain is m_i / h = J_i omega; far from it
        # 1 / (1 / k_p + h / m_i) = J_i omega / 2.
        "k_p": [j * omega for j in inertia],
        "nominal_inertia": [period * j * omega for j in inertia],
        "lam": [min(v, omega / settings["lambda_ratio"]) for v in lam_max],
        "k_i": [float(r) for r in reach],
        "integral_knee": [r / k for r, k in zip(reach, slope)],
        "kappa": omega_z / settings["leakage_ratio"],
    }


def _margins_of(inertia, period, delay, lag, gains):
    slope = [k / z for k, z in zip(gains["k_i"], gains["integral_knee"])]
    return loop_margins(inertia, period, delay, lag, gains["k_p"], gains["nominal_inertia"],
                        gains["lam"], slope)


def tune_adaptive(inertia, period, delay=0.0, lag=0.0, capacity=(math.inf,) * 3,
                  lam_max=(math.inf,) * 3, integral_reach=None,
                  deceleration=(math.inf,) * 3, **options):
    """
    Gains of controller O for a vessel, a control period, a loop delay and an actuator lag.

    Parameters
    ----------
    inertia : array_like, shape (3,)
        J_i: the inertia of each Earth-frame axis x, y, psi, added mass included (kg, kg,
        kg m^2 in SI, or bis units), each > 0.
    period : float
        Control period h, > 0 (s, or bis time).
    delay : float
        Loop delay D beyond the sample-and-hold, >= 0 (same unit).
    lag : float
        Time constant T_a of the actuators' first-order lag, >= 0 (same unit).
    capacity : array_like, shape (3,)
        Per-axis capacity (N, N, N m, or bis), each > 0; inf for none.
    lam_max : array_like, shape (3,)
        Upper bound of each lambda_i (rad per unit time): e.g. the paper's (1, 2, 2) in
        bis units; inf leaves lambda at ``omega / lambda_ratio``.
    integral_reach : array_like, shape (3,), optional
        What the integral term may carry on each axis, ``k_I`` (force units, each > 0,
        finite): the capacity by default, which must then be finite.
    deceleration : array_like, shape (3,)
        The deceleration the capacity gives each axis at the least (the law's units),
        each > 0; inf (the default) leaves the paper's surface (step 5).
    **options
        ``phase_margin`` (rad, in (0, pi/2): at the gain cap), ``lambda_ratio``,
        ``integral_ratio``, ``leakage_ratio`` (each >= 1), ``lead_periods`` (>= 0, step
        3), ``braking_share`` (in (0, 1], step 5), ``observer_ratio`` (>= 0, step 7; 0:
        no observer): :data:`TUNING_DEFAULTS`.

    Returns
    -------
    Tuning

    """
    unknown = sorted(set(options) - set(TUNING_DEFAULTS))
    if unknown:
        raise ParameterError(f"unknown tuning option {unknown[0]!r}; known: "
                             f"{', '.join(TUNING_DEFAULTS)}")
    settings = dict(TUNING_DEFAULTS, **options)
    settings["phase_margin"] = scalar("phase_margin", settings["phase_margin"], _PHASE_MARGIN)
    for name in ("lambda_ratio", "integral_ratio", "leakage_ratio"):
        settings[name] = scalar(name, settings[name], _RATIO)
    settings["lead_periods"] = scalar("lead_periods", settings["lead_periods"], NON_NEGATIVE)
    settings["braking_share"] = scalar("braking_share", settings["braking_share"], _SHARE)
    settings["observer_ratio"] = scalar("observer_ratio", settings["observer_ratio"],
                                        NON_NEGATIVE)
    deceleration = _three("deceleration", deceleration)
    if not all(a > 0.0 for a in deceleration):
        raise ParameterError(f"deceleration must be > 0 on every axis, got "
                             f"{deceleration.tolist()}")
    period = positive("period", period)
    delay = scalar("delay", delay, NON_NEGATIVE)
    actuator_lag = scalar("lag", lag, NON_NEGATIVE)
    # Step 3: a lag the lead can shorten is designed for as the lag it leaves.
    compensated = settings["lead_periods"] * period
    lag = compensated if 0.0 < compensated < actuator_lag else actuator_lag
    inertia = as_vector("inertia", inertia, 3)
    if not all(j > 0.0 for j in inertia):
        raise ParameterError(f"inertia must be three values > 0, got {inertia.tolist()}")
    inertia = inertia.tolist()
    capacity = _three("capacity", capacity)
    if not all(c > 0.0 for c in capacity):
        raise ParameterError(f"capacity must be > 0 on every axis, got {capacity.tolist()}")
    lam_max = _three("lam_max", lam_max)
    if not all(v > 0.0 for v in lam_max):
        raise ParameterError(f"lam_max must be > 0 on every axis, got {lam_max.tolist()}")
    lam_max = lam_max.tolist()
    reach = capacity if integral_reach is None else _three("integral_reach", integral_reach)
    if not all(0.0 < r < math.inf for r in reach):
        raise ParameterError(
            f"integral_reach must be finite and > 0 on every axis, got {reach.tolist()}"
            + ("; give a finite capacity or integral_reach" if integral_reach is None else ""))
    reach = reach.tolist()

    def margin(omega):
        gains = _rule_gains(inertia, period, omega, lam_max, reach, settings)
        return min(_margins_of(inertia, period, delay, lag, gains).phase_margin)

    # The phase margin falls as omega rises (more phase lost to delay and lag at a higher
    # crossover): the largest omega <= 1 / h (m_i <= J_i, one sample's correction) that
    # keeps it, by bisection.
    target = settings["phase_margin"]
    omega = 1.0 / period
    if margin(omega) < target:
        low, high = 0.0, omega
        for _ in range(200):
            middle = 0.5 * (low + high)
            if margin(middle) >= target:
                low = middle
            else:
                high = middle
            if high - low <= 1e-12 * high:
                break
        omega = low
        if omega == 0.0:
            raise ParameterError(f"no bandwidth keeps a phase margin of "
                                 f"{math.degrees(target):g} deg at this delay and lag")
    gains = _rule_gains(inertia, period, omega, lam_max, reach, settings)
    bound = float(min(capacity))
    gains.update({
        "z_max": list(gains["integral_knee"]),      # past the knee z only winds up
        "k_hat_max": bound,
        # K_i(0): the paper's 0.1 unless the bound is lower; a tenth of the bound then.
        "k_hat0": [min(0.1, bound / 10.0)] * 3,
        "loop_delay": delay,
        # The prediction over the delay moves s with the vessel's inertia, not the cap.
        "model_inertia": list(inertia),
        "actuator_lag": actuator_lag if lag < actuator_lag else 0.0,
        "compensated_lag": lag if lag < actuator_lag else 0.0,
        "braking": (settings["braking_share"] * deceleration).tolist(),
        # The command for the period it holds: s and the heading one period on.
        "predict_sample": True,
        # Step 7: behind a delay, the observed disturbance, filtered well above omega.
        "observer_time": (1.0 / (settings["observer_ratio"] * omega)
                          if delay > 0.0 and settings["observer_ratio"] > 0.0 else 0.0),
    })
    if all(math.isfinite(c) for c in capacity):
        gains["tau_max"] = capacity.tolist()
    return Tuning(gains=gains, bandwidth=omega,
                  margins=_margins_of(inertia, period, delay, lag, gains),
                  integral_zero=omega / settings["integral_ratio"])
