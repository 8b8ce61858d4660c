"""Reading odometry, wrenches and joint states from their CDR bytes equals rclpy's reading."""

from hypothesis import given, settings, strategies as st
import numpy as np
import pytest
from rclpy.serialization import serialize_message

from vessel_control.messages.build import InternalsMessage, state_to_odometry, vector_to_wrench
from vessel_control.messages.cdr import joint_state_from_cdr, odometry_from_cdr, wrench_from_cdr
from vessel_control.messages.read import (internal_field_names, joint_state_to_internals,
                                          MessageError, odometry_fields_to_state,
                                          odometry_to_state, wrench_fields_to_vector,
                                          wrench_to_vector)

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
frames = st.text(alphabet=st.characters(min_codepoint=32, max_codepoint=0x2FF), max_size=9)
stamps = st.integers(min_value=0, max_value=2**31 * 10**9 - 1)


@settings(max_examples=200, deadline=None)
@given(st.lists(finite, min_size=6, max_size=6), stamps, frames, frames)
def test_odometry_from_bytes_equals_the_message(values, stamp, frame, child):
    msg = state_to_odometry(values[0:3], values[3:6], stamp, frame, child)
    got_stamp, got_frame, got_child, position, orientation, linear, angular = \
        odometry_from_cdr(serialize_message(msg))
    assert (got_stamp, got_frame, got_child) == (stamp, frame, child)
    q = msg.pose.pose.orientation
    assert orientation == (q.x, q.y, q.z, q.w)
    read = odometry_fields_to_state(got_stamp, position[0:2], orientation,
                                    (linear[0], linear[1], angular[2]))
    want = odometry_to_state(msg)
    assert read[0] == want[0]
    np.testing.assert_array_equal(read[1], want[1])
    np.testing.assert_array_equal(read[2], want[2])


@settings(max_examples=200, deadline=None)
@given(st.lists(finite, min_size=3, max_size=3), stamps, frames)
def test_wrench_from_bytes_equals_the_message(values, stamp, frame):
    msg = vector_to_wrench(values, stamp, frame)
    msg.wrench.torque.x = 0.5
    got_stamp, got_frame, force, torque = wrench_from_cdr(serialize_message(msg))
    assert (got_stamp, got_frame) == (stamp, frame)
    tau, ignored = wrench_fields_to_vector(force, torque)
    want, want_ignored = wrench_to_vector(msg)
    np.testing.assert_array_equal(tau, want)
    assert ignored is want_ignored is True


def test_joint_state_from_bytes_and_its_internals():
    names = ("e", "e_dot", "s", "eta_d", "z", "k_hat")
    values = {name: np.arange(3.0) + 10 * k for k, name in enumerate(names)}
    msg = InternalsMessage(names, "odom").build(values, 1_500_000_001)
    stamp, frame, fields, position = joint_state_from_cdr(serialize_message(msg))
    assert (stamp, frame) == (1_500_000_001, "odom")
    assert fields == internal_field_names(names) == list(msg.name)
    np.testing.assert_array_equal(position, np.concatenate([values[n] for n in names]))
    stamp, read = joint_state_to_internals(msg)
    assert list(read) == list(names)
    for name in names:
        np.testing.assert_array_equal(read[name], values[name])


def test_a_wrong_joint_state_is_refused_naming_the_field():
    msg = InternalsMessage(("e", "s"), "odom").build({"e": [1, 2, 3], "s": [4, 5, 6]}, 0)
    msg.name = ["e.x", "e.y", "e.psi", "s.x", "s.psi", "s.y"]
    with pytest.raises(MessageError, match=r"name\[3:6\]"):
        joint_state_to_internals(msg)
    msg.name = ["e.x"]
    with pytest.raises(MessageError, match="name has 1 entries but position 6"):
        joint_state_to_internals(msg)


def test_bytes_that_are_not_cdr_are_refused():
    with pytest.raises(MessageError, match="encapsulation"):
        odometry_from_cdr(b"\x07\x07\x00\x00abcd")
    data = serialize_message(vector_to_wrench([1.0, 2.0, 3.0], 0, "base_link"))
    with pytest.raises(MessageError, match="truncated"):
        wrench_from_cdr(data[:30])


