"""
Per-thruster commands and states as ``sensor_msgs/JointState``: one joint per thruster.

The convention of ``thruster_cmd``, ``thruster_states`` (and the names of
``thruster_faults``): ``name`` lists the layout's thrusters, ``position`` is each one's
direction (rad, ``base_link``, from +x towards +y; an azimuth's angle, the fixed
direction of a tunnel or fixed thruster), ``velocity`` its shaft speed (rad/s, SI as
REP 103 asks) and ``effort`` its thrust (N, along the direction; negative astern).
The core works in RPM: :data:`RAD_S_PER_RPM` converts here, at the message boundary.
One message a step carries every thruster, so that a lockstep plant gets one answer per
step and the names say which thruster each value is.
"""

import math

import numpy as np

from vessel_control.messages.read import MessageError, stamp_to_ns

__all__ = ["RAD_S_PER_RPM", "ThrusterMessage", "failed_from_joint_state",
           "thrusters_from_joint_state", "thrusters_to_joint_state"]

#: rad/s per RPM: 2 pi / 60.
RAD_S_PER_RPM = 2.0 * math.pi / 60.0


class ThrusterMessage:
    """
    The thrusters of one message: stamp, speeds, angles, thrusts.

    Attributes
    ----------
    stamp_ns : int
        ``header.stamp`` (ns).
    speeds : ndarray, shape (n,)
        Shaft speeds (RPM), in the layout's order.
    angles : ndarray, shape (n,)
        Directions (rad, ``base_link``).
    thrusts : ndarray, shape (n,) or None
        Thrusts (N); None when the message has no ``effort``.

    """

    __slots__ = ("stamp_ns", "speeds", "angles", "thrusts")

    def __init__(self, stamp_ns, speeds, angles, thrusts):
        self.stamp_ns, self.speeds, self.angles, self.thrusts = stamp_ns, speeds, angles, thrusts


def thrusters_to_joint_state(names, stamp_ns, frame_id, speeds, angles, thrusts):
    """
    Return the ``sensor_msgs/JointState`` of the thrusters ``names``.

    Parameters
    ----------
    names : sequence of str
        The layout's thruster names, in order.
    stamp_ns : int
        ``header.stamp`` (ns).
    frame_id : str
        ``header.frame_id`` (the body frame).
    speeds : array_like, shape (n,)
        Shaft speeds (RPM); published in rad/s.
    angles, thrusts : array_like, shape (n,)
        Directions (rad) and thrusts (N).

    """
    # Here, not at the top: reading (a bag, `vessel_control view`) works without ROS.
    from sensor_msgs.msg import JointState

    from vessel_control.messages.build import ns_to_stamp

    msg = JointState(name=list(names),
                     position=[float(a) for a in angles],
                     velocity=[float(s) * RAD_S_PER_RPM for s in speeds],
                     effort=[float(t) for t in thrusts])
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.header.frame_id = frame_id
    return msg


def _order(msg_names, names, topic):
    """Return the index in the message of each of ``names``; refuse unknown and missing."""
    index = {name: i for i, name in enumerate(msg_names)}
    if len(index) != len(msg_names):
        raise MessageError(f"{topic}: name lists a thruster twice: {list(msg_names)}")
    unknown = [name for name in msg_names if name not in names]
    if unknown:
        raise MessageError(f"{topic}: unknown thruster(s) {unknown}; the thrusters are "
                           f"{list(names)}")
    missing = [name for name in names if name not in index]
    if missing:
        raise MessageError(f"{topic}: thruster(s) {missing} missing; one message carries "
                           f"every thruster of the layout {list(names)}")
    return [index[name] for name in names]


def _field(msg, field, order, topic, names, required=True):
    values = getattr(msg, field)
    if len(values) == 0 and not required:
        return None
    if len(values) != len(msg.name):
        raise MessageError(f"{topic}: {field} has {len(values)} values for {len(msg.name)} "
                           f"names")
    array = np.array([values[i] for i in order], dtype=float)
    bad = np.flatnonzero(~np.isfinite(array))
    if bad.size:
        raise MessageError(f"{topic}: {field} of {names[bad[0]]} must be finite, got "
                           f"{array[bad[0]]}")
    return array


def thrusters_from_joint_state(msg, names, topic="thruster_cmd", thrusts=False):
    """
    Read a thrusters' ``JointState`` in the layout's order: a :class:`ThrusterMessage`.

    Parameters
    ----------
    msg : sensor_msgs.msg.JointState
        Every thruster of ``names`` once, in any order; ``position`` and ``velocity``
        (rad/s) one value each, finite; ``effort`` likewise, or empty.
    names : sequence of str
        The layout's thruster names.
    topic : str
        Named in the errors.
    thrusts : bool
        Require ``effort``.

    Raises
    ------
    MessageError
        Naming the topic and the unknown, missing or repeated thruster, the field of the
        wrong size, or the thruster whose value is not finite.

    """
    order = _order(msg.name, names, topic)
    angles = _field(msg, "position", order, topic, names)
    speeds = _field(msg, "velocity", order, topic, names) / RAD_S_PER_RPM
    effort = _field(msg, "effort", order, topic, names, required=thrusts)
    return ThrusterMessage(stamp_to_ns(msg.header.stamp), speeds, angles, effort)


def failed_from_joint_state(msg, names, topic="thruster_faults"):
    """
    Return the failed thrusters a ``thruster_faults`` message names, a tuple of str.

    Its ``name`` lists the thrusters failed now (none: every one works again); its other
    fields are not read. Raises :class:`MessageError` for a name not in ``names``.
    """
    unknown = [name for name in msg.name if name not in names]
    if unknown:
        raise MessageError(f"{topic}: unknown thruster(s) {unknown}; the thrusters are "
                           f"{list(names)}")
    return tuple(dict.fromkeys(msg.name))
