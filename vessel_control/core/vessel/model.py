"""
The 3-DOF surface vessel model of the paper, equations (1)-(3).

Notation follows Fossen and the paper:

* ``eta = [x, y, psi]``: Earth-frame position (m) and yaw (rad);
* ``nu = [u, v, r]``: body-frame surge, sway (m/s) and yaw rate (rad/s), the paper's ``v``;
* ``tau = [X, Y, N]``: body-frame forces (N) and yaw moment (N m);
* ``d``: body-frame disturbance ``d_E`` of (1), same units as ``tau``;
* ``nu_c``: body-frame velocity of an irrotational current (m/s, no yaw component,
  :class:`~vessel_control.core.vessel.current.Current`), None for still water.

The state of the plant is ``x = [eta, nu]`` (6,), and :func:`VesselModel.derivative`
is the pure function ``f(t, x, tau, d, nu_c) -> x_dot`` that every integrator calls. In a
current the damping acts on the relative velocity ``nu_r = nu - nu_c`` (Fossen 2011,
Section 8.3); ``eta_dot = R(psi) nu`` stays the velocity over ground.
"""

from dataclasses import dataclass, field
import math

import numpy as np

from vessel_control.core.errors import ParameterError
from vessel_control.core.validate import as_matrix, positive_definite

__all__ = ["CYBERSHIP2_LENGTH", "CYBERSHIP2_MASS", "CYBERSHIP2_QUADRATIC", "FossenModel",
           "PAPER_D", "PAPER_M", "VesselModel", "bis_quadratic_damping", "rotation",
           "rotation_derivative", "wrap_angle"]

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

    def derivative(self, t, state, tau, d=None, nu_c=None):
        """
        Right-hand side of (1)-(2): ``x_dot = f(t, x, tau, d, nu_c)``.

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
        nu_c : array_like, shape (3,), optional
            Body-frame current velocity; None (still water) is ``nu_c = 0``.

        Returns
        -------
        ndarray, shape (6,)
            ``[eta_dot, nu_dot]`` with ``eta_dot = R(psi) nu`` (2) and
            ``nu_dot = M^-1 (tau + d - D (nu - nu_c))`` (1) with the damping on the
            relative velocity. The linear model has no Coriolis terms, so the current
            enters through the damping alone, as in the supply vessel of Fossen's
            PythonVehicleSimulator (``vehicles/supply.py``).

        """
        nu = state[3:6]
        nu_r = nu if nu_c is None else np.asarray(nu, dtype=float) - nu_c
        force = np.asarray(tau, dtype=float) - self.D @ nu_r
        if d is not None:
            force = force + d
        out = np.empty(6)
        out[0:3] = rotation(state[2]) @ nu
        out[3:6] = self._M_inv @ force
        return out

    def derivative_values(self, state, tau, d, nu_c=None):
        """
        :meth:`derivative` on plain floats: ``state`` (6,), ``tau``, ``d``, ``nu_c`` (3,).

        Returns a tuple of six floats; the same arithmetic as :meth:`derivative`.
        """
        x, y, psi, u, v, r = state
        (d00, d01, d02), (d10, d11, d12), (d20, d21, d22) = self._D_rows
        if nu_c is None:
            u_r, v_r, r_r = u, v, r
        else:
            u_r, v_r, r_r = u - nu_c[0], v - nu_c[1], r - nu_c[2]
        f0 = tau[0] + d[0] - (d00 * u_r + d01 * v_r + d02 * r_r)
        f1 = tau[1] + d[1] - (d10 * u_r + d11 * v_r + d12 * r_r)
        f2 = tau[2] + d[2] - (d20 * u_r + d21 * v_r + d22 * r_r)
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


# --- the plant with the dynamics the paper's model leaves out -----------------------------

#: CyberShip II, a 1:70 model of a supply vessel (L = 1.255 m, m = 23.8 kg): the quadratic
#: damping coefficients of Skjetne, Smogeli & Fossen (2004), in SI units, Fossen's names.
CYBERSHIP2_LENGTH = 1.255
CYBERSHIP2_MASS = 23.8
CYBERSHIP2_QUADRATIC = {
    "X_|u|u": -1.3274,
    "Y_|v|v": -36.2823, "Y_|r|v": -0.805, "Y_|v|r": -0.845, "Y_|r|r": -3.45,
    "N_|v|v": 5.0437, "N_|r|v": 0.130, "N_|v|r": 0.080, "N_|r|r": -0.75,
}


