"""
The fail-safe of adaptive_controller: stale input, resumption, stamps and clock jumps.

Covered: stale input, resumption, out-of-order stamps, clock jumps, shutdown. Times are
measured on simulated time (the test publishes /clock), so that the figures hold on a
loaded machine.
"""

import os
import signal
import subprocess
import sys

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rcl_interfaces.msg import Log
from rclpy.qos import qos_profile_sensor_data
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState

from conftest import localhost_harness, subprocess_env
from vessel_control.messages.build import ns_to_stamp, state_to_odometry
from vessel_control.messages.read import (joint_state_to_internals, stamp_to_ns,
                                          wrench_to_vector)
from vessel_control.nodes.adaptive_controller import AdaptiveControllerNode
from vessel_control.nodes.trajectory_generator import TrajectoryGenerator

MS = 1_000_000
PERIOD_NS = 10 * MS                      # rate_hz 100
TIMEOUT = 0.5                            # state_timeout (s), the default
ETA = np.array([1.0, -0.5, 0.2])         # held off the station-keeping pose [0, 0, 0]
NU = np.zeros(3)
K_HAT0 = np.full(3, 0.1)


class SimBench:
    """Generator and controller on a /clock the test publishes, odometry from the test."""

    def __init__(self, ros, controller=None, generator=None):
        self.ros = ros
        self.commands = ros.collect(WrenchStamped, "cmd_wrench", 1000)
        self.internals = ros.collect(JointState, "/adaptive_controller/internals", 1000)
        self.e, self.z, self.k_hat = "e", "z", "k_hat"
        self.logs = ros.collect(Log, "/rosout", 1000)
        self.diagnostics = ros.collect(DiagnosticArray, "/diagnostics", 1000)
        sim = {"use_sim_time": True}
        self.generator = ros.start(TrajectoryGenerator, dict(
            sim, **{"trajectory.type": "station_keeping"}, **(generator or {})))
        # The timer-driven realtime controller: each tick of /clock is one control cycle.
        overrides = dict({"trigger": "timer"}, **(controller or {}))
        self.node = ros.start_active(AdaptiveControllerNode, dict(
            sim, mode="realtime", rate_hz=100.0, **overrides))
        self.clock_pub = ros.publisher(ClockMsg, "/clock")
        self.seen = {}
        self.odom_pub = ros.publisher(Odometry, "odom", qos_profile_sensor_data)

    def forget(self):
        """From now on, look only at messages that come after this call."""
        self.seen = {id(table): len(table) for table in (self.commands, self.internals)}

    def _since(self, table):
        return table[self.seen.get(id(table), 0):]

    def command_at(self, stamp):
        return [m for m in self._since(self.commands) if stamp_to_ns(m.header.stamp) == stamp]

    def tick(self, stamp, odometry=True, required=True):
        """Odometry (optionally) and /clock at ``stamp``; wait for the command of that tick."""
        if odometry:
            self.odom_pub.publish(state_to_odometry(ETA, NU, stamp, "odom", "base_link"))
        self.clock_pub.publish(ClockMsg(clock=ns_to_stamp(stamp)))
        got = self.ros.spin_until(lambda: self.command_at(stamp), timeout=5.0 if required
                                  else 0.2)
        assert got or not required, f"no command at t = {stamp * 1e-9:.3f} s"
        return self.command_at(stamp)[-1] if got else None

    def start(self, until_ns):
        """Ticks from 0 until the controller commands, then to ``until_ns``."""
        stamp = 0
        while not self.tick(stamp, required=False):
            stamp += PERIOD_NS
            assert stamp < 1_000 * MS, "the controller never commanded"
        while stamp < until_ns:
            stamp += PERIOD_NS
            self.tick(stamp)
        return stamp

    def internal(self, name, stamp):
        def matches():
            return [m for m in self._since(self.internals)
                    if stamp_to_ns(m.header.stamp) == stamp]
        assert self.ros.spin_until(matches), f"no internal value at {stamp * 1e-9:.3f} s"
        return joint_state_to_internals(matches()[-1])[1][name]


def tau(msg):
    return wrench_to_vector(msg)[0]


