"""
Controller O's gains and options, their admissible values, and its state (no step).

The law itself, (22)-(23) and its discrete forms, is
:class:`vessel_control.core.laws.adaptive.AdaptiveController`; the controller's ROS
parameters declare their ranges and choices from :data:`GAIN_RANGES` and
:data:`GAIN_CHOICES`. Each gain states its unit.
"""

from dataclasses import dataclass, field, replace
import math

import numpy as np

from vessel_control.core.errors import ParameterError
from vessel_control.core.validate import (NON_NEGATIVE, POSITIVE, POSITIVE_OR_INF, Range,
                                          scalar, vector_in)

__all__ = ["AdaptiveGains", "AdaptiveState", "DISCRETIZATIONS", "GAIN_CHOICES", "GAIN_RANGES",
           "PROPORTIONAL_KINDS", "SIGMA_KINDS", "THETA_KINDS"]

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
    "k_hat_max": POSITIVE_OR_INF, "z_max": POSITIVE_OR_INF, "tau_max": POSITIVE,
    "loop_delay": NON_NEGATIVE,
}
_VECTOR_GAINS = ("lam", "beta", "k_hat0", "nominal_inertia", "tau_max")
#: The options of controller O and their choices.
GAIN_CHOICES = {"proportional": PROPORTIONAL_KINDS, "sigma": SIGMA_KINDS,
                "theta": THETA_KINDS, "discretization": DISCRETIZATIONS}


@dataclass(frozen=True)
class AdaptiveGains:
    """
    Gains and options of controller O. Defaults are the paper's Section 4.

    Parameters
    ----------
    k_p : float
        Proportional gain of (22), > 0.
    k_i : float
        Gain of the saturated integral term ``k_I sigma[z]``, >= 0.
    kappa : float
        Leakage of ``z_dot = s - kappa z``, > 0 (1/s).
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
    k_hat_max : float
        Upper bound of each K_i (inf for none).
    z_max : float
        Bound of each element of z (inf for none).
    tau_max : array_like, shape (3,), optional
        Body-frame actuator limits (N, N, N m); the command is clipped and the
        integrator and gains are frozen while it is (anti-windup).
    loop_delay : float
        Known loop delay D (s), >= 0: the time from the instant the state is measured
        (the odometry's stamp) to the instant a command computed from it acts, beyond
        the sample-and-hold. With D > 0 the implicit form predicts the surface over the
        commands already sent (see :meth:`AdaptiveController.step_values`). 0 for none.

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
    k_hat_max: float = math.inf
    z_max: float = math.inf
    tau_max: tuple = None
    loop_delay: float = 0.0

    def __post_init__(self):
        for name, bounds in GAIN_RANGES.items():
            value = getattr(self, name)
            if name in _VECTOR_GAINS:
                if value is not None:
                    object.__setattr__(self, name,
                                       tuple(vector_in(name, value, bounds).tolist()))
            else:
                object.__setattr__(self, name, scalar(name, value, bounds))
        for name, kinds in GAIN_CHOICES.items():
            if getattr(self, name) not in kinds:
                raise ParameterError(f"{name} must be one of {kinds}, got {getattr(self, name)!r}")
        if max(self.k_hat0) > self.k_hat_max:
            raise ParameterError("k_hat0 must not exceed k_hat_max")

    def with_(self, **changes):
        """Return a copy with some fields changed (validated again)."""
        return replace(self, **changes)


@dataclass
class AdaptiveState:
    """Internal state of controller O: the integrator z and the gains K_i."""

    z: np.ndarray = field(default_factory=lambda: np.zeros(3))
    k_hat: np.ndarray = field(default_factory=lambda: np.full(3, 0.1))
