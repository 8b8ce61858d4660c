"""The model-based linearizing law L of (31): the baseline that knows M and D."""

import math

import numpy as np

from vessel_control.core.laws.base import ControlOutput
from vessel_control.core.validate import positive, positive_vector
from vessel_control.core.vessel.model import VesselModel, wrap_angle

__all__ = ["LinearizingController"]


def _floats(vector):
    """Three Python floats from a sequence or an ndarray."""
    if type(vector) is np.ndarray:
        vector = vector.tolist()
    a, b, c = vector
    return float(a), float(b), float(c)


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
        # Plain floats for the step (numpy costs ~1 us per call on 3-vectors).
        self._lam_values = tuple(self._lam.tolist())
        self._k_p_values = tuple(np.broadcast_to(np.asarray(self.k_p, dtype=float),
                                                 (3,)).tolist())
        self._M_rows = tuple(map(tuple, self.model.M.tolist()))
        self._D_rows = tuple(map(tuple, self.model.D.tolist()))
        self._tau_max_values = None if tau_max is None else tuple(self._tau_max.tolist())

    @property
    def tau_max(self):
        """Return the body-frame actuator limits [X (N), Y (N), N (N m)], or None."""
        return self._tau_max

    def reset(self):
        """Do nothing: the law has no state."""

    def command(self, eta, nu, eta_d, eta_d_dot, eta_d_ddot):
        """``(tau, tau_n, e, e_dot, s)`` for the given state and reference (arrays, no limits)."""
        tau, tau_n, e, e_dot, s = self._values(eta, nu, eta_d, eta_d_dot, eta_d_ddot)
        return np.array(tau), np.array(tau_n), np.array(e), np.array(e_dot), np.array(s)

    def _values(self, eta, nu, eta_d, eta_d_dot, eta_d_ddot):
        """
        Evaluate the law (31) on plain floats: ``(tau, tau_n, e, e_dot, s)`` as tuples.

        With ``R^T J = M R^T``, ``R^T C = M dR^T/dt`` and ``R^T F eta_dot = D nu``, the
        body-frame command is ``tau = M (R^T eta_r_ddot + dR^T/dt eta_r_dot) + D nu -
        R^T k_p s`` and ``tau_n = R tau``: the same law as the matrix form, in an order of
        operations that the batched core (:mod:`vessel_control.core.batch`) repeats.
        """
        x, y, psi = _floats(eta)
        u, v, r = _floats(nu)
        xd, yd, psid = _floats(eta_d)
        dxd, dyd, dpsid = _floats(eta_d_dot)
        ddxd, ddyd, ddpsid = _floats(eta_d_ddot)
        c, s = math.cos(psi), math.sin(psi)
        l0, l1, l2 = self._lam_values
        e0, e1, e2 = x - xd, y - yd, wrap_angle(psi - psid)
        d0, d1, d2 = c * u - s * v - dxd, s * u + c * v - dyd, r - dpsid
        s0, s1, s2 = d0 + l0 * e0, d1 + l1 * e1, d2 + l2 * e2
        a0, a1 = dxd - l0 * e0, dyd - l1 * e1            # eta_r_dot (its yaw not needed)
        b0, b1, b2 = ddxd - l0 * d0, ddyd - l1 * d1, ddpsid - l2 * d2     # eta_r_ddot
        w0 = (c * b0 + s * b1) + r * (c * a1 - s * a0)
        w1 = (c * b1 - s * b0) - r * (c * a0 + s * a1)
        (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = self._M_rows
        (f00, f01, f02), (f10, f11, f12), (f20, f21, f22) = self._D_rows
        k0, k1, k2 = self._k_p_values
        g0, g1, g2 = k0 * s0, k1 * s1, k2 * s2
        X = (m00 * w0 + m01 * w1 + m02 * b2) + (f00 * u + f01 * v + f02 * r) - (c * g0 + s * g1)
        Y = (m10 * w0 + m11 * w1 + m12 * b2) + (f10 * u + f11 * v + f12 * r) - (c * g1 - s * g0)
        N = (m20 * w0 + m21 * w1 + m22 * b2) + (f20 * u + f21 * v + f22 * r) - g2
        return ((X, Y, N), (c * X - s * Y, s * X + c * Y, N), (e0, e1, e2), (d0, d1, d2),
                (s0, s1, s2))

    def step_values(self, eta, nu, eta_d, eta_d_dot, eta_d_ddot, stamp=None):
        """:meth:`step` as tuples ``(tau, tau_n, e, e_dot, s, z, k_hat, saturated)``."""
        tau, tau_n, e, e_dot, s = self._values(eta, nu, eta_d, eta_d_dot, eta_d_ddot)
        saturated = False
        if self._tau_max is not None:
            (X, Y, N), (m0, m1, m2) = tau, self._tau_max_values
            if abs(X) > m0 or abs(Y) > m1 or abs(N) > m2:
                saturated = True
                X, Y, N = min(m0, max(-m0, X)), min(m1, max(-m1, Y)), min(m2, max(-m2, N))
                c, s_ = math.cos(float(eta[2])), math.sin(float(eta[2]))
                tau, tau_n = (X, Y, N), (c * X - s_ * Y, s_ * X + c * Y, N)
        return tau, tau_n, e, e_dot, s, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), saturated

    def step(self, eta, nu, eta_d, eta_d_dot, eta_d_ddot, stamp=None):
        """Compute one control step as a :class:`ControlOutput` (the law is static)."""
        values = self.step_values(eta, nu, eta_d, eta_d_dot, eta_d_ddot, stamp=stamp)
        rows = np.array(values[:7])
        return ControlOutput(tau=rows[0], tau_n=rows[1], e=rows[2], e_dot=rows[3], s=rows[4],
                             z=rows[5], k_hat=rows[6], saturated=values[7])