def test_stale_odometry_gives_a_zero_wrench_within_the_timeout_and_resumes_with_z_held(ros):
    bench = SimBench(ros)
    last_odometry = bench.start(1_000 * MS)
    # Odometry stops; the clock goes on for 1 s. Until the timeout the law steps on the
    # latest odometry; from then on it must send zero.
    outage, held = [], None
    for k in range(1, 101):
        outage.append(bench.tick(last_odometry + k * PERIOD_NS, odometry=False))
        if np.any(tau(outage[-1])):
            before = tau(outage[-1])
        elif held is None:
            held = bench.node.law.state
    assert np.linalg.norm(before) > 1.0
    zero = [k for k, msg in enumerate(outage, start=1) if not np.any(tau(msg))]
    first_zero = last_odometry + zero[0] * PERIOD_NS
    delay = (first_zero - last_odometry) * 1e-9
    assert TIMEOUT < delay <= TIMEOUT + PERIOD_NS * 1e-9 + 1e-12, delay
    assert zero == list(range(zero[0], 101))                   # zero in every later cycle
    assert bench.node.supervisor.zero_wrench_cycles == len(zero)
    # Reported: one log line for the whole outage, and a WARN status on /diagnostics.
    assert ros.spin_until(lambda: any(
        s.level == DiagnosticStatus.WARN and "odometry older than state_timeout" in s.message
        for m in bench.diagnostics for s in m.status))
    assert ros.spin_until(lambda: any("sending a zero wrench" in m.msg for m in bench.logs))
    assert sum("sending a zero wrench" in m.msg for m in bench.logs) == 1
    # z and K_hat were held through the outage, not integrated and not reset.
    state = bench.node.law.state
    assert np.array_equal(state.z, held.z) and np.array_equal(state.k_hat, held.k_hat)
    assert np.any(held.z != 0.0) and np.any(held.k_hat != K_HAT0)
    # Fresh odometry: the law resumes from the held state, with no jump in the command.
    resume = last_odometry + 101 * PERIOD_NS
    after = tau(bench.tick(resume))
    np.testing.assert_array_equal(bench.internal(bench.z, resume), held.z)
    np.testing.assert_array_equal(bench.internal(bench.k_hat, resume), held.k_hat)
    change = np.linalg.norm(after - before) / np.linalg.norm(before)
    assert change <= 0.01, (before, after)
    print(f"zero wrench {delay:.3f} s after the last odometry; command at resumption "
          f"{100 * change:.3f} % from the last one before the outage")
    assert ros.spin_until(lambda: any("fresh data again" in m.msg for m in bench.logs))


def test_stale_reference_gives_a_zero_wrench_within_the_timeout(ros):
    # A horizon longer than the timeout: the reference's age, not its end, stops the law.
    bench = SimBench(ros, generator={"horizon": 1.0})
    stamp = bench.start(500 * MS)
    bench.ros.executor.remove_node(bench.generator)        # the reference stops
    while True:
        stamp += PERIOD_NS
        if not np.any(tau(bench.tick(stamp))):
            break
        assert stamp < 3_000 * MS
    delay = (stamp - bench.node.supervisor.reference_ns) * 1e-9
    assert TIMEOUT < delay <= TIMEOUT + PERIOD_NS * 1e-9 + 1e-12, delay
    assert bench.node.supervisor.holding == f"reference older than state_timeout {TIMEOUT:g} s"
    for _ in range(5):
        stamp += PERIOD_NS
        assert not np.any(tau(bench.tick(stamp)))
    bench.ros.add(bench.generator)


def test_a_backward_clock_jump_resets_the_law_and_the_time_base_within_one_cycle(ros):
    bench = SimBench(ros)
    stamp = bench.start(800 * MS)
    assert np.any(bench.node.law.state.z != 0.0)
    origin = bench.generator.grid.start_ns
    # The simulation restarts: /clock goes back to 0.2 s.
    restart = 200 * MS
    bench.forget()                           # the new run repeats the old run's stamps
    bench.tick(restart, odometry=False, required=False)
    assert ros.spin_until(lambda: bench.node.clock_resets == 1
                          and bench.generator.clock_resets == 1)
    state = bench.node.law.state
    np.testing.assert_array_equal(state.z, np.zeros(3))
    np.testing.assert_array_equal(state.k_hat, K_HAT0)
    assert bench.generator.grid.start_ns == restart != origin
    assert ros.spin_until(lambda: any(
        "clock jumped back by 0.600 s" in m.msg and m.name == "adaptive_controller"
        for m in bench.logs))
    assert ros.spin_until(lambda: any("restarting the trajectory's time base" in m.msg
                                      for m in bench.logs))
    # Odometry of the new run, older than the old run's, is taken; its first step starts
    # from z = 0 and K_hat(0).
    stamp = restart
    while True:
        stamp += PERIOD_NS
        msg = bench.tick(stamp)
        if np.any(tau(msg)):
            break
        assert stamp < restart + 500 * MS
    np.testing.assert_array_equal(bench.internal(bench.z, stamp), np.zeros(3))
    np.testing.assert_array_equal(bench.internal(bench.k_hat, stamp), K_HAT0)
    assert bench.node.supervisor.out_of_order == 0


