"""
Reading ROS messages into the core's arrays, without ROS.

Every function here reads fields by attribute only, so it takes the messages of rclpy and
the ones rosbags deserializes from a bag alike, and this module imports no rclpy and no
message package: a recorded run can be analysed where ROS is not installed.

Frames follow REP 103/105: the pose is in an Earth-fixed frame (``odom``) with x east,
y north, yaw counter-clockwise from x; the body frame (``base_link``) has x forward and
y left. Time stamps are handled as integer nanoseconds, the resolution of
``builtin_interfaces/Time``, so that a stamp computed from a step count survives a round
trip exactly. Malformed messages raise :class:`MessageError`, naming the field.
"""

import math

import numpy as np

from vessel_control.core.errors import VesselControlError
from vessel_control.core.reference import SampledReference

__all__ = ["MessageError", "NS_PER_S", "odometry_to_state", "quaternion_to_yaw",
           "stamp_to_ns", "trajectory_msg_to_reference", "vector3_to_array",
           "wrench_to_vector"]


NS_PER_S = 1_000_000_000


class MessageError(VesselControlError):
    """A message cannot be used: a non-finite value, a wrong frame, missing points."""


def stamp_to_ns(stamp):
    """``builtin_interfaces/Time`` or ``Duration`` to integer nanoseconds."""
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def quaternion_to_yaw(q, field="orientation", tolerance=None):
    """
    Yaw (rad, in (-pi, pi]) of a quaternion: the z-y-x (heading) angle of REP 103.

    Roll and pitch, if any, are ignored. Raises :class:`MessageError` for a non-finite
    or zero quaternion, and, when ``tolerance`` is given, for one whose norm differs
    from 1 by more than ``tolerance``.
    """
    values = (q.x, q.y, q.z, q.w)
    if not all(math.isfinite(v) for v in values):
        raise MessageError(f"{field} must be finite, got {values}")
    norm = math.sqrt(sum(v * v for v in values))
    if norm == 0.0:
        raise MessageError(f"{field} is the zero quaternion")
    if tolerance is not None and not abs(norm - 1.0) <= tolerance:
        raise MessageError(f"{field} must be a unit quaternion (norm within {tolerance:g} "
                           f"of 1), got norm {norm:.6g}")
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def _finite(fields, values):
    """Return the values as an array; raise MessageError naming the first non-finite field."""
    for field, value in zip(fields, values):
        if not math.isfinite(value):
            raise MessageError(f"{field} must be finite, got {value}")
    return np.array(values, dtype=float)


def _bounded(fields, values, bound, unit):
    """Raise MessageError naming the first field whose magnitude exceeds ``bound``."""
    for field, value in zip(fields, values):
        if not abs(value) <= bound:
            raise MessageError(f"{field} = {value:g} is beyond the bound {bound:g} {unit}")


_ODOM_POSITION = ("pose.pose.position.x", "pose.pose.position.y")
_ODOM_TWIST = ("twist.twist.linear.x", "twist.twist.linear.y", "twist.twist.angular.z")


def odometry_to_state(msg, limits=None):
    """
    ``(stamp_ns, eta, nu)`` of a ``nav_msgs/Odometry``; yaw in (-pi, pi].

    ``limits`` (an :class:`~vessel_control.params.controller.InputLimits`), when given, bounds the
    position and velocity magnitudes and the quaternion's distance from unit norm.
    Raises :class:`MessageError` naming the first non-finite or out-of-bound field.
    """
    position = msg.pose.pose.position
    eta = np.empty(3)
    eta[0:2] = _finite(_ODOM_POSITION, (position.x, position.y))
    tolerance = None if limits is None else limits.quaternion_tolerance
    eta[2] = quaternion_to_yaw(msg.pose.pose.orientation, "pose.pose.orientation", tolerance)
    twist = msg.twist.twist
    nu = _finite(_ODOM_TWIST, (twist.linear.x, twist.linear.y, twist.angular.z))
    if limits is not None:
        _bounded(_ODOM_POSITION, eta[0:2], limits.position, "m")
        _bounded(_ODOM_TWIST, nu, limits.velocity, "(m/s, rad/s)")
    return stamp_to_ns(msg.header.stamp), eta, nu


