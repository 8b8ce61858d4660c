"""
The managed controller's lifecycle, in-process: each transition and what it publishes.

Lockstep, so that every command answers one odometry the test publishes and the law's
steps can be repeated with the core alone.
"""

import math

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rcl_interfaces.msg import Log
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import MultiDOFJointTrajectory

from vessel_control.core.errors import ParameterError
from vessel_control.core.laws.adaptive import AdaptiveController
from vessel_control.core.laws.gains import AdaptiveGains
from vessel_control.core.reference.grid import ReferenceGrid
from vessel_control.core.reference.trajectories import EllipseTrajectory
from vessel_control.messages.build import reference_to_trajectory_msg, state_to_odometry
from vessel_control.messages.read import stamp_to_ns, wrench_to_vector
from vessel_control.nodes.adaptive_controller import AdaptiveControllerNode
from vessel_control.nodes.parameters import STARTUP_ERRORS
from vessel_control.nodes.plant_simulator import PlantSimulator
from vessel_control.nodes.qos import LATCHED
from vessel_control.nodes.trajectory_generator import TrajectoryGenerator

SUCCESS, FAILURE = TransitionCallbackReturn.SUCCESS, TransitionCallbackReturn.FAILURE
H = 0.01
STEP = 10_000_000                          # ns, one period at 100 Hz
LOCKSTEP = {"mode": "lockstep", "rate_hz": 100.0}
ETA, NU = np.array([4.0, 8.0, 0.3]), np.array([0.5, -0.2, 0.1])
#: The reference horizon the test publishes: 4 s of the paper's ellipse.
WINDOW = ReferenceGrid(EllipseTrajectory(), 0, 1.0 / H).window(0, 4_000_000_000)


class Bench:
    """The controller, unconfigured; a reference horizon and odometry from the test."""

    def __init__(self, ros, overrides=None):
        self.ros = ros
        self.commands = ros.collect(WrenchStamped, "cmd_wrench", 1000)
        self.internals = ros.collect(JointState, "/adaptive_controller/internals", 1000)
        self.logs = ros.collect(Log, "/rosout", 1000)
        self.diagnostics = ros.collect(DiagnosticArray, "/diagnostics", 1000)
        self.node = ros.start(AdaptiveControllerNode, dict(LOCKSTEP, **(overrides or {})))
        self.reference_pub = ros.probe.create_publisher(MultiDOFJointTrajectory, "reference",
                                                        LATCHED)
        self.reference_pub.publish(reference_to_trajectory_msg(WINDOW, "odom", "base_link"))
        self.odom_pub = ros.publisher(Odometry, "odom")

    def configure(self):
        assert self.node.trigger_configure() == SUCCESS
        # The latched reference reaches the new subscription.
        assert self.ros.spin_until(lambda: self.node.supervisor.references_held == 1)

    def odometry(self, k):
        self.odom_pub.publish(state_to_odometry(ETA, NU, k * STEP, "odom", "base_link"))

    def answer(self, k):
        """Publish the odometry of step ``k``; return the command answering it."""
        count, internals = len(self.commands) + 1, len(self.internals) + 1
        self.odometry(k)
        assert self.ros.spin_until(lambda: len(self.commands) >= count), f"no answer to {k}"
        assert self.ros.spin_until(lambda: len(self.internals) >= internals)
        msg = self.commands[-1]
        assert stamp_to_ns(msg.header.stamp) == k * STEP
        return wrench_to_vector(msg)[0]

    def quiet(self, k, seconds=0.5):
        """Publish the odometry of step ``k``; assert that nothing comes out."""
        self.ros.spin_for(0.2)                        # what was sent before has arrived
        before = (len(self.commands), len(self.internals))
        self.odometry(k)
        self.ros.spin_for(seconds)
        assert (len(self.commands), len(self.internals)) == before

    def logged(self, text):
        return self.ros.spin_until(lambda: any(text in m.msg for m in self.logs))


