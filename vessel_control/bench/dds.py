"""Benchmarks of the nodes over DDS, for ``vessel_control bench`` (sections 3 to 5).

* :func:`lockstep_loop`: the whole system of :func:`vessel_control.commands.run.run_scenario`
  (with its defaults: the three nodes and whatever records the run) in lockstep, steps
  per second and real-time factor.
* :func:`lockstep_breakdown`: one more lockstep run with every callback and every
  ``publish`` timed, which splits the wall time of a step into the nodes' own work,
  publishing, and the executor (waiting, taking and deserialising, dispatching).
* :func:`message_costs`: what one message costs in rclpy on this machine, per message
  type, and the step rate of a bare odometry -> wrench ping-pong: the bound of any
  message-driven lockstep loop.
* :func:`realtime_latency`: the three nodes as separate processes on wall-clock timers,
  with a measuring node in this process.
* :func:`memory_run`: peak resident memory of a long lockstep run, in a subprocess.
"""

import contextlib
import json
import math
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from collections import defaultdict

CONFIG = "ellipse"


def _percentile(values, q):
    """The nearest-rank percentile ``q`` (0..100) of ``values``."""
    ordered = sorted(values)
    if not ordered:
        return math.nan
    return ordered[min(len(ordered) - 1, max(0, int(math.ceil(q / 100 * len(ordered))) - 1))]


@contextlib.contextmanager
def _scratch_directory():
    """Run inside a fresh temporary directory (anything a run writes is discarded)."""
    saved = os.getcwd()
    path = tempfile.mkdtemp(prefix="vessel_control-bench-")
    os.chdir(path)
    try:
        yield path
    finally:
        os.chdir(saved)
        shutil.rmtree(path, ignore_errors=True)


@contextlib.contextmanager
def _environment(**values):
    saved = {name: os.environ.get(name) for name in values}
    os.environ.update({name: str(value) for name, value in values.items()})
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def _run_scenario(duration):
    from vessel_control.commands.run import run_scenario
    with _scratch_directory():
        return run_scenario(CONFIG, duration=duration)


# --- 3. lockstep ----------------------------------------------------------------------
def lockstep_loop(duration=30.0, repeats=3, say=None):
    """Steps per second and real-time factor of ``run_scenario`` in lockstep (medians)."""
    runs = []
    for index in range(repeats):
        run = _run_scenario(duration)
        info = run.info
        runs.append({"steps": info["steps"], "wall_s": info["wall_time"],
                     "steps_per_s": info["steps"] / info["wall_time"],
                     "real_time_factor": info["real_time_factor"],
                     "lockstep_timeouts": info["lockstep_timeouts"]})
        if say:
            say(f"      run {index + 1}/{repeats}: {runs[-1]['steps_per_s']:.0f} steps/s, "
                f"{runs[-1]['real_time_factor']:.1f}x real time")
    return {"duration_s": duration, "rate_hz": 1.0 / (duration / runs[0]["steps"]),
            "runs": runs,
            "steps_per_s": statistics.median(r["steps_per_s"] for r in runs),
            "real_time_factor": statistics.median(r["real_time_factor"] for r in runs),
            "wall_s": statistics.median(r["wall_s"] for r in runs),
            "steps": runs[0]["steps"]}


def lockstep_bag(duration=30.0):
    """One lockstep run recording a bag, as ``vessel_control run`` does by default.

    Returns ``None`` where :func:`run_scenario` records no bags.
    """
    import inspect

    from vessel_control.commands.run import run_scenario
    if "bag" not in inspect.signature(run_scenario).parameters:
        return None
    with _scratch_directory() as scratch:
        started = time.perf_counter()
        run = run_scenario(CONFIG, duration=duration, bag=os.path.join(scratch, "bag"))
        total = time.perf_counter() - started
    info = run.info
    messages = info.get("bag_messages", {})
    return {"duration_s": duration, "steps": info["steps"], "wall_s": info["wall_time"],
            "steps_per_s": info["steps"] / info["wall_time"],
            "real_time_factor": info["real_time_factor"], "total_wall_s": total,
            "bag_messages": sum(messages.values()),
            "bag_odometries": messages.get("/odom", messages.get("odom"))}


