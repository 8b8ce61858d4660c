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
