"""
The reference horizon (``trajectory_msgs/MultiDOFJointTrajectory``) as serialized bytes.

The generator publishes a horizon of 31 points ten times a second and the controller
reads each one; field by field that was about 220 ``struct`` calls each way. Every point
the package sends holds one transform, one velocity and one acceleration, so the points'
layout is fixed by their number and where they start: one ``struct.Struct`` per layout
(cached) writes or reads them all at once. A horizon of any other shape, or big-endian,
is read field by field (:func:`trajectory_from_cdr`), which names what is wrong.
"""

import math
import struct

import numpy as np

from vessel_control.messages.cdr import _aligned, _Cursor, _header_and_frame, _LENGTH, \
    _LITTLE, _string_at, _Writer
from vessel_control.messages.read import check_point_entries, NS_PER_S

__all__ = ["POINT_VALUES", "horizon_from_cdr", "reference_to_trajectory_cdr",
           "trajectory_from_cdr"]

#: Values per point in the layout below: the transform's count, translation and rotation
#: (columns 0-7), the velocity's count, linear and angular (8-14), the acceleration's
#: (15-21), and the two ints of ``time_from_start`` (22, 23).
POINT_VALUES = 24
_POINTS = {}
_PREFIXES = {}


def _points_struct(count, offset):
    """
    Return the little-endian Struct of ``count`` points from byte ``offset``.

    Each point holds one transform, one velocity and one acceleration (each count 1);
    the padding between fields depends on where the points start, modulo 8.
    """
    key = (count, (offset - 4) % 8)
    found = _POINTS.get(key)
    if found is None:
        parts, position = ["<"], offset

        def field(code, size, n=1):
            nonlocal position
            pad = (-(position - 4)) % size
            parts.append(f"{pad}x{n}{code}" if pad else f"{n}{code}")
            position += pad + size * n
        for _ in range(count):
            for doubles in (7, 6, 6):
                field("I", 4)
                field("d", 8, doubles)
            field("i", 4)
            field("I", 4)
        if len(_POINTS) > 32:
            _POINTS.clear()
        found = _POINTS[key] = struct.Struct("".join(parts))
    return found


def trajectory_from_cdr(data):
    """
    Read a serialized ``trajectory_msgs/MultiDOFJointTrajectory``, field by field.

    Returns
    -------
    tuple
        ``(stamp_ns, frame_id, joint_names, rows)``, the rows as
        :func:`~vessel_control.messages.read.trajectory_rows_to_reference` takes them.

    Raises
    ------
    MessageError
        If a point holds other than one transform, velocity and acceleration (naming
        it), or the bytes are not such a message.

    """
    cursor = _Cursor(data)
    stamp = cursor.stamp()
    frame_id = cursor.string()
    joint_names = [cursor.string() for _ in range(cursor.count("joint_names"))]
    rows = []
    for k in range(cursor.count("points")):
        transforms = cursor.count(f"points[{k}].transforms")
        values = cursor.unpack("d", 8, 7 * transforms) if transforms else ()
        velocities = cursor.count(f"points[{k}].velocities")
        twist = cursor.unpack("d", 8, 6 * velocities) if velocities else ()
        accelerations = cursor.count(f"points[{k}].accelerations")
        twist_dot = cursor.unpack("d", 8, 6 * accelerations) if accelerations else ()
        offset = cursor.stamp()
        check_point_entries(k, transforms, velocities, accelerations)
        rows.append((offset, values[0], values[1], values[3:7],
                     (twist[0], twist[1], twist[5]), (twist_dot[0], twist_dot[1], twist_dot[5])))
    return stamp, frame_id, joint_names, rows