def bis_quadratic_damping(coefficients=None, length=CYBERSHIP2_LENGTH, mass=CYBERSHIP2_MASS):
    """
    Quadratic damping coefficients made non-dimensional in Fossen's bis system.

    The paper's M and D are the bis-scaled (mass 1, length 1) model of a supply vessel,
    so coefficients measured on another vessel of the class enter in the same scale:
    forces divide by ``m g``, moments by ``m g L``, speeds by ``sqrt(g L)`` and the yaw
    rate by ``sqrt(g / L)``. That gives ``X_|u|u L / m``, ``Y_|v|v L / m``,
    ``Y_|r|v / m``, ``Y_|v|r / m``, ``Y_|r|r / (m L)``, ``N_|v|v / m``,
    ``N_|r|v / (m L)``, ``N_|v|r / (m L)`` and ``N_|r|r / (m L^2)``.

    Parameters
    ----------
    coefficients : dict, optional
        SI coefficients by Fossen's names; CyberShip II's by default.
    length, mass : float
        Length L (m) and mass m (kg) of the vessel they were measured on.

    Returns
    -------
    dict
        The same names, non-dimensional.

    """
    c = CYBERSHIP2_QUADRATIC if coefficients is None else coefficients
    L, m = float(length), float(mass)
    scale = {"X_|u|u": L / m, "Y_|v|v": L / m, "Y_|r|v": 1.0 / m, "Y_|v|r": 1.0 / m,
             "Y_|r|r": 1.0 / (m * L), "N_|v|v": 1.0 / m, "N_|r|v": 1.0 / (m * L),
             "N_|v|r": 1.0 / (m * L), "N_|r|r": 1.0 / (m * L * L)}
    return {name: float(c[name]) * scale[name] for name in scale}


