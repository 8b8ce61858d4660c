"""adaptive_controller alone: its commands against the core's control step."""

import math

from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import MultiDOFJointTrajectory

from vessel_control.core.laws.adaptive import AdaptiveController
from vessel_control.core.laws.gains import AdaptiveGains
from vessel_control.core.laws.linearizing import LinearizingController
from vessel_control.core.laws.scaling import BisScaling, ScaledController
from vessel_control.core.reference.grid import ReferenceGrid
from vessel_control.core.reference.trajectories import EllipseTrajectory
from vessel_control.core.vessel.model import VesselModel
from vessel_control.messages.build import reference_to_trajectory_msg, state_to_odometry
from vessel_control.messages.read import (internal_field_names, joint_state_to_internals,
                                          stamp_to_ns, wrench_to_vector)
from vessel_control.nodes.adaptive_controller import AdaptiveControllerNode
from vessel_control.nodes.qos import LATCHED
from vessel_control.nodes.trajectory_generator import TrajectoryGenerator

H = 0.01
LOCKSTEP = {"mode": "lockstep", "rate_hz": 100.0}
INTERNALS = ("e", "e_dot", "s", "eta_d", "z", "k_hat")


class Bench:
    """The test's side of the controller: reference and odometry in, commands out."""

    def __init__(self, ros, overrides, trajectory=None, internals=INTERNALS):
        self.ros = ros
        self.commands = ros.collect(WrenchStamped, "cmd_wrench")
        self.names = internals
        self.internals = ros.collect(JointState, "/adaptive_controller/internals")
        self.node = ros.start_active(AdaptiveControllerNode, overrides)
        self.trajectory = trajectory or EllipseTrajectory()
        self.grid = ReferenceGrid(self.trajectory, 0, 1.0 / H)
        self.reference_pub = ros.probe.create_publisher(MultiDOFJointTrajectory, "reference",
                                                        LATCHED)
        self.odom_pub = ros.publisher(Odometry, "odom")

    def publish_reference(self, first_ns=0, last_ns=2_000_000_000):
        window = self.grid.window(first_ns, last_ns)
        self.reference_pub.publish(reference_to_trajectory_msg(window, "odom", "base_link"))
        return window

    def odometry(self, stamp, eta, nu, frame="odom", child="base_link"):
        self.odom_pub.publish(state_to_odometry(eta, nu, stamp, frame, child))

    def answer(self, stamp, eta, nu, count=None):
        """Publish odometry; wait for the command answering it (the ``count``-th)."""
        count = len(self.commands) + 1 if count is None else count
        self.odometry(stamp, eta, nu)
        assert self.ros.spin_until(lambda: len(self.commands) >= count), f"no answer to {stamp}"
        assert self.ros.spin_until(lambda: any(
            stamp_to_ns(m.header.stamp) == stamp for m in self.internals))
        return self.commands[-1]

    def internal(self, name, stamp):
        matches = [m for m in self.internals if stamp_to_ns(m.header.stamp) == stamp]
        assert list(matches[-1].name) == internal_field_names(self.names)
        return joint_state_to_internals(matches[-1])[1][name], matches[-1].header.frame_id


def states(count, yaw0=0.3, seed=4):
    """Return a smooth random walk of poses and velocities, one per step."""
    rng = np.random.default_rng(seed)
    eta = np.array([4.0, 8.0, yaw0])
    nu = np.array([0.5, -0.2, 0.1])
    out = []
    for _ in range(count):
        eta = eta + H * np.array([1.0, -0.5, 0.2]) + 0.01 * rng.standard_normal(3)
        nu = nu + 0.05 * rng.standard_normal(3)
        out.append((eta.copy(), nu.copy()))
    return out