def _fast_horizon(data):
    """Little-endian points of one entry each, in one call; None for anything else."""
    stamp, frame_id, offset = _header_and_frame(data)
    offset = _aligned(offset, 4)
    joints = _LENGTH.unpack_from(data, offset)[0]
    offset += 4
    if joints > len(data):
        return None
    joint_names = []
    for _ in range(joints):
        name, offset = _string_at(data, _aligned(offset, 4))
        joint_names.append(name)
    offset = _aligned(offset, 4)
    count = _LENGTH.unpack_from(data, offset)[0]
    if not 0 < count <= len(data):
        return None
    flat = _points_struct(count, offset + 4).unpack_from(data, offset + 4)
    values = np.array(flat, dtype=float).reshape(count, POINT_VALUES)
    if not (values[:, (0, 8, 15)] == 1.0).all():
        return None
    offsets = [sec * NS_PER_S + nanosec for sec, nanosec in zip(flat[22::24], flat[23::24])]
    return stamp, frame_id, joint_names, offsets, values


def horizon_from_cdr(data):
    """
    Read a serialized ``MultiDOFJointTrajectory`` as arrays, as the controller uses it.

    Returns
    -------
    tuple
        ``(stamp_ns, frame_id, joint_names, offsets_ns, values)``: per point its
        ``time_from_start`` (int ns, a list) and one row of ``values`` (N, 24), laid out
        as :data:`POINT_VALUES` says; the counts are 1.
        :func:`~vessel_control.messages.read.horizon_to_reference` reads them.

    Raises
    ------
    MessageError
        As :func:`trajectory_from_cdr`.

    """
    if data[0:2] == _LITTLE:
        try:
            found = _fast_horizon(data)
        except (struct.error, UnicodeDecodeError):
            found = None
        if found is not None:
            return found
    # Big-endian, truncated, no points or points of other counts: read field by field,
    # which raises the error that names the field.
    stamp, frame_id, joint_names, rows = trajectory_from_cdr(data)
    values = np.ones((len(rows), POINT_VALUES))
    for k, (_, x, y, rotation, velocity, acceleration) in enumerate(rows):
        values[k, 1:3], values[k, 4:8] = (x, y), rotation
        values[k, (9, 10, 14)], values[k, (16, 17, 21)] = velocity, acceleration
    return stamp, frame_id, joint_names, [row[0] for row in rows], values


def _prefix(frame_id, child_frame_id):
    """Return the bytes between a horizon's stamp and its points' count (per frames)."""
    key = (frame_id, child_frame_id)
    found = _PREFIXES.get(key)
    if found is None:
        out = _Writer()
        out.stamp(0)
        out.string(frame_id)
        out.pack("I", 4, 1)
        out.string(child_frame_id)
        out._align(4)
        if len(_PREFIXES) > 32:
            _PREFIXES.clear()
        found = _PREFIXES[key] = out.value()[4 + 8:]
    return found


def reference_to_trajectory_cdr(reference, frame_id, child_frame_id):
    """
    Serialize the ``MultiDOFJointTrajectory`` that ``reference_to_trajectory_msg`` builds.

    The same header, joint, points and values as
    :func:`vessel_control.messages.build.reference_to_trajectory_msg` (yaw to quaternion
    by the same arithmetic), as bytes.
    """
    first = int(reference.first_ns)
    prefix = _prefix(frame_id, child_frame_id)
    times = reference.times_ns.tolist()
    values = []
    for t_ns, (x, y, psi), (vx, vy, vpsi), (ax, ay, apsi) in zip(
            times, reference.eta.tolist(), reference.eta_dot.tolist(),
            reference.eta_ddot.tolist()):
        half = 0.5 * psi
        sec, nanosec = divmod(int(t_ns) - first, NS_PER_S)
        values += (1, x, y, 0.0, 0.0, 0.0, math.sin(half), math.cos(half),
                   1, vx, vy, 0.0, 0.0, 0.0, vpsi, 1, ax, ay, 0.0, 0.0, 0.0, apsi, sec, nanosec)
    sec, nanosec = divmod(first, NS_PER_S)
    head = struct.pack("<4siI", b"\x00\x01\x00\x00", sec, nanosec) + prefix
    count = struct.pack("<I", len(times))
    return b"".join((head, count, _points_struct(len(times), len(head) + 4).pack(*values)))
