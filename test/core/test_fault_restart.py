"""A vessel that restarted, as the controller's supervisor sees it (core alone, no ROS)."""

import math

import numpy as np
import pytest

from vessel_control.core.laws.adaptive import AdaptiveController
from vessel_control.core.laws.gains import AdaptiveGains
from vessel_control.core.reference.grid import ReferenceGrid
from vessel_control.core.reference.trajectories import EllipseTrajectory
from vessel_control.core.safety.rules import COMMAND, IGNORE, RestartRule, WAIT
from vessel_control.core.safety.supervisor import ControlSupervisor

STEP = 10_000_000                       # 10 ms in ns
TRAJECTORY = EllipseTrajectory()
GRID = ReferenceGrid(TRAJECTORY, 0, 100.0)
ETA0, NU0 = np.array([5.0, 7.5, 0.5]), np.zeros(3)


def supervisor(lockstep=True, rule=None):
    # No state_timeout: the references below are published once, long horizons.
    return ControlSupervisor(AdaptiveController(AdaptiveGains(), dt=0.01), math.inf, lockstep,
                             restart_rule=rule)


def horizon(first_k, length=400):
    return GRID.window(first_k * STEP, (first_k + length) * STEP)


def on_the_trajectory(k):
    """Pose and body velocity of a vessel exactly on the ellipse at sample k."""
    eta_d, eta_d_dot, _ = TRAJECTORY.sample(k * STEP * 1e-9)
    c, s = math.cos(eta_d[2]), math.sin(eta_d[2])
    nu = np.array([c * eta_d_dot[0] + s * eta_d_dot[1], -s * eta_d_dot[0] + c * eta_d_dot[1],
                   eta_d_dot[2]])
    return np.asarray(eta_d, dtype=float), nu


def _run(sup, first, last):
    decisions = []
    for k in range(first, last):
        eta, nu = on_the_trajectory(k)
        decisions.append(sup.add_odometry(k * STEP, eta, nu))
    return decisions


def test_a_vessel_on_its_trajectory_never_looks_restarted():
    sup = supervisor()
    sup.add_reference(horizon(0, length=2000))
    decisions = _run(sup, 0, 2000)
    assert all(d.action == COMMAND and d.restarted is None for d in decisions)
    assert sup.restarts == 0


def test_time_going_backwards_resets_the_law_and_forgets_the_references():
    sup = supervisor()
    sup.add_reference(horizon(0))
    _run(sup, 0, 300)                                      # 3 s of tracking
    assert np.any(sup.law.state.z != 0.0)
    # The simulator starts again at t = 0 from its initial state, a new reference with it.
    # It sends its first odometry until answered (as the lockstep plant does): the second
    # agrees with the first.
    assert sup.add_odometry(0, ETA0, NU0).action == IGNORE and sup.restarts == 0
    back = sup.add_odometry(0, ETA0, NU0)
    assert back.action == WAIT and sup.restarts == 1
    assert back.restarted.startswith("the odometry's time went back by 2.990 s")
    assert sup.references_held == 0
    first = sup.add_reference(horizon(0))
    fresh = supervisor()
    fresh.add_odometry(0, ETA0, NU0)
    expected = fresh.add_reference(horizon(0))
    assert first.action == COMMAND
    np.testing.assert_array_equal(first.output.tau, expected.output.tau)
    np.testing.assert_array_equal(first.output.z, expected.output.z)


def test_a_jump_of_the_state_resets_the_law_and_keeps_the_references():
    sup = supervisor(lockstep=False, rule=RestartRule(position_jump=1.0))
    sup.per_odometry = True
    sup.add_reference(horizon(0, length=2000))
    _run(sup, 0, 300)
    # A realtime simulator started again: time goes on, the vessel is back at its start.
    assert sup.add_odometry(350 * STEP, ETA0, NU0).action == IGNORE
    jump = sup.add_odometry(351 * STEP, ETA0, NU0)
    assert jump.action == COMMAND and sup.restarts == 1
    assert jump.restarted.startswith("the odometry's position jumped by")
    fresh = supervisor()
    fresh.add_reference(horizon(0, length=2000))
    expected = fresh.add_odometry(351 * STEP, ETA0, NU0)
    np.testing.assert_array_equal(jump.output.tau, expected.output.tau)


def test_a_single_stray_odometry_is_ignored_and_the_law_goes_on():
    sup = supervisor()
    sup.add_reference(horizon(0, length=2000))
    _run(sup, 0, 300)
    # Far in the past, then far away: each ignored, and the next odometry goes on.
    assert sup.add_odometry(0, ETA0, NU0).action == IGNORE
    decisions = _run(sup, 300, 302)
    assert sup.add_odometry(302 * STEP, ETA0, NU0).action == IGNORE
    decisions += _run(sup, 303, 305)
    assert all(d.action == COMMAND and d.restarted is None for d in decisions)
    assert sup.restarts == 0 and sup.out_of_order == 2