def test_a_trajectory_from_bytes_gives_the_same_reference():
    from vessel_control.core.reference.grid import ReferenceGrid
    from vessel_control.core.reference.trajectories import EllipseTrajectory
    from vessel_control.messages.build import reference_to_trajectory_msg
    from vessel_control.messages.horizon_cdr import trajectory_from_cdr
    from vessel_control.messages.read import (trajectory_msg_to_reference,
                                              trajectory_rows_to_reference)
    window = ReferenceGrid(EllipseTrajectory(initial_yaw=3.1), 7 * 10**9 + 3, 100.0).window(
        8 * 10**9, 8 * 10**9 + 3 * 10**8)
    msg = reference_to_trajectory_msg(window, "odom", "base_link")
    stamp, frame, joints, rows = trajectory_from_cdr(serialize_message(msg))
    assert (frame, joints) == ("odom", ["base_link"])
    got = trajectory_rows_to_reference(stamp, joints, rows)
    want = trajectory_msg_to_reference(msg)
    for name in ("times_ns", "eta", "eta_dot", "eta_ddot"):
        np.testing.assert_array_equal(getattr(got, name), getattr(want, name), name)
    msg.points[4].velocities = []
    with pytest.raises(MessageError, match=r"points\[4\]\.velocities must hold one entry, got 0"):
        trajectory_from_cdr(serialize_message(msg))


def test_a_joint_state_read_with_a_names_cache_equals_one_read_without():
    names = ("e", "e_dot", "s", "eta_d")
    build = InternalsMessage(names, "odom")
    cache = {}
    for k in range(3):
        msg = build.build({name: np.full(3, k + j) for j, name in enumerate(names)}, k)
        data = serialize_message(msg)
        got = joint_state_from_cdr(data, cache)
        want = joint_state_from_cdr(data)
        assert got[0:3] == want[0:3]
        np.testing.assert_array_equal(got[3], want[3])
    other = InternalsMessage(("e", "s"), "odom").build({"e": [1, 2, 3], "s": [4, 5, 6]}, 9)
    assert joint_state_from_cdr(serialize_message(other), cache)[2] == list(other.name)


@settings(max_examples=200, deadline=None)
@given(st.lists(finite, min_size=6, max_size=6), stamps, frames, frames)
def test_serialized_odometry_and_wrench_are_the_builders_messages(values, stamp, frame, child):
    """What the plant and controller publish as bytes reads back as the built messages."""
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message
    from rosgraph_msgs.msg import Clock

    from vessel_control.messages.build import ns_to_stamp
    from vessel_control.messages.cdr import (clock_to_cdr, planar_wrench_to_cdr,
                                             state_to_odometry_cdr)
    eta, nu = np.array(values[0:3]), np.array(values[3:6])
    assert deserialize_message(state_to_odometry_cdr(eta, nu, stamp, frame, child),
                               Odometry) == state_to_odometry(eta, nu, stamp, frame, child)
    assert deserialize_message(planar_wrench_to_cdr(eta, stamp, frame),
                               WrenchStamped) == vector_to_wrench(eta, stamp, frame)
    assert deserialize_message(clock_to_cdr(stamp), Clock) == Clock(clock=ns_to_stamp(stamp))


@settings(max_examples=100, deadline=None)
@given(st.lists(finite, min_size=18, max_size=18), stamps, frames, st.booleans())
def test_serialized_internals_are_the_builders_message(values, stamp, frame, law_o):
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    from vessel_control.messages.cdr import JointStateSerializer
    names = ("e", "e_dot", "s", "eta_d") + (("z", "k_hat") if law_o else ())
    values = values[:3 * len(names)]
    build = InternalsMessage(names, frame)
    want = build.build({name: values[3 * k:3 * k + 3] for k, name in enumerate(names)}, stamp)
    data = JointStateSerializer(frame, build.fields).serialize(stamp, values)
    assert deserialize_message(data, JointState) == want