class _CallTimer:
    """Times every subscription and timer callback and every ``publish`` of the nodes
    created while it is active (class-level wrappers of rclpy's methods)."""

    def __init__(self):
        self.callbacks = defaultdict(lambda: [0, 0])    # (node, topic) -> [calls, ns]
        self.publishes = defaultdict(lambda: [0, 0])    # topic -> [calls, ns]
        self._publish_ns = 0
        self._saved = []
        self.entities = {}                               # node -> counts at add_node
        self.waits = [0, 0]                              # rcl waits: [calls, ns]

    def _wrap_callback(self, key, callback):
        clock = time.perf_counter_ns
        entry = self.callbacks[key]

        def timed(*args):
            published = self._publish_ns
            start = clock()
            try:
                return callback(*args)
            finally:
                entry[0] += 1
                # A callback's own time: without the publishing it did.
                entry[1] += clock() - start - (self._publish_ns - published)
        return timed

    def __enter__(self):
        from rclpy.node import Node
        from rclpy.publisher import Publisher
        timer = self
        create_subscription, create_timer = Node.create_subscription, Node.create_timer
        publish = Publisher.publish
        topics = {}
        clock = time.perf_counter_ns

        def subscription(node, msg_type, topic, callback, *args, **kwargs):
            wrapped = timer._wrap_callback((node.get_name(), topic), callback)
            return create_subscription(node, msg_type, topic, wrapped, *args, **kwargs)

        def timer_(node, period, callback, *args, **kwargs):
            wrapped = timer._wrap_callback((node.get_name(), f"timer {period:g} s"), callback)
            return create_timer(node, period, wrapped, *args, **kwargs)

        def timed_publish(publisher, msg):
            name = topics.get(id(publisher))
            if name is None:
                name = topics[id(publisher)] = publisher.topic_name
            start = clock()
            try:
                return publish(publisher, msg)
            finally:
                spent = clock() - start
                entry = timer.publishes[name]
                entry[0] += 1
                entry[1] += spent
                timer._publish_ns += spent

        from rclpy.executors import Executor
        add_node = Executor.add_node

        def counting_add_node(executor, node):
            timer.entities[node.get_name()] = {
                "subscriptions": len(list(node.subscriptions)),
                "timers": len(list(node.timers)),
                "publishers": len(list(node.publishers)),
                "waitables": len(list(node.waitables)),
                "guards": len(list(node.guards))}
            return add_node(executor, node)
        Executor.add_node = counting_add_node
        # The executor's rcl wait: blocked until a message is delivered (or timed out).
        from rclpy.impl.implementation_singleton import rclpy_implementation
        wait_set_class = rclpy_implementation.WaitSet
        wait = wait_set_class.wait

        def timed_wait(wait_set, timeout):
            start = clock()
            try:
                return wait(wait_set, timeout)
            finally:
                timer.waits[0] += 1
                timer.waits[1] += clock() - start
        wait_set_class.wait = timed_wait
        self._saved = [(wait_set_class, "wait", wait), (Executor, "add_node", add_node),
                       (Node, "create_subscription", create_subscription),
                       (Node, "create_timer", create_timer),
                       (Publisher, "publish", publish)]
        Node.create_subscription = subscription
        Node.create_timer = timer_
        Publisher.publish = timed_publish
        return self

    def __exit__(self, *exc):
        for owner, name, value in self._saved:
            setattr(owner, name, value)


