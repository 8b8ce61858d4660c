"""
The adaptive_controller under bad and hostile input.

Each bad field is dropped, counted and named; thousands of generated messages never
make it publish a non-finite command or one beyond tau_max.
"""

import math

from geometry_msgs.msg import Quaternion, Transform, Twist, Vector3, WrenchStamped
from hypothesis import given, HealthCheck, settings
from hypothesis import strategies as st
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rcl_interfaces.msg import Log
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from vessel_control.core.reference.grid import ReferenceGrid
from vessel_control.core.reference.trajectories import EllipseTrajectory
from vessel_control.messages.build import (ns_to_duration, ns_to_stamp,
                                           reference_to_trajectory_msg, state_to_odometry,
                                           yaw_to_quaternion)
from vessel_control.messages.read import wrench_to_vector
from vessel_control.nodes.adaptive_controller import AdaptiveControllerNode
from vessel_control.nodes.qos import LATCHED

STEP = 10_000_000
TAU_MAX = np.array([5.0, 5.0, 1.0])
CONTROLLER = {"mode": "lockstep", "rate_hz": 100.0, "tau_max": TAU_MAX.tolist()}
EXAMPLES = 1000
ETA = np.array([4.0, 14.0, 1.5])
NU = np.array([0.3, 0.0, 0.1])


class Bench:
    def __init__(self, ros):
        self.ros = ros
        self.commands = ros.collect(WrenchStamped, "cmd_wrench", 1000)
        self.logs = ros.collect(Log, "/rosout", 1000)
        self.node = ros.start_active(AdaptiveControllerNode, CONTROLLER)
        self.grid = ReferenceGrid(EllipseTrajectory(), 0, 100.0)
        self.reference_pub = ros.publisher(MultiDOFJointTrajectory, "reference", LATCHED)
        self.odom_pub = ros.publisher(Odometry, "odom")
        self.k = 0                     # the newest odometry step sent

    def send(self, topic, msg):
        """Publish and spin until the controller has handled the message."""
        before = self.node.received[topic]
        (self.odom_pub if topic == "odom" else self.reference_pub).publish(msg)
        assert self.ros.spin_until(lambda: self.node.received[topic] > before)

    def fresh_reference(self):
        window = self.grid.window(self.k * STEP, self.k * STEP + 400_000_000)
        self.send("reference", reference_to_trajectory_msg(window, "odom", "base_link"))

    def odometry(self, stamp, eta=ETA, nu=NU):
        return state_to_odometry(eta, nu, stamp, "odom", "base_link")

    def check_commands(self):
        taus = np.array([wrench_to_vector(m)[0] for m in self.commands])
        assert np.all(np.isfinite(taus))
        assert np.all(np.abs(taus) <= TAU_MAX), np.max(np.abs(taus), axis=0)
        return taus


# --- single bad fields ---------------------------------------------------------------

ODOMETRY_FAULTS = [
    ("pose.pose.position.x", math.nan, "pose.pose.position.x must be finite"),
    ("pose.pose.position.y", -math.inf, "pose.pose.position.y must be finite"),
    ("pose.pose.position.x", 2.0e6, "pose.pose.position.x = 2e.06 is beyond the bound 1e.06"),
    ("twist.twist.linear.x", 150.0, "twist.twist.linear.x = 150 is beyond the bound 100"),
    ("twist.twist.angular.z", math.inf, "twist.twist.angular.z must be finite"),
    ("pose.pose.orientation.w", 2.0, "pose.pose.orientation must be a unit quaternion"),
    ("pose.pose.orientation.z", math.nan, "pose.pose.orientation must be finite"),
]


@pytest.mark.parametrize("field, value, message", ODOMETRY_FAULTS,
                         ids=[f"{f}={v}" for f, v, _ in ODOMETRY_FAULTS])
def test_a_bad_odometry_field_is_dropped_counted_and_named(ros, field, value, message):
    bench = Bench(ros)
    bench.fresh_reference()
    msg = bench.odometry(0)
    target = msg
    *path, last = field.split(".")
    for part in path:
        target = getattr(target, part)
    setattr(target, last, value)
    bench.send("odom", msg)
    assert bench.node.dropped_messages == 1
    assert ros.spin_until(lambda: any(m.msg.startswith("odom: dropped a message") for m in
                                      bench.logs))
    warning = next(m.msg for m in bench.logs if m.msg.startswith("odom: dropped"))
    assert message.replace("e.0", "e+0") in warning, warning
    ros.spin_for(0.05)
    assert bench.commands == []
    bench.send("odom", bench.odometry(0))               # a good one is still taken
    assert ros.spin_until(lambda: len(bench.commands) == 1)


