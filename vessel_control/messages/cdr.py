"""
Reading a few message types straight from their serialized (CDR) bytes, without ROS.

A subscription created with ``raw=True`` hands its callback the message as the
middleware carries it; reading the few fields a node needs from those bytes costs a
few microseconds, where rclpy's conversion into a Python message builds every nested
object (an ``Odometry`` took about 55 µs here, a 31-point horizon 630 µs). Only the
layouts of the types below, plain CDR (XCDR1) as ROS 2 serializes them, little- or
big-endian; anything else raises :class:`~vessel_control.messages.read.MessageError`.

The writers do the reverse for the messages the nodes send every step: a publisher's
``publish`` takes the bytes as they are. They write little-endian with zero padding;
rclpy's deserialization of them gives the same message as the builders of
:mod:`vessel_control.messages.build` (tested).
"""

import math
import struct

import numpy as np

from vessel_control.messages.read import MessageError, NS_PER_S

__all__ = ["clock_from_cdr", "clock_to_cdr", "joint_state_from_cdr", "JointStateSerializer",
           "odometry_from_cdr", "odometry_to_cdr", "planar_wrench_to_cdr",
           "pose_transform_to_cdr", "state_to_odometry_cdr", "wrench_from_cdr", "wrench_to_cdr"]

_ENDIAN = {b"\x00\x00": ">", b"\x00\x01": "<"}
_LITTLE = b"\x00\x01"
# Little-endian layouts read in one call each: the stamp and the first string's length;
# a string's length; the doubles of the messages below.
_STAMP = struct.Struct("<iI")
_STAMP_LENGTH = struct.Struct("<iII")
_LENGTH = struct.Struct("<I")
_DOUBLES = {n: struct.Struct(f"<{n}d") for n in (6, 7)}


class _Cursor:
    """A position in a CDR payload; alignment counts from after the 4-byte header."""

    __slots__ = ("data", "end", "offset")

    def __init__(self, data):
        data = bytes(data)
        if len(data) < 4 or data[0:2] not in _ENDIAN:
            raise MessageError("not a plain CDR message (unknown encapsulation header)")
        self.end = _ENDIAN[data[0:2]]
        self.data = data
        self.offset = 4

    def _align(self, size):
        self.offset += (-(self.offset - 4)) % size

    def unpack(self, code, size, count=1):
        self._align(size)
        try:
            values = struct.unpack_from(f"{self.end}{count}{code}", self.data, self.offset)
        except struct.error as exc:
            raise MessageError(f"truncated message: {exc}") from None
        self.offset += size * count
        return values

    def count(self, field):
        value = self.unpack("I", 4)[0]
        if value > len(self.data):
            raise MessageError(f"{field}: a sequence of {value} cannot fit the message")
        return value

    def stamp(self):
        sec, nanosec = self.unpack("i", 4)[0], self.unpack("I", 4)[0]
        return sec * NS_PER_S + nanosec

    def string(self):
        length = self.unpack("I", 4)[0]
        raw = self.data[self.offset:self.offset + length]
        if len(raw) != length or length == 0:
            raise MessageError("truncated message: a string runs past the end")
        self.offset += length
        return raw[:-1].decode("utf-8")


def _string_at(data, offset):
    """Return ``(text, offset after it)`` of the CDR string at ``offset`` (little-endian)."""
    length = _LENGTH.unpack_from(data, offset)[0]
    end = offset + 4 + length
    if length == 0 or end > len(data):
        raise struct.error("a string runs past the end")
    return data[offset + 4:end - 1].decode("utf-8"), end


def _aligned(offset, size):
    """Return ``offset`` moved on to a multiple of ``size`` counted after the header."""
    return offset + (-(offset - 4)) % size


def _header_and_frame(data):
    """Little-endian bytes: ``(stamp_ns, frame_id, offset after it)``; struct.error if short."""
    sec, nanosec, length = _STAMP_LENGTH.unpack_from(data, 4)
    end = 16 + length
    if length == 0 or end > len(data):
        raise struct.error("a string runs past the end")
    return sec * NS_PER_S + nanosec, data[16:end - 1].decode("utf-8"), end


