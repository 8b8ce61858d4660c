"""
Two commanders for one vessel: more than one publisher on cmd_wrench, or on odom.

The decision alone (core), then the plant and the controller in a private context with a
second publisher on the graph: reported on /diagnostics and in the log naming the nodes,
and, with ``multiple_publishers: refuse``, zero thrust (plant) or no command (controller)
until one remains.
"""

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rcl_interfaces.msg import Log
import rclpy
from rclpy.qos import qos_profile_sensor_data
from test_failsafe_controller import MS, PERIOD_NS, SimBench, tau

from test_node_plant import BASE, TAU
from vessel_control.core.disturbances import NoDisturbance
from vessel_control.core.safety.single_publisher import describe_publishers, SinglePublisherGuard
from vessel_control.core.vessel.integration import integrate_plant
from vessel_control.core.vessel.model import VesselModel
from vessel_control.messages.build import vector_to_wrench
from vessel_control.messages.read import odometry_to_state, stamp_to_ns
from vessel_control.nodes.plant_simulator import PlantSimulator


# --- the decision alone ---------------------------------------------------------------
def test_the_guard_reports_a_second_publisher_naming_both_and_blocks_only_if_refusing():
    for action, blocked in (("warn", False), ("refuse", True)):
        guard = SinglePublisherGuard(["cmd_wrench"], action, "zero thrust")
        assert guard.update("cmd_wrench", ["/adaptive_controller"]) is None
        level, text = guard.update("cmd_wrench", ["/vessel2/adaptive_controller",
                                                  "/adaptive_controller"])
        assert level == "warn"
        assert text.startswith("cmd_wrench has 2 publishers: /adaptive_controller, "
                               "/vessel2/adaptive_controller; ")
        assert ("zero thrust until one remains" in text) == blocked
        assert guard.blocked == blocked and guard.conflicts_seen == 1
        assert guard.status()[0] == ("error" if blocked else "warn")
        again = ["/adaptive_controller", "/vessel2/adaptive_controller"]
        assert guard.update("cmd_wrench", again) is None      # the same set: nothing new
        level, text = guard.update("cmd_wrench", ["/adaptive_controller"])
        assert level == "info" and text.startswith("cmd_wrench has 1 publisher again")
        assert not guard.blocked and guard.status()[0] == "ok"


@pytest.mark.parametrize("names, described", [
    ([], ""), (["/a"], "/a"), (["/b", "/a"], "/a, /b"), (["/a", "/a"], "/a (2 publishers)")])
def test_publishers_are_described_by_node_with_their_count(names, described):
    assert describe_publishers(names) == described


def test_no_publisher_at_all_is_no_conflict():
    guard = SinglePublisherGuard(["odom", "cmd_wrench"], "refuse")
    assert guard.update("odom", []) is None and not guard.blocked
    with pytest.raises(ValueError, match="action must be one of warn, refuse"):
        SinglePublisherGuard(["odom"], "ignore")


# --- the nodes ------------------------------------------------------------------------
def _status(diagnostics, name):
    return [s for m in diagnostics for s in m.status if s.name == name]


def _answer_next(ros, odom, pub, command):
    """Answer the latest lockstep odometry with ``command``; return it and the next one."""
    latest = odom[-1]
    stamp = stamp_to_ns(latest.header.stamp)
    pub.publish(vector_to_wrench(command, stamp, "base_link"))

    def following():      # the first odometry is sent again until a command answers it
        return [m for m in odom if stamp_to_ns(m.header.stamp) > stamp]
    assert ros.spin_until(following, timeout=10.0)
    return latest, following()[0]


def _integrated(before, command):
    _, eta, nu = odometry_to_state(before)
    return integrate_plant(VesselModel(), NoDisturbance(), np.concatenate([eta, nu]), command,
                           0.0, BASE_PERIOD, "rk4", 10)


BASE_PERIOD = 1.0 / BASE["rate_hz"]


def _assert_step(before, after, command):
    _, eta, nu = odometry_to_state(after)
    np.testing.assert_allclose(np.concatenate([eta, nu]), _integrated(before, command),
                               rtol=0, atol=1e-12)