REFERENCE_FAULTS = [
    ("translation", "x", 5.0e6, "points[1].translation is beyond the bound"),
    ("velocities", "x", 1.0e3, "points[1].velocities is beyond the bound 100"),
    ("accelerations", "z", 1.0e4, "points[1].accelerations is beyond the bound 1000"),
    ("accelerations", "x", math.nan, "points[1].accelerations must be finite"),
    ("rotation", "w", 0.5, "points[1].transforms[0].rotation must be a unit quaternion"),
]


@pytest.mark.parametrize("part, axis, value, message", REFERENCE_FAULTS,
                         ids=[f"{p}.{a}={v}" for p, a, v, _ in REFERENCE_FAULTS])
def test_a_bad_reference_point_is_dropped_counted_and_named(ros, part, axis, value, message):
    bench = Bench(ros)
    msg = reference_to_trajectory_msg(bench.grid.window(0, 100_000_000), "odom", "base_link")
    point = msg.points[1]
    if part == "translation":
        setattr(point.transforms[0].translation, axis, value)
    elif part == "rotation":
        setattr(point.transforms[0].rotation, axis, value)
    else:
        setattr(getattr(point, part)[0].angular if axis == "z" else
                getattr(point, part)[0].linear, axis, value)
    bench.send("reference", msg)
    assert bench.node.dropped_messages == 1
    assert ros.spin_until(lambda: any(m.msg.startswith("reference: dropped") for m in
                                      bench.logs))
    warning = next(m.msg for m in bench.logs if m.msg.startswith("reference: dropped"))
    assert message in warning, warning
    bench.send("odom", bench.odometry(0))
    ros.spin_for(0.05)
    assert bench.commands == []                          # no reference was taken


def test_out_of_order_and_repeated_references_are_ignored_and_counted(ros):
    bench = Bench(ros)
    bench.k = 10
    bench.fresh_reference()                              # stamp 0.1 s
    bench.send("odom", bench.odometry(10 * STEP))
    assert ros.spin_until(lambda: len(bench.commands) == 1)
    bench.fresh_reference()                              # the same stamp again
    bench.k = 5
    bench.fresh_reference()                              # older than the one in use
    assert bench.node.supervisor.out_of_order == 2 and bench.node.dropped_messages == 0
    assert bench.node.supervisor.references_held == 1


# --- generated messages --------------------------------------------------------------

SANE = st.floats(-30.0, 30.0)
WILD = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                 st.sampled_from([math.nan, math.inf, -math.inf, 1e300, -1e300, 2e6, 150.0]))
YAW = st.floats(-math.pi, math.pi).map(yaw_to_quaternion)
QUATERNION = st.one_of(
    YAW, YAW, YAW,
    st.tuples(YAW, st.floats(0.5, 1.5)).map(lambda a: Quaternion(
        x=0.0, y=0.0, z=a[0].z * a[1], w=a[0].w * a[1])),
    st.tuples(WILD, WILD, WILD, WILD).map(lambda q: Quaternion(x=q[0], y=q[1], z=q[2],
                                                               w=q[3])))


def values(count):
    """``count`` floats, sane ones with a few (often none) replaced by wild ones."""
    return st.tuples(st.lists(SANE, min_size=count, max_size=count),
                     st.one_of(st.just(()), st.just(()), st.just(()), st.lists(
                         st.tuples(st.integers(0, count - 1), WILD), min_size=1,
                         max_size=2))).map(
        _corrupt)


def _corrupt(drawn):
    sane, faults = drawn
    sane = list(sane)
    for index, value in faults:
        sane[index] = value
    return tuple(sane)


STAMP = st.sampled_from(["next", "next", "next", "same", "older"])
FRAMES = st.sampled_from([("odom", "base_link")] * 8 + [("map", "base_link"),
                                                        ("odom", "imu")])
HEALTH = settings(max_examples=EXAMPLES, deadline=None, database=None, derandomize=True,
                  suppress_health_check=list(HealthCheck))