def test_commands_equal_the_core_step_on_and_between_reference_points(ros):
    bench = Bench(ros, LOCKSTEP)
    reference = bench.publish_reference()
    core = AdaptiveController(AdaptiveGains(), H)
    # On the points, then off them (3 ms past each point): interpolated references.
    stamps = ([k * 10_000_000 for k in range(12)]
              + [k * 10_000_000 + 3_000_000 for k in range(12, 20)])
    for stamp, (eta, nu) in zip(stamps, states(len(stamps))):
        msg = bench.answer(stamp, eta, nu)
        sample = reference.sample(stamp)
        if stamp % 10_000_000 == 0:
            exact = bench.trajectory.sample(stamp // 10_000_000 * H)
            for got, want in zip(sample, exact):
                assert np.array_equal(got, want)
        else:
            for got, want in zip(sample, bench.trajectory.sample(stamp * 1e-9)):
                np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)
        out = core.step(eta, nu, *sample, stamp=stamp * 1e-9)
        assert stamp_to_ns(msg.header.stamp) == stamp and msg.header.frame_id == "base_link"
        np.testing.assert_allclose(wrench_to_vector(msg)[0], out.tau, rtol=1e-12, atol=1e-9)
        for name, want in (("e", out.e), ("e_dot", out.e_dot), ("s", out.s), ("z", out.z),
                           ("k_hat", out.k_hat), ("eta_d", sample[0])):
            got, frame = bench.internal(name, stamp)
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12, err_msg=name)
            assert frame == "odom"
    assert bench.node.supervisor.steps == len(stamps)


def test_the_command_goes_out_before_the_internals(ros):
    """Of a control step's two messages the command is published first, then the rest."""
    bench = Bench(ros, LOCKSTEP)
    published = []
    for publisher in (bench.node._cmd_pub, bench.node._internals_pub):
        def recording(message, publish=publisher.publish, topic=publisher.topic_name):
            published.append(topic)
            return publish(message)
        publisher.publish = recording
    bench.publish_reference()
    for k, (eta, nu) in enumerate(states(3)):
        bench.answer(k * 10_000_000, eta, nu)
    bench.answer(2 * 10_000_000, *states(3)[-1])        # the same answer, again
    assert published == ["/cmd_wrench", "/adaptive_controller/internals"] * 4


def test_linearizing_law_uses_the_given_model(ros):
    m = [2.0, 0.0, 0.0, 0.0, 3.0, -0.1, 0.0, -0.1, 0.5]
    d = [0.1, 0.0, 0.0, 0.0, 0.2, 0.0, 0.0, 0.0, 0.05]
    overrides = dict(LOCKSTEP, law="linearizing", **{"model.M": m, "model.D": d,
                                                     "gains.k_p": 7.0})
    bench = Bench(ros, overrides, internals=("e", "e_dot", "s", "eta_d"))
    assert bench.node.internal_names == ("e", "e_dot", "s", "eta_d")
    assert bench.node.internals_topic == "/adaptive_controller/internals"
    reference = bench.publish_reference()
    core = LinearizingController(VesselModel(np.reshape(m, (3, 3)), np.reshape(d, (3, 3))),
                                 7.0, (1.0, 2.0, 2.0), H)
    for k, (eta, nu) in enumerate(states(5)):
        stamp = k * 10_000_000
        msg = bench.answer(stamp, eta, nu)
        np.testing.assert_allclose(wrench_to_vector(msg)[0],
                                   core.step(eta, nu, *reference.sample(stamp)).tau,
                                   rtol=1e-12, atol=1e-12)


def test_yaw_reference_winding_past_pi_causes_no_jump(ros):
    trajectory = EllipseTrajectory(initial_yaw=3.1)     # psi_d passes pi at t = 0.208 s
    bench = Bench(ros, LOCKSTEP, trajectory=trajectory)
    bench.publish_reference(0, 1_000_000_000)
    core = AdaptiveController(AdaptiveGains(), H)
    offset = np.array([0.2, -0.1, 0.05])
    yaw_errors, taus = [], []
    for k in range(40):
        stamp = k * 10_000_000
        eta_d, eta_d_dot, eta_d_ddot = trajectory.sample(k * H)
        eta, nu = eta_d + offset, np.array([0.3, 0.0, 0.2])
        msg = bench.answer(stamp, eta, nu)       # the message's yaw wraps past pi
        out = core.step(eta, nu, eta_d, eta_d_dot, eta_d_ddot)
        np.testing.assert_allclose(wrench_to_vector(msg)[0], out.tau, rtol=1e-12, atol=1e-9)
        yaw_errors.append(bench.internal("e", stamp)[0][2])
        taus.append(wrench_to_vector(msg)[0])
    np.testing.assert_allclose(yaw_errors, 0.05, rtol=0, atol=1e-12)
    assert np.max(np.abs(np.diff(np.array(taus), axis=0))) < 5.0    # no 2 pi kick


