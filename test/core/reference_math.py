"""Textbook formulas the tests check the package against, kept out of the package."""

from vessel_control.core.vessel.model import rotation, rotation_derivative


def rk4_step(func, t, x, h):
    """One classical Runge-Kutta step of ``x_dot = func(t, x)``."""
    k1 = func(t, x)
    k2 = func(t + 0.5 * h, x + 0.5 * h * k1)
    k3 = func(t + 0.5 * h, x + 0.5 * h * k2)
    k4 = func(t + h, x + h * k3)
    return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def j_derivative(model, psi, r):
    """dJ/dt of J = R M R^T (3) along a motion with yaw rate ``r``, shape (3, 3)."""
    rot, rot_dot = rotation(psi), rotation_derivative(psi, r)
    return rot_dot @ model.M @ rot.T + rot @ model.M @ rot_dot.T