def odometry_from_cdr(data):
    """
    Read a serialized ``nav_msgs/Odometry``.

    Returns
    -------
    tuple
        ``(stamp_ns, frame_id, child_frame_id, position (x, y, z), orientation
        (x, y, z, w), linear (x, y, z), angular (x, y, z))``, floats as in the message.

    """
    if data[0:2] == _LITTLE:
        # The usual case, in a few struct calls; anything short or odd is read again below,
        # which names what is wrong.
        try:
            stamp, frame_id, offset = _header_and_frame(data)
            child_frame_id, offset = _string_at(data, _aligned(offset, 4))
            offset = _aligned(offset, 8)
            pose = _DOUBLES[7].unpack_from(data, offset)
            twist = _DOUBLES[6].unpack_from(data, offset + 8 * (7 + 36))
            return (stamp, frame_id, child_frame_id, pose[0:3], pose[3:7], twist[0:3],
                    twist[3:6])
        except (struct.error, UnicodeDecodeError):
            pass
    cursor = _Cursor(data)
    stamp = cursor.stamp()
    frame_id, child_frame_id = cursor.string(), cursor.string()
    pose = cursor.unpack("d", 8, 7 + 36)
    twist = cursor.unpack("d", 8, 6)
    return stamp, frame_id, child_frame_id, pose[0:3], pose[3:7], twist[0:3], twist[3:6]


def clock_from_cdr(data):
    """Read a serialized ``rosgraph_msgs/Clock``: its time (ns)."""
    if data[0:2] == _LITTLE and len(data) >= 12:
        sec, nanosec = _STAMP.unpack_from(data, 4)
        return sec * NS_PER_S + nanosec
    return _Cursor(data).stamp()


def wrench_from_cdr(data):
    """
    Read a serialized ``geometry_msgs/WrenchStamped``.

    Returns
    -------
    tuple
        ``(stamp_ns, frame_id, force (x, y, z), torque (x, y, z))``.

    """
    if data[0:2] == _LITTLE:
        try:
            stamp, frame_id, offset = _header_and_frame(data)
            values = _DOUBLES[6].unpack_from(data, _aligned(offset, 8))
            return stamp, frame_id, values[0:3], values[3:6]
        except (struct.error, UnicodeDecodeError):
            pass
    cursor = _Cursor(data)
    stamp = cursor.stamp()
    frame_id = cursor.string()
    values = cursor.unpack("d", 8, 6)
    return stamp, frame_id, values[0:3], values[3:6]


def joint_state_from_cdr(data, names_cache=None):
    """
    Read a serialized ``sensor_msgs/JointState``: ``(stamp_ns, frame_id, name, position)``.

    ``name`` is a list of str, ``position`` a float array; velocity and effort are not
    read. ``names_cache``, a dict kept by the caller between messages, holds the bytes of
    the last ``name`` sequence and its strings: a stream whose names never change (the
    controller's internals) then compares those bytes instead of decoding 18 strings.
    """
    cursor = _Cursor(data)
    stamp = cursor.stamp()
    frame_id = cursor.string()
    start = cursor.offset
    cached = None if names_cache is None else names_cache.get("bytes")
    if cached is not None and cursor.data.startswith(cached, start):
        names = list(names_cache["names"])
        cursor.offset = start + len(cached)
    else:
        count = cursor.count("name")
        names = [cursor.string() for _ in range(count)]
        if names_cache is not None:
            names_cache["bytes"] = cursor.data[start:cursor.offset]
            names_cache["names"] = tuple(names)
    length = cursor.count("position")
    position = np.array(cursor.unpack("d", 8, length) if length else (), dtype=float)
    return stamp, frame_id, names, position


# --- writing ----------------------------------------------------------------------------
_HEADER = b"\x00\x01\x00\x00"       # plain CDR, little-endian, as rclpy serializes
_CLOCK = struct.Struct("<4siI")


class _Writer:
    """Builds a little-endian CDR payload; alignment counts from after the header."""

    __slots__ = ("parts", "size")

    def __init__(self):
        self.parts = [_HEADER]
        self.size = 0

    def _align(self, size):
        pad = (-self.size) % size
        if pad:
            self.parts.append(bytes(pad))
            self.size += pad

    def pack(self, code, size, *values):
        self._align(size)
        self.parts.append(struct.pack(f"<{len(values)}{code}", *values))
        self.size += size * len(values)

    def stamp(self, stamp_ns):
        sec, nanosec = divmod(int(stamp_ns), NS_PER_S)
        self.pack("i", 4, sec)
        self.pack("I", 4, nanosec)

    def string(self, text):
        data = text.encode("utf-8") + b"\x00"
        self.pack("I", 4, len(data))
        self.parts.append(data)
        self.size += len(data)

    def value(self):
        return b"".join(self.parts)


_LAYOUTS = {}


def _layout(kind, frames, doubles):
    """
    Return ``(Struct, frames' bytes)`` of a message: stamp, the strings ``frames``, doubles.

    ``doubles`` is the Struct format of what follows the strings (8-aligned); the strings
    are fixed per publisher, so each layout is built once (at most 64 kept).
    """
    key = (kind, frames)
    found = _LAYOUTS.get(key)
    if found is None:
        out = _Writer()
        out.stamp(0)
        for frame in frames:
            out.string(frame)
        out._align(8)
        prefix = out.value()[4 + 8:]
        if len(_LAYOUTS) > 64:
            _LAYOUTS.clear()
        found = _LAYOUTS[key] = (struct.Struct(f"<4siI{len(prefix)}s{doubles}"), prefix)
    return found


