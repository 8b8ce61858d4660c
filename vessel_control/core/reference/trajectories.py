"""
Desired trajectories: ``sample(t) -> (eta_d, eta_d_dot, eta_d_ddot)``, analytically.

All three are Earth-frame quantities (m, rad; m/s, rad/s; m/s^2, rad/s^2), shape (3,)
each. The yaw reference is returned unwrapped (continuous); tracking errors are
wrapped where they are formed (:func:`vessel_control.core.vessel.model.wrap_angle`).
"""

import math

import numpy as np

from vessel_control.core.errors import ParameterError
from vessel_control.core.validate import as_vector, positive, scalar

__all__ = ["EllipseTrajectory", "RestToRestTrajectory", "StationKeepingTrajectory", "Trajectory",
           "TranslatedTrajectory", "bezier_blend"]


class Trajectory:
    """Base class of the desired trajectories."""

    def sample(self, t):
        """``(eta_d, eta_d_dot, eta_d_ddot)`` at time ``t`` (s), each shape (3,)."""
        raise NotImplementedError

    def sample_values(self, t):
        """
        Return :meth:`sample` at ``t`` as three tuples of three floats: the same values.

        The offline loop's path (numpy's per-call cost dominates on 3-vectors); a
        trajectory with a faster way overrides it, with the same arithmetic.
        """
        eta, eta_dot, eta_ddot = self.sample(t)
        return tuple(eta.tolist()), tuple(eta_dot.tolist()), tuple(eta_ddot.tolist())

    def sample_many(self, times):
        """Sample at an array of times: three arrays of shape (N, 3)."""
        samples = [self.sample(float(t)) for t in np.asarray(times, dtype=float)]
        return tuple(np.array([s[k] for s in samples]).reshape(-1, 3) for k in range(3))


class EllipseTrajectory(Trajectory):
    """
    The turning ellipse of the paper's Experiment 1.

    ``eta_d(t) = [cx + ax sin(w t), cy + ay cos(w t), psi0 + yaw_rate t]``; the
    paper's values are ``ax = 10 m, ay = 15 m, w = 0.2 rad/s, yaw_rate = 0.2 rad/s,
    psi0 = pi/2``, centred at the origin.
    """

    def __init__(self, semi_axis_x=10.0, semi_axis_y=15.0, angular_rate=0.2,
                 yaw_rate=0.2, initial_yaw=math.pi / 2.0, center=(0.0, 0.0)):
        self.semi_axis_x = scalar("semi_axis_x", semi_axis_x)
        self.semi_axis_y = scalar("semi_axis_y", semi_axis_y)
        self.angular_rate = scalar("angular_rate", angular_rate)
        self.yaw_rate = scalar("yaw_rate", yaw_rate)
        self.initial_yaw = scalar("initial_yaw", initial_yaw)
        self.center = as_vector("center", center, size=2)

    @classmethod
    def from_period(cls, period, **kwargs):
        """Ellipse traversed once every ``period`` seconds (must be > 0)."""
        return cls(angular_rate=2.0 * math.pi / positive("period", period), **kwargs)

    def sample(self, t):
        w, ax, ay = self.angular_rate, self.semi_axis_x, self.semi_axis_y
        s, c = math.sin(w * t), math.cos(w * t)
        eta = np.array([self.center[0] + ax * s, self.center[1] + ay * c,
                        self.initial_yaw + self.yaw_rate * t])
        eta_dot = np.array([ax * w * c, -ay * w * s, self.yaw_rate])
        eta_ddot = np.array([-ax * w * w * s, -ay * w * w * c, 0.0])
        return eta, eta_dot, eta_ddot

    def sample_values(self, t):
        # sample()'s arithmetic on floats: float64 and Python floats round alike.
        w, ax, ay = self.angular_rate, self.semi_axis_x, self.semi_axis_y
        s, c = math.sin(w * t), math.cos(w * t)
        cx, cy = self.center.tolist()
        return ((cx + ax * s, cy + ay * c, self.initial_yaw + self.yaw_rate * t),
                (ax * w * c, -ay * w * s, self.yaw_rate),
                (-ax * w * w * s, -ay * w * w * c, 0.0))


def bezier_blend(tau):
    """
    Phi(tau) of the paper's Experiment 2 and its first two derivatives in tau.

    ``Phi = tau^5 (252 - 1050 tau + 1800 tau^2 - 1575 tau^3 + 700 tau^4 - 126 tau^5)``,
    the degree-10 polynomial with ``Phi(0) = 0, Phi(1) = 1`` and its first four
    derivatives zero at both ends. ``tau`` is clamped to [0, 1].
    """
    if tau <= 0.0:
        return 0.0, 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0, 0.0
    coeffs = (252.0, -1050.0, 1800.0, -1575.0, 700.0, -126.0)   # of tau^5 ... tau^10
    phi = dphi = ddphi = 0.0
    for k, a in enumerate(coeffs):
        n = 5 + k
        phi += a * tau ** n
        dphi += a * n * tau ** (n - 1)
        ddphi += a * n * (n - 1) * tau ** (n - 2)
    return phi, dphi, ddphi


class RestToRestTrajectory(Trajectory):
    """
    Rest-to-rest manoeuvre of Experiment 2 between two poses and times.

    ``eta_d(t) = eta_start + Phi((t - t_start) / (t_final - t_start)) (eta_final - eta_start)``.
    The paper's case is ``eta_start = 0, eta_final = (10 m, 15 m, 0), t in [0, 15 s]``.
    """

    def __init__(self, eta_final=(10.0, 15.0, 0.0), t_final=15.0, eta_start=(0.0, 0.0, 0.0),
                 t_start=0.0):
        self.eta_start = as_vector("eta_start", eta_start)
        self.eta_final = as_vector("eta_final", eta_final)
        self.t_start = scalar("t_start", t_start)
        self.t_final = scalar("t_final", t_final)
        if not self.t_final > self.t_start:
            raise ParameterError(
                f"t_final must be greater than t_start, got t_start={self.t_start}, "
                f"t_final={self.t_final}")

    def sample(self, t):
        span = self.t_final - self.t_start
        phi, dphi, ddphi = bezier_blend((t - self.t_start) / span)
        delta = self.eta_final - self.eta_start
        return (self.eta_start + phi * delta, (dphi / span) * delta,
                (ddphi / (span * span)) * delta)


class StationKeepingTrajectory(Trajectory):
    """Hold a constant pose ``eta_hold`` (m, m, rad)."""

    def __init__(self, eta_hold=(0.0, 0.0, 0.0)):
        self.eta_hold = as_vector("eta_hold", eta_hold)

    def sample(self, t):
        return self.eta_hold.copy(), np.zeros(3), np.zeros(3)


class TranslatedTrajectory(Trajectory):
    """
    A trajectory moved by ``[dx, dy]`` (m) in the Earth frame: a fleet vessel's own copy.

    ``eta_d = base eta_d + [dx, dy, 0]``; the rates and accelerations are the base's.
    """

    def __init__(self, base, offset):
        if not isinstance(base, Trajectory):
            raise ParameterError(f"base must be a Trajectory, got {type(base).__name__}")
        self.base = base
        self.offset = as_vector("offset", offset, size=2)
        self._shift = np.array([self.offset[0], self.offset[1], 0.0])

    def sample(self, t):
        eta, eta_dot, eta_ddot = self.base.sample(t)
        return eta + self._shift, eta_dot, eta_ddot
