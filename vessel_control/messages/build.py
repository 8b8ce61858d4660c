"""
Building ROS messages from the core's arrays (imports the message packages).

The inverse of :mod:`vessel_control.messages.read`, with the same frames and integer
nanosecond stamps; values are float64 in the messages and stay bit-exact, except yaw,
which goes through a quaternion (about 1e-16 rad).
"""

from array import array
import math

from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import (PoseStamped, Quaternion, Transform, Twist, Vector3,
                               Vector3Stamped, WrenchStamped)
from nav_msgs.msg import Odometry, Path
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from vessel_control.messages.read import internal_field_names, NS_PER_S

__all__ = ["InternalsMessage", "ns_to_duration", "ns_to_stamp", "poses_to_path",
           "reference_to_trajectory_msg", "state_to_odometry", "vector_stamped",
           "vector_to_wrench", "yaw_to_quaternion"]


def ns_to_stamp(ns):
    """Integer nanoseconds (>= 0) to ``builtin_interfaces/Time``."""
    sec, nanosec = divmod(int(ns), NS_PER_S)
    return Time(sec=sec, nanosec=nanosec)


def ns_to_duration(ns):
    """Integer nanoseconds to ``builtin_interfaces/Duration`` (nanosec in [0, 1e9))."""
    sec, nanosec = divmod(int(ns), NS_PER_S)
    return Duration(sec=sec, nanosec=nanosec)


def yaw_to_quaternion(psi):
    """Rotation by ``psi`` (rad) about z as a ``geometry_msgs/Quaternion``."""
    return Quaternion(x=0.0, y=0.0, z=math.sin(0.5 * psi), w=math.cos(0.5 * psi))


def _vector3(values):
    return Vector3(x=float(values[0]), y=float(values[1]), z=float(values[2]))


def _stamped(msg, stamp_ns, frame_id):
    """Set a message's header: the stamp from integer nanoseconds and the frame."""
    header = msg.header
    header.stamp.sec, header.stamp.nanosec = divmod(int(stamp_ns), NS_PER_S)
    header.frame_id = frame_id
    return msg


def state_to_odometry(eta, nu, stamp_ns, frame_id, child_frame_id, msg=None):
    """
    ``nav_msgs/Odometry`` of the pose ``eta`` (Earth) and body velocity ``nu``.

    Pose ``[x, y, psi]`` in ``frame_id``; twist ``[u, v, r]`` in ``child_frame_id``
    (linear.x surge, linear.y sway, angular.z yaw rate). Covariances stay zero.
    ``msg``, when given, is filled instead of a new message (a publisher that sends
    one message a step saves building it anew).
    """
    msg = _stamped(Odometry() if msg is None else msg, stamp_ns, frame_id)
    msg.child_frame_id = child_frame_id
    pose = msg.pose.pose
    pose.position.x = float(eta[0])
    pose.position.y = float(eta[1])
    half = 0.5 * float(eta[2])
    orientation = pose.orientation
    orientation.x, orientation.y = 0.0, 0.0
    orientation.z, orientation.w = math.sin(half), math.cos(half)
    twist = msg.twist.twist
    twist.linear.x = float(nu[0])
    twist.linear.y = float(nu[1])
    twist.angular.z = float(nu[2])
    return msg


def vector_to_wrench(tau, stamp_ns, frame_id, msg=None):
    """
    ``geometry_msgs/WrenchStamped`` of a planar ``[X, Y, N]`` in ``frame_id``.

    ``msg``, when given, is filled instead of a new message (its other components are
    left as they are: zero).
    """
    msg = _stamped(WrenchStamped() if msg is None else msg, stamp_ns, frame_id)
    wrench = msg.wrench
    wrench.force.x = float(tau[0])
    wrench.force.y = float(tau[1])
    wrench.torque.z = float(tau[2])
    return msg


def vector_stamped(values, stamp_ns, frame_id):
    """``geometry_msgs/Vector3Stamped`` of a 3-vector (x, y, psi components)."""
    msg = Vector3Stamped()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.header.frame_id = frame_id
    msg.vector = _vector3(values)
    return msg


