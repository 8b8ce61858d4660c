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
from vessel_control.core.reference.grid import SampledReference

__all__ = ["INTERNAL_COMPONENTS", "INTERNAL_NAMES", "MessageError", "NS_PER_S",
           "check_point_entries", "horizon_to_reference", "internal_field_names",
           "internals_from_fields",
           "joint_state_to_internals", "odometry_fields_to_state", "odometry_to_state",
           "quaternion_to_yaw", "stamp_to_ns", "trajectory_msg_to_reference",
           "trajectory_rows_to_reference", "vector3_to_array", "wrench_fields_to_vector",
           "wrench_to_vector"]


NS_PER_S = 1_000_000_000


class MessageError(VesselControlError):
    """A message cannot be used: a non-finite value, a wrong frame, missing points."""


#: The controller's internals, in the order it publishes them (z and k_hat: law O only).
INTERNAL_NAMES = ("e", "e_dot", "s", "eta_d", "z", "k_hat")
#: The components of each internal: x, y, psi, or the three diagonal gains of K_hat.
INTERNAL_COMPONENTS = {"e": ("x", "y", "psi"), "e_dot": ("x", "y", "psi"),
                       "s": ("x", "y", "psi"), "eta_d": ("x", "y", "psi"),
                       "z": ("x", "y", "psi"), "k_hat": ("0", "1", "2")}


def internal_field_names(names):
    """
    Return the field names of the internals ``names`` in one message.

    ``["e.x", "e.y", "e.psi", ..., "k_hat.0", "k_hat.1", "k_hat.2"]``: the ``name`` of the
    controller's ``sensor_msgs/JointState`` of internals, three per internal, in order.
    """
    return [f"{name}.{component}" for name in names for component in INTERNAL_COMPONENTS[name]]


def joint_state_to_internals(msg):
    """
    Read the controller's internals from its ``sensor_msgs/JointState``.

    Returns
    -------
    (int, dict)
        The stamp (ns) and ``{name: (3,) array}`` of each internal the message holds.

    Raises
    ------
    MessageError
        If ``name`` and ``position`` differ in length, or a name is not one of the
        fields of :func:`internal_field_names` with all three components, in order.

    """
    return internals_from_fields(stamp_to_ns(msg.header.stamp), list(msg.name), msg.position)


def internals_from_fields(stamp_ns, fields, values):
    """:func:`joint_state_to_internals` of a JointState's stamp, ``name`` and ``position``."""
    if len(fields) != len(values):
        raise MessageError(f"name has {len(fields)} entries but position {len(values)}")
    names = []
    for index in range(0, len(fields), 3):
        name = fields[index].partition(".")[0]
        if name not in INTERNAL_COMPONENTS or \
                fields[index:index + 3] != internal_field_names([name]):
            raise MessageError(f"name[{index}:{index + 3}] must be the three components of "
                               f"an internal ({', '.join(INTERNAL_NAMES)}), got "
                               f"{fields[index:index + 3]}")
        names.append(name)
    array = np.asarray(values, dtype=float)
    return stamp_ns, {name: array[3 * k:3 * k + 3] for k, name in enumerate(names)}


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
    return _yaw((q.x, q.y, q.z, q.w), field, tolerance)


def _yaw(values, field, tolerance):
    """Yaw of the quaternion ``values`` = (x, y, z, w); see :func:`quaternion_to_yaw`."""
    if not all(math.isfinite(v) for v in values):
        raise MessageError(f"{field} must be finite, got {values}")
    norm = math.sqrt(sum(v * v for v in values))
    if norm == 0.0:
        raise MessageError(f"{field} is the zero quaternion")
    if tolerance is not None and not abs(norm - 1.0) <= tolerance:
        raise MessageError(f"{field} must be a unit quaternion (norm within {tolerance:g} "
                           f"of 1), got norm {norm:.6g}")
    x, y, z, w = values
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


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
    position, q = msg.pose.pose.position, msg.pose.pose.orientation
    twist = msg.twist.twist
    return odometry_fields_to_state(
        stamp_to_ns(msg.header.stamp), (position.x, position.y), (q.x, q.y, q.z, q.w),
        (twist.linear.x, twist.linear.y, twist.angular.z), limits)


def odometry_fields_to_state(stamp_ns, position, orientation, twist, limits=None):
    """
    ``(stamp_ns, eta, nu)`` from an odometry's fields, checked as :func:`odometry_to_state`.

    ``position`` is ``(x, y)``, ``orientation`` the quaternion ``(x, y, z, w)`` and
    ``twist`` ``(linear.x, linear.y, angular.z)``.
    """
    # On floats, one array each at the end: this runs on every odometry.
    x, y = position[0], position[1]
    isfinite = math.isfinite
    if not (isfinite(x) and isfinite(y)):
        _finite(_ODOM_POSITION, (x, y))          # raises, naming the field
    tolerance = None if limits is None else limits.quaternion_tolerance
    yaw = _yaw(orientation, "pose.pose.orientation", tolerance)
    if not all(isfinite(v) for v in twist):
        _finite(_ODOM_TWIST, twist)
    if limits is not None:
        _bounded(_ODOM_POSITION, (x, y), limits.position, "m")
        _bounded(_ODOM_TWIST, twist, limits.velocity, "(m/s, rad/s)")
    return stamp_ns, np.array((x, y, yaw), dtype=float), np.array(twist, dtype=float)


