"""
The two executors the package spins on: timers, sim time and signals with each.

rclpy's ``EventsExecutor`` is marked experimental; what the package relies on is
tested here with it and with the ``SingleThreadedExecutor`` fallback (the limits found
are in docs/executors.md).
"""

import os
import signal
import subprocess
import sys
import time

import pytest
from rclpy.clock import Clock, ClockType
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg

from conftest import subprocess_env
from vessel_control.core.errors import ParameterError
from vessel_control.messages.build import ns_to_stamp
from vessel_control.nodes.executors import (events_executor_available, EXECUTORS, make_executor,
                                            resolve_executor)

BOTH = pytest.mark.parametrize("kind", EXECUTORS)


@pytest.fixture
def context():
    import rclpy
    from rclpy.context import Context
    ctx = Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.try_shutdown(context=ctx)


def _spin_until(executor, predicate, timeout=5.0):
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        executor.spin_once(timeout_sec=0.01)
    return True


def test_the_events_executor_is_there_and_names_are_checked():
    assert events_executor_available()
    assert resolve_executor("events") == "events" and resolve_executor("single") == "single"
    with pytest.raises(ParameterError, match="executor must be one of events, single, got 'x'"):
        resolve_executor("x")


def test_the_events_executor_is_built_with_stderr_captured(context, capsys):
    """The factory of rclpy needs a real stderr (faulthandler); make_executor does without."""
    executor, kind = make_executor("events", context)
    assert kind == "events" and type(executor).__name__ == "EventsExecutor"
    executor.shutdown()


@BOTH
def test_a_sim_time_timer_fires_once_per_period_of_clock(context, kind):
    """A 10 Hz timer on /clock fires 100 times in 10 s of simulated time, 10 ms steps."""
    import rclpy
    executor, built = make_executor(kind, context)
    assert built == kind
    node = rclpy.create_node("sim_timer", context=context,
                             parameter_overrides=[Parameter("use_sim_time", value=True)])
    source = rclpy.create_node("sim_clock", context=context)
    fired, heard = [], []
    node.create_timer(0.1, lambda: fired.append(node.get_clock().now().nanoseconds))
    node.create_subscription(ClockMsg, "/clock", lambda m: heard.append(m), 10)
    clock_pub = source.create_publisher(ClockMsg, "/clock", 10)
    for made in (node, source):
        executor.add_node(made)
    try:
        assert _spin_until(executor, lambda: clock_pub.get_subscription_count() >= 2)
        for k in range(1001):
            clock_pub.publish(ClockMsg(clock=ns_to_stamp(k * 10_000_000)))
            assert _spin_until(executor, lambda: len(heard) > k
                               and node.get_clock().now().nanoseconds == k * 10_000_000)
            # Let a timer due at this time fire before the next tick.
            executor.spin_once(timeout_sec=0.0)
        assert _spin_until(executor, lambda: len(fired) >= 100, timeout=2.0)
        assert len(fired) == 100, len(fired)
        assert fired[0] == 100_000_000 and fired[-1] == 10_000_000_000
    finally:
        executor.shutdown()
        node.destroy_node()
        source.destroy_node()


@BOTH
def test_a_steady_timer_fires_while_nothing_else_happens(context, kind):
    import rclpy
    executor, _ = make_executor(kind, context)
    node = rclpy.create_node("steady_timer", context=context)
    fired = []
    node.create_timer(0.02, lambda: fired.append(1), clock=Clock(clock_type=ClockType.STEADY_TIME))
    executor.add_node(node)
    try:
        assert _spin_until(executor, lambda: len(fired) >= 10, timeout=5.0)
    finally:
        executor.shutdown()
        node.destroy_node()


def _executable(name):
    return os.path.join(os.path.dirname(sys.executable), name)


@pytest.mark.parametrize("stop", [signal.SIGINT, signal.SIGTERM])
@BOTH
def test_an_executable_stops_on_a_signal_with_either_executor(stop, kind):
    """The plant in lockstep (a steady retry timer, nobody answering) exits 0 on a signal."""
    process = subprocess.Popen(
        [_executable("plant_simulator"), "--ros-args", "-p", f"executor:={kind}",
         "-p", "mode:=lockstep"],
        env=subprocess_env("OFF"), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        # Spinning: its retry timer has logged that it waits for a command.
        for line in process.stderr:
            if "waiting for the first command" in line:
                break
        process.send_signal(stop)
        _, errors = process.communicate(timeout=15)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
    assert process.returncode == 0, errors
    assert "Traceback" not in errors


def test_an_unknown_executor_is_refused_naming_the_parameter():
    result = subprocess.run(
        [_executable("trajectory_generator"), "--ros-args", "-p", "executor:=multi"],
        env=subprocess_env("OFF"), capture_output=True, text=True, timeout=30)
    assert result.returncode == 1
    assert "executor must be one of events, single, got 'multi'" in result.stderr