def test_a_repeated_odometry_gets_the_same_answer_without_a_second_step(ros):
    bench = Bench(ros, LOCKSTEP)
    bench.publish_reference()
    eta, nu = states(1)[0]
    first = bench.answer(0, eta, nu)
    again = bench.answer(0, eta, nu, count=2)
    assert bench.node.supervisor.steps == 1
    assert np.array_equal(wrench_to_vector(first)[0], wrench_to_vector(again)[0])
    # An older stamp than the answered one is refused.
    bench.answer(10_000_000, eta, nu)
    repeated = bench.node.supervisor.out_of_order
    bench.odometry(5_000_000, eta, nu)
    assert ros.spin_until(lambda: bench.node.supervisor.out_of_order == repeated + 1)
    assert bench.node.supervisor.steps == 2 and bench.node.dropped_messages == 0


def test_waits_for_a_reference_that_covers_the_stamp(ros):
    bench = Bench(ros, LOCKSTEP)
    eta, nu = states(1)[0]
    bench.odometry(0, eta, nu)
    ros.spin_for(0.2)
    # none received yet
    assert bench.commands == [] and bench.node.supervisor.missing_reference == 0
    late = bench.publish_reference(500_000_000, 1_000_000_000)           # does not cover 0
    ros.spin_for(0.2)
    assert bench.commands == [] and bench.node.supervisor.missing_reference == 1
    reference = bench.publish_reference()
    assert ros.spin_until(lambda: len(bench.commands) == 1)
    expected = AdaptiveController(AdaptiveGains(), H).step(eta, nu, *reference.sample(0)).tau
    np.testing.assert_allclose(wrench_to_vector(bench.commands[0])[0], expected,
                               rtol=1e-12, atol=1e-12)
    assert not late.covers(0)


@pytest.mark.parametrize("field, value", [("header.frame_id", "map"),
                                          ("child_frame_id", "imu_link"),
                                          ("pose.pose.position.x", math.nan)])
def test_odometry_in_other_frames_or_not_finite_is_dropped(ros, field, value):
    bench = Bench(ros, LOCKSTEP)
    bench.publish_reference()
    eta, nu = states(1)[0]
    msg = state_to_odometry(eta, nu, 0, "odom", "base_link")
    target = msg
    *path, last = field.split(".")
    for part in path:
        target = getattr(target, part)
    setattr(target, last, value)
    bench.odom_pub.publish(msg)
    assert ros.spin_until(lambda: bench.node.dropped_messages == 1)
    ros.spin_for(0.05)
    assert bench.commands == []


def test_realtime_commands_on_its_timer_from_best_effort_odometry(ros):
    commands = ros.collect(WrenchStamped, "cmd_wrench")
    ros.start(TrajectoryGenerator, {})
    node = ros.start_active(AdaptiveControllerNode, {"mode": "realtime", "rate_hz": 50.0,
                                                     "state_timeout": 0.2})
    sensor = ros.publisher(Odometry, "odom", qos_profile_sensor_data)
    eta, nu = np.array([0.5, 15.0, 1.6]), np.zeros(3)

    def publish_odometry():
        sensor.publish(state_to_odometry(eta, nu, ros.probe.get_clock().now().nanoseconds,
                                         "odom", "base_link"))

    deadline = ros.probe.get_clock().now().nanoseconds + 400_000_000
    while ros.probe.get_clock().now().nanoseconds < deadline:
        publish_odometry()
        ros.spin_for(0.01)
    count = len(commands)
    assert count >= 5                       # about 20 at 50 Hz; loose for a loaded machine
    stamps = [stamp_to_ns(m.header.stamp) for m in commands]
    assert all(b > a for a, b in zip(stamps, stamps[1:]))   # the controller's clock
    # Odometry stops: once it is older than state_timeout, only zero wrenches follow.
    ros.spin_for(0.3)
    settled, heard = node.supervisor.steps, len(commands)
    ros.spin_for(0.3)
    assert node.supervisor.steps == settled and node.supervisor.zero_wrench_cycles >= 1
    # What came once the law stopped stepping (counted in messages: a loaded machine can
    # also have sent zero wrenches at the start, before the first reference was fresh).
    assert len(commands) > heard
    assert all(not np.any(wrench_to_vector(m)[0]) for m in commands[heard:])


