"""
What both control laws share: their names, the tracking errors (19) and one step's output.

Both laws compute the Earth-frame generalized force ``tau_n`` from the tracking errors
(19) and send the body-frame command ``tau = R^T(psi) tau_n`` (the paper's (3):
``tau_n = R tau``). Controller O, the paper's adaptive law, is in
:mod:`vessel_control.core.laws.adaptive`; the linearizing law L of (31) in
:mod:`vessel_control.core.laws.linearizing`.
"""

from dataclasses import dataclass

import numpy as np

from vessel_control.core.errors import ParameterError
from vessel_control.core.vessel.model import rotation, wrap_angle

__all__ = ["ControlOutput", "delivered", "LAWS", "LAW_SYMBOLS", "law_name",
           "signed_power", "three_floats", "tracking_errors", "unit_saturation"]

#: The two laws: controller O of (22)-(23) and the linearizing baseline L of (31).
LAWS = ("adaptive", "linearizing")
#: The paper's letters for them, used in tables and legends and accepted on the command
#: line as aliases.
LAW_SYMBOLS = {"adaptive": "O", "linearizing": "L"}


def law_name(name):
    """
    Return the law called ``name`` or by its letter (``O``, ``L``): 'adaptive' or 'linearizing'.

    Raises
    ------
    ParameterError
        For any other name.

    """
    for law, symbol in LAW_SYMBOLS.items():
        if name in (law, symbol):
            return law
    raise ParameterError(f"law must be one of {', '.join(LAWS)} (or O, L), got {name!r}")


def unit_saturation(x):
    """sigma[x] of (22): element-wise ``x`` if ``|x| < 1`` else ``sign(x)``."""
    return np.clip(x, -1.0, 1.0)


def signed_power(x, rho):
    """[x]^rho = sign(x) |x|^rho, element-wise."""
    return np.sign(x) * np.abs(x) ** rho


def tracking_errors(eta, nu, eta_d, eta_d_dot):
    """
    Earth-frame tracking errors ``e_T = eta - eta_d`` and ``e_T_dot`` of (19).

    The yaw error is wrapped to (-pi, pi], so a reference that winds past +-pi
    causes no 2 pi jump. ``nu`` is the body-frame velocity; ``eta_dot = R(psi) nu``.
    """
    e = np.asarray(eta, dtype=float) - eta_d
    e[2] = wrap_angle(e[2])
    eta_dot = rotation(eta[2]) @ nu
    return e, eta_dot - eta_d_dot, eta_dot


@dataclass
class ControlOutput:
    """One control step: the command and the internals it was computed from."""

    tau: np.ndarray         # body-frame command [X, Y, N]
    tau_n: np.ndarray       # Earth-frame generalized force, tau = R^T tau_n
    e: np.ndarray           # tracking error e_T (yaw wrapped)
    e_dot: np.ndarray       # its rate
    s: np.ndarray           # sliding surface (19)
    z: np.ndarray           # integrator state used for this command
    k_hat: np.ndarray       # adaptive gains used for this command
    saturated: bool = False


def three_floats(vector):
    """Return three Python floats from a sequence or an ndarray (tolist is the fast path)."""
    if type(vector) is np.ndarray:
        vector = vector.tolist()
    a, b, c = vector
    return float(a), float(b), float(c)


def delivered(tau, commanded, tolerance):
    """
    Return whether the wrench ``tau`` the vessel got is the ``commanded`` one.

    Within ``tolerance`` of it on every axis, plus a floor of that share of its largest
    element (a near-zero axis of a large command).
    """
    x, y, n = three_floats(tau)
    c0, c1, c2 = three_floats(commanded)
    floor = tolerance * max(abs(c0), abs(c1), abs(c2))
    return (abs(x - c0) <= tolerance * abs(c0) + floor
            and abs(y - c1) <= tolerance * abs(c1) + floor
            and abs(n - c2) <= tolerance * abs(c2) + floor)