def odometry_to_cdr(stamp_ns, frame_id, child_frame_id, position, orientation, linear,
                    angular):
    """
    Serialize a ``nav_msgs/Odometry`` with zero covariances, as rclpy would.

    ``position``, ``linear`` and ``angular`` are (x, y, z), ``orientation`` (x, y, z, w),
    floats. A publisher's ``publish`` takes the bytes as they are.
    """
    # The covariances are zero bytes (the struct's padding: 36 doubles each).
    layout, prefix = _layout("odometry", (frame_id, child_frame_id), "7d288x6d288x")
    sec, nanosec = divmod(int(stamp_ns), NS_PER_S)
    return layout.pack(_HEADER, sec, nanosec, prefix, *position, *orientation, *linear,
                       *angular)


def state_to_odometry_cdr(eta, nu, stamp_ns, frame_id, child_frame_id):
    """
    Serialize the ``nav_msgs/Odometry`` that ``state_to_odometry`` builds.

    The same fields and values (yaw to quaternion by the same arithmetic) as
    :func:`vessel_control.messages.build.state_to_odometry`, as bytes.
    """
    half = 0.5 * float(eta[2])
    return odometry_to_cdr(stamp_ns, frame_id, child_frame_id,
                           (float(eta[0]), float(eta[1]), 0.0),
                           (0.0, 0.0, math.sin(half), math.cos(half)),
                           (float(nu[0]), float(nu[1]), 0.0), (0.0, 0.0, float(nu[2])))


def planar_wrench_to_cdr(tau, stamp_ns, frame_id):
    """
    Serialize the ``WrenchStamped`` of :func:`~vessel_control.messages.build.vector_to_wrench`.

    ``[X, Y, N]`` as force.x, force.y and torque.z, the rest zero.
    """
    return wrench_to_cdr(stamp_ns, frame_id, (float(tau[0]), float(tau[1]), 0.0),
                         (0.0, 0.0, float(tau[2])))


def wrench_to_cdr(stamp_ns, frame_id, force, torque):
    """Serialize a ``geometry_msgs/WrenchStamped``; ``force``, ``torque`` (x, y, z) floats."""
    layout, prefix = _layout("wrench", (frame_id,), "6d")
    sec, nanosec = divmod(int(stamp_ns), NS_PER_S)
    return layout.pack(_HEADER, sec, nanosec, prefix, *force, *torque)


def pose_transform_to_cdr(eta, stamp_ns, frame_id, child_frame_id):
    """
    Serialize a ``tf2_msgs/TFMessage`` of one transform: ``child_frame_id`` at ``eta``.

    The planar pose ``[x, y, psi]`` (m, rad) of the body frame in ``frame_id``, yaw to
    quaternion as :func:`state_to_odometry_cdr` does.
    """
    out = _Writer()
    out.pack("I", 4, 1)
    out.stamp(stamp_ns)
    out.string(frame_id)
    out.string(child_frame_id)
    half = 0.5 * float(eta[2])
    out.pack("d", 8, float(eta[0]), float(eta[1]), 0.0, 0.0, 0.0, math.sin(half),
             math.cos(half))
    return out.value()


def clock_to_cdr(stamp_ns):
    """Serialize a ``rosgraph_msgs/Clock``."""
    sec, nanosec = divmod(int(stamp_ns), NS_PER_S)
    return _CLOCK.pack(_HEADER, sec, nanosec)


class JointStateSerializer:
    """
    Serializes ``sensor_msgs/JointState`` messages of fixed ``frame_id`` and ``name``.

    Everything but the stamp and the positions is the same in each message, so it is
    serialized once; :meth:`serialize` adds the stamp and ``position`` (velocity and
    effort empty).
    """

    def __init__(self, frame_id, names):
        if not names:
            raise ValueError("names must not be empty")
        out = _Writer()
        out.stamp(0)
        out.string(frame_id)
        out.pack("I", 4, len(names))
        for name in names:
            out.string(name)
        self.count = len(names)
        self._prefix = out.value()[4 + 8:]           # after the header and the stamp
        out.pack("I", 4, self.count)
        out._align(8)
        self._middle = out.value()[4 + 8 + len(self._prefix):]
        self._format = struct.Struct(f"<{self.count}d")
        self._suffix = struct.pack("<2I", 0, 0)

    def serialize(self, stamp_ns, position):
        """Return the message's bytes; ``position`` holds one float per name."""
        sec, nanosec = divmod(int(stamp_ns), NS_PER_S)
        return b"".join((_HEADER, struct.pack("<iI", sec, nanosec), self._prefix,
                         self._middle, self._format.pack(*position), self._suffix))
