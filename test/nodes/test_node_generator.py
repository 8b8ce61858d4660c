"""trajectory_generator alone: its samples against the core's trajectories."""

import math

from nav_msgs.msg import Path
import numpy as np
import pytest
from rosgraph_msgs.msg import Clock as ClockMsg
from trajectory_msgs.msg import MultiDOFJointTrajectory

from vessel_control.core.reference.trajectories import (EllipseTrajectory, RestToRestTrajectory,
                                                        StationKeepingTrajectory)
from vessel_control.core.vessel.model import wrap_angle
from vessel_control.messages.build import ns_to_stamp
from vessel_control.messages.read import (quaternion_to_yaw, stamp_to_ns,
                                          trajectory_msg_to_reference)
from vessel_control.nodes.qos import LATCHED
from vessel_control.nodes.trajectory_generator import TrajectoryGenerator

CASES = {
    "ellipse": ({"trajectory.type": "ellipse"}, EllipseTrajectory()),
    "rest_to_rest": ({"trajectory.type": "rest_to_rest",
                      "trajectory.rest_to_rest.eta_start": [1.0, -1.0, 0.5],
                      "trajectory.rest_to_rest.eta_final": [10.0, 15.0, -2.0],
                      "trajectory.rest_to_rest.t_final": 0.4},
                     RestToRestTrajectory((10.0, 15.0, -2.0), 0.4, (1.0, -1.0, 0.5))),
    "station_keeping": ({"trajectory.type": "station_keeping",
                         "trajectory.station_keeping.eta_hold": [3.0, 4.0, -1.0]},
                        StationKeepingTrajectory((3.0, 4.0, -1.0))),
}


def assert_points_equal_core(msg, trajectory, start_ns, h, atol=1e-12):
    """Every point j of ``msg`` is ``trajectory.sample(j h)`` at stamp ``start + j h``."""
    origin = stamp_to_ns(msg.header.stamp)
    for point in msg.points:
        t_ns = origin + stamp_to_ns(point.time_from_start)
        j = round((t_ns - start_ns) * 1e-9 / h)
        assert t_ns == start_ns + round(j * h * 1e9)
        eta, eta_dot, eta_ddot = trajectory.sample(j * h) if j >= 0 else (
            trajectory.sample(0.0)[0], np.zeros(3), np.zeros(3))
        transform, velocity, acceleration = (point.transforms[0], point.velocities[0],
                                             point.accelerations[0])
        np.testing.assert_allclose([transform.translation.x, transform.translation.y],
                                   eta[0:2], rtol=0, atol=atol)
        assert abs(wrap_angle(quaternion_to_yaw(transform.rotation) - eta[2])) <= atol
        np.testing.assert_allclose([velocity.linear.x, velocity.linear.y, velocity.angular.z],
                                   eta_dot, rtol=0, atol=atol)
        np.testing.assert_allclose(
            [acceleration.linear.x, acceleration.linear.y, acceleration.angular.z],
            eta_ddot, rtol=0, atol=atol)


@pytest.mark.parametrize("name", list(CASES))
def test_points_are_samples_of_the_core_trajectory(ros, name):
    overrides, trajectory = CASES[name]
    references = ros.collect(MultiDOFJointTrajectory, "reference", LATCHED)
    clock = ros.probe.create_publisher(ClockMsg, "/clock", 10)
    generator = ros.start(TrajectoryGenerator, dict(overrides, use_sim_time=True))
    # Nothing before the first /clock message, which fixes trajectory time 0.
    ros.spin_for(0.1)
    assert references == [] and generator.grid is None
    t0 = 2_000_000_000
    assert ros.spin_until(lambda: clock.get_subscription_count() >= 2)
    clock.publish(ClockMsg(clock=ns_to_stamp(t0)))
    assert ros.spin_until(lambda: len(references) == 1)
    first = references[0]
    assert first.header.frame_id == "odom" and first.joint_names == ["base_link"]
    assert stamp_to_ns(first.header.stamp) == t0
    assert_points_equal_core(first, trajectory, t0, 0.01)
    covered = trajectory_msg_to_reference(first)
    assert covered.first_ns == t0 and covered.last_ns == t0 + 300_000_000   # horizon 0.3 s
    # The timer ticks on /clock: at 0.25 s a new horizon from that tick.
    for step in range(1, 26):
        clock.publish(ClockMsg(clock=ns_to_stamp(t0 + step * 10_000_000)))
        ros.spin_for(0.005)
    assert ros.spin_until(lambda: len(references) >= 3)
    for msg in references[1:]:
        assert_points_equal_core(msg, trajectory, t0, 0.01)
    latest = trajectory_msg_to_reference(references[-1])
    assert latest.covers(t0 + 250_000_000) and latest.covers(t0 + 500_000_000)


