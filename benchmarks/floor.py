"""
The floors under the loop's figures: what the messages alone cost, in the same run.

* :func:`loop_ping_pong`: the lockstep loop's own messages, every step, between nodes
  that do nothing else (each callback only publishes bytes prepared beforehand): the
  plant's ``/clock``, ``odom`` and ``disturbance/applied``, the controller's
  ``cmd_wrench`` and ``~/internals``, heard by a recorder and the generator as the loop's
  are. Its steps per second, on the executor a lockstep run used, bound that run's: the
  run's rate as a share of it is what the nodes' own work leaves of the middleware's
  rate (:func:`benchmarks.dds.lockstep_loop` measures both, interleaved).
* :func:`transport_floor`: one odometry from ``publish`` in another process to a Python
  callback here, at 100 Hz, in the settings the realtime loop runs with and in others
  (the receiving executor, Fast DDS's transports chosen by an XML profile), so that the
  realtime section shows what of its latency is the middleware's.
"""

import os
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time

from benchmarks.stats import summary

__all__ = ["FLOOR_VARIANTS", "PROFILES", "loop_ping_pong", "profile_file", "transport_floor"]

#: Fast DDS participant profiles (``FASTDDS_DEFAULT_PROFILES_FILE``) the floor is measured
#: with besides the middleware's defaults: its shared-memory transport alone, and UDP on
#: the loopback alone.
PROFILES = {
    "shm": """
        <transport_descriptors>
          <transport_descriptor><transport_id>shm</transport_id><type>SHM</type>
          </transport_descriptor>
        </transport_descriptors>
        <participant profile_name="vessel_control_shm" is_default_profile="true">
          <rtps><userTransports><transport_id>shm</transport_id></userTransports>
            <useBuiltinTransports>false</useBuiltinTransports></rtps>
        </participant>""",
    "udp": """
        <transport_descriptors>
          <transport_descriptor><transport_id>udp</transport_id><type>UDPv4</type>
            <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
          </transport_descriptor>
        </transport_descriptors>
        <participant profile_name="vessel_control_udp" is_default_profile="true">
          <rtps><userTransports><transport_id>udp</transport_id></userTransports>
            <useBuiltinTransports>false</useBuiltinTransports></rtps>
        </participant>""",
}
#: The floor's variants: (name, receiving executor, profile or None for the defaults).
#: The first is how the realtime section's probe receives (the SingleThreadedExecutor).
FLOOR_VARIANTS = (("single executor, defaults", "single", None),
                  ("events executor, defaults", "events", None),
                  ("events executor, shared memory only", "events", "shm"),
                  ("events executor, UDP loopback only", "events", "udp"))


def profile_file(name, directory):
    """Write the Fast DDS XML profile ``name`` of :data:`PROFILES` in ``directory``; its path."""
    path = os.path.join(directory, f"fastdds_{name}.xml")
    with open(path, "w", encoding="utf-8") as stream:
        stream.write('<?xml version="1.0" encoding="UTF-8" ?>\n<dds><profiles xmlns='
                     '"http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">'
                     + textwrap.dedent(PROFILES[name]) + "\n</profiles></dds>\n")
    return path


