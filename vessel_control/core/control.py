"""
What both control laws share, and the model-based linearizing law L of (31).

Both laws compute the Earth-frame generalized force ``tau_n`` from the tracking errors
(19) and send the body-frame command ``tau = R^T(psi) tau_n`` (the paper's (3):
``tau_n = R tau``). Controller O, the paper's adaptive law, is in
:mod:`vessel_control.core.adaptive`.
"""

from dataclasses import dataclass

import numpy as np

from vessel_control.core.errors import ParameterError
from vessel_control.core.model import rotation, VesselModel, wrap_angle
from vessel_control.core.validate import positive, positive_vector

__all__ = ["ControlOutput", "LAWS", "LAW_SYMBOLS", "LinearizingController", "law_name",
           "signed_power", "tracking_errors", "unit_saturation"]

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


class LinearizingController:
    """
    The model-based linearizing law L of (31), our Slotine-Li reading.

    ``tau_n = J eta_r_ddot + C eta_r_dot + F eta_dot - k_p s`` with
    ``eta_r_dot = eta_d_dot - Lambda e_T`` and ``eta_r_ddot = eta_d_ddot - Lambda e_T_dot``.

    Parameters
    ----------
    model : VesselModel
        The M and D the law assumes known.
    k_p : float
        Gain on s, > 0 (the paper uses 10).
    lam : array_like, shape (3,)
        Diagonal of Lambda, each > 0.
    tau_max : array_like, shape (3,), optional
        Body-frame actuator limits.

    """

    def __init__(self, model=None, k_p=10.0, lam=(1.0, 2.0, 2.0), dt=None, tau_max=None):
        self.model = model if model is not None else VesselModel()
        self.k_p = positive("k_p", k_p)
        self._lam = positive_vector("lam", lam)
        self.dt = None if dt is None else positive("dt", dt)
        self._tau_max = None if tau_max is None else positive_vector("tau_max", tau_max)

    def reset(self):
        """Do nothing: the law has no state."""

    def command(self, eta, nu, eta_d, eta_d_dot, eta_d_ddot):
        """``(tau, tau_n, e, e_dot, s)`` for the given state and reference."""
        eta = np.asarray(eta, dtype=float)
        e, e_dot, eta_dot = tracking_errors(eta, np.asarray(nu, dtype=float),
                                            np.asarray(eta_d, dtype=float),
                                            np.asarray(eta_d_dot, dtype=float))
        s = e_dot + self._lam * e
        eta_r_dot = eta_d_dot - self._lam * e
        eta_r_ddot = np.asarray(eta_d_ddot, dtype=float) - self._lam * e_dot
        psi, r = eta[2], eta_dot[2]
        m = self.model
        tau_n = (m.J(psi) @ eta_r_ddot + m.C(psi, r) @ eta_r_dot + m.F(psi) @ eta_dot
                 - self.k_p * s)
        return rotation(psi).T @ tau_n, tau_n, e, e_dot, s

    def step_values(self, eta, nu, eta_d, eta_d_dot, eta_d_ddot, stamp=None):
        """:meth:`step` as tuples ``(tau, tau_n, e, e_dot, s, z, k_hat, saturated)``."""
        out = self.step(eta, nu, eta_d, eta_d_dot, eta_d_ddot)
        return (tuple(out.tau.tolist()), tuple(out.tau_n.tolist()), tuple(out.e.tolist()),
                tuple(out.e_dot.tolist()), tuple(out.s.tolist()), (0.0, 0.0, 0.0),
                (0.0, 0.0, 0.0), out.saturated)

    def step(self, eta, nu, eta_d, eta_d_dot, eta_d_ddot, stamp=None):
        """Compute one control step as a :class:`ControlOutput` (the law is static)."""
        tau, tau_n, e, e_dot, s = self.command(eta, nu, eta_d, eta_d_dot, eta_d_ddot)
        saturated = False
        if self._tau_max is not None and np.any(np.abs(tau) > self._tau_max):
            tau = np.clip(tau, -self._tau_max, self._tau_max)
            tau_n = rotation(eta[2]) @ tau
            saturated = True
        return ControlOutput(tau=tau, tau_n=tau_n, e=e, e_dot=e_dot, s=s, z=np.zeros(3),
                             k_hat=np.zeros(3), saturated=saturated)