def core_steps(ks, state=None):
    """Return the core law's commands for the odometry of steps ``ks`` (from ``state``)."""
    law = AdaptiveController(AdaptiveGains(), H)
    if state is not None:
        law.state = state
    return [law.step(ETA, NU, *WINDOW.sample(k * STEP), stamp=k * STEP * 1e-9).tau for k in ks]


def test_a_plain_start_is_unconfigured_and_sends_nothing(ros):
    bench = Bench(ros)
    node = bench.node
    assert node.lifecycle_state == "unconfigured" and node.settings is None
    assert node.supervisor is None
    bench.quiet(0)
    assert node.received["odom"] == 0                 # not even subscribed yet
    assert ros.spin_until(lambda: any(
        s.message == "unconfigured: waiting for configure"
        and ("lifecycle_state", "unconfigured") in [(v.key, v.value) for v in s.values]
        for m in bench.diagnostics for s in m.status))


BAD = [
    ({"tau_max": [1.0, math.inf, 1.0]}, "tau_max must be finite on every axis"),
    ({"gains.k_hat_max": 0.05}, "gains.k_hat0 must not exceed"),
    ({"gains.lam": [1.0, -2.0, 1.0]}, "gains.lam[1] must be in"),
    ({"law": "pid"}, "law must be one of adaptive, linearizing"),
    ({"activate_from": "later"}, "activate_from must be one of initial, held"),
    ({"law": "linearizing", "model.D": [1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 1.0]},
     "model.D must be positive definite"),
]


@pytest.mark.parametrize("overrides, message", BAD, ids=[next(iter(o)) for o, _ in BAD])
def test_configure_refuses_a_bad_parameter_naming_it_and_stays_unconfigured(
        ros, overrides, message):
    bench = Bench(ros, overrides)
    node = bench.node
    assert node.trigger_configure() == FAILURE
    assert node.lifecycle_state == "unconfigured" and node.settings is None
    assert message in node.refusal
    assert bench.logged("configure refused the parameters: ")
    assert any(message in m.msg for m in bench.logs if "configure refused" in m.msg)
    assert ros.spin_until(lambda: any(
        s.level == DiagnosticStatus.ERROR and message in s.message
        for m in bench.diagnostics for s in m.status))
    bench.quiet(0)


def test_a_refused_value_can_be_mended_while_unconfigured_and_configure_then_succeeds(ros):
    bench = Bench(ros, {"tau_max": [1.0, math.inf, 1.0]})
    node = bench.node
    assert node.trigger_configure() == FAILURE
    # Unconfigured, a change is checked by ROS alone, so the set can be mended value by value.
    (result,) = node.set_parameters([Parameter("tau_max", value=[500.0, 500.0, 50.0])])
    assert result.successful, result.reason
    bench.configure()
    assert node.lifecycle_state == "inactive" and node.settings.tau_max == (500.0, 500.0, 50.0)
    # Configured, the whole set is checked again on every change.
    (result,) = node.set_parameters([Parameter("tau_max", value=[1.0, math.inf, 1.0])])
    assert not result.successful and "tau_max must be finite" in result.reason


def test_start_state_active_refuses_a_bad_parameter_at_construction(ros):
    with pytest.raises(ParameterError, match="gains.k_hat0 must not exceed"):
        ros.start(AdaptiveControllerNode, {"gains.k_hat_max": 0.05, "start_state": "active"})
    with pytest.raises(STARTUP_ERRORS, match="start_state must be one of unconfigured, "
                                             "inactive, active"):
        ros.start(AdaptiveControllerNode, {"start_state": "running"})


@pytest.mark.parametrize("start_state", ["inactive", "active"])
def test_start_state_takes_the_node_there_by_itself(ros, start_state):
    node = ros.start(AdaptiveControllerNode, dict(LOCKSTEP, start_state=start_state))
    assert node.lifecycle_state == start_state and node.settings is not None


def test_inactive_publishes_nothing_and_does_not_step(ros):
    bench = Bench(ros)
    bench.configure()
    assert bench.node.lifecycle_state == "inactive"
    for k in range(3):
        bench.quiet(k, seconds=0.2)
    assert bench.node.supervisor.steps == 0 and bench.node.received["odom"] == 3
    np.testing.assert_array_equal(bench.node.law.state.z, np.zeros(3))