# --- the lockstep loop's messages alone -----------------------------------------------
def loop_ping_pong(executor_kind, steps=2000):
    """
    Return the steps per second of the lockstep loop's messages alone on ``executor_kind``.

    Five nodes in one context (as ``run_scenario`` has them: plant, generator,
    controller, recorder; a fifth holds nothing): per step the plant publishes ``/clock``,
    ``disturbance/applied`` and ``odom``; the controller answers each odometry with
    ``cmd_wrench`` and its internals; the recorder hears odometry, command, internals and
    the applied disturbance, the generator ``/clock``; the command starts the next step.
    Subscriptions are raw, messages serialized beforehand, QoS as the nodes' (reliable,
    depth 10), so what is left is the middleware and the executor.
    """
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from rclpy.context import Context
    from rclpy.task import Future
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    from benchmarks.dds import environment
    from vessel_control.messages.cdr import (clock_to_cdr, JointStateSerializer,
                                             odometry_to_cdr, planar_wrench_to_cdr)
    from vessel_control.nodes.executors import make_executor
    from vessel_control.nodes.qos import QUIET_PUBLISHER, QUIET_SUBSCRIPTION

    context = Context()
    with environment(ROS_AUTOMATIC_DISCOVERY_RANGE="OFF"):
        rclpy.init(context=context)
    executor, _ = make_executor(executor_kind, context)
    nodes = {name: rclpy.create_node(f"floor_{name}", context=context,
                                     start_parameter_services=False, enable_rosout=False)
             for name in ("plant", "generator", "controller", "recorder")}
    try:
        for node in nodes.values():
            executor.add_node(node)
        odometry = odometry_to_cdr(10**9, "odom", "base_link", (1.0, 2.0, 0.0),
                                   (0.0, 0.0, 0.1, 0.99), (0.1, 0.0, 0.0), (0.0, 0.0, 0.01))
        wrench = planar_wrench_to_cdr((0.1, 0.2, 0.3), 10**9, "base_link")
        internals = JointStateSerializer("odom", [f"x.{k}" for k in range(18)]).serialize(
            10**9, [0.5] * 18)
        clock = clock_to_cdr(10**9)

        def publisher(node, kind, topic):
            return nodes[node].create_publisher(kind, topic, 10, event_callbacks=QUIET_PUBLISHER)

        def subscribe(node, kind, topic, callback):
            nodes[node].create_subscription(kind, topic, callback, 10, raw=True,
                                            event_callbacks=QUIET_SUBSCRIPTION)
        clock_pub = publisher("plant", Clock, "floor_clock")
        applied_pub = publisher("plant", WrenchStamped, "floor_applied")
        odom_pub = publisher("plant", Odometry, "floor_odom")
        cmd_pub = publisher("controller", WrenchStamped, "floor_cmd")
        internals_pub = publisher("controller", JointState, "floor_internals")
        done, count, timing = Future(), [0], {}

        def step():
            clock_pub.publish(clock)
            applied_pub.publish(applied)
            odom_pub.publish(odometry)
        applied = wrench

        def on_odometry(_data):
            cmd_pub.publish(wrench)
            internals_pub.publish(internals)

        def on_command(_data):
            count[0] += 1
            if count[0] == 100:
                timing["start"] = time.perf_counter()     # matched and warm
            if count[0] == 100 + steps:
                timing["end"] = time.perf_counter()
                done.set_result(True)
            elif not done.done():
                step()
        subscribe("controller", Odometry, "floor_odom", on_odometry)
        subscribe("plant", WrenchStamped, "floor_cmd", on_command)
        subscribe("generator", Clock, "floor_clock", lambda _data: None)
        for kind, topic in ((Odometry, "floor_odom"), (WrenchStamped, "floor_cmd"),
                            (JointState, "floor_internals"), (WrenchStamped, "floor_applied")):
            subscribe("recorder", kind, topic, lambda _data: None)
        deadline = time.monotonic() + 10.0
        while odom_pub.get_subscription_count() < 2 or cmd_pub.get_subscription_count() < 2:
            executor.spin_once(timeout_sec=0.01)
            if time.monotonic() > deadline:
                raise RuntimeError("the ping-pong's nodes did not match")
        step()
        executor.spin_until_future_complete(done, timeout_sec=60.0)
        if "end" not in timing:
            raise RuntimeError(f"the ping-pong stopped after {count[0]} steps")
        return steps / (timing["end"] - timing["start"])
    finally:
        executor.shutdown()
        for node in nodes.values():
            node.destroy_node()
        rclpy.try_shutdown(context=context)


# --- one odometry across processes ----------------------------------------------------
_PUBLISHER = """
import sys, time
import rclpy
from rclpy.context import Context
from nav_msgs.msg import Odometry
from vessel_control.messages.cdr import odometry_to_cdr
from vessel_control.nodes.qos import offering_liveliness, QUIET_PUBLISHER
count, rate = int(sys.argv[1]), float(sys.argv[2])
context = Context()
rclpy.init(context=context)
node = rclpy.create_node("floor_publisher", context=context, start_parameter_services=False,
                         enable_rosout=False)
pub = node.create_publisher(Odometry, "floor_odom", offering_liveliness(10),
                            event_callbacks=QUIET_PUBLISHER)
deadline = time.monotonic() + 30.0
while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
    time.sleep(0.01)
time.sleep(0.5)
period, due = 1.0 / rate, time.monotonic()
for k in range(count):
    due += period
    time.sleep(max(0.0, due - time.monotonic()))
    # Stamped with the system clock just before publish: the latency's start.
    pub.publish(odometry_to_cdr(time.time_ns(), "odom", "base_link", (1.0, 2.0, 0.0),
                                (0.0, 0.0, 0.1, 0.99), (0.1, 0.0, 0.0), (0.0, 0.0, 0.01)))
time.sleep(0.3)
node.destroy_node()
rclpy.try_shutdown(context=context)
"""