def wrench_to_vector(msg, field="wrench"):
    """
    ``(tau, ignored)`` of a ``WrenchStamped``: ``tau = [force.x, force.y, torque.z]``.

    ``ignored`` is True when force.z, torque.x or torque.y is non-zero (a planar model has
    no use for them). Raises :class:`MessageError` if a used component is not finite.
    """
    w = msg.wrench
    tau = _finite((f"{field}.force.x", f"{field}.force.y", f"{field}.torque.z"),
                  (w.force.x, w.force.y, w.torque.z))
    ignored = any(v != 0.0 for v in (w.force.z, w.torque.x, w.torque.y))
    return tau, ignored


def vector3_to_array(vector):
    """Return the (3,) array of a ``geometry_msgs/Vector3``."""
    return np.array([vector.x, vector.y, vector.z], dtype=float)


def trajectory_msg_to_reference(msg, limits=None):
    """
    Build a :class:`SampledReference` from a ``MultiDOFJointTrajectory`` of one joint.

    Every point must carry one transform, one velocity and one acceleration (the
    controller never combines samples of different instants), with strictly increasing
    times. ``limits`` (an :class:`~vessel_control.params.controller.InputLimits`), when given,
    bounds the magnitudes of positions, velocities and accelerations and the
    quaternions' distance from unit norm. Raises :class:`MessageError` naming the point
    and field otherwise.
    """
    if len(msg.joint_names) != 1:
        raise MessageError(f"joint_names must name one joint (the vessel), got {msg.joint_names}")
    if not msg.points:
        raise MessageError("points must not be empty")
    start = stamp_to_ns(msg.header.stamp)
    n = len(msg.points)
    times = np.empty(n, dtype=np.int64)
    eta, eta_dot, eta_ddot = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))
    for k, point in enumerate(msg.points):
        for name in ("transforms", "velocities", "accelerations"):
            if len(getattr(point, name)) != 1:
                raise MessageError(
                    f"points[{k}].{name} must hold one entry, got {len(getattr(point, name))}")
        transform, velocity, acceleration = (point.transforms[0], point.velocities[0],
                                             point.accelerations[0])
        times[k] = start + stamp_to_ns(point.time_from_start)
        eta[k, 0:2] = (transform.translation.x, transform.translation.y)
        eta[k, 2] = quaternion_to_yaw(transform.rotation, f"points[{k}].transforms[0].rotation",
                                      None if limits is None else limits.quaternion_tolerance)
        eta_dot[k] = (velocity.linear.x, velocity.linear.y, velocity.angular.z)
        eta_ddot[k] = (acceleration.linear.x, acceleration.linear.y, acceleration.angular.z)
    for name, array in (("translation", eta), ("velocities", eta_dot),
                        ("accelerations", eta_ddot)):
        bad = np.nonzero(~np.all(np.isfinite(array), axis=1))[0]
        if len(bad):
            raise MessageError(f"points[{bad[0]}].{name} must be finite")
    if limits is not None:
        for name, array, bound, unit in (
                ("translation", eta[:, 0:2], limits.position, "m"),
                ("velocities", eta_dot, limits.velocity, "(m/s, rad/s)"),
                ("accelerations", eta_ddot, limits.acceleration, "(m/s^2, rad/s^2)")):
            bad = np.nonzero(np.any(np.abs(array) > bound, axis=1))[0]
            if len(bad):
                raise MessageError(f"points[{bad[0]}].{name} is beyond the bound "
                                   f"{bound:g} {unit}")
    if np.any(np.diff(times) <= 0):
        raise MessageError("points[].time_from_start must be strictly increasing")
    return SampledReference(times, eta, eta_dot, eta_ddot)