def lockstep_breakdown(duration=10.0):
    """Where the wall time of a lockstep step goes, from one timed run.

    Every callback and ``publish`` is timed (a ``perf_counter_ns`` pair, ~0.1 µs, per
    call). The rest of the loop's wall time is the executor's: building the wait set,
    waiting, taking and deserialising each message, dispatching its callback.
    """
    with _CallTimer() as timer:
        run = _run_scenario(duration)
    steps, wall_ns = run.info["steps"], run.info["wall_time"] * 1e9
    deliveries = sum(calls for calls, _ in timer.callbacks.values())
    callbacks_ns = sum(ns for _, ns in timer.callbacks.values())
    publish_ns = sum(ns for _, ns in timer.publishes.values())
    executor_ns = wall_ns - callbacks_ns - publish_ns
    return {
        "duration_s": duration, "steps": steps, "wall_s": wall_ns / 1e9,
        "step_us": wall_ns / steps / 1e3,
        "callbacks_per_step": deliveries / steps,
        "publishes_per_step": sum(c for c, _ in timer.publishes.values()) / steps,
        "callback_us_per_step": callbacks_ns / steps / 1e3,
        "publish_us_per_step": publish_ns / steps / 1e3,
        "executor_us_per_step": executor_ns / steps / 1e3,
        "executor_us_per_callback": executor_ns / deliveries / 1e3,
        "waits_per_step": timer.waits[0] / steps,
        "wait_us_per_step": timer.waits[1] / steps / 1e3,
        "executor_python_us_per_step": (executor_ns - timer.waits[1]) / steps / 1e3,
        "entities": timer.entities,
        "callbacks": sorted(({"node": node, "topic": topic, "per_step": calls / steps,
                              "us_per_call": ns / calls / 1e3 if calls else 0.0,
                              "us_per_step": ns / steps / 1e3}
                             for (node, topic), (calls, ns) in timer.callbacks.items()
                             if calls), key=lambda row: -row["us_per_step"]),
        "publishes": sorted(({"topic": topic, "per_step": calls / steps,
                              "us_per_call": ns / calls / 1e3 if calls else 0.0,
                              "us_per_step": ns / steps / 1e3}
                             for topic, (calls, ns) in timer.publishes.items() if calls),
                            key=lambda row: -row["us_per_step"]),
    }


# --- message costs ----------------------------------------------------------------------
def _sample_messages():
    """One message of each type the lockstep loop carries, filled like the nodes do."""
    import numpy as np
    from rosgraph_msgs.msg import Clock

    from vessel_control.messages.conversions import (ns_to_stamp, reference_to_trajectory_msg,
                                                  state_to_odometry, vector_stamped,
                                                  vector_to_wrench)
    from vessel_control.core.reference import ReferenceGrid
    from vessel_control.core.trajectories import EllipseTrajectory
    messages = {
        "nav_msgs/Odometry": state_to_odometry(np.array([1.0, 2.0, 0.3]),
                                               np.array([0.1, 0.0, 0.01]), 10**9,
                                               "odom", "base_link"),
        "geometry_msgs/WrenchStamped": vector_to_wrench(np.array([0.1, 0.2, 0.3]), 10**9,
                                                        "base_link"),
        "geometry_msgs/Vector3Stamped": vector_stamped(np.array([0.1, 0.2, 0.3]), 10**9,
                                                       "odom"),
        "rosgraph_msgs/Clock": Clock(clock=ns_to_stamp(10**9)),
    }
    # The generator's horizon: 0.3 s of points at 100 Hz.
    window = ReferenceGrid(EllipseTrajectory(), 0, 100.0).window(0, 3 * 10**8)
    messages[f"trajectory_msgs/MultiDOFJointTrajectory ({len(window.times_ns)} points)"] = \
        reference_to_trajectory_msg(window, "odom", "base_link")
    return messages


def _isolated_context():
    import rclpy
    from rclpy.context import Context
    context = Context()
    with _environment(ROS_AUTOMATIC_DISCOVERY_RANGE="OFF"):
        rclpy.init(context=context)
    return context



