"""
The fail-safe of plant_simulator: bad commands, a non-finite state, unknown frames.

Bad commands are held over, a non-finite state stops it (and the controller falls to a
zero wrench), disturbances in unknown frames are refused.
"""

import math

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rcl_interfaces.msg import Log

from test_node_plant import assert_state, offline, start_plant, TAU
from vessel_control.core.disturbances import NoDisturbance
from vessel_control.messages.build import vector_to_wrench
from vessel_control.messages.read import stamp_to_ns, wrench_to_vector
from vessel_control.nodes.adaptive_controller import AdaptiveControllerNode
from vessel_control.nodes.plant_simulator import PlantSimulator
from vessel_control.nodes.trajectory_generator import TrajectoryGenerator


@pytest.mark.parametrize("field, value", [("force.x", math.nan), ("torque.z", math.inf),
                                          ("force.y", -math.inf)])
def test_a_non_finite_command_is_dropped_and_the_last_good_one_held(ros, field, value):
    logs = ros.collect(Log, "/rosout")
    plant, answerer = start_plant(ros, {"lockstep.timeout": 0.1, "lockstep.on_timeout": "hold"})
    answerer.run([TAU])                                   # step 0 answered with TAU
    bad = vector_to_wrench(-TAU, stamp_to_ns(answerer.latest(1).header.stamp), "base_link")
    part, axis = field.split(".")
    setattr(getattr(bad.wrench, part), axis, value)
    answerer.pub.publish(bad)
    assert ros.spin_until(lambda: plant.dropped_messages == 1)
    # Nothing answers step 1 now: the plant times out and steps with TAU, not -TAU.
    assert ros.spin_until(lambda: answerer.latest(2) is not None)
    assert plant.lockstep_timeouts >= 1
    assert_state(answerer.latest(2), offline(NoDisturbance(), [TAU, TAU])[2])
    assert ros.spin_until(lambda: any(
        f"cmd_wrench: dropped a message: wrench.{field} must be finite" in m.msg
        and "the last good command is held" in m.msg for m in logs))


def test_a_disturbance_in_an_unknown_frame_is_refused_with_a_clear_error(ros):
    logs = ros.collect(Log, "/rosout")
    plant, answerer = start_plant(ros, {})
    pub = ros.publisher(WrenchStamped, "disturbance")
    pub.publish(vector_to_wrench([5.0, 0.0, 0.0], 0, "world"))
    assert ros.spin_until(lambda: plant.dropped_messages == 1)
    assert ros.spin_until(lambda: any(
        "disturbance: dropped a message: header.frame_id must be 'odom' (Earth) or "
        "'base_link' (body), got 'world'" in m.msg for m in logs))
    answerer.run([TAU] * 2)                               # and it is not applied
    for k in range(3):
        assert_state(answerer.latest(k), offline(NoDisturbance(), [TAU] * 2)[k])
    assert all(not np.any(wrench_to_vector(m)[0]) for m in answerer.applied)


def test_a_non_finite_plant_stops_and_the_controller_falls_to_a_zero_wrench(ros):
    """Closed loop in realtime, on the wall clock: the figure allows for scheduling."""
    timeout, rate = 0.3, 50.0
    odom = ros.collect(Odometry, "odom", 1000)
    commands = ros.collect(WrenchStamped, "cmd_wrench", 1000)
    diagnostics = ros.collect(DiagnosticArray, "/diagnostics", 1000)
    logs = ros.collect(Log, "/rosout", 1000)
    plant = ros.start(PlantSimulator, {"mode": "realtime", "rate_hz": rate,
                                       "initial.eta": [5.0, 7.5, 0.5]})
    ros.start(TrajectoryGenerator)
    controller = ros.start_active(AdaptiveControllerNode, {"mode": "realtime", "rate_hz": rate,
                                                           "state_timeout": timeout})
    assert ros.spin_until(lambda: controller.supervisor.steps >= 20, timeout=20.0)
    # An absurd, finite external force: the state overflows in the next step.
    ros.publisher(WrenchStamped, "disturbance").publish(
        vector_to_wrench([1e308, 1e308, 1e308], 0, "odom"))
    assert ros.spin_until(lambda: not plant.running, timeout=10.0)
    published = len(odom)
    last_used = controller.supervisor.odometry_ns
    assert ros.spin_until(lambda: any(
        stamp_to_ns(m.header.stamp) > last_used and not np.any(wrench_to_vector(m)[0])
        for m in commands), timeout=10.0)
    first_zero = min(stamp_to_ns(m.header.stamp) for m in commands
                     if stamp_to_ns(m.header.stamp) > last_used
                     and not np.any(wrench_to_vector(m)[0]))
    delay = (first_zero - last_used) * 1e-9
    # Within the timeout plus one control period, plus 0.2 s for a loaded machine's timers.
    assert timeout < delay <= timeout + 1.0 / rate + 0.2, delay
    ros.spin_for(0.5)
    assert len(odom) == published                          # no odometry after the stop
    later = [m for m in commands if stamp_to_ns(m.header.stamp) >= first_zero]
    assert len(later) >= 5 and not any(np.any(wrench_to_vector(m)[0]) for m in later)
    assert ros.spin_until(lambda: any(
        s.level == DiagnosticStatus.ERROR and "non-finite" in s.message
        for m in diagnostics for s in m.status if s.hardware_id == "plant_simulator"))
    assert ros.spin_until(lambda: any(
        m.level == Log.ERROR and "plant state became non-finite" in m.msg for m in logs))
    print(f"zero wrench {delay:.3f} s after the last odometry used "
          f"(state_timeout {timeout} s, period {1.0 / rate} s)")
