"""The model-based linearizing law L of (31): the baseline that knows M and D."""

import numpy as np

from vessel_control.core.laws.base import ControlOutput, tracking_errors
from vessel_control.core.validate import positive, positive_vector
from vessel_control.core.vessel.model import rotation, VesselModel

__all__ = ["LinearizingController"]


class LinearizingController:
    """
    The model-based linearizing law L of (31), our Slotine-Li reading.

    ``tau_n = J eta_r_ddot + C eta_r_dot + F eta_dot - k_p s`` with
    ``eta_r_dot = eta_d_dot - Lambda e_T`` and ``eta_r_ddot = eta_d_ddot - Lambda e_T_dot``.

    Parameters
    ----------
    model : VesselModel
        The M and D the law assumes known.
    k_p : float or array_like, shape (3,)
        Gain on s, > 0 (the paper uses 10): one for the three Earth-frame axes or one per
        axis (x, y, psi).
    lam : array_like, shape (3,)
        Diagonal of Lambda, each > 0.
    tau_max : array_like, shape (3,), optional
        Body-frame actuator limits.

    """

    def __init__(self, model=None, k_p=10.0, lam=(1.0, 2.0, 2.0), dt=None, tau_max=None):
        self.model = model if model is not None else VesselModel()
        self.k_p = (positive("k_p", k_p) if np.ndim(k_p) == 0
                    else positive_vector("k_p", k_p))
        self._lam = positive_vector("lam", lam)
        self.dt = None if dt is None else positive("dt", dt)
        self._tau_max = None if tau_max is None else positive_vector("tau_max", tau_max)

    @property
    def tau_max(self):
        """Return the body-frame actuator limits [X (N), Y (N), N (N m)], or None."""
        return self._tau_max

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
