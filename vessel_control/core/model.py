"""
The 3-DOF surface vessel model of the paper, equations (1)-(3).

Notation follows Fossen and the paper:

* ``eta = [x, y, psi]``: Earth-frame position (m) and yaw (rad);
* ``nu = [u, v, r]``: body-frame surge, sway (m/s) and yaw rate (rad/s), the paper's ``v``;
* ``tau = [X, Y, N]``: body-frame forces (N) and yaw moment (N m);
* ``d``: body-frame disturbance ``d_E`` of (1), same units as ``tau``.

The state of the plant is ``x = [eta, nu]`` (6,), and :func:`VesselModel.derivative`
is the pure function ``f(t, x, tau, d) -> x_dot`` that every integrator calls.
"""

from dataclasses import dataclass, field
import math

import numpy as np

from vessel_control.core.validate import as_matrix, positive_definite

__all__ = ["PAPER_D", "PAPER_M", "VesselModel", "rotation", "rotation_derivative", "wrap_angle"]

#: Inertia matrix M of the paper's Section 4 (the supply vessel of its ref. [14]).
PAPER_M = np.array([[1.1274, 0.0, 0.0],
                    [0.0, 1.8902, -0.0744],
                    [0.0, -0.0744, 0.1274]])
#: Damping matrix D of the paper's Section 4.
PAPER_D = np.array([[0.0358, 0.0, 0.0],
                    [0.0, 0.1183, -0.0124],
                    [0.0, -0.0124, 0.0308]])


def rotation(psi):
    """R(psi) of (2): maps body-frame rates to Earth-frame rates, shape (3, 3)."""
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_derivative(psi, r):
    """dR/dt = R(psi) S(r) for yaw rate ``r``, shape (3, 3)."""
    c, s = math.cos(psi), math.sin(psi)
    return r * np.array([[-s, -c, 0.0], [c, -s, 0.0], [0.0, 0.0, 0.0]])


def wrap_angle(angle):
    """Wrap an angle (rad, scalar or array) to (-pi, pi]."""
    if isinstance(angle, float):
        # The scalar path of the control step: math is ~20 times faster than numpy here.
        wrapped = math.fmod(angle + math.pi, _TWO_PI)
        if wrapped <= 0.0:
            wrapped += _TWO_PI
        return wrapped - math.pi
    wrapped = np.remainder(np.asarray(angle, dtype=float) + math.pi, _TWO_PI) - math.pi
    # remainder maps +pi to -pi; the interval is closed at +pi.
    wrapped = np.where(wrapped == -math.pi, math.pi, wrapped)
    return float(wrapped) if np.ndim(wrapped) == 0 else wrapped


_TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class VesselModel:
    """
    Vessel model (1)-(2) with inertia ``M`` and damping ``D``.

    Parameters
    ----------
    M : array_like, shape (3, 3)
        Inertia matrix including added mass, symmetric positive definite
        (kg, kg, kg m^2 on the diagonal).
    D : array_like, shape (3, 3)
        Linear damping matrix, positive definite (its symmetric part).

    Raises
    ------
    ParameterError
        If M is not symmetric positive definite or D not positive definite.

    """

    M: np.ndarray = field(default_factory=lambda: PAPER_M.copy())
    D: np.ndarray = field(default_factory=lambda: PAPER_D.copy())

    def __post_init__(self):
        inertia = positive_definite("M", as_matrix("M", self.M), symmetric=True)
        damping = positive_definite("D", as_matrix("D", self.D), symmetric=False)
        object.__setattr__(self, "M", inertia)
        object.__setattr__(self, "D", damping)
        object.__setattr__(self, "_M_inv", np.linalg.inv(inertia))
        # Row-major floats for the pure-Python right-hand side.
        object.__setattr__(self, "_M_inv_rows", tuple(map(tuple, self._M_inv.tolist())))
        object.__setattr__(self, "_D_rows", tuple(map(tuple, damping.tolist())))

    def derivative(self, t, state, tau, d=None):
        """
        Right-hand side of (1)-(2): ``x_dot = f(t, x, tau, d)``.

        Parameters
        ----------
        t : float
            Time (s); the model itself is time invariant.
        state : array_like, shape (6,)
            ``[x, y, psi, u, v, r]``.
        tau : array_like, shape (3,)
            Body-frame command [X, Y, N].
        d : array_like, shape (3,), optional
            Body-frame disturbance ``d_E`` of (1).

        Returns
        -------
        ndarray, shape (6,)
            ``[eta_dot, nu_dot]`` with ``eta_dot = R(psi) nu`` (2) and
            ``nu_dot = M^-1 (tau + d - D nu)`` (1).

        """
        nu = state[3:6]
        force = np.asarray(tau, dtype=float) - self.D @ nu
        if d is not None:
            force = force + d
        out = np.empty(6)
        out[0:3] = rotation(state[2]) @ nu
        out[3:6] = self._M_inv @ force
        return out

    def derivative_values(self, state, tau, d):
        """
        :meth:`derivative` on plain floats: ``state`` (6,), ``tau``, ``d`` (3,) tuples.

        Returns a tuple of six floats; the same arithmetic as :meth:`derivative`.
        """
        x, y, psi, u, v, r = state
        (d00, d01, d02), (d10, d11, d12), (d20, d21, d22) = self._D_rows
        f0 = tau[0] + d[0] - (d00 * u + d01 * v + d02 * r)
        f1 = tau[1] + d[1] - (d10 * u + d11 * v + d12 * r)
        f2 = tau[2] + d[2] - (d20 * u + d21 * v + d22 * r)
        (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = self._M_inv_rows
        c, s = math.cos(psi), math.sin(psi)
        return (c * u - s * v, s * u + c * v, r,
                m00 * f0 + m01 * f1 + m02 * f2,
                m10 * f0 + m11 * f1 + m12 * f2,
                m20 * f0 + m21 * f1 + m22 * f2)

    # Earth-frame, robot-like form (3).
    def J(self, psi):
        """Return J = R M R^T of (3) at yaw ``psi``, shape (3, 3)."""
        rot = rotation(psi)
        return rot @ self.M @ rot.T

    def C(self, psi, r):
        """Return C = R M dR^T/dt of (3) at yaw ``psi`` and yaw rate ``r``, shape (3, 3)."""
        return rotation(psi) @ self.M @ rotation_derivative(psi, r).T

    def F(self, psi):
        """Return F = R D R^T of (3) at yaw ``psi``, shape (3, 3)."""
        rot = rotation(psi)
        return rot @ self.D @ rot.T
