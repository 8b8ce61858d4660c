"""
Benchmarks of the nodes over DDS in one process, for ``python -m benchmarks bench`` (section 3).

* :func:`lockstep_loop`: the whole system of :func:`vessel_control.runner.engine.run_scenario`
  (with its defaults: the three nodes and whatever records the run) in lockstep, steps
  per second and real-time factor, on each executor (rclpy's EventsExecutor, the
  default, and the SingleThreadedExecutor), runs interleaved; :func:`lockstep_bag`, the
  same recording a bag.
* :func:`lockstep_breakdown`: one more lockstep run with every callback and every
  ``publish`` timed (:class:`~benchmarks.profiling.CallTimer`), which splits
  the wall time of a step into the nodes' own work, publishing, and the executor
  (waiting, taking and deserialising, dispatching).
* :func:`message_costs`: what one message costs in rclpy on this machine, per message
  type, and the step rate of a bare odometry -> wrench ping-pong: the bound of any
  message-driven lockstep loop, on each executor.

The realtime section is :mod:`benchmarks.realtime`, the memory section
:mod:`benchmarks.memory_probe`.
"""

import contextlib
import inspect
import os
import shutil
import statistics
import tempfile
import time

from benchmarks.profiling import CallTimer

__all__ = ["CONFIG", "EXECUTORS", "environment", "lockstep_bag", "lockstep_breakdown",
           "lockstep_loop", "message_costs", "scratch_directory"]

#: The scenario every DDS benchmark runs.
CONFIG = "ellipse"
#: The executors measured, the default first (its figures are the section's headline).
EXECUTORS = ("events", "single")


@contextlib.contextmanager
def scratch_directory():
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
def environment(**values):
    """Set environment variables for the duration of the block, then restore them."""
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


def _run_scenario(duration, **options):
    from vessel_control.runner.engine import run_scenario
    with scratch_directory():
        return run_scenario(CONFIG, duration=duration, **options)


def _supported(function, option):
    from vessel_control.runner.engine import run_scenario
    return option in inspect.signature(run_scenario).parameters


def lockstep_loop(duration=30.0, repeats=3, say=None, executors=EXECUTORS, floor_steps=2000):
    """
    Measure steps per second and real-time factor of ``run_scenario`` in lockstep.

    After each run, the loop's own messages alone on the same executor
    (:func:`benchmarks.floor.loop_ping_pong`, ``floor_steps`` steps): the bound of that
    run, and its rate as a share of it, pair by pair.

    Parameters
    ----------
    duration : float
        Simulated seconds of each run.
    repeats : int
        How many runs per executor, interleaved (one of each, then again); the figures
        are their medians.
    say : callable, optional
        Takes a progress line (for stderr).
    executors : sequence of str
        The executors to measure (``run_scenario(executor=...)``); the first one's
        figures are also the top-level ones.
    floor_steps : int
        Steps of each ping-pong of the loop's messages (0: none).

    Returns
    -------
    dict
        ``executors``: per executor its ``runs`` and the medians ``steps_per_s``,
        ``real_time_factor``, ``wall_s``, ``floor_steps_per_s`` (the messages alone) and
        ``share_of_floor`` (the median of each run's steps/s over the ping-pong's after
        it); the same medians of the first executor at the top level, with ``executor``,
        ``duration_s``, ``rate_hz``, ``steps``.

    """
    from benchmarks.floor import loop_ping_pong
    if not _supported(lockstep_loop, "executor"):
        executors = (None,)
    runs = {kind: [] for kind in executors}
    for index in range(repeats):
        for kind in executors:
            options = {} if kind is None else {"executor": kind}
            info = _run_scenario(duration, **options).info
            row = {"steps": info["steps"], "wall_s": info["wall_time"],
                   "steps_per_s": info["steps"] / info["wall_time"],
                   "real_time_factor": info["real_time_factor"],
                   "lockstep_timeouts": info["lockstep_timeouts"]}
            if floor_steps:
                row["floor_steps_per_s"] = loop_ping_pong(kind or "single", floor_steps)
                row["share_of_floor"] = row["steps_per_s"] / row["floor_steps_per_s"]
            runs[kind].append(row)
            if say:
                say(f"      run {index + 1}/{repeats}, {kind or 'default'} executor: "
                    f"{row['steps_per_s']:.0f} steps/s, {row['real_time_factor']:.1f}x real "
                    f"time" + (f"; its messages alone {row['floor_steps_per_s']:.0f} steps/s"
                               if floor_steps else ""))
    per_executor = {}
    for kind, rows in runs.items():
        per_executor[kind or "default"] = {
            "runs": rows, "steps": rows[0]["steps"],
            "steps_per_s": statistics.median(r["steps_per_s"] for r in rows),
            "real_time_factor": statistics.median(r["real_time_factor"] for r in rows),
            "wall_s": statistics.median(r["wall_s"] for r in rows),
            "floor_steps_per_s": statistics.median(r["floor_steps_per_s"] for r in rows)
            if floor_steps else None,
            "share_of_floor": statistics.median(r["share_of_floor"] for r in rows)
            if floor_steps else None}
    first = next(iter(per_executor))
    steps = per_executor[first]["steps"]
    return dict(per_executor[first], executor=first, executors=per_executor,
                duration_s=duration, rate_hz=steps / duration)