def wrench_to_vector(msg, field="wrench"):
    """
    ``(tau, ignored)`` of a ``WrenchStamped``: ``tau = [force.x, force.y, torque.z]``.

    ``ignored`` is True when force.z, torque.x or torque.y is non-zero (a planar model has
    no use for them). Raises :class:`MessageError` if a used component is not finite.
    """
    w = msg.wrench
    return wrench_fields_to_vector((w.force.x, w.force.y, w.force.z),
                                   (w.torque.x, w.torque.y, w.torque.z), field)


def wrench_fields_to_vector(force, torque, field="wrench"):
    """``(tau, ignored)`` from a wrench's ``force`` and ``torque`` (x, y, z); see above."""
    tau = _finite((f"{field}.force.x", f"{field}.force.y", f"{field}.torque.z"),
                  (force[0], force[1], torque[2]))
    ignored = any(v != 0.0 for v in (force[2], torque[0], torque[1]))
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
    rows = []
    for k, point in enumerate(msg.points):
        check_point_entries(k, len(point.transforms), len(point.velocities),
                            len(point.accelerations))
        transform, velocity, acceleration = (point.transforms[0], point.velocities[0],
                                             point.accelerations[0])
        q = transform.rotation
        rows.append((stamp_to_ns(point.time_from_start),
                     transform.translation.x, transform.translation.y, (q.x, q.y, q.z, q.w),
                     (velocity.linear.x, velocity.linear.y, velocity.angular.z),
                     (acceleration.linear.x, acceleration.linear.y, acceleration.angular.z)))
    return trajectory_rows_to_reference(stamp_to_ns(msg.header.stamp), list(msg.joint_names),
                                        rows, limits)


def check_point_entries(k, transforms, velocities, accelerations):
    """Raise MessageError unless point ``k`` holds one transform, velocity and acceleration."""
    for name, count in (("transforms", transforms), ("velocities", velocities),
                        ("accelerations", accelerations)):
        if count != 1:
            raise MessageError(f"points[{k}].{name} must hold one entry, got {count}")


def trajectory_rows_to_reference(start_ns, joint_names, rows, limits=None):
    """
    Build the :class:`SampledReference` of a trajectory's fields, checked as above.

    ``rows`` holds one ``(time_from_start_ns, x, y, (qx, qy, qz, qw), (x_dot, y_dot,
    psi_dot), (x_ddot, y_ddot, psi_ddot))`` per point (see
    :func:`trajectory_msg_to_reference`).
    """
    values = np.ones((len(rows), 24))
    for k, (_, x, y, rotation, velocity, acceleration) in enumerate(rows):
        values[k, 1:3], values[k, 4:8] = (x, y), rotation
        values[k, (9, 10, 14)], values[k, (16, 17, 21)] = velocity, acceleration
    return horizon_to_reference(start_ns, joint_names, [row[0] for row in rows], values,
                                limits)


def horizon_to_reference(start_ns, joint_names, offsets_ns, values, limits=None):
    """
    Build the :class:`SampledReference` of a horizon's arrays, checked as above.

    ``offsets_ns`` holds each point's ``time_from_start`` (int ns) and ``values`` its
    fields, one row (24,) per point as
    :func:`~vessel_control.messages.horizon_cdr.horizon_from_cdr` reads them:
    translation x, y at columns 1, 2, the rotation's quaternion (x, y, z, w) at 4-7, the
    velocity's linear x, y and angular z at 9, 10, 14, the acceleration's at 16, 17, 21.
    """
    if len(joint_names) != 1:
        raise MessageError(f"joint_names must name one joint (the vessel), got {joint_names}")
    n = len(offsets_ns)
    if not n:
        raise MessageError("points must not be empty")
    times = np.array([start_ns + offset for offset in offsets_ns], dtype=np.int64)
    tolerance = None if limits is None else limits.quaternion_tolerance
    q = values[:, 4:8]
    # The checks of _yaw, on all points at once; the first point that fails is read again
    # by _yaw, which names its problem. The norm sums in _yaw's order (bit for bit).
    with np.errstate(invalid="ignore", over="ignore"):
        norm = np.sqrt(q[:, 0] * q[:, 0] + q[:, 1] * q[:, 1] + q[:, 2] * q[:, 2]
                       + q[:, 3] * q[:, 3])
        bad = ~np.isfinite(q).all(axis=1) | (norm == 0.0)
        if tolerance is not None:
            bad |= ~(np.abs(norm - 1.0) <= tolerance)
    if bad.any():
        k = int(np.argmax(bad))
        _yaw(tuple(q[k].tolist()), f"points[{k}].transforms[0].rotation", tolerance)
    eta = np.empty((n, 3))
    eta[:, 0:2] = values[:, 1:3]
    eta[:, 2] = [math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
                 for x, y, z, w in q.tolist()]
    eta_dot, eta_ddot = values[:, (9, 10, 14)], values[:, (16, 17, 21)]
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
    return SampledReference.from_checked(times, eta, eta_dot, eta_ddot)