class InternalsMessage:
    """
    Builds the controller's internals of one step as one ``sensor_msgs/JointState``.

    ``name`` lists the fields (``e.x``, ``e.y``, ``e.psi``, ..., ``k_hat.2``; see
    :func:`~vessel_control.messages.read.internal_field_names`) and ``position`` their
    values, so that bag viewers (PlotJuggler, Foxglove) plot each by name. ``velocity``
    and ``effort`` stay empty.

    Parameters
    ----------
    names : sequence of str
        The internals, in order (``e``, ``e_dot``, ``s``, ``eta_d`` and for law O ``z``,
        ``k_hat``).
    frame_id : str
        ``header.frame_id`` (the Earth frame of ``e`` and ``eta_d``).

    """

    def __init__(self, names, frame_id):
        self.names = tuple(names)
        self.fields = internal_field_names(self.names)
        self.frame_id = frame_id

    def build(self, values, stamp_ns):
        """Return the message of ``{name: 3-vector}`` stamped ``stamp_ns``."""
        msg = JointState()
        msg.header.stamp = ns_to_stamp(stamp_ns)
        msg.header.frame_id = self.frame_id
        msg.name = self.fields
        position = array("d")
        for name in self.names:
            position.extend(float(v) for v in values[name])
        msg.position = position
        return msg


def _trajectory_point(eta, eta_dot, eta_ddot):
    """Return a ``MultiDOFJointTrajectoryPoint`` of one sample (``time_from_start`` 0)."""
    transform = Transform()
    transform.translation = Vector3(x=float(eta[0]), y=float(eta[1]), z=0.0)
    transform.rotation = yaw_to_quaternion(float(eta[2]))
    velocity = Twist(linear=Vector3(x=float(eta_dot[0]), y=float(eta_dot[1]), z=0.0),
                     angular=Vector3(x=0.0, y=0.0, z=float(eta_dot[2])))
    acceleration = Twist(linear=Vector3(x=float(eta_ddot[0]), y=float(eta_ddot[1]), z=0.0),
                         angular=Vector3(x=0.0, y=0.0, z=float(eta_ddot[2])))
    return MultiDOFJointTrajectoryPoint(transforms=[transform], velocities=[velocity],
                                        accelerations=[acceleration])


def reference_to_trajectory_msg(reference, frame_id, child_frame_id, points=None):
    """
    ``trajectory_msgs/MultiDOFJointTrajectory`` of a :class:`SampledReference`.

    One joint named ``child_frame_id`` (the vessel). Each point is one sample: transform
    (x, y and yaw in ``frame_id``), velocity (Earth-frame rates: linear.x = x_dot,
    linear.y = y_dot, angular.z = psi_dot) and acceleration (the same layout).
    ``header.stamp`` is the stamp of the first point, ``time_from_start`` counts from it.

    ``points``, when given, is a dict ``{stamp_ns: point}`` of points built before, reused
    for the samples of the same stamps (their ``time_from_start`` set anew) and filled
    with the new ones: a publisher of overlapping horizons builds each sample once. Its
    keys before this reference's first stamp are dropped.
    """
    msg = MultiDOFJointTrajectory()
    first = reference.first_ns
    msg.header.stamp = ns_to_stamp(first)
    msg.header.frame_id = frame_id
    msg.joint_names = [child_frame_id]
    out = []
    for k, t_ns in enumerate(reference.times_ns):
        t_ns = int(t_ns)
        point = None if points is None else points.get(t_ns)
        if point is None:
            point = _trajectory_point(reference.eta[k], reference.eta_dot[k],
                                      reference.eta_ddot[k])
            if points is not None:
                points[t_ns] = point
        sec, nanosec = divmod(t_ns - first, NS_PER_S)
        point.time_from_start.sec, point.time_from_start.nanosec = sec, nanosec
        out.append(point)
    if points is not None:
        for stale in [key for key in points if key < first]:
            del points[stale]
    msg.points = out
    return msg


def poses_to_path(times_ns, eta, frame_id):
    """``nav_msgs/Path`` through the poses ``eta`` (N, 3) stamped ``times_ns``."""
    msg = Path()
    msg.header.frame_id = frame_id
    msg.header.stamp = ns_to_stamp(int(times_ns[0]))
    poses = []
    for t_ns, pose in zip(times_ns, eta):
        stamped = PoseStamped()
        stamped.header.frame_id = frame_id
        stamped.header.stamp = ns_to_stamp(int(t_ns))
        stamped.pose.position.x = float(pose[0])
        stamped.pose.position.y = float(pose[1])
        stamped.pose.orientation = yaw_to_quaternion(float(pose[2]))
        poses.append(stamped)
    msg.poses = poses
    return msg