def _stamp(bench, kind):
    if kind == "next":
        bench.k += 1
    return max(0, bench.k - (3 if kind == "older" else 0)) * STEP


def _run_and_report(ros, bench, check, seen):
    """
    Run the property, let the last answers arrive, check every command.

    Print the counts (the figures of the fail-safe table) and return
    ``(commands, node)``.
    """
    check()
    ros.spin_for(0.1)
    taus = bench.check_commands()
    node = bench.node
    print(f"{len(seen)} messages: {node.supervisor.steps} steps, {node.dropped_messages} dropped, "
          f"{node.supervisor.out_of_order} out of order, "
          f"{node.supervisor.zero_wrench_cycles} zero, {len(taus)} commands")
    assert len(seen) >= EXAMPLES
    return taus, node


def test_generated_odometry_never_gives_a_bad_command(ros):
    bench = Bench(ros)
    bench.fresh_reference()
    seen = []

    @HEALTH
    @given(fields=values(5), orientation=QUATERNION, stamp=STAMP, frames=FRAMES)
    def check(fields, orientation, stamp, frames):
        position, twist = fields[0:2], fields[2:5]
        if bench.k % 20 == 0:
            bench.fresh_reference()
        msg = Odometry()
        msg.header.stamp = ns_to_stamp(_stamp(bench, stamp))
        msg.header.frame_id, msg.child_frame_id = frames
        msg.pose.pose.position.x, msg.pose.pose.position.y = position
        msg.pose.pose.orientation = orientation
        msg.twist.twist.linear.x, msg.twist.twist.linear.y, msg.twist.twist.angular.z = twist
        bench.send("odom", msg)
        seen.append(1)

    taus, node = _run_and_report(ros, bench, check, seen)
    # The table of what happened, all of it exercised.
    assert node.dropped_messages >= 100 and node.supervisor.out_of_order >= 30
    assert node.supervisor.steps >= 100 and len(taus) >= node.supervisor.steps
    assert np.any(np.abs(taus) == TAU_MAX)                 # saturated ones among them


def _point(values, t_ns):
    (x, y), rotation, velocity, acceleration = values
    return MultiDOFJointTrajectoryPoint(
        transforms=[Transform(translation=Vector3(x=x, y=y, z=0.0), rotation=rotation)],
        velocities=[Twist(linear=Vector3(x=velocity[0], y=velocity[1], z=0.0),
                          angular=Vector3(x=0.0, y=0.0, z=velocity[2]))],
        accelerations=[Twist(linear=Vector3(x=acceleration[0], y=acceleration[1], z=0.0),
                             angular=Vector3(x=0.0, y=0.0, z=acceleration[2]))],
        time_from_start=ns_to_duration(t_ns))


POINT = values(8).map(lambda v: (v[0:2], None, v[2:5], v[5:8]))
POINT = st.tuples(POINT, QUATERNION).map(lambda a: (a[0][0], a[1], a[0][2], a[0][3]))


def test_generated_references_never_give_a_bad_command(ros):
    bench = Bench(ros)
    seen = []

    @HEALTH
    @given(points=st.lists(POINT, min_size=1, max_size=3), stamp=STAMP,
           spacing=st.sampled_from([STEP, 5 * STEP, 0, -STEP]),
           frame=st.sampled_from(["odom"] * 9 + ["map"]),
           joints=st.sampled_from([["base_link"]] * 9 + [[]]))
    def check(points, stamp, spacing, frame, joints):
        start = _stamp(bench, stamp)
        if bench.k % 20 == 0:
            # Now and then a good reference, so that steps happen whatever share of the
            # generated ones is usable (Hypothesis's choices move with the package's code).
            bench.fresh_reference()
        msg = MultiDOFJointTrajectory(joint_names=joints)
        msg.header.stamp = ns_to_stamp(start)
        msg.header.frame_id = frame
        msg.points = [_point(values, max(0, j * spacing)) for j, values in enumerate(points)]
        bench.send("reference", msg)
        bench.send("odom", bench.odometry(bench.k * STEP + STEP // 2))
        seen.append(1)

    taus, node = _run_and_report(ros, bench, check, seen)
    assert node.dropped_messages >= 100 and node.supervisor.out_of_order >= 10
    assert node.supervisor.steps >= 50 and len(taus) >= node.supervisor.steps