def _receive(context, executor_kind, count, timeout, publisher):
    """
    Receive up to ``count`` odometries on ``executor_kind``; their latencies (ms).

    Best effort may lose some: receiving ends once the ``publisher`` process has ended
    and nothing came for 0.5 s.
    """
    import rclpy
    from nav_msgs.msg import Odometry
    from rclpy.qos import qos_profile_sensor_data

    from vessel_control.messages.cdr import odometry_from_cdr
    from vessel_control.nodes.executors import make_executor
    from vessel_control.nodes.qos import QUIET_SUBSCRIPTION

    executor, _ = make_executor(executor_kind, context)
    node = rclpy.create_node("floor_receiver", context=context,
                             start_parameter_services=False, enable_rosout=False)
    latencies, now_ns = [], time.time_ns

    def on_odometry(data):
        received = now_ns()
        latencies.append((received - odometry_from_cdr(data)[0]) / 1e6)
    # As the realtime controller subscribes: best effort (sensor data), raw.
    node.create_subscription(Odometry, "floor_odom", on_odometry, qos_profile_sensor_data,
                             raw=True, event_callbacks=QUIET_SUBSCRIPTION)
    executor.add_node(node)
    try:
        deadline = time.monotonic() + timeout
        heard, last = 0, time.monotonic()
        while len(latencies) < count and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
            if len(latencies) > heard:
                heard, last = len(latencies), time.monotonic()
            elif publisher.poll() is not None and time.monotonic() - last > 0.5:
                break
    finally:
        executor.shutdown()
        node.destroy_node()
    return latencies


def _one_floor(executor_kind, profile, count, rate, domain, scratch):
    import rclpy
    from rclpy.context import Context

    from benchmarks.dds import environment
    env = {"ROS_DOMAIN_ID": str(domain), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    if profile is not None:
        env["FASTDDS_DEFAULT_PROFILES_FILE"] = profile_file(profile, scratch)
    with environment(**env):
        context = Context()
        rclpy.init(context=context, domain_id=domain)
        publisher = subprocess.Popen([sys.executable, "-c", _PUBLISHER, str(count), str(rate)],
                                     env=dict(os.environ, **env), stdout=subprocess.DEVNULL,
                                     stderr=subprocess.PIPE)
    try:
        latencies = _receive(context, executor_kind, count, 30.0 + count / rate, publisher)
    finally:
        try:
            publisher.wait(timeout=10)
        except subprocess.TimeoutExpired:
            publisher.kill()
            publisher.wait()
        rclpy.try_shutdown(context=context)
    if not latencies:
        raise RuntimeError("no odometry crossed: " + publisher.stderr.read().decode()[-500:])
    publisher.stderr.close()
    return latencies


def transport_floor(count=1000, rate=100.0, repeats=2, variants=FLOOR_VARIANTS, domain=None,
                    say=None):
    """
    Measure one odometry from ``publish`` in another process to a Python callback here.

    A publisher process sends ``count`` odometries at ``rate`` Hz, each stamped with the
    system clock just before its ``publish``; a raw best-effort subscription here notes
    the system clock in its callback (one clock: one machine). Per variant of
    :data:`FLOOR_VARIANTS` (the receiving executor, the Fast DDS profile), ``repeats``
    runs, the variants interleaved; a domain of its own, discovery on this host.

    Returns
    -------
    dict
        Per variant name: ``latency_ms`` (a :func:`~benchmarks.stats.summary` over all
        its runs), ``run_p50_ms`` (each run's median), ``executor``, ``profile``;
        ``count``, ``rate_hz``, ``order`` (the variants' names) and the load before and
        after.

    """
    from benchmarks.processes import claim_bench_domain
    claim = claim_bench_domain() if domain is None else None
    try:
        return _floor_runs(count, rate, repeats, variants,
                           claim.domain if claim is not None else domain, say)
    finally:
        if claim is not None:
            claim.release()


def _floor_runs(count, rate, repeats, variants, domain, say):
    load_before = list(os.getloadavg())
    found = {name: [] for name, _, _ in variants}
    per_run = {name: [] for name, _, _ in variants}
    with tempfile.TemporaryDirectory(prefix="vessel_control-floor-") as scratch:
        for index in range(repeats):
            for name, executor_kind, profile in variants:
                latencies = _one_floor(executor_kind, profile, count, rate, domain, scratch)
                found[name] += latencies
                per_run[name].append(statistics.median(latencies))
                if say:
                    say(f"      floor {index + 1}/{repeats}, {name}: p50 "
                        f"{per_run[name][-1]:.3f} ms ({len(latencies)} received)")
    result = {"count": count, "rate_hz": rate, "order": [v[0] for v in variants],
              "load_before": load_before, "load_after": list(os.getloadavg())}
    for name, executor_kind, profile in variants:
        result[name] = {"latency_ms": summary(found[name]), "run_p50_ms": per_run[name],
                        "executor": executor_kind, "profile": profile}
    return result