def _timed_exchanges(executor, publish, counter, count):
    """Nanoseconds per exchange in 10 batches: ``publish()``, then spin until
    ``counter[0]`` has grown by one. Warm-up (discovery) and a drain come first."""
    for _ in range(50):
        publish()
        executor.spin_once(timeout_sec=0.01)
    deadline = time.perf_counter() + 0.2          # drain what the warm-up left queued
    while time.perf_counter() < deadline:
        executor.spin_once(timeout_sec=0.01)
    batch = max(1, count // 10)
    batches = []
    for _ in range(10):
        started = time.perf_counter_ns()
        for _ in range(batch):
            target = counter[0] + 1
            publish()
            while counter[0] < target:
                executor.spin_once(timeout_sec=1.0)
        batches.append((time.perf_counter_ns() - started) / batch)
    return batches

def message_costs(count=2000):
    """Per message type: publish, then ``spin_once`` until its callback ran (µs, median
    of batches); and a bare odometry -> wrench ping-pong between two nodes (steps/s).

    One context, one SingleThreadedExecutor, topics inside the process, reliable QoS
    depth 10: the lockstep loop's setting.
    """
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from rclpy.executors import SingleThreadedExecutor

    context = _isolated_context()
    nodes = []
    executor = SingleThreadedExecutor(context=context)
    try:
        def node(name):
            made = rclpy.create_node(name, context=context, start_parameter_services=False,
                                     enable_rosout=False)
            nodes.append(made)
            executor.add_node(made)
            return made
        sender, receiver = node("bench_sender"), node("bench_receiver")
        per_type = {}
        received = [0]

        def on_message(_msg):
            received[0] += 1
        # Vector3Stamped last: its publisher and subscription stay for what follows.
        samples = sorted(_sample_messages().items(),
                         key=lambda item: item[0] == "geometry_msgs/Vector3Stamped")
        for index, (name, message) in enumerate(samples):
            publisher = sender.create_publisher(type(message), f"bench_{index}", 10)
            subscription = receiver.create_subscription(type(message), f"bench_{index}",
                                                        on_message, 10)
            batches = _timed_exchanges(executor, lambda p=publisher, m=message: p.publish(m),
                                       received, count)
            per_type[name] = statistics.median(batches) / 1e3
            if name != "geometry_msgs/Vector3Stamped":
                # Each type measured with the same entities in the wait set.
                sender.destroy_publisher(publisher)
                receiver.destroy_subscription(subscription)
            else:
                vector_pub, vector, vector_sub = publisher, message, subscription

        # The same Vector3Stamped with idle entities in the wait set: rclpy rebuilds the
        # wait set, every entity included, on each spin_once. A node's subscriptions and
        # publishers come with QoS event handlers (waitables of their own) unless
        # created with use_default_callbacks=False.
        from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks

        def measure_vector():
            deadline = time.perf_counter() + 0.2
            while time.perf_counter() < deadline:
                executor.spin_once(timeout_sec=0.01)
            batches = []
            batch = max(1, count // 10)
            for _ in range(10):
                started = time.perf_counter_ns()
                for _ in range(batch):
                    target = received[0] + 1
                    vector_pub.publish(vector)
                    while received[0] < target:
                        executor.spin_once(timeout_sec=1.0)
                batches.append((time.perf_counter_ns() - started) / batch / 1e3)
            return statistics.median(batches)
        def measure_empty(calls=2000):
            # spin_once with nothing ready: build the wait set, wait 0 s, return.
            started = time.perf_counter_ns()
            for _ in range(calls):
                executor.spin_once(timeout_sec=0.0)
            return (time.perf_counter_ns() - started) / calls / 1e3
        idle_count = 30
        base = measure_vector()
        base_empty = measure_empty()
        idle = {"count": idle_count, "base_us_per_message": base,
                "base_empty_spin_us": base_empty, "empty_spin_us_per_entity": {}}
        variants = {
            "subscription": lambda n, i: n.create_subscription(
                type(vector), f"bench_idle_{i}", on_message, 10),
            "subscription_quiet": lambda n, i: n.create_subscription(
                type(vector), f"bench_idle_{i}", on_message, 10,
                event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False)),
            "publisher": lambda n, i: n.create_publisher(type(vector), f"bench_idle_{i}", 10),
            "publisher_quiet": lambda n, i: n.create_publisher(
                type(vector), f"bench_idle_{i}", 10,
                event_callbacks=PublisherEventCallbacks(use_default_callbacks=False)),
        }
        for kind, create in variants.items():
            idle_node = rclpy.create_node(f"bench_idle_{kind}", context=context,
                                          start_parameter_services=False, enable_rosout=False)
            executor.add_node(idle_node)
            for index in range(idle_count):
                create(idle_node, index)
            idle[kind] = (measure_vector() - base) / idle_count     # µs per entity per spin
            idle["empty_spin_us_per_entity"][kind] = (measure_empty() - base_empty) / idle_count
            executor.remove_node(idle_node)
            idle_node.destroy_node()

        # Ping-pong: odometry -> wrench -> next odometry, nothing else on the executor.
        sender.destroy_publisher(vector_pub)
        receiver.destroy_subscription(vector_sub)
        for made in (sender, receiver):
            executor.remove_node(made)
        plant, controller = node("bench_plant"), node("bench_controller")
        odometry = _sample_messages()["nav_msgs/Odometry"]
        wrench = _sample_messages()["geometry_msgs/WrenchStamped"]
        odom_pub = plant.create_publisher(Odometry, "bench_odom", 10)
        cmd_pub = controller.create_publisher(WrenchStamped, "bench_cmd", 10)
        answered = [0]
        controller.create_subscription(Odometry, "bench_odom", lambda m: cmd_pub.publish(wrench),
                                       10)

        def on_command(_msg):
            answered[0] += 1
        plant.create_subscription(WrenchStamped, "bench_cmd", on_command, 10)
        batches = _timed_exchanges(executor, lambda: odom_pub.publish(odometry), answered, count)
        return {"us_per_message": per_type,
                "ping_pong_steps_per_s": 1e9 / statistics.median(batches),
                "idle_entities_us": idle}
    finally:
        executor.shutdown()
        for made in nodes:
            made.destroy_node()
        rclpy.try_shutdown(context=context)


# --- 4. realtime ------------------------------------------------------------------------
def _domain_id():
    """A ROS domain of its own: 1..9 (the tests use 10..101)."""
    return 1 + os.getpid() % 9


def _node_command(executable, extra):
    from vessel_control.params.config import resolve_config
    path = resolve_config(CONFIG)
    found = shutil.which(executable, path=os.path.dirname(sys.executable)) \
        or shutil.which(executable)
    if found:
        command = [found]
    else:
        module = {"plant_simulator": "plant_simulator",
                  "trajectory_generator": "trajectory_generator",
                  "adaptive_controller": "adaptive_controller"}[executable]
        command = [sys.executable, "-c",
                   f"import sys; from vessel_control.nodes.{module} import main; "
                   f"sys.exit(main())"]
    return command + ["--ros-args", "--params-file", path] + \
        [item for pair in extra for item in ("-p", pair)]


def _stop(processes):
    for process in processes:
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
    deadline = time.monotonic() + 5.0
    for process in processes:
        try:
            process.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


def realtime_latency(duration=20.0, warmup=2.0, startup_timeout=60.0, say=None):
    """Latency odometry -> command and the control period's jitter, nodes in processes.

    The plant, generator and controller run as separate processes in realtime mode
    (wall-clock timers at the file's ``rate_hz``) in a domain of their own, discovery
    on this host only. A measuring node in this process subscribes to ``odom``,
    ``cmd_wrench`` and the controller's ``~/e`` and ``~/eta_d``, and notes the system
    clock at each message's receipt.

    Latency of odometry k: receipt of the first command computed from it minus the
    odometry's stamp (the plant's system clock when it published it). Which odometry a
    command was computed from follows from its internals: the position of the odometry
    used is ``eta_d + e`` at the command's stamp. It includes the wait for the
    controller's next timer tick (its timer is not synchronised with the plant's),
    the control step and both transports. Its parts: ``command stamp - odometry
    stamp`` (odometry transport plus the wait for the tick) and ``command receipt -
    command stamp`` (the step, publishing and transport). Period jitter: ``|Δ - h|``
    between consecutive command stamps (the controller's clock at each step).
    """
    import rclpy
    from geometry_msgs.msg import Vector3Stamped, WrenchStamped
    from nav_msgs.msg import Odometry
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from vessel_control.messages.conversions import stamp_to_ns

    load_before = list(os.getloadavg())
    domain = _domain_id()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    logs = tempfile.TemporaryFile(mode="w+")
    processes = []
    context = Context()
    with _environment(ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=domain):
        rclpy.init(context=context, domain_id=domain)
    node = None
    executor = SingleThreadedExecutor(context=context)
    odoms, commands, errors, samples = [], [], {}, {}
    recording = [False]
    now_ns = time.time_ns
    try:
        node = rclpy.create_node("bench_probe", context=context, start_parameter_services=False,
                                 enable_rosout=False)
        executor.add_node(node)
        qos = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)

        def on_odom(msg):
            if recording[0]:
                p = msg.pose.pose.position
                odoms.append((stamp_to_ns(msg.header.stamp), now_ns(), p.x, p.y))

        def on_command(msg):
            received = now_ns()
            if recording[0]:
                commands.append((stamp_to_ns(msg.header.stamp), received))
            elif not commands:
                commands.append(None)       # the loop runs

        def store(target):
            def on_vector(msg):
                if recording[0]:
                    target[stamp_to_ns(msg.header.stamp)] = (msg.vector.x, msg.vector.y)
            return on_vector
        node.create_subscription(Odometry, "odom", on_odom, qos)
        node.create_subscription(WrenchStamped, "cmd_wrench", on_command, qos)
        node.create_subscription(Vector3Stamped, "adaptive_controller/e", store(errors), qos)
        node.create_subscription(Vector3Stamped, "adaptive_controller/eta_d", store(samples),
                                 qos)

        realtime = ["mode:=realtime", "use_sim_time:=false"]
        for executable, extra in (("plant_simulator", realtime),
                                  ("trajectory_generator", ["use_sim_time:=false"]),
                                  ("adaptive_controller", realtime)):
            processes.append(subprocess.Popen(_node_command(executable, extra), env=env,
                                              stdout=logs, stderr=logs))
        deadline = time.monotonic() + startup_timeout
        while not commands:
            executor.spin_once(timeout_sec=0.05)
            if time.monotonic() > deadline or any(p.poll() is not None for p in processes):
                logs.seek(0)
                raise RuntimeError("the realtime nodes did not close the loop; their output:\n"
                                   + logs.read()[-2000:])
        settle = time.monotonic() + warmup
        while time.monotonic() < settle:
            executor.spin_once(timeout_sec=0.05)
        commands.clear()
        recording[0] = True
        if say:
            say(f"      loop closed; measuring for {duration:g} s")
        end = time.monotonic() + duration
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        recording[0] = False
        for _ in range(20):     # internals of the last commands
            executor.spin_once(timeout_sec=0.01)
    finally:
        _stop(processes)
        logs.close()
        executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
    figures = _latency_figures(odoms, commands, errors, samples)
    figures["load_before"], figures["load_after"] = load_before, list(os.getloadavg())
    return figures