def test_deactivate_sends_exactly_one_zero_wrench_and_holds_z_and_k_hat(ros):
    bench = Bench(ros)
    bench.configure()
    assert bench.node.trigger_activate() == SUCCESS
    commands = [bench.answer(k) for k in range(10)]
    np.testing.assert_allclose(commands, core_steps(range(10)), rtol=1e-12, atol=1e-9)
    held = bench.node.law.state
    count, internals = len(bench.commands), len(bench.internals)
    assert bench.node.trigger_deactivate() == SUCCESS
    assert bench.node.lifecycle_state == "inactive"
    assert ros.spin_until(lambda: len(bench.commands) == count + 1)
    zero = bench.commands[-1]
    assert not np.any(wrench_to_vector(zero)[0]) and zero.header.frame_id == "base_link"
    for k in range(10, 13):                           # odometry goes on; nothing answers it
        bench.quiet(k, seconds=0.2)
    assert len(bench.commands) == count + 1 and len(bench.internals) == internals
    state = bench.node.law.state
    np.testing.assert_array_equal(state.z, held.z)
    np.testing.assert_array_equal(state.k_hat, held.k_hat)
    assert bench.logged("deactivated: sent a zero wrench")


def test_an_odometry_waiting_for_its_reference_at_deactivate_is_answered_after_activate(ros):
    # The lockstep plant sends the odometry it waits on again until it is answered; one
    # left waiting for its reference at the deactivation was once ignored for good.
    bench = Bench(ros)
    grid = ReferenceGrid(EllipseTrajectory(), 0, 1.0 / H)
    bench.reference_pub.publish(reference_to_trajectory_msg(   # 0 to 40 ms only
        grid.window(0, 4 * STEP), "odom", "base_link"))
    bench.configure()
    assert bench.node.trigger_activate() == SUCCESS
    for k in range(5):
        bench.answer(k)
    bench.quiet(5)                                    # past the horizon: it waits
    assert bench.logged("no reference covers t = 0.050 s yet")
    assert bench.node.trigger_deactivate() == SUCCESS
    assert bench.node.trigger_activate() == SUCCESS
    bench.reference_pub.publish(reference_to_trajectory_msg(
        grid.window(4 * STEP, 400 * STEP), "odom", "base_link"))
    assert ros.spin_until(lambda: bench.node.supervisor.references_held == 2)
    bench.answer(5)                                   # the plant's resend, answered


@pytest.mark.parametrize("activate_from", ["initial", "held"])
def test_activate_commands_from_the_initial_or_the_held_state(ros, activate_from):
    bench = Bench(ros, {"activate_from": activate_from})
    bench.configure()
    assert bench.node.trigger_activate() == SUCCESS
    for k in range(10):
        bench.answer(k)
    held = bench.node.law.state
    assert np.any(held.z != 0.0)
    assert bench.node.trigger_deactivate() == SUCCESS
    bench.quiet(10, seconds=0.2)
    assert bench.node.trigger_activate() == SUCCESS
    resumed = [bench.answer(k) for k in range(20, 25)]
    expected = core_steps(range(20, 25), held if activate_from == "held" else None)
    np.testing.assert_allclose(resumed, expected, rtol=1e-12, atol=1e-9)
    word = "z and K_hat as held" if activate_from == "held" else "z = 0, K_hat(0)"
    assert bench.logged(f"active: commanding from {word}")


def test_cleanup_then_configure_starts_from_a_new_law(ros):
    bench = Bench(ros, {"activate_from": "held"})
    bench.configure()
    bench.node.trigger_activate()
    for k in range(5):
        bench.answer(k)
    assert bench.node.trigger_deactivate() == SUCCESS
    assert bench.node.trigger_cleanup() == SUCCESS
    assert bench.node.lifecycle_state == "unconfigured" and bench.node.supervisor is None
    bench.quiet(5, seconds=0.2)
    bench.configure()
    bench.node.trigger_activate()
    np.testing.assert_allclose([bench.answer(k) for k in range(6, 9)], core_steps(range(6, 9)),
                               rtol=1e-12, atol=1e-9)


