"""
A reference sampled on a time grid, and its interpolation (numpy only).

The trajectory generator publishes the reference as points ``(t_j, eta_d, eta_d_dot,
eta_d_ddot)`` on a grid of integer nanosecond stamps; the controller reads the sample
for the stamp of its odometry from them. At a grid point the sample is the point itself,
bit for bit. Between points each of the three is taken from the same quintic Hermite
polynomial, which matches position, rate and acceleration at both ends (the quintic
segments of ros2_controllers' joint_trajectory_controller), so pose, rate and
acceleration always belong to one instant.

All quantities are Earth-frame: ``eta_d = [x, y, psi]`` (m, m, rad) and its first two
time derivatives. Times are integers in nanoseconds (the resolution of
``builtin_interfaces/Time``); durations handed to the core are in seconds.
"""

import bisect
import math

import numpy as np

from vessel_control.core.errors import ParameterError, ShapeError

__all__ = ["ReferenceGrid", "SampledReference", "grid_ns", "quintic_hermite", "unwrap_yaw",
           "unwrap_yaw_sequence"]

_TWO_PI = 2.0 * math.pi


def grid_ns(index, period, origin_ns=0):
    """
    Integer stamp (ns) of sample ``index`` of a grid of ``period`` ns from ``origin_ns``.

    Rounded sample by sample, so the grid never drifts from ``index * period``.
    """
    return origin_ns + int(round(index * period))


class ReferenceGrid:
    """
    A trajectory sampled on the grid ``t_j = start + j / sample_rate_hz``.

    Point ``j`` holds ``trajectory.sample(j * h)`` with ``h = 1 / sample_rate_hz``, the
    time the offline simulation uses for its sample ``j`` at the same rate. Before the
    start (``j < 0``) the grid holds the initial pose at rest.

    Parameters
    ----------
    trajectory : Trajectory
        Any core trajectory.
    start_ns : int
        Stamp (ns) of trajectory time 0.
    sample_rate_hz : float
        Points per second, > 0.

    """

    def __init__(self, trajectory, start_ns, sample_rate_hz):
        if not sample_rate_hz > 0.0:
            raise ParameterError(f"sample_rate_hz must be > 0, got {sample_rate_hz}")
        self.trajectory = trajectory
        self.start_ns = int(start_ns)
        self.h = 1.0 / sample_rate_hz
        self.period_ns = 1e9 / sample_rate_hz
        # The points of the last window, by index: the next window overlaps it (a horizon
        # of 0.3 s published every 0.1 s samples each point three times otherwise).
        self._points = {}

    def stamp(self, index):
        """Stamp (ns) of point ``index``."""
        return grid_ns(index, self.period_ns, self.start_ns)

    def point(self, index):
        """``(eta_d, eta_d_dot, eta_d_ddot)`` of point ``index``, each shape (3,)."""
        if index < 0:
            eta, _, _ = self.trajectory.sample(0.0)
            return eta, np.zeros(3), np.zeros(3)
        return self.trajectory.sample(index * self.h)

    def indices(self, first_ns, last_ns):
        """
        Return the indices of the points spanning ``[first_ns, last_ns]``.

        They run from the last point at or before ``first_ns`` to the first point at or
        after ``last_ns``.
        """
        low = math.floor((first_ns - self.start_ns) / self.period_ns)
        high = math.ceil((last_ns - self.start_ns) / self.period_ns)
        while self.stamp(low) > first_ns:
            low -= 1
        while self.stamp(high) < last_ns:
            high += 1
        return range(low, high + 1)

    def window(self, first_ns, last_ns):
        """Return the points spanning ``[first_ns, last_ns]`` as a :class:`SampledReference`."""
        indices = self.indices(first_ns, last_ns)
        held = self._points
        self._points = {j: held[j] if j in held else self.point(j) for j in indices}
        samples = list(self._points.values())
        return SampledReference([self.stamp(j) for j in indices],
                                [s[0] for s in samples], [s[1] for s in samples],
                                [s[2] for s in samples])


def quintic_hermite(s, h, p0, v0, a0, p1, v1, a1):
    """
    Quintic Hermite segment on ``[0, h]`` evaluated at ``s * h``, ``0 <= s <= 1``.

    The polynomial has position, rate and acceleration ``(p0, v0, a0)`` at the start and
    ``(p1, v1, a1)`` at the end of the segment (``h`` seconds long).

    Returns
    -------
    (p, v, a) : ndarray, each the shape of ``p0``

    """
    dp = p1 - p0
    c1 = v0 * h
    c2 = 0.5 * a0 * h * h
    c3 = 10.0 * dp - 6.0 * v0 * h - 4.0 * v1 * h - 1.5 * a0 * h * h + 0.5 * a1 * h * h
    c4 = -15.0 * dp + 8.0 * v0 * h + 7.0 * v1 * h + 1.5 * a0 * h * h - a1 * h * h
    c5 = 6.0 * dp - 3.0 * v0 * h - 3.0 * v1 * h - 0.5 * a0 * h * h + 0.5 * a1 * h * h
    p = p0 + s * (c1 + s * (c2 + s * (c3 + s * (c4 + s * c5))))
    v = (c1 + s * (2.0 * c2 + s * (3.0 * c3 + s * (4.0 * c4 + s * 5.0 * c5)))) / h
    a = (2.0 * c2 + s * (6.0 * c3 + s * (12.0 * c4 + s * 20.0 * c5))) / (h * h)
    return p, v, a