def _latency_figures(odoms, commands, errors, samples, period_ns=10**7):
    odoms.sort()
    commands.sort()
    odom_stamps = [o[0] for o in odoms]
    import bisect
    first_answer = {}           # odometry index -> (command stamp, command receipt)
    unmatched = without_internals = 0
    for stamp, received in commands:
        if stamp not in errors or stamp not in samples:
            without_internals += 1      # a command sent without a control step
            continue
        x = samples[stamp][0] + errors[stamp][0]
        y = samples[stamp][1] + errors[stamp][1]
        index = bisect.bisect_right(odom_stamps, stamp) - 1
        found = None
        while index >= 0 and stamp - odom_stamps[index] < 20 * period_ns:
            if abs(odoms[index][2] - x) < 1e-7 and abs(odoms[index][3] - y) < 1e-7:
                found = index
                break
            index -= 1
        if found is None:
            unmatched += 1
            continue
        if found not in first_answer:
            first_answer[found] = (stamp, received)
    latency, wait, out = [], [], []
    for index, (stamp, received) in first_answer.items():
        odom_stamp = odoms[index][0]
        latency.append((received - odom_stamp) / 1e6)
        wait.append((stamp - odom_stamp) / 1e6)
        out.append((received - stamp) / 1e6)
    transport = [(received - stamp) / 1e6 for stamp, received, _, _ in odoms]
    stamps = [c[0] for c in commands]
    jitter = [abs(b - a - period_ns) / 1e6 for a, b in zip(stamps, stamps[1:])]
    plant_jitter = [abs(b - a - period_ns) / 1e6 for a, b in zip(odom_stamps, odom_stamps[1:])]
    if odoms:
        first, last = odom_stamps[0], odom_stamps[-1]
        inside = [i for i in range(len(odoms)) if first <= odoms[i][0] <= last]
    else:
        inside = []

    def summary(values):
        return {"p50": _percentile(values, 50), "p99": _percentile(values, 99),
                "max": max(values) if values else math.nan, "n": len(values)}
    return {
        "commands": len(commands), "odometries": len(odoms),
        "unmatched_commands": unmatched,
        "commands_without_internals": without_internals,
        "odometries_answered": len(first_answer),
        "odometries_not_used": len(inside) - len(first_answer),
        "latency_ms": summary(latency),
        "odom_to_control_step_ms": summary(wait),
        "control_step_to_receipt_ms": summary(out),
        "odom_transport_ms": summary(transport),
        "control_period_jitter_ms": summary(jitter),
        "plant_period_jitter_ms": summary(plant_jitter),
    }


