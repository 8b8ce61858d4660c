"""
A controller started on a running vessel: its first command continues from the last one.

In process, on a /clock the test publishes: a previous commander's command on
``cmd_wrench`` and odometry of a moving vessel, then a controller that activates.
"""

from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rcl_interfaces.msg import Log
from rclpy.qos import qos_profile_sensor_data
from rosgraph_msgs.msg import Clock as ClockMsg

from vessel_control.messages.build import ns_to_stamp, state_to_odometry, vector_to_wrench
from vessel_control.messages.read import stamp_to_ns, wrench_to_vector
from vessel_control.nodes.adaptive_controller import AdaptiveControllerNode
from vessel_control.nodes.trajectory_generator import TrajectoryGenerator

MS = 1_000_000
PERIOD_NS = 10 * MS                                  # rate_hz 100
ETA = np.array([1.0, -0.5, 0.2])                     # off the station-keeping pose
NU = np.array([0.8, -0.3, 0.1])                      # and moving
LAST = np.array([40.0, -25.0, 3.0])                  # the previous commander's last command


def _bench(ros, initial_command):
    commands = ros.collect(WrenchStamped, "cmd_wrench", 1000)
    logs = ros.collect(Log, "/rosout", 1000)
    sim = {"use_sim_time": True}
    ros.start(TrajectoryGenerator, dict(sim, **{"trajectory.type": "station_keeping"}))
    clock = ros.publisher(ClockMsg, "/clock")
    previous = ros.publisher(WrenchStamped, "cmd_wrench")
    odom = ros.publisher(Odometry, "odom", qos_profile_sensor_data)
    node = ros.start_active(AdaptiveControllerNode, dict(
        sim, mode="realtime", rate_hz=100.0, trigger="timer",
        **{"restart.initial_command": initial_command}))

    def own(stamp=None):
        # The previous commander's stamps are 3 ms off the controller's grid.
        return [m for m in commands if stamp in (None, stamp_to_ns(m.header.stamp))
                and stamp_to_ns(m.header.stamp) % PERIOD_NS == 0]

    def tick(stamp, last=None):
        if last is not None:
            previous.publish(vector_to_wrench(last, stamp - 3 * MS, "base_link"))
        odom.publish(state_to_odometry(ETA + NU * stamp * 1e-9, NU, stamp, "odom",
                                       "base_link"))
        clock.publish(ClockMsg(clock=ns_to_stamp(stamp)))
        ros.spin_until(lambda: own(stamp), timeout=0.3)
        return own(stamp)

    return node, tick, logs, own


@pytest.mark.parametrize("initial_command", ["last_command", "law"])
def test_a_controller_joining_a_moving_vessel_continues_from_the_last_command(
        ros, initial_command):
    node, tick, logs, own = _bench(ros, initial_command)
    stamp, first = 0, []
    while not first:                      # the previous commander goes on until the first
        stamp += PERIOD_NS
        first = tick(stamp, LAST)
        assert stamp < 2_000 * MS, "the controller never commanded"
    for _ in range(20):
        stamp += PERIOD_NS
        assert tick(stamp), f"no command at {stamp * 1e-9:.3f} s"
    # The node's own commands, in the order of their stamps (the first may have come
    # while the test waited for the next tick).
    taus = [wrench_to_vector(m)[0] for m in sorted(own(), key=lambda m: stamp_to_ns(
        m.header.stamp))]
    if initial_command == "law":
        # The law's own first command, from z = 0 and K_hat(0): far from the last one.
        assert np.linalg.norm(taus[0] - LAST) > 10.0
        return
    np.testing.assert_allclose(taus[0], LAST, rtol=0.0, atol=1e-6)
    steps = np.abs(np.diff(taus, axis=0)).max(axis=0)
    assert np.all(steps < [5.0, 5.0, 0.5]), steps          # and on without a jump
    assert node.supervisor.blending is not None            # fading out over 1 s
    k_hat0 = np.asarray(node.settings.gains.k_hat0)
    assert np.all(node.law.state.k_hat <= k_hat0) and np.all(node.law.state.k_hat > 0.99 * k_hat0)
    assert any("joined a running vessel: the first command continues from the last "
               "command on cmd_wrench" in m.msg for m in logs)