def lockstep_bag(duration=30.0, executors=EXECUTORS, floor_steps=2000):
    """
    Measure a lockstep run recording a bag, as ``vessel_control run`` does, per executor.

    Returns
    -------
    dict or None
        Per executor (``executors``) steps, wall time of the loop and of the whole call,
        real-time factor, the messages in the bag, and the loop's messages alone after
        it (``floor_steps_per_s``, ``share_of_floor``: see :func:`lockstep_loop`); the
        first executor's also at the top level. None where :func:`run_scenario` records
        no bags.

    """
    from benchmarks.floor import loop_ping_pong
    from vessel_control.runner.engine import run_scenario
    if "bag" not in inspect.signature(run_scenario).parameters:
        return None
    if not _supported(lockstep_bag, "executor"):
        executors = (None,)
    per_executor = {}
    for kind in executors:
        options = {} if kind is None else {"executor": kind}
        with scratch_directory() as scratch:
            started = time.perf_counter()
            run = run_scenario(CONFIG, duration=duration, bag=os.path.join(scratch, "bag"),
                               **options)
            total = time.perf_counter() - started
        info = run.info
        messages = info.get("bag_messages", {})
        floor = loop_ping_pong(kind or "single", floor_steps) if floor_steps else None
        per_executor[kind or "default"] = {
            "duration_s": duration, "steps": info["steps"], "wall_s": info["wall_time"],
            "steps_per_s": info["steps"] / info["wall_time"],
            "real_time_factor": info["real_time_factor"], "total_wall_s": total,
            "bag_messages": sum(messages.values()),
            "bag_odometries": messages.get("/odom", messages.get("odom")),
            "floor_steps_per_s": floor,
            "share_of_floor": info["steps"] / info["wall_time"] / floor if floor else None}
    first = next(iter(per_executor))
    return dict(per_executor[first], executor=first, executors=per_executor)


def _per_step_rows(counts, steps, names):
    """Return per-step rows of ``{key: [calls, ns]}``, labelled by ``names``, costliest first."""
    rows = []
    for key, (calls, ns) in counts.items():
        if calls:
            labels = key if isinstance(key, tuple) else (key,)
            rows.append({**dict(zip(names, labels)), "per_step": calls / steps,
                         "us_per_call": ns / calls / 1e3, "us_per_step": ns / steps / 1e3})
    return sorted(rows, key=lambda row: -row["us_per_step"])


def lockstep_breakdown(duration=10.0, executor="single"):
    """
    Split the wall time of a lockstep step into its parts, from one timed run.

    Every callback and ``publish`` is timed (a ``perf_counter_ns`` pair, ~0.1 µs, per
    call). The rest of the loop's wall time is the executor's: building the wait set,
    waiting, taking and deserialising each message, dispatching its callback. With the
    SingleThreadedExecutor its rcl waits are timed too; the EventsExecutor waits in C++,
    untimed (``waits_timed`` False).

    Returns
    -------
    dict
        Per step: callbacks, publishes and executor waits, and the µs of each part;
        ``callbacks`` (node, topic) and ``publishes`` (topic) rows, the costliest first;
        ``entities``, what each node brought to the executor.

    """
    options = {"executor": executor} if _supported(lockstep_breakdown, "executor") else {}
    with CallTimer() as timer:
        run = _run_scenario(duration, **options)
    steps, wall_ns = run.info["steps"], run.info["wall_time"] * 1e9
    deliveries = sum(calls for calls, _ in timer.callbacks.values())
    callbacks_ns = sum(ns for _, ns in timer.callbacks.values())
    publish_ns = sum(ns for _, ns in timer.publishes.values())
    executor_ns = wall_ns - callbacks_ns - publish_ns
    return {
        "duration_s": duration, "steps": steps, "wall_s": wall_ns / 1e9,
        "executor": run.info.get("executor", "single"),
        "waits_timed": run.info.get("executor", "single") == "single",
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
        "callbacks": _per_step_rows(timer.callbacks, steps, ("node", "topic")),
        "publishes": _per_step_rows(timer.publishes, steps, ("topic",)),
    }