@dataclass(frozen=True)
class FossenModel:
    """
    The vessel with Coriolis-centripetal terms and quadratic damping (Fossen's 3-DOF form).

    ``M nu_dot + C(nu) nu + D nu + D_n(nu) nu = tau + d``, ``eta_dot = R(psi) nu``, with

    * ``C(nu) = C_RB(nu) + C_A(nu) = [[0, 0, -p_v], [0, 0, p_u], [p_v, -p_u, 0]]``,
      ``[p_u, p_v, p_r] = M nu`` (Fossen 2011, *Handbook of Marine Craft Hydrodynamics and
      Motion Control*, eqs. (6.43)-(6.51) with (3.46): the skew-symmetric
      parametrisation is linear in the inertia, so the rigid-body and added-mass parts
      sum to the same form in the total M, whatever their split); scaled by
      ``coriolis`` (1 is the physical value, 0 removes it);
    * ``D_n(nu) = -[[X_|u|u |u|, 0, 0], [0, Y_|v|v |v| + Y_|r|v |r|, Y_|v|r |v| + Y_|r|r |r|],
      [0, N_|v|v |v| + N_|r|v |r|, N_|v|r |v| + N_|r|r |r|]]`` (Fossen 2011, eq. (6.110)),
      with the coefficients of CyberShip II (Skjetne, Smogeli & Fossen 2004, *A nonlinear
      ship manoeuvering model: identification and adaptive control with experiments for
      a model ship*, MIC 25(1)), a 1:70 supply vessel, made non-dimensional like the
      paper's M and D (:func:`bis_quadratic_damping`) and scaled by ``quadratic``.

    With ``coriolis = quadratic = 0`` this is :class:`VesselModel`, to the last bit on
    the :meth:`derivative_values` path.

    In an irrotational current, Earth-fixed and constant, ``nu_c`` in the body frame
    (:mod:`~vessel_control.core.vessel.current`), the damping, quadratic damping and
    Coriolis-centripetal terms act on ``nu_r = nu - nu_c``:
    ``M nu_r_dot + C(nu_r) nu_r + D nu_r + D_n(nu_r) nu_r = tau + d``. This is exact for
    the rigid body too: with ``nu_c_dot = -S(r) nu_c = [r v_c, -r u_c, 0]`` the
    rigid-body terms satisfy ``M_RB nu_dot + C_RB(nu) nu = M_RB nu_r_dot + C_RB(nu_r) nu_r``
    (Fossen 2011, Section 8.3, the property of an irrotational constant current; the
    vector ``C_RB(nu) nu`` is the same for every parametrisation), so the split of M into
    rigid body and added mass is not needed. In the frame moving with such a current the
    vessel moves as in still water, which the tests check. Integrated in ``nu`` (the
    state), it reads
    ``M nu_dot = tau + d - C(nu_r) nu_r - D nu_r - D_n(nu_r) nu_r + M nu_c_dot``; the term
    ``M nu_c_dot`` is the Coriolis of the current and is scaled by ``coriolis`` with
    ``C``, so that ``coriolis = 0`` is :class:`VesselModel`'s current through the damping
    alone. A current whose speed varies enters with the same ``nu_c_dot`` (its own rate of
    change, slow by assumption, is left out).

    Parameters
    ----------
    M, D : array_like, shape (3, 3)
        As for :class:`VesselModel`; M must have ``M[0, 1] = M[0, 2] = 0`` (port-starboard
        symmetry), as Fossen's 3-DOF form assumes.
    coriolis : float
        Scale of C(nu), >= 0.
    quadratic : float
        Scale of the quadratic damping, >= 0.
    coefficients : dict, optional
        Non-dimensional quadratic coefficients by name; :func:`bis_quadratic_damping`
        of CyberShip II by default.

    """

    M: np.ndarray = field(default_factory=lambda: PAPER_M.copy())
    D: np.ndarray = field(default_factory=lambda: PAPER_D.copy())
    coriolis: float = 1.0
    quadratic: float = 1.0
    coefficients: dict = None

    def __post_init__(self):
        base = VesselModel(self.M, self.D)
        if base.M[0, 1] != 0.0 or base.M[0, 2] != 0.0:
            raise ParameterError("M: Fossen's 3-DOF form needs M[0, 1] = M[0, 2] = 0, got "
                                 f"{base.M[0, 1]:g}, {base.M[0, 2]:g}")
        for name in ("coriolis", "quadratic"):
            value = float(getattr(self, name))
            if not (math.isfinite(value) and value >= 0.0):
                raise ParameterError(f"{name} must be a finite number >= 0, got {value}")
            object.__setattr__(self, name, value)
        coefficients = bis_quadratic_damping() if self.coefficients is None else dict(
            self.coefficients)
        missing = set(CYBERSHIP2_QUADRATIC) - set(coefficients)
        if missing:
            raise ParameterError(f"coefficients: missing {sorted(missing)}")
        object.__setattr__(self, "coefficients", coefficients)
        object.__setattr__(self, "M", base.M)
        object.__setattr__(self, "D", base.D)
        object.__setattr__(self, "_base", base)
        q = self.quadratic
        object.__setattr__(self, "_q", tuple(q * coefficients[name] for name in (
            "X_|u|u", "Y_|v|v", "Y_|r|v", "Y_|v|r", "Y_|r|r",
            "N_|v|v", "N_|r|v", "N_|v|r", "N_|r|r")))
        object.__setattr__(self, "_M_rows", tuple(map(tuple, base.M.tolist())))

    def coriolis_matrix(self, nu):
        """C(nu) = C_RB(nu) + C_A(nu), scaled by ``coriolis``, shape (3, 3), skew-symmetric."""
        p = self.M @ np.asarray(nu, dtype=float)
        c = self.coriolis
        return c * np.array([[0.0, 0.0, -p[1]], [0.0, 0.0, p[0]], [p[1], -p[0], 0.0]])

    def quadratic_damping(self, nu):
        """D_n(nu), scaled by ``quadratic``, shape (3, 3)."""
        u, v, r = (abs(float(x)) for x in nu)
        xuu, yvv, yrv, yvr, yrr, nvv, nrv, nvr, nrr = self._q
        return -np.array([[xuu * u, 0.0, 0.0],
                          [0.0, yvv * v + yrv * r, yvr * v + yrr * r],
                          [0.0, nvv * v + nrv * r, nvr * v + nrr * r]])

    def derivative(self, t, state, tau, d=None, nu_c=None):
        """
        ``x_dot = f(t, x, tau, d, nu_c)`` as :meth:`VesselModel.derivative`, shape (6,).

        ``nu_dot = M^-1 (tau + d - C(nu) nu - D nu - D_n(nu) nu)`` in still water; with
        ``nu_c`` (3,), body frame, the terms act on ``nu_r = nu - nu_c`` and
        ``coriolis M nu_c_dot`` is added (the class's notes).
        """
        nu = np.asarray(state[3:6], dtype=float)
        nu_r = nu if nu_c is None else nu - nu_c
        force = (np.asarray(tau, dtype=float) - self.D @ nu_r
                 - self.coriolis_matrix(nu_r) @ nu_r - self.quadratic_damping(nu_r) @ nu_r)
        if nu_c is not None:
            r = nu[2]
            force = force + self.coriolis * (self.M @ np.array([r * nu_c[1], -r * nu_c[0],
                                                                0.0]))
        if d is not None:
            force = force + d
        out = np.empty(6)
        out[0:3] = rotation(state[2]) @ nu
        out[3:6] = self._base._M_inv @ force
        return out

    def derivative_values(self, state, tau, d, nu_c=None):
        """:meth:`derivative` on plain floats (the simulator's RK4 path), a 6-tuple."""
        if nu_c is not None:
            return self._current_values(state, tau, d, nu_c)
        x, y, psi, u, v, r = state
        (m00, _, _), (m10, m11, m12), _ = self._M_rows
        c = self.coriolis
        p_u, p_v = c * m00 * u, c * (m10 * u + m11 * v + m12 * r)
        au, av, ar = abs(u), abs(v), abs(r)
        xuu, yvv, yrv, yvr, yrr, nvv, nrv, nvr, nrr = self._q
        # Extra forces (C(nu) + D_n(nu)) nu moved to the right-hand side.
        extra = (tau[0] + d[0] + r * p_v + xuu * au * u,
                 tau[1] + d[1] - r * p_u + (yvv * av + yrv * ar) * v + (yvr * av + yrr * ar) * r,
                 tau[2] + d[2] - (u * p_v - v * p_u) + (nvv * av + nrv * ar) * v
                 + (nvr * av + nrr * ar) * r)
        return self._base.derivative_values(state, extra, (0.0, 0.0, 0.0))

    def _current_values(self, state, tau, d, nu_c):
        """:meth:`derivative_values` in a current: the terms on ``nu_r`` (class notes)."""
        x, y, psi, u, v, r = state
        u_c, v_c, r_c = nu_c
        u_r, v_r, r_r = u - u_c, v - v_c, r - r_c
        (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = self._M_rows
        c = self.coriolis
        p_u, p_v = c * m00 * u_r, c * (m10 * u_r + m11 * v_r + m12 * r_r)
        au, av, ar = abs(u_r), abs(v_r), abs(r_r)
        xuu, yvv, yrv, yvr, yrr, nvv, nrv, nvr, nrr = self._q
        # The current's Coriolis, c M nu_c_dot with nu_c_dot = [r v_c, -r u_c, 0].
        a_u, a_v = c * r * v_c, -c * r * u_c
        extra = (tau[0] + d[0] + r_r * p_v + xuu * au * u_r + (m00 * a_u + m01 * a_v),
                 tau[1] + d[1] - r_r * p_u + (yvv * av + yrv * ar) * v_r
                 + (yvr * av + yrr * ar) * r_r + (m10 * a_u + m11 * a_v),
                 tau[2] + d[2] - (u_r * p_v - v_r * p_u) + (nvv * av + nrv * ar) * v_r
                 + (nvr * av + nrr * ar) * r_r + (m20 * a_u + m21 * a_v))
        return self._base.derivative_values(state, extra, (0.0, 0.0, 0.0), nu_c)