def test_the_plant_refuses_two_commanders_with_zero_thrust_until_one_remains(ros):
    diagnostics = ros.collect(DiagnosticArray, "/diagnostics", 1000)
    logs = ros.collect(Log, "/rosout", 1000)
    odom = ros.collect(Odometry, "odom")
    ros.start(PlantSimulator, dict(BASE, multiple_publishers="refuse",
                                   **{"lockstep.timeout": 1e6}))
    ours = ros.publisher(WrenchStamped, "cmd_wrench")
    assert ros.spin_until(lambda: odom)
    before, after = _answer_next(ros, odom, ours, TAU)
    _assert_step(before, after, TAU)                            # one commander: it acts

    stale = ros.add(rclpy.create_node("stale_controller", context=ros.context))
    theirs = stale.create_publisher(WrenchStamped, "cmd_wrench", 10)
    name = "plant_simulator: publishers"
    assert ros.spin_until(lambda: any(s.level == DiagnosticStatus.ERROR
                                      for s in _status(diagnostics, name)), timeout=10.0)
    refused = [s for s in _status(diagnostics, name) if s.level == DiagnosticStatus.ERROR][0]
    assert "/stale_controller" in refused.message and "/test_probe" in refused.message
    assert ros.spin_until(lambda: any("cmd_wrench has 2 publishers" in m.msg for m in logs))
    said = [m.msg for m in logs if "cmd_wrench has 2 publishers" in m.msg]
    assert said == ["cmd_wrench has 2 publishers: /stale_controller, /test_probe; zero thrust "
                    "until one remains (multiple_publishers: refuse)"]
    for _ in range(3):                                          # commands, zero thrust
        before, after = _answer_next(ros, odom, ours, TAU)
        _assert_step(before, after, np.zeros(3))

    stale.destroy_publisher(theirs)
    assert ros.spin_until(lambda: any(s.level == DiagnosticStatus.OK
                                      for s in _status(diagnostics, name)), timeout=10.0)
    assert ros.spin_until(lambda: any(
        "cmd_wrench has 1 publisher again (/test_probe); acting again" in m.msg for m in logs))
    before, after = _answer_next(ros, odom, ours, TAU)
    _assert_step(before, after, TAU)


def test_the_plant_only_warns_of_two_commanders_by_default(ros):
    diagnostics = ros.collect(DiagnosticArray, "/diagnostics", 1000)
    odom = ros.collect(Odometry, "odom")
    ros.start(PlantSimulator, dict(BASE, **{"lockstep.timeout": 1e6}))
    ours = ros.publisher(WrenchStamped, "cmd_wrench")
    stale = ros.add(rclpy.create_node("stale_controller", context=ros.context))
    stale.create_publisher(WrenchStamped, "cmd_wrench", 10)
    assert ros.spin_until(lambda: any(s.level == DiagnosticStatus.WARN for s in _status(
        diagnostics, "plant_simulator: publishers")), timeout=10.0)
    assert ros.spin_until(lambda: odom)
    before, after = _answer_next(ros, odom, ours, TAU)
    _assert_step(before, after, TAU)


@pytest.mark.parametrize("topic, msg_type", [("odom", Odometry), ("cmd_wrench", WrenchStamped)])
def test_the_controller_sends_no_command_while_its_topics_have_another_publisher(
        ros, topic, msg_type):
    bench = SimBench(ros, controller={"multiple_publishers": "refuse"})
    stamp = bench.start(100 * MS)
    other = ros.add(rclpy.create_node("second_source", context=ros.context))
    publisher = other.create_publisher(msg_type, topic, qos_profile_sensor_data)
    name = "adaptive_controller: publishers"
    assert ros.spin_until(lambda: any(s.level == DiagnosticStatus.ERROR for s in _status(
        bench.diagnostics, name)), timeout=10.0)
    refused = [s for s in _status(bench.diagnostics, name) if s.level == DiagnosticStatus.ERROR]
    assert "/second_source" in refused[0].message
    assert ros.spin_until(lambda: any(
        f"{topic} has 2 publishers" in m.msg and "/second_source" in m.msg
        and "no command until one remains" in m.msg for m in bench.logs))
    bench.forget()
    held = bench.node.law.state
    for _ in range(5):
        stamp += PERIOD_NS
        assert bench.tick(stamp, required=False) is None        # no command, not even zero
    # Refusing to act, the law does not step: z and K_hat are held for the vessel's return.
    np.testing.assert_array_equal(bench.node.law.state.z, held.z)
    np.testing.assert_array_equal(bench.node.law.state.k_hat, held.k_hat)
    other.destroy_publisher(publisher)
    assert ros.spin_until(lambda: _status(bench.diagnostics, name)[-1].level
                          == DiagnosticStatus.OK, timeout=10.0)
    stamp += PERIOD_NS
    assert np.any(tau(bench.tick(stamp)))                       # commanding again