def test_a_serialized_horizon_is_the_built_message():
    from rclpy.serialization import deserialize_message
    from trajectory_msgs.msg import MultiDOFJointTrajectory

    from vessel_control.core.reference.grid import ReferenceGrid
    from vessel_control.core.reference.trajectories import EllipseTrajectory
    from vessel_control.messages.build import reference_to_trajectory_msg
    from vessel_control.messages.horizon_cdr import reference_to_trajectory_cdr
    grid = ReferenceGrid(EllipseTrajectory(initial_yaw=3.1), 123, 100.0)
    for first in (0, 5 * 10**9 + 7):
        window = grid.window(first, first + 3 * 10**8)
        for frame in ("odom", "od", "o"):
            data = reference_to_trajectory_cdr(window, frame, "base_link")
            assert deserialize_message(data, MultiDOFJointTrajectory) == \
                reference_to_trajectory_msg(window, frame, "base_link")


# --- the one-call readers and writers against the field-by-field ones -------------------
def _windows():
    """Return horizons of a few lengths, starting on and off the grid."""
    from vessel_control.core.reference.grid import ReferenceGrid
    from vessel_control.core.reference.trajectories import EllipseTrajectory
    grid = ReferenceGrid(EllipseTrajectory(initial_yaw=3.1), 7 * 10**9 + 3, 100.0)
    return [grid.window(first, first + span) for first, span in
            ((8 * 10**9, 3 * 10**8), (8 * 10**9 + 5, 10**6), (9 * 10**9, 10**8))]


@pytest.mark.parametrize("frame", ["o", "od", "odo", "odom", "odom_frame"])
def test_a_horizon_read_in_one_call_is_the_horizon_sent(frame):
    """Every alignment of the points (the frames' lengths move them): the grid's own values."""
    from vessel_control.messages.horizon_cdr import horizon_from_cdr, reference_to_trajectory_cdr
    from vessel_control.messages.read import horizon_to_reference
    for window in _windows():
        for child in ("b", "base_link"):
            data = reference_to_trajectory_cdr(window, frame, child)
            stamp, got_frame, joints, offsets, values = horizon_from_cdr(data)
            assert (stamp, got_frame, joints) == (window.first_ns, frame, [child])
            got = horizon_to_reference(stamp, joints, offsets, values)
            np.testing.assert_array_equal(got.times_ns, window.times_ns)
            np.testing.assert_array_equal(got.eta[:, 0:2], window.eta[:, 0:2])
            # The yaw through its quaternion and back: the same angles, by one whole number
            # of turns (the first is read in (-pi, pi], the rest unwrapped from it).
            turns = (got.eta[:, 2] - window.eta[:, 2]) / (2 * np.pi)
            np.testing.assert_allclose(turns, np.round(turns[0]), rtol=0, atol=1e-14)
            np.testing.assert_array_equal(got.eta_dot, window.eta_dot)
            np.testing.assert_array_equal(got.eta_ddot, window.eta_ddot)


def test_a_horizon_the_fast_reader_cannot_take_is_read_field_by_field():
    from vessel_control.messages.build import reference_to_trajectory_msg
    from vessel_control.messages.horizon_cdr import horizon_from_cdr, trajectory_from_cdr
    from vessel_control.messages.read import horizon_to_reference, trajectory_msg_to_reference
    msg = reference_to_trajectory_msg(_windows()[0], "odom", "base_link")
    msg.joint_names = ["base_link", "other"]
    stamp, _, joints, offsets, values = horizon_from_cdr(serialize_message(msg))
    assert joints == ["base_link", "other"]
    with pytest.raises(MessageError, match="joint_names must name one joint"):
        horizon_to_reference(stamp, joints, offsets, values)
    msg.joint_names = ["base_link"]
    msg.points[3].accelerations = []
    with pytest.raises(MessageError,
                       match=r"points\[3\]\.accelerations must hold one entry, got 0"):
        horizon_from_cdr(serialize_message(msg))
    msg.points[3].accelerations = msg.points[2].accelerations * 2
    with pytest.raises(MessageError,
                       match=r"points\[3\]\.accelerations must hold one entry, got 2"):
        horizon_from_cdr(serialize_message(msg))
    msg.points = msg.points[:2]
    data = serialize_message(msg)
    for cut in range(4, len(data), 7):
        with pytest.raises(MessageError):
            horizon_from_cdr(data[:cut])
    got = horizon_to_reference(*_without_frame(horizon_from_cdr(data)))
    want = trajectory_msg_to_reference(msg)
    assert trajectory_from_cdr(data)[2] == ["base_link"]
    for name in ("times_ns", "eta", "eta_dot", "eta_ddot"):
        np.testing.assert_array_equal(getattr(got, name), getattr(want, name), name)