# --- 5. memory --------------------------------------------------------------------------
_MEMORY_SCRIPT = r"""
import json, os, resource, sys, time

def status():
    values = {}
    with open('/proc/self/status') as handle:
        for line in handle:
            name, _, rest = line.partition(':')
            if name in ('VmRSS', 'VmHWM'):
                values[name] = int(rest.split()[0]) * 1024
    return values

import rclpy
from vessel_control.commands.run import run_scenario
traced = sys.argv[3] == 'traced'
if traced:
    import tracemalloc
    run_scenario(sys.argv[1], duration=0.5)     # first-run allocations out of the count
    tracemalloc.start(1)
    heap_start = tracemalloc.get_traced_memory()[0]
before = status()['VmRSS']
samples = []
def progress(fraction):
    samples.append((fraction, status()['VmRSS'],
                    tracemalloc.get_traced_memory()[0] - heap_start if traced else 0))
    sys.stderr.write('      memory run: %3.0f %%\n' % (100 * fraction))
    sys.stderr.flush()
started = time.perf_counter()
run = run_scenario(sys.argv[1], duration=float(sys.argv[2]), progress=progress)
wall = time.perf_counter() - started
end = status()
heap_peak = tracemalloc.get_traced_memory()[1] - heap_start if traced else None
print(json.dumps({'python_heap_peak': heap_peak, 'rss_before_run': before, 'rss_end': end['VmRSS'], 'peak_rss': end['VmHWM'],
                  'ru_maxrss': resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
                  'samples': samples, 'steps': run.info['steps'], 'wall_s': wall,
                  'real_time_factor': run.info['real_time_factor']}))
"""