def test_out_of_order_and_repeated_odometry_is_ignored_and_counted(ros):
    bench = SimBench(ros)
    stamp = bench.start(300 * MS)
    steps = bench.node.supervisor.steps
    for old in (stamp, stamp - 5 * PERIOD_NS, 0):              # repeated, older, much older
        bench.odom_pub.publish(state_to_odometry(ETA + 1.0, NU, old, "odom", "base_link"))
    assert ros.spin_until(lambda: bench.node.supervisor.out_of_order == 3)
    assert bench.node.supervisor.odometry_ns == stamp
    bench.tick(stamp + PERIOD_NS, odometry=False)
    # The step used the odometry of `stamp` (ETA), not the ignored ones (ETA + 1).
    np.testing.assert_allclose(bench.internal(bench.e, stamp + PERIOD_NS), ETA, rtol=0,
                               atol=1e-12)
    assert bench.node.supervisor.steps == steps + 1 and bench.node.dropped_messages == 0


@pytest.mark.parametrize("stop", [signal.SIGINT, signal.SIGTERM])
@pytest.mark.parametrize("executor", ["events", "single"])
def test_a_signal_makes_the_controller_send_one_zero_wrench_before_it_exits(stop, executor):
    env = subprocess_env("LOCALHOST")
    process = subprocess.Popen(
        [os.path.join(os.path.dirname(sys.executable), "adaptive_controller"), "--ros-args",
         "-p", "mode:=realtime", "-p", "rate_hz:=50.0", "-p", f"executor:={executor}",
         "-p", "start_state:=active"],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    ros = localhost_harness(env)
    try:
        commands = ros.collect(WrenchStamped, "cmd_wrench", 1000)
        ros.start(TrajectoryGenerator)
        odom = ros.probe.create_publisher(Odometry, "odom", qos_profile_sensor_data)

        def feed(predicate, timeout):
            def fed():
                odom.publish(state_to_odometry([5.0, 5.0, 0.0], NU,
                                               ros.probe.get_clock().now().nanoseconds,
                                               "odom", "base_link"))
                return predicate()
            return ros.spin_until(fed, timeout=timeout)

        assert feed(lambda: sum(np.any(tau(m)) for m in commands) >= 5, 30.0), \
            process.poll()
        process.send_signal(stop)
        assert feed(lambda: process.poll() is not None, 15.0)
        ros.spin_for(0.3)
    finally:
        ros.close()
        if process.poll() is None:
            process.kill()
        _, errors = process.communicate(timeout=10)
    assert process.returncode == 0, errors
    assert "Traceback" not in errors
    values = [tau(m) for m in commands]
    last_active = max(k for k, v in enumerate(values) if np.any(v))
    tail = values[last_active + 1:]
    assert len(tail) == 1 and not np.any(tail[0]), tail


def test_event_driven_realtime_steps_once_per_odometry_and_watches_its_age(ros):
    """trigger=odometry: one command per odometry, stamped with it; zero once it is stale."""
    bench = SimBench(ros, controller={"trigger": "odometry"})
    start = 1_000 * MS
    bench.clock_pub.publish(ClockMsg(clock=ns_to_stamp(start)))
    assert ros.spin_until(lambda: bench.node.supervisor.references_held > 0)
    for k in range(20):
        stamp = start + k * PERIOD_NS
        bench.clock_pub.publish(ClockMsg(clock=ns_to_stamp(stamp)))
        bench.odom_pub.publish(state_to_odometry(ETA, NU, stamp, "odom", "base_link"))
        assert ros.spin_until(lambda: bench.command_at(stamp)), k
    assert bench.node.supervisor.steps == 20
    stamps = [stamp_to_ns(m.header.stamp) for m in bench.commands]
    assert stamps == [start + k * PERIOD_NS for k in range(20)]   # the odometry's stamps
    # No odometry any more: only the clock goes on; zero wrenches after state_timeout.
    last = start + 19 * PERIOD_NS
    for k in range(1, 80):
        bench.clock_pub.publish(ClockMsg(clock=ns_to_stamp(last + k * PERIOD_NS)))
        ros.spin_for(0.005)
    assert ros.spin_until(lambda: any(not np.any(tau(m)) for m in bench.commands))
    zero = [stamp_to_ns(m.header.stamp) for m in bench.commands if not np.any(tau(m))]
    assert TIMEOUT * 1e9 < zero[0] - last <= TIMEOUT * 1e9 + 2 * PERIOD_NS, zero[0] - last
    assert bench.node.supervisor.steps == 20