def test_new_gains_at_runtime_keep_the_adaptive_state(ros):
    bench = Bench(ros, LOCKSTEP)
    reference = bench.publish_reference()
    core = AdaptiveController(AdaptiveGains(), H)
    walk = states(6)
    for k in range(3):
        bench.answer(k * 10_000_000, *walk[k])
        core.step(*walk[k], *reference.sample(k * 10_000_000))
    result = bench.node.set_parameters([Parameter("gains.k_p", value=20.0),
                                        Parameter("gains.lam", value=[2.0, 2.0, 3.0])])
    assert all(r.successful for r in result)
    tuned = AdaptiveController(AdaptiveGains(k_p=20.0, lam=(2.0, 2.0, 3.0)), H)
    tuned.state = core.state
    for k in range(3, 6):
        stamp = k * 10_000_000
        msg = bench.answer(stamp, *walk[k])
        np.testing.assert_allclose(wrench_to_vector(msg)[0],
                                   tuned.step(*walk[k], *reference.sample(stamp)).tau,
                                   rtol=1e-12, atol=1e-9)


def test_bis_scaled_law_answers_as_the_core_scaled_law(ros):
    """
    With gains.scaling bis the node's commands are ScaledController's, the SI vessel's.

    The paper's ellipse Froude-scaled to a vessel of L = 76.2 m, m = 6e6 kg and SI states
    near it; the commands (up to 1e10 N m) to rtol 1e-12, the internals e, s (SI) and
    z, K_hat (bis) likewise; then new gains at runtime keep z and K_hat.
    """
    scaling = BisScaling(76.2, 6.0e6)
    length, time = scaling.length, scaling.time
    trajectory = EllipseTrajectory(10.0 * length, 15.0 * length, 0.2 / time, 0.2 / time)
    # the random walk scaled by L moves farther in a step than its velocity says
    overrides = dict(LOCKSTEP, **{"gains.scaling": "bis", "gains.length": 76.2,
                                  "gains.mass": 6.0e6, "restart.position_jump": math.inf})
    bench = Bench(ros, overrides, trajectory=trajectory)
    assert isinstance(bench.node.law, ScaledController)
    reference = bench.publish_reference()
    core = ScaledController(AdaptiveController(AdaptiveGains()), scaling, H)
    walk = [(eta * np.array(scaling.pose), nu * np.array(scaling.velocity))
            for eta, nu in states(6)]
    for k in range(6):
        stamp = k * 10_000_000
        if k == 3:
            result = bench.node.set_parameters([Parameter("gains.k_p", value=20.0)])
            assert all(r.successful for r in result)
            tuned = ScaledController(AdaptiveController(AdaptiveGains(k_p=20.0)), scaling, H)
            tuned.state = core.state
            core = tuned
        msg = bench.answer(stamp, *walk[k])
        out = core.step(*walk[k], *reference.sample(stamp), stamp=stamp * 1e-9)
        assert np.abs(out.tau).max() > 1e6
        np.testing.assert_allclose(wrench_to_vector(msg)[0], out.tau, rtol=1e-12, atol=1e-6)
        for name in ("e", "s", "z", "k_hat"):
            got, _ = bench.internal(name, stamp)
            np.testing.assert_allclose(got, getattr(out, name), rtol=1e-12, atol=1e-12,
                                       err_msg=name)
