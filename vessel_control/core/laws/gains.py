"""
Controller O's gains and options, their admissible values, and its state (no step).

The law itself, (22)-(23) and its discrete forms, is
:class:`vessel_control.core.laws.adaptive.AdaptiveController`; the controller's ROS
parameters declare their ranges and choices from :data:`GAIN_RANGES` and
:data:`GAIN_CHOICES`. Each gain states its unit.

``k_p``, ``k_i``, ``kappa`` and ``z_max`` are a scalar for all three Earth-frame axes
(x, y, psi) or one value per axis (:data:`AXIS_GAINS`): the three axes of a surface
vessel differ in inertia by about L^2, so one SI value cannot suit them all.
``k_hat_max`` is a scalar or one bound per adaptive gain K_0, K_1, K_2: the K_i of (23)
multiply theta^i and are shared by the axes, so they have no axis.
"""

from dataclasses import dataclass, field, replace
import math

import numpy as np

from vessel_control.core.errors import ParameterError, ShapeError
from vessel_control.core.validate import (NON_NEGATIVE, POSITIVE, POSITIVE_OR_INF, Range,
                                          scalar, vector_in)

__all__ = ["AXIS_GAINS", "AdaptiveGains", "AdaptiveState", "DISCRETIZATIONS", "GAIN_CHOICES",
           "GAIN_RANGES", "PROPORTIONAL_KINDS", "SIGMA_KINDS", "SCALAR_OR_VECTOR_GAINS",
           "THETA_KINDS"]

SIGMA_KINDS = ("saturation", "tanh")
PROPORTIONAL_KINDS = ("power", "saturated")
THETA_KINDS = ("error", "state")
DISCRETIZATIONS = ("implicit", "explicit")

#: The admissible values of each numeric gain (each element, for the vectors); the
#: controller's ROS parameters declare their ranges from this table.
GAIN_RANGES = {
    "k_p": POSITIVE, "k_i": NON_NEGATIVE, "kappa": POSITIVE,
    "rho": Range(0.0, 1.0, low_open=True),
    "lam": POSITIVE, "beta": NON_NEGATIVE, "k_hat0": POSITIVE,
    "sign_epsilon": POSITIVE, "dead_zone": NON_NEGATIVE, "nominal_inertia": POSITIVE,
    "model_inertia": POSITIVE,
    "k_hat_max": POSITIVE_OR_INF, "z_max": POSITIVE_OR_INF, "tau_max": POSITIVE,
    "loop_delay": NON_NEGATIVE, "integral_knee": POSITIVE,
    "actuator_lag": NON_NEGATIVE, "compensated_lag": NON_NEGATIVE, "braking": POSITIVE_OR_INF,
    "observer_time": NON_NEGATIVE,
}
_VECTOR_GAINS = ("lam", "beta", "k_hat0", "nominal_inertia", "model_inertia", "tau_max")
#: The gains given as one scalar for the three Earth-frame axes (x, y, psi) or one value each.
AXIS_GAINS = ("k_p", "k_i", "kappa", "z_max", "integral_knee")
#: Those and ``k_hat_max`` (one bound for K_0, K_1, K_2 or one each): a scalar or 3 values.
SCALAR_OR_VECTOR_GAINS = AXIS_GAINS + ("k_hat_max",)
#: The options of controller O and their choices.
GAIN_CHOICES = {"proportional": PROPORTIONAL_KINDS, "sigma": SIGMA_KINDS,
                "theta": THETA_KINDS, "discretization": DISCRETIZATIONS}