# --- message costs ----------------------------------------------------------------------
def _sample_messages():
    """Return one message of each type the lockstep loop carries, filled like the nodes do."""
    import numpy as np
    from rosgraph_msgs.msg import Clock

    from vessel_control.core.reference.grid import ReferenceGrid
    from vessel_control.core.reference.trajectories import EllipseTrajectory
    from vessel_control.messages.build import (ns_to_stamp, reference_to_trajectory_msg,
                                               state_to_odometry, vector_stamped, vector_to_wrench)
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
    with environment(ROS_AUTOMATIC_DISCOVERY_RANGE="OFF"):
        rclpy.init(context=context)
    return context


def _timed_exchanges(executor, publish, counter, count, warmup=50):
    """
    Return nanoseconds per exchange in 10 batches of publish-and-spin.

    An exchange is ``publish()``, then ``spin_once`` until ``counter[0]`` has grown by
    one. ``warmup`` exchanges without waiting (discovery) and a 0.2 s drain of what is
    queued come first.
    """
    for _ in range(warmup):
        publish()
        executor.spin_once(timeout_sec=0.01)
    deadline = time.perf_counter() + 0.2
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


def _idle_entity_costs(executor, context, vector_pub, vector, counter, on_message, count):
    """
    Measure what each idle entity in the executor adds to a message and to an empty spin.

    rclpy rebuilds the wait set, every entity included, on each ``spin_once``. A node's
    subscriptions and publishers come with QoS event handlers (waitables of their own)
    unless created with ``use_default_callbacks=False``.
    """
    import rclpy
    from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks

    def measure_vector():
        return statistics.median(_timed_exchanges(
            executor, lambda: vector_pub.publish(vector), counter, count, warmup=0)) / 1e3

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
    kind_of = type(vector)
    variants = {
        "subscription": lambda n, i: n.create_subscription(
            kind_of, f"bench_idle_{i}", on_message, 10),
        "subscription_quiet": lambda n, i: n.create_subscription(
            kind_of, f"bench_idle_{i}", on_message, 10,
            event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False)),
        "publisher": lambda n, i: n.create_publisher(kind_of, f"bench_idle_{i}", 10),
        "publisher_quiet": lambda n, i: n.create_publisher(
            kind_of, f"bench_idle_{i}", 10,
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
    return idle


def _ping_pong(context, executor, count):
    """Return the steps/s of a bare odometry -> wrench ping-pong on ``executor``."""
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry

    nodes = []
    try:
        for name in ("bench_plant", "bench_controller"):
            nodes.append(rclpy.create_node(name, context=context,
                                           start_parameter_services=False, enable_rosout=False))
            executor.add_node(nodes[-1])
        plant, controller = nodes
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
        return 1e9 / statistics.median(batches)
    finally:
        for made in nodes:
            executor.remove_node(made)
            made.destroy_node()


def message_costs(count=2000):
    """
    Measure what one message costs in rclpy, and the rate of a bare ping-pong.

    Per message type: publish, then ``spin_once`` until its callback ran (µs, median of
    batches); what idle entities add to that; and a bare odometry -> wrench ping-pong
    between two nodes (steps/s), on the SingleThreadedExecutor and on the EventsExecutor.
    One context, topics inside the process, reliable QoS depth 10: the lockstep loop's
    setting.

    Returns
    -------
    dict
        ``us_per_message`` per type (SingleThreadedExecutor), ``ping_pong_steps_per_s``
        (SingleThreadedExecutor), ``ping_pong_by_executor`` and ``idle_entities_us``.

    """
    import rclpy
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
        # The same Vector3Stamped with idle entities in the wait set.
        idle = _idle_entity_costs(executor, context, vector_pub, vector, received, on_message,
                                  count)

        # Ping-pong: odometry -> wrench -> next odometry, nothing else on the executor.
        sender.destroy_publisher(vector_pub)
        receiver.destroy_subscription(vector_sub)
        for made in (sender, receiver):
            executor.remove_node(made)
        ping = {"single": _ping_pong(context, executor, count)}
        from vessel_control.nodes.executors import make_executor
        events, kind = make_executor("events", context)
        if kind == "events":
            try:
                ping["events"] = _ping_pong(context, events, count)
            finally:
                events.shutdown()
        return {"us_per_message": per_type, "ping_pong_steps_per_s": ping["single"],
                "ping_pong_by_executor": ping, "idle_entities_us": idle}
    finally:
        executor.shutdown()
        for made in nodes:
            made.destroy_node()
        rclpy.try_shutdown(context=context)