def test_an_exception_in_a_step_goes_to_error_processing_with_a_zero_wrench(ros):
    bench = Bench(ros)
    bench.configure()
    bench.node.trigger_activate()
    for k in range(5):
        bench.answer(k)

    def broken(*args, **kwargs):
        raise RuntimeError("a fault in the law")
    bench.node.law.step = broken
    count = len(bench.commands)
    bench.odometry(5)
    assert ros.spin_until(lambda: bench.node.lifecycle_state == "unconfigured")
    assert ros.spin_until(lambda: len(bench.commands) == count + 1)
    assert not np.any(wrench_to_vector(bench.commands[-1])[0])
    assert bench.node.supervisor is None and bench.node.settings is None
    assert bench.logged("RuntimeError: a fault in the law; going to error processing")
    assert bench.logged("error processing (RuntimeError: a fault in the law): sent a zero "
                        "wrench")
    assert ros.spin_until(lambda: any(
        s.level == DiagnosticStatus.ERROR and "error processing after RuntimeError" in s.message
        for m in bench.diagnostics for s in m.status))
    bench.quiet(6, seconds=0.2)
    # Configured again, it commands from a new law.
    bench.configure()
    bench.node.trigger_activate()
    np.testing.assert_allclose([bench.answer(k) for k in range(7, 9)], core_steps(range(7, 9)),
                               rtol=1e-12, atol=1e-9)


def test_an_exception_in_activate_goes_to_error_processing_with_a_zero_wrench(ros):
    bench = Bench(ros)
    bench.configure()

    def broken(keep_state):
        raise RuntimeError("cannot restart")
    bench.node.supervisor.restart = broken
    count = len(bench.commands)
    assert bench.node.trigger_activate() == TransitionCallbackReturn.ERROR
    assert bench.node.lifecycle_state == "unconfigured"
    assert ros.spin_until(lambda: len(bench.commands) == count + 1)
    assert not np.any(wrench_to_vector(bench.commands[-1])[0])
    assert bench.logged("activate failed: RuntimeError: cannot restart")


@pytest.mark.parametrize("state, zero_wrenches", [("unconfigured", 0), ("inactive", 0),
                                                  ("active", 1)])
def test_shutdown_finalizes_and_sends_a_zero_wrench_only_if_active(ros, state, zero_wrenches):
    bench = Bench(ros, {"start_state": state})
    if state == "active":
        assert ros.spin_until(lambda: bench.node.supervisor.references_held == 1)
        bench.answer(0)
    count = len(bench.commands)
    bench.node.before_exit()                          # what SIGINT and SIGTERM do
    assert bench.node.lifecycle_state == "finalized" and bench.node.finished
    ros.spin_for(0.3)
    assert len(bench.commands) == count + zero_wrenches
    assert all(not np.any(wrench_to_vector(m)[0]) for m in bench.commands[count:])


def test_the_lockstep_plant_takes_the_deactivation_zero_wrench_as_its_next_command(ros):
    """Stamped as the odometry the plant waits for: it steps with zero, not the old command."""
    plant = ros.start(PlantSimulator, {"mode": "lockstep", "lockstep.timeout": math.inf})
    ros.start(TrajectoryGenerator, {"use_sim_time": True})
    node = ros.start(AdaptiveControllerNode, dict(LOCKSTEP, use_sim_time=True,
                                                  start_state="active"))
    assert ros.spin_until(lambda: node.supervisor.steps >= 20, timeout=30.0)
    assert node.trigger_deactivate() == SUCCESS
    answered = round(node.supervisor.answered_ns / STEP)
    # The plant takes the last answer (step `answered`), then the zero wrench as the answer
    # to the next odometry, then waits (the controller is inactive, no lockstep timeout).
    assert ros.spin_until(lambda: plant.step_index == answered + 2)
    ros.spin_for(0.3)
    assert plant.step_index == answered + 2 and plant.stale_commands == 0
    assert node.supervisor.steps == answered + 1