def test_a_small_step_back_is_out_of_order_not_a_restart():
    sup = supervisor()
    sup.add_reference(horizon(0))
    _run(sup, 0, 50)
    eta, nu = on_the_trajectory(45)
    assert sup.add_odometry(45 * STEP, eta, nu).action == IGNORE    # 50 ms back < 0.1 s
    assert sup.restarts == 0


@pytest.mark.parametrize("rule, restarts", [
    (RestartRule(), 2), (RestartRule(backward_time=math.inf), 1),
    (RestartRule(position_jump=math.inf), 1),
    (RestartRule(backward_time=math.inf, position_jump=math.inf), 0)])
def test_either_rule_can_be_switched_off(rule, restarts):
    sup = supervisor(rule=rule)
    sup.add_reference(horizon(0, length=2000))
    _run(sup, 0, 300)
    for k in (310, 311):
        sup.add_odometry(k * STEP, ETA0, NU0)               # a jump, time going on
    sup.add_reference(horizon(0, length=2000))
    for _ in range(2):
        sup.add_odometry(0, ETA0, NU0)                      # time going back
    assert sup.restarts == restarts


def test_the_rule_names_the_size_of_the_jump():
    rule = RestartRule(position_jump=0.5)
    previous = (0, np.array([0.0, 0.0, 0.0]), np.array([1.0, 0.0, 0.0]))
    # Moving east at 1 m/s for 1 s: at (1, 0) as expected, 0.6 m off is a jump.
    assert rule.check(previous, 1_000_000_000, (1.0, 0.4, 0.0)) is None
    assert "jumped by 0.60 m in 1.000 s" in rule.check(previous, 1_000_000_000, (1.0, 0.6, 0.0))
    assert rule.check(None, 0, (9.0, 9.0, 0.0)) is None


def test_a_lockstep_plant_started_again_is_tracked_again_exactly_as_the_first_time(make_ros):
    """
    The lockstep plant replaced by a new one: time goes back to 0, the run repeats.

    Three nodes in one context on the ellipse's file; after 1 s the plant node is
    destroyed and a new one started. Its odometry starts again at t = 0, the generator's
    time base restarts with ``/clock``, and the controller (on the system clock, so no
    clock jump tells it) resets on the odometry alone: the commands of the second run
    equal those of the first, stamp for stamp.
    """
    from geometry_msgs.msg import WrenchStamped

    from vessel_control.messages.read import stamp_to_ns, wrench_to_vector
    from vessel_control.nodes.adaptive_controller import AdaptiveControllerNode
    from vessel_control.nodes.plant_simulator import PlantSimulator
    from vessel_control.nodes.trajectory_generator import TrajectoryGenerator
    from vessel_control.params.files import resolve_config

    ros = make_ros(args=["--ros-args", "--params-file", resolve_config("ellipse")])
    commands = ros.collect(WrenchStamped, "cmd_wrench", 1000)
    controller = ros.start(AdaptiveControllerNode, {"use_sim_time": False,
                                                    "start_state": "active"})
    ros.start(TrajectoryGenerator, {"use_sim_time": True})
    plant = ros.start(PlantSimulator, {"use_sim_time": False})
    assert ros.spin_until(lambda: plant.step_index >= 100, timeout=60.0)
    ros.executor.remove_node(plant)
    ros.nodes.remove(plant)
    plant.destroy_node()
    first = {stamp_to_ns(m.header.stamp): wrench_to_vector(m)[0] for m in commands}
    count = len(commands)
    plant = ros.start(PlantSimulator, {"use_sim_time": False})
    assert ros.spin_until(lambda: plant.step_index >= 100, timeout=60.0), \
        "the loop did not go on after the plant started again"
    assert controller.supervisor.restarts == 1
    again = {}
    for m in commands[count:]:
        again.setdefault(stamp_to_ns(m.header.stamp), wrench_to_vector(m)[0])
    shared = sorted(set(first) & set(again))
    assert len(shared) >= 90 and shared[0] == 0
    for stamp in shared:
        np.testing.assert_array_equal(again[stamp], first[stamp], err_msg=f"t = {stamp} ns")


def test_a_reference_of_the_new_time_base_heard_before_the_odometry_is_kept():
    """The generator may restart its time base before the restarted plant's odometry comes."""
    sup = supervisor()
    for k in range(0, 300, 10):
        sup.add_reference(horizon(k, length=40))
        _run(sup, k, k + 10)
    assert sup.add_reference(horizon(0, length=40)).action == IGNORE   # the new time base
    assert sup.add_odometry(0, ETA0, NU0).action == IGNORE
    again = sup.add_odometry(0, ETA0, NU0)
    assert again.action == COMMAND and sup.restarts == 1