@dataclass(frozen=True)
class AdaptiveGains:
    """
    Gains and options of controller O. Defaults are the paper's Section 4.

    Parameters
    ----------
    k_p : float or array_like, shape (3,)
        Proportional gain of (22), > 0: one for the three Earth-frame axes (x, y, psi) or
        one per axis (force per speed: N s/m, N s/m, N m s/rad in SI; bis units under
        :mod:`vessel_control.core.laws.scaling`).
    k_i : float or array_like, shape (3,)
        Gain of the saturated integral term ``k_I sigma[z]``, >= 0, one or one per axis
        (N, N, N m).
    kappa : float or array_like, shape (3,)
        Leakage of ``z_dot = s - kappa z``, > 0 (1/s), one or one per axis.
    integral_knee : float or array_like, shape (3,)
        z_k of the integral term ``k_I sigma[z / z_k]``, > 0, one or one per axis: 1 is
        the paper's ``k_I sigma[z]``. ``k_I`` is then what the term can carry (N, N, N m)
        and ``k_I / z_k`` its gain per unit of z, set apart (docs/tuning.md).
    rho : float
        Exponent of ``[s]^rho``, in (0, 1].
    lam : array_like, shape (3,)
        Diagonal of Lambda in ``s = e_dot + Lambda e``, each > 0 (1/s).
    beta : array_like, shape (3,)
        Leakage beta_i of (23), each >= 0 (use a dead zone when 0).
    k_hat0 : array_like, shape (3,)
        Initial adaptive gains K_i(0), each > 0 (not given in the paper; 0.1).
    proportional : {"power", "saturated"}
        ``k_p [s]^rho`` of (22) or ``k_p sigma[s]`` of variant (30).
    sigma : {"saturation", "tanh"}
        The bounded function sigma of the integral term.
    theta : {"error", "state"}
        ``theta = ||[e_T, e_T_dot]||`` (our reading) or ``||[eta, eta_dot]||`` (literal).
    sign_epsilon : float
        Smoothing of the literal ``sign(s) = s / (||s|| + eps)``, > 0.
    dead_zone : float
        Adaptation stops while ``||s|| <= dead_zone`` (15); 0 disables it.
    discretization : {"implicit", "explicit"}
        See :mod:`vessel_control.core.laws.adaptive`.
    nominal_inertia : array_like, shape (3,)
        Lower estimate m_i of the Earth-frame inertia (kg, kg, kg m^2), implicit form only.
        ``m_i / h`` caps the gain of the whole law on axis i (docs/tuning.md): a
        bandwidth cap as well as an inertia bound.
    model_inertia : array_like, shape (3,), optional
        The inertia J_i (kg, kg, kg m^2) with which ``loop_delay``'s prediction moves s
        over the commands in flight; None (the default) uses ``nominal_inertia``. A tuned
        ``nominal_inertia`` far below J_i (a low bandwidth cap) would make that prediction
        overshoot by J_i / m_i: give the vessel's inertia here.
    k_hat_max : float or array_like, shape (3,)
        Upper bound of each K_i (inf for none), one for all or one per K_0, K_1, K_2.
    z_max : float or array_like, shape (3,)
        Bound of each element of z (inf for none), one or one per axis.
    tau_max : array_like, shape (3,), optional
        Body-frame actuator limits (N, N, N m); the command is clipped and the
        integrator and gains are frozen while it is (anti-windup).
    loop_delay : float
        Known loop delay D (s), >= 0: the time from the instant the state is measured
        (the odometry's stamp) to the instant a command computed from it acts, beyond
        the sample-and-hold. With D > 0 the implicit form predicts the surface over the
        commands already sent (see :meth:`AdaptiveController.step_values`). 0 for none.
    actuator_lag : float
        The actuators' first-order time constant T_a (s), >= 0: with T_a > 0 the command
        goes through the lead ``(1 + T_a p) / (1 + T_r p)`` before it is clipped and sent,
        so that the actuators answer as a lag of ``compensated_lag``
        (:mod:`vessel_control.core.laws.lead`). 0 (the default) for none.
    compensated_lag : float
        T_r (s), the lag the actuators show through the lead: in (0, actuator_lag] when
        ``actuator_lag`` > 0, unused (0) otherwise.
    braking : array_like, shape (3,)
        The deceleration a_i per Earth-frame axis (law units) the surface may ask for: far
        from the reference the position term of s follows the braking curve
        ``sqrt(2 a_i |e_i|)`` instead of ``lambda_i e_i``
        (:mod:`vessel_control.core.laws.surface`). inf (the default): the paper's surface.
    predict_sample : bool
        Implicit form only. True: the implicit step solves for the surface the command
        meets one command period h on, its position term moved by the measured e_dot
        (``lambda h e_dot``, or the braking curve's change): the law then brings s to its
        target over the period instead of leaving the drift of ``Lambda e`` to the next
        sample. False (the default): the paper's form, the drift left out.
    observer_time : float
        T_o (s), >= 0: with T_o > 0 the law subtracts from its Earth-frame command the
        disturbance observed from the measured velocity and the commands in force, through
        a first-order filter of T_o (:mod:`vessel_control.core.laws.observer`; it uses
        ``model_inertia``, ``loop_delay`` and ``actuator_lag``). 0 (the default): none.

    """

    k_p: float = 10.0
    k_i: float = 25.0
    kappa: float = 0.1
    rho: float = 1.0
    lam: tuple = (1.0, 2.0, 2.0)
    beta: tuple = (0.01, 0.01, 0.01)
    k_hat0: tuple = (0.1, 0.1, 0.1)
    proportional: str = "power"
    sigma: str = "saturation"
    theta: str = "error"
    sign_epsilon: float = 0.001
    dead_zone: float = 0.0
    discretization: str = "implicit"
    nominal_inertia: tuple = (1.0, 1.0, 0.1)
    model_inertia: tuple = None
    k_hat_max: float = math.inf
    z_max: float = math.inf
    tau_max: tuple = None
    loop_delay: float = 0.0
    integral_knee: float = 1.0
    actuator_lag: float = 0.0
    compensated_lag: float = 0.0
    braking: tuple = (math.inf, math.inf, math.inf)
    predict_sample: bool = False
    observer_time: float = 0.0

    def __post_init__(self):
        for name, bounds in GAIN_RANGES.items():
            value = getattr(self, name)
            if name == "braking":                    # per axis, inf allowed: one for all
                value = _scalar_or_vector(name, value, bounds)
                object.__setattr__(self, name, value if isinstance(value, tuple) else
                                   (value,) * 3)
            elif name in SCALAR_OR_VECTOR_GAINS:
                object.__setattr__(self, name, _scalar_or_vector(name, value, bounds))
            elif name in _VECTOR_GAINS:
                if value is not None:
                    object.__setattr__(self, name,
                                       tuple(vector_in(name, value, bounds).tolist()))
            else:
                object.__setattr__(self, name, scalar(name, value, bounds))
        for name, kinds in GAIN_CHOICES.items():
            if getattr(self, name) not in kinds:
                raise ParameterError(f"{name} must be one of {kinds}, got {getattr(self, name)!r}")
        if not isinstance(self.predict_sample, (bool, np.bool_)):
            raise ParameterError(f"predict_sample must be true or false, got "
                                 f"{self.predict_sample!r}")
        object.__setattr__(self, "predict_sample", bool(self.predict_sample))
        if self.predict_sample and self.discretization != "implicit":
            raise ParameterError("predict_sample needs discretization implicit (the explicit "
                                 "form is the paper's literal law)")
        if any(k > bound for k, bound in zip(self.k_hat0, self.axes("k_hat_max"))):
            raise ParameterError("k_hat0 must not exceed k_hat_max")
        if self.actuator_lag > 0.0 and not 0.0 < self.compensated_lag <= self.actuator_lag:
            raise ParameterError(f"compensated_lag must be in (0, actuator_lag = "
                                 f"{self.actuator_lag:g} s] when actuator_lag > 0, got "
                                 f"{self.compensated_lag:g}")

    def with_(self, **changes):
        """Return a copy with some fields changed (validated again)."""
        return replace(self, **changes)

    def axes(self, name):
        """
        Return a gain of :data:`SCALAR_OR_VECTOR_GAINS` as three floats.

        A scalar is repeated: the x, y and psi values (K_0, K_1, K_2 for ``k_hat_max``).
        """
        if name not in SCALAR_OR_VECTOR_GAINS:
            raise ParameterError(f"{name} is not one of {SCALAR_OR_VECTOR_GAINS}")
        value = getattr(self, name)
        return value if isinstance(value, tuple) else (value, value, value)


def _scalar_or_vector(name, value, bounds):
    """
    Return a scalar as a float, three values as a tuple of floats, each within ``bounds``.

    Raises
    ------
    ShapeError
        For an array that is not a scalar or three values.
    ParameterError
        Naming ``name`` (``name[i]`` for an element) for a value outside ``bounds``.

    """
    if isinstance(value, (bool, np.bool_)):
        raise ParameterError(f"{name} must be a number, got {value!r}")
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"{name} must be a number or three numbers, got {value!r}") from exc
    if array.ndim == 0:
        return bounds.check(name, float(array))
    if array.shape != (3,):
        raise ShapeError(f"{name} must be a number or have shape (3,), got shape {array.shape}")
    return tuple(bounds.check(f"{name}[{i}]", v) for i, v in enumerate(array.tolist()))


@dataclass
class AdaptiveState:
    """Internal state of controller O: the integrator z and the gains K_i."""

    z: np.ndarray = field(default_factory=lambda: np.zeros(3))
    k_hat: np.ndarray = field(default_factory=lambda: np.full(3, 0.1))