def _without_frame(read):
    stamp, _, joints, offsets, values = read
    return stamp, joints, offsets, values


def _bad_horizon(point, field, value):
    from vessel_control.messages.build import reference_to_trajectory_msg
    msg = reference_to_trajectory_msg(_windows()[0], "odom", "base_link")
    target = msg.points[point]
    if field == "time":
        target.time_from_start = msg.points[point - 1].time_from_start
    elif field.startswith("rotation"):
        for axis, v in zip("xyzw", value):
            setattr(target.transforms[0].rotation, axis, v)
    elif field == "translation":
        target.transforms[0].translation.y = value
    else:
        getattr(target, field)[0].linear.x = value
    return serialize_message(msg)


@pytest.mark.parametrize("point, field, value, limited, error", [
    (4, "rotation", (0.0, float("nan"), 0.0, 1.0), False,
     r"points\[4\]\.transforms\[0\]\.rotation must be finite"),
    (7, "rotation", (0.0, 0.0, 0.0, 0.0), False,
     r"points\[7\]\.transforms\[0\]\.rotation is the zero quaternion"),
    (9, "rotation", (0.0, 0.0, 0.0, 2.0), True,
     r"points\[9\]\.transforms\[0\]\.rotation must be a unit quaternion"),
    (9, "rotation", (0.0, 0.0, 0.0, 2.0), False, None),
    (2, "translation", float("inf"), False, r"points\[2\]\.translation must be finite"),
    (5, "velocities", float("nan"), False, r"points\[5\]\.velocities must be finite"),
    (6, "velocities", 1e9, True, r"points\[6\]\.velocities is beyond the bound"),
    (8, "accelerations", 1e9, True, r"points\[8\]\.accelerations is beyond the bound"),
    (3, "time", None, False, r"time_from_start must be strictly increasing"),
])
def test_a_bad_horizon_is_refused_naming_the_point(point, field, value, limited, error):
    """The array checks name the point and field, as the point-by-point ones did."""
    from vessel_control.messages.horizon_cdr import horizon_from_cdr
    from vessel_control.messages.read import horizon_to_reference
    from vessel_control.params.controller import InputLimits
    limits = InputLimits() if limited else None
    read = _without_frame(horizon_from_cdr(_bad_horizon(point, field, value)))
    if error is None:
        horizon_to_reference(*read, limits)          # a non-unit quaternion, no tolerance
        return
    with pytest.raises(MessageError, match=error):
        horizon_to_reference(*read, limits)


@settings(max_examples=100, deadline=None)
@given(st.lists(finite, min_size=6, max_size=6), stamps, frames, frames)
def test_the_one_call_readers_equal_the_field_by_field_ones(values, stamp, frame, child):
    """Odometry, wrench and clock: the same fields, and every truncation refused by name."""
    from vessel_control.messages import cdr
    data = cdr.state_to_odometry_cdr(np.array(values[0:3]), np.array(values[3:6]), stamp,
                                     frame, child)
    cursor = cdr._Cursor(data)
    want = (cursor.stamp(), cursor.string(), cursor.string(), cursor.unpack("d", 8, 43),
            cursor.unpack("d", 8, 6))
    got = cdr.odometry_from_cdr(data)
    assert got[0:3] == want[0:3] and got[3] + got[4] == want[3][0:7]
    assert got[5] + got[6] == want[4]
    wrench = cdr.planar_wrench_to_cdr(values[0:3], stamp, frame)
    cursor = cdr._Cursor(wrench)
    got = cdr.wrench_from_cdr(wrench)
    assert got[0:2] == (cursor.stamp(), cursor.string())
    assert got[2] + got[3] == cursor.unpack("d", 8, 6)
    assert cdr.clock_from_cdr(cdr.clock_to_cdr(stamp)) == stamp
    # Neither reads the odometry's last covariance: a cut there is not seen, as before.
    for message, reader, used in ((data, cdr.odometry_from_cdr, len(data) - 8 * 36),
                                  (wrench, cdr.wrench_from_cdr, len(wrench))):
        for cut in (0, 3, 11, 15, used // 2, used - 1):
            with pytest.raises(MessageError):
                reader(message[:cut])