def test_the_path_is_latched_and_spans_the_whole_reference(ros):
    generator = ros.start(TrajectoryGenerator, {"path.sample_rate_hz": 2.0})
    start = generator.grid.start_ns
    paths = ros.collect(Path, "reference/path", LATCHED)     # subscribes after publication
    assert ros.spin_until(lambda: len(paths) == 1)
    ellipse = EllipseTrajectory()
    period = 2.0 * math.pi / 0.2
    poses = paths[0].poses
    assert len(poses) == math.floor(period * 2.0) + 1
    assert paths[0].header.frame_id == "odom"
    for i, pose in enumerate(poses):
        eta = ellipse.sample(i / 2.0)[0]
        assert stamp_to_ns(pose.header.stamp) == start + i * 500_000_000
        np.testing.assert_allclose([pose.pose.position.x, pose.pose.position.y], eta[0:2],
                                   rtol=0, atol=1e-12)
        assert abs(wrap_angle(quaternion_to_yaw(pose.pose.orientation) - eta[2])) < 1e-12


def test_first_tick_on_the_system_clock_is_construction(ros):
    before = ros.probe.get_clock().now().nanoseconds
    generator = ros.start(TrajectoryGenerator, {"start_time": 1.5})
    after = ros.probe.get_clock().now().nanoseconds
    assert before + 1_500_000_000 <= generator.grid.start_ns <= after + 1_500_000_000


def test_absolute_start_holds_the_initial_pose_before_it(ros):
    references = ros.collect(MultiDOFJointTrajectory, "reference", LATCHED)
    clock = ros.probe.create_publisher(ClockMsg, "/clock", 10)
    ros.start(TrajectoryGenerator, {"use_sim_time": True, "start_mode": "absolute",
                                    "start_time": 3.0})
    assert ros.spin_until(lambda: clock.get_subscription_count() >= 2)
    clock.publish(ClockMsg(clock=ns_to_stamp(2_850_000_000)))
    assert ros.spin_until(lambda: len(references) == 1)
    reference = trajectory_msg_to_reference(references[0])
    eta0 = EllipseTrajectory().sample(0.0)[0]
    before = reference.sample(2_950_000_000)
    np.testing.assert_allclose(before[0][0:2], eta0[0:2], rtol=0, atol=1e-12)
    assert np.all(before[1] == 0.0) and np.all(before[2] == 0.0)
    assert_points_equal_core(references[0], EllipseTrajectory(), 3_000_000_000, 0.01)


def test_yaw_winding_past_pi_decodes_without_a_jump(ros):
    references = ros.collect(MultiDOFJointTrajectory, "reference", LATCHED)
    clock = ros.probe.create_publisher(ClockMsg, "/clock", 10)
    # psi_d = 3.1 + 0.2 t passes pi at t = 0.208 s, inside the first horizon.
    ros.start(TrajectoryGenerator, {"use_sim_time": True,
                                    "trajectory.ellipse.initial_yaw": 3.1})
    assert ros.spin_until(lambda: clock.get_subscription_count() >= 2)
    clock.publish(ClockMsg(clock=ns_to_stamp(0)))
    assert ros.spin_until(lambda: len(references) == 1)
    wrapped = [quaternion_to_yaw(p.transforms[0].rotation) for p in references[0].points]
    assert max(wrapped) > 3.1 and min(wrapped) < -3.1                 # the message wraps
    reference = trajectory_msg_to_reference(references[0])
    yaw = reference.eta[:, 2]
    np.testing.assert_allclose(np.diff(yaw), 0.2 * 0.01, rtol=0, atol=1e-12)
    np.testing.assert_allclose(yaw, 3.1 + 0.2 * 0.01 * np.arange(len(yaw)), rtol=0,
                               atol=1e-12)
    # Between points the interpolated yaw and its rate are continuous too.
    mid = reference.sample(205_000_000)
    assert abs(mid[0][2] - (3.1 + 0.2 * 0.205)) < 1e-12
    assert abs(mid[1][2] - 0.2) < 1e-12


def test_on_simulated_time_a_horizon_goes_out_at_each_tick_and_on_a_repeated_time(ros):
    """
    The ticks come from /clock: one per publish period, and one more for a repeated time.

    A lockstep plant sends its /clock again while it waits for an answer; the horizon
    covering it must come again, whatever became of the previous one.
    """
    references = ros.collect(MultiDOFJointTrajectory, "reference", LATCHED)
    clock = ros.probe.create_publisher(ClockMsg, "/clock", 10)
    ros.start(TrajectoryGenerator, {"use_sim_time": True})       # 10 Hz, 0.3 s ahead
    assert ros.spin_until(lambda: clock.get_subscription_count() >= 2)

    def tick(ns, expected):
        clock.publish(ClockMsg(clock=ns_to_stamp(ns)))
        assert ros.spin_until(lambda: len(references) == expected, timeout=5.0), (ns, expected)
        ros.spin_for(0.05)
        assert len(references) == expected, (ns, len(references))

    tick(0, 1)                                   # the first /clock: the time base
    for step in range(1, 10):                    # 10 ms steps up to 90 ms: no tick due
        tick(step * 10_000_000, 1)
    tick(100_000_000, 2)                         # the 100 ms tick
    ros.spin_for(0.15)                           # longer than the plant's resend period
    tick(100_000_000, 3)                         # the same time again: once more
    tick(100_000_000, 3)                         # at once again: not yet
    assert [stamp_to_ns(r.header.stamp) for r in references] == [0, 100_000_000, 100_000_000]
    # Each covers its time and the publish period after it.
    last = references[-1]
    assert stamp_to_ns(last.points[-1].time_from_start) >= 300_000_000