def memory_run(duration=1800.0, traced=False):
    """Peak resident memory of one lockstep ``run_scenario`` of ``duration`` simulated
    seconds, in a fresh process (VmHWM; ``ru_maxrss`` agrees).

    With ``traced``, tracemalloc also counts what of it is the Python heap (slower).
    """
    with tempfile.TemporaryDirectory(prefix="vessel_control-bench-") as scratch:
        done = subprocess.run([sys.executable, "-c", _MEMORY_SCRIPT, CONFIG, repr(duration),
                               "traced" if traced else "plain"],
                              cwd=scratch, stdout=subprocess.PIPE, text=True, check=False)
    if done.returncode != 0:
        raise RuntimeError(f"the memory run failed with status {done.returncode}")
    figures = json.loads(done.stdout.strip().splitlines()[-1])
    figures["duration_s"] = duration
    samples = figures["samples"]
    figures["growth_per_step"] = figures["heap_growth_per_step"] = math.nan
    if len(samples) >= 2 and samples[-1][0] > samples[0][0]:
        (f0, r0, h0), (f1, r1, h1) = samples[0], samples[-1]
        steps = (f1 - f0) * figures["steps"]
        figures["growth_per_step"] = (r1 - r0) / steps
        figures["heap_growth_per_step"] = (h1 - h0) / steps if traced else math.nan
    return figures