class SampledReference:
    """
    Reference points on strictly increasing integer stamps, interpolated on demand.

    Parameters
    ----------
    times_ns : array_like of int, shape (N,)
        Stamps (ns), strictly increasing, N >= 1.
    eta, eta_dot, eta_ddot : array_like, shape (N, 3)
        Earth-frame pose, rate and acceleration at each stamp. The yaw column may be
        wrapped: it is unwrapped along the points (each step taken as the shortest turn),
        so a reference winding past +-pi interpolates without a jump.

    """

    def __init__(self, times_ns, eta, eta_dot, eta_ddot):
        self.times_ns = np.array([int(t) for t in times_ns], dtype=np.int64)
        if self.times_ns.ndim != 1 or len(self.times_ns) < 1:
            raise ShapeError("times_ns must hold at least one stamp")
        if np.any(np.diff(self.times_ns) <= 0):
            raise ParameterError("times_ns must be strictly increasing")
        arrays = []
        for name, value in (("eta", eta), ("eta_dot", eta_dot), ("eta_ddot", eta_ddot)):
            array = np.array(value, dtype=float).reshape(-1, 3) if len(value) else np.zeros((0, 3))
            if array.shape != (len(self.times_ns), 3):
                raise ShapeError(
                    f"{name} must have shape ({len(self.times_ns)}, 3), got {array.shape}")
            if not np.all(np.isfinite(array)):
                raise ParameterError(f"{name} must be finite")
            arrays.append(array)
        self.eta, self.eta_dot, self.eta_ddot = arrays
        self._unwrap()

    @classmethod
    def from_checked(cls, times_ns, eta, eta_dot, eta_ddot):
        """
        Build a reference from arrays already checked as the constructor checks them.

        ``times_ns`` an int64 array (N,), strictly increasing, N >= 1; ``eta``,
        ``eta_dot``, ``eta_ddot`` finite float arrays (N, 3), taken as they are (the yaw
        column of ``eta`` is unwrapped in place). For a reader that has checked every
        field already, naming it (:func:`vessel_control.messages.read.horizon_to_reference`).
        """
        reference = cls.__new__(cls)
        reference.times_ns = times_ns
        reference.eta, reference.eta_dot, reference.eta_ddot = eta, eta_dot, eta_ddot
        reference._unwrap()
        return reference

    def _unwrap(self):
        self.eta[:, 2] = unwrap_yaw_sequence(self.eta[:, 2])
        # The stamps as Python ints, for the lookups of sample() (bisect, no numpy call).
        self._times = self.times_ns.tolist()

    @property
    def first_ns(self):
        return self._times[0]

    @property
    def last_ns(self):
        return self._times[-1]

    def covers(self, t_ns):
        """Whether ``t_ns`` lies within the points."""
        return self._times[0] <= t_ns <= self._times[-1]

    def sample(self, t_ns):
        """
        ``(eta_d, eta_d_dot, eta_d_ddot)`` at stamp ``t_ns`` (ns), each shape (3,).

        Raises
        ------
        ParameterError
            If ``t_ns`` is outside ``[first_ns, last_ns]`` (no extrapolation).

        """
        t_ns = int(t_ns)
        if not self.covers(t_ns):
            raise ParameterError(
                f"t = {t_ns * 1e-9:.9f} s is outside the reference points "
                f"[{self.first_ns * 1e-9:.9f}, {self.last_ns * 1e-9:.9f}] s")
        times = self._times
        k = bisect.bisect_right(times, t_ns) - 1
        if times[k] == t_ns:
            return self.eta[k].copy(), self.eta_dot[k].copy(), self.eta_ddot[k].copy()
        span_ns = times[k + 1] - times[k]
        s = (t_ns - times[k]) / span_ns
        return quintic_hermite(s, span_ns * 1e-9, self.eta[k], self.eta_dot[k],
                               self.eta_ddot[k], self.eta[k + 1], self.eta_dot[k + 1],
                               self.eta_ddot[k + 1])


def unwrap_yaw(previous, yaw):
    """
    Return the angle equal to ``yaw`` modulo 2 pi that is nearest to ``previous`` (rad).

    ``yaw`` itself, bit for bit, when it is already within pi of ``previous``.
    """
    turns = round((previous - yaw) / _TWO_PI)
    return yaw + turns * _TWO_PI if turns else yaw


def unwrap_yaw_sequence(yaws):
    """Unwrap a sequence of angles (rad) step by step, keeping the first as it is."""
    # On Python floats: the same arithmetic as on numpy's scalars, at a fraction of the cost.
    out = np.asarray(yaws, dtype=float).tolist()
    for i in range(1, len(out)):
        out[i] = unwrap_yaw(out[i - 1], out[i])
    return np.array(out, dtype=float)
