"""Benchmarks: the control step, the offline closed loop and, with rclpy, the nodes
over DDS (lockstep loop, realtime latency, memory); writes a Markdown table with the
machine it ran on.

Every figure in one table is measured in the same run, so ratios between rows
compare like with like on a shared, noisy machine. Timing never enters a pass/fail
test; ``test/test_bench.py`` only checks that the command runs.
"""

import functools
import gc
import json
import math
import os
import platform
import statistics
import sys
import time

import numpy as np

from vessel_control.bench.numpy_step import step_numpy
from vessel_control.core.adaptive import AdaptiveController, AdaptiveGains
from vessel_control.params.experiments import ellipse_experiment


def machine_description():
    """CPU model, core count, Python and numpy versions, as one line."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as handle:
            for line in handle:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return (f"{cpu}, {os.cpu_count()} cores, Linux {platform.release()}, "
            f"Python {platform.python_version()}, numpy {np.__version__}")


def _percentiles(samples_ns):
    values = sorted(samples_ns)
    return {"median_us": statistics.median(values) / 1e3,
            "p99_us": values[min(len(values) - 1, int(math.ceil(0.99 * len(values))) - 1)] / 1e3,
            "samples": len(values)}


def recorded_inputs(rate_hz=100.0, duration=40.0):
    """Controller inputs (eta, nu, eta_d, eta_d_dot) along a closed-loop ellipse run."""
    run = ellipse_experiment(duration).run("O", rate_hz, integrator="rk4", substeps=1)
    return [(run.eta[k], run.nu[k], run.eta_d[k], run.eta_d_dot[k]) for k in range(len(run.t))]


def time_control_step(repeats=5, rate_hz=100.0):
    """Per-call time of one discrete-time step of law O, three formulations.

    The inputs replay a closed-loop ellipse run in order (transient included), so the
    implicit solve does the work it does in a real run. Each call is timed alone with
    ``perf_counter_ns``; the timer's own cost, measured on an empty call, is subtracted.
    """
    inputs = recorded_inputs(rate_hz)
    as_lists = [tuple(x.tolist() for x in row) for row in inputs]
    controller = AdaptiveController(AdaptiveGains(), dt=1.0 / rate_hz)
    clock = time.perf_counter_ns
    overhead = []
    for _ in range(20000):
        start = clock()
        overhead.append(clock() - start)
    timer_cost = statistics.median(overhead)
    variants = {
        "step_values (floats in, tuples out)": (controller.step_values, as_lists),
        "step (ControlOutput of numpy arrays)": (controller.step, inputs),
        "step_numpy (plain numpy formulation)": (functools.partial(step_numpy, controller), inputs),
    }
    results = {}
    gc_was_enabled = gc.isenabled()
    gc.disable()
    try:
        for name, (function, rows) in variants.items():
            samples = []
            for _ in range(repeats):
                controller.reset()
                for eta, nu, eta_d, eta_d_dot in rows:
                    start = clock()
                    function(eta, nu, eta_d, eta_d_dot)
                    samples.append(clock() - start - timer_cost)
            results[name] = _percentiles(samples)
    finally:
        if gc_was_enabled:
            gc.enable()
    return {"timer_cost_ns": timer_cost, "variants": results}


def offline_loop(rate_hz=100.0, duration=60.0, substeps=1, repeats=3):
    """Simulated seconds per wall second of the ellipse, core only, and its accuracy.

    The plant is integrated with RK4 (``substeps`` per period); the same run with
    DOP853 at rtol 1e-10 is the reference for the accuracy columns.
    """
    experiment = ellipse_experiment(duration)
    walls = []
    for _ in range(repeats):
        started = time.perf_counter()
        fast = experiment.run("O", rate_hz, integrator="rk4", substeps=substeps)
        walls.append(time.perf_counter() - started)
    started = time.perf_counter()
    reference = experiment.run("O", rate_hz, integrator="accurate")
    reference_wall = time.perf_counter() - started
    from vessel_control.core.metrics import result_metrics
    fast_metrics = result_metrics(fast, horizons=(40.0,))
    reference_metrics = result_metrics(reference, horizons=(40.0,))
    return {
        "rate_hz": rate_hz, "duration_s": duration, "substeps": substeps,
        "wall_s": min(walls), "real_time_factor": duration / min(walls),
        "reference_wall_s": reference_wall, "reference_real_time_factor": duration / reference_wall,
        "max_pose_error_vs_reference": float(np.max(np.abs(fast.eta - reference.eta))),
        "I40_relative_difference": abs(fast_metrics["I"]["40"] / reference_metrics["I"]["40"] - 1),
    }


def add_arguments(parser):
    parser.add_argument("--out", default="docs/benchmarks.md",
                        help="Markdown file for the table (default %(default)s)")
    parser.add_argument("--json", default=None, help="also write the raw figures as JSON here")
    parser.add_argument("--quick", action="store_true",
                        help="fewer repeats and shorter runs (a smoke run, not for the docs)")
    parser.set_defaults(func=run_command)


def _say(text):
    sys.stderr.write(text + "\n")
    sys.stderr.flush()


def _ros_available():
    import importlib.util
    return importlib.util.find_spec("rclpy") is not None


def run_command(args):
    quick = args.quick
    repeats = 1 if quick else 5
    results = {"machine": machine_description(),
               "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
               "quick": quick, "load_average": list(os.getloadavg())}
    started = time.perf_counter()
    ros = _ros_available()
    total = 5 if ros else 2

    def step(index, text):
        _say(f"[{index}/{total}] {text} ({time.perf_counter() - started:.0f} s so far)")
    step(1, "control step")
    results["control_step"] = time_control_step(repeats=repeats)
    step(2, "offline closed loop")
    results["offline"] = offline_loop(duration=10.0 if quick else 60.0,
                                      repeats=1 if quick else 3)
    if ros:
        from vessel_control.bench import dds as bench_dds
        step(3, "lockstep closed loop over DDS")
        results["lockstep"] = bench_dds.lockstep_loop(duration=2.0 if quick else 30.0,
                                                      repeats=1 if quick else 3, say=_say)
        if not quick:
            _say("      the same, recording a bag")
            results["lockstep_bag"] = bench_dds.lockstep_bag(duration=30.0)
        _say("      a timed run: where a step's time goes")
        results["breakdown"] = bench_dds.lockstep_breakdown(duration=1.0 if quick else 10.0)
        _say("      the cost of one message")
        results["messages"] = bench_dds.message_costs(count=100 if quick else 2000)
        step(4, "realtime, three processes")
        results["realtime"] = bench_dds.realtime_latency(duration=2.0 if quick else 20.0,
                                                         say=_say)
        memory_duration = 2.0 if quick else 1800.0
        step(5, f"memory of a {memory_duration:g} s lockstep run (in a subprocess)")
        results["memory"] = bench_dds.memory_run(duration=memory_duration)
        _say("      a shorter run with tracemalloc: how much of it is the Python heap")
        results["memory_traced"] = bench_dds.memory_run(duration=1.0 if quick else 60.0,
                                                        traced=True)
    results["bench_wall_s"] = time.perf_counter() - started
    _say(f"done in {results['bench_wall_s']:.0f} s")
    text = benchmark_table(results)
    print(text)
    if args.out:
        os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
        with open(args.out, "w", encoding="utf-8") as handle:
            handle.write(text)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as handle:
            json.dump(results, handle, indent=2)
    return 0


def benchmark_table(results):
    step = results["control_step"]
    offline = results["offline"]
    lines = [
        "# Benchmarks", "",
        f"Measured {results['date']} on {results['machine']}, with "
        "`tools/venv-run vessel_control bench`"
        + (f" (load average {results['load_average'][0]:.1f} at the start: the machine is "
           "shared)" if "load_average" in results else "")
        + ". All rows of one table come from one run.", "",
        "## 1. The control step (law O, implicit form, one call: state update and command)", "",
        "| formulation | median [µs] | p99 [µs] | calls |", "|---|---|---|---|",
    ]
    for name, figures in step["variants"].items():
        lines.append(f"| {name} | {figures['median_us']:.2f} | {figures['p99_us']:.2f} | "
                     f"{figures['samples']} |")
    lines += [
        "", f"Inputs replay a closed-loop ellipse run at 100 Hz; the timer's own cost "
        f"({step['timer_cost_ns']:.0f} ns) is subtracted. Target: median at most 10 µs.", "",
        "## 2. Offline closed loop (core only)", "",
        "| run | wall [s] | simulated s per wall s | max pose error vs DOP853 | I(40 s) rel. diff. |",
        "|---|---|---|---|---|",
        f"| ellipse O, {offline['rate_hz']:g} Hz, {offline['duration_s']:g} s, RK4 "
        f"{offline['substeps']} step/period | {offline['wall_s']:.3f} | "
        f"{offline['real_time_factor']:.0f}x | {offline['max_pose_error_vs_reference']:.2e} | "
        f"{offline['I40_relative_difference']:.1e} |",
        f"| same, plant by DOP853 (rtol 1e-10) | {offline['reference_wall_s']:.3f} | "
        f"{offline['reference_real_time_factor']:.0f}x | 0 | 0 |",
        "", "Target: at least 200x real time.", "",
    ]
    if "lockstep" in results:
        lines += _dds_sections(results)
    else:
        lines += ["Sections 3 to 5 (the nodes over DDS) need rclpy; it was not installed.", ""]
    return "\n".join(lines)


def _verdict(ok):
    return "**met**" if ok else "**missed**"


def _mb(value):
    return f"{value / 2**20:.0f} MiB"


def _dds_sections(results):
    loop = results["lockstep"]
    bag = results.get("lockstep_bag")
    cut = results["breakdown"]
    messages = results["messages"]
    realtime = results["realtime"]
    memory = results["memory"]
    rtf_ok = loop["real_time_factor"] >= 20.0
    lines = [
        "## 3. Lockstep closed loop over DDS", "",
        "`run_scenario('ellipse')` with its defaults: plant simulator, trajectory generator, "
        "adaptive controller and the scenario recorder in one process, one "
        "SingleThreadedExecutor, 100 Hz; wall time of the stepping loop.", "",
        "| run | steps | wall [s] | steps/s | real-time factor | target ≥ 20x |",
        "|---|---|---|---|---|---|",
        f"| {loop['duration_s']:g} s simulated, median of {len(loop['runs'])} | {loop['steps']} | "
        f"{loop['wall_s']:.2f} | {loop['steps_per_s']:.0f} | {loop['real_time_factor']:.1f}x | "
        f"{_verdict(rtf_ok)} |",
    ]
    if bag:
        lines.append(
            f"| the same recording a bag (`bag=`, as `vessel_control run` does), one run | "
            f"{bag['steps']} | {bag['wall_s']:.2f} (whole call {bag['total_wall_s']:.1f}) | "
            f"{bag['steps_per_s']:.0f} | {bag['real_time_factor']:.1f}x | "
            f"{_verdict(bag['real_time_factor'] >= 20.0)} |")
    ping = messages["ping_pong_steps_per_s"]
    lines += [
        f"| bound: a bare odometry → wrench ping-pong between two nodes, nothing else on "
        f"the executor | | | "
        f"{ping:.0f} | {ping / loop['rate_hz']:.1f}x | |", ""]
    # (a few more than the steps: the initial sample, and its start-up repeats)
    if bag and bag.get("bag_odometries") and bag["bag_odometries"] > bag["steps"] + 10:
        lines += [
            f"The bag of the recording run holds {bag['bag_odometries']} odometries for "
            f"{bag['steps']} steps: the loop keeps stepping while the bag is drained after "
            "the run, until the drain's time limit; that is the difference between the "
            "loop's wall time and the whole call's.", ""]

    step_us = cut["step_us"]

    def share(value):
        return f"{value:.0f} | {100 * value / step_us:.0f} %"
    lines += [
        f"### Where a lockstep step's time goes (one timed run of {cut['duration_s']:g} s, "
        f"{cut['steps']} steps, {step_us:.0f} µs a step)", "",
        "Every callback and every `publish` timed; the executor's share is the rest of the "
        "loop's wall time. "
        f"{cut['callbacks_per_step']:.1f} callbacks and {cut['publishes_per_step']:.1f} "
        f"publishes a step, in {cut['waits_per_step']:.1f} executor waits.", "",
        "| part | µs per step | share |", "|---|---|---|",
        f"| executor, Python side: build and scan the wait set, take and deserialise each "
        f"message, dispatch ({cut['executor_us_per_callback']:.0f} µs per callback, wait "
        f"excluded) | {share(cut['executor_python_us_per_step'])} |",
        f"| executor, blocked in the rcl wait (DDS delivery) | {share(cut['wait_us_per_step'])} |",
        f"| `publish` (serialise, DDS write) | {share(cut['publish_us_per_step'])} |",
        f"| callbacks, the nodes' own work (publishing excluded) | "
        f"{share(cut['callback_us_per_step'])} |", "",
        "| callback (node: topic or timer) | calls per step | µs per call | µs per step |",
        "|---|---|---|---|",
    ]
    for row in cut["callbacks"]:
        if row["us_per_step"] >= 1.0:
            lines.append(f"| {row['node']}: {row['topic']} | {row['per_step']:.2f} | "
                         f"{row['us_per_call']:.0f} | {row['us_per_step']:.0f} |")
    lines += ["", "| publish (topic) | per step | µs per call | µs per step |",
              "|---|---|---|---|"]
    for row in cut["publishes"]:
        if row["us_per_step"] >= 1.0:
            lines.append(f"| {row['topic']} | {row['per_step']:.2f} | "
                         f"{row['us_per_call']:.0f} | {row['us_per_step']:.0f} |")
    # What a loop exchanging only odometry and the command would cost, by the same figures.
    cb = {(row["node"], row["topic"]): row["us_per_call"] for row in cut["callbacks"]}
    pub = {row["topic"]: row["us_per_call"] for row in cut["publishes"]}
    essential = (2 * cut["executor_us_per_callback"] + pub.get("/odom", 0.0)
                 + pub.get("/cmd_wrench", 0.0) + cb.get(("adaptive_controller", "odom"), 0.0)
                 + cb.get(("plant_simulator", "cmd_wrench"), 0.0))
    entities = cut.get("entities", {})
    waitables = sum(counts["waitables"] for counts in entities.values())
    subscriptions = sum(counts["subscriptions"] for counts in entities.values())
    idle = messages["idle_entities_us"]
    lines += [
        "",
        f"A step that delivered only the odometry and the command (no `/clock`, no "
        f"internals, no recorder), at these per-callback and per-publish costs: about "
        f"{essential:.0f} µs, {1e6 / essential:.0f} steps/s, "
        f"{1e6 / essential / loop['rate_hz']:.0f}x real time.", "",
        "### The cost of one message in rclpy here", "",
        "Publish, then `spin_once` until the subscription's callback has run (one context, "
        "one SingleThreadedExecutor, two nodes, reliable, depth 10; median of 10 batches).", "",
        "| message | µs per message |", "|---|---|",
    ]
    for name, value in messages["us_per_message"].items():
        lines.append(f"| {name} | {value:.0f} |")
    lines += [
        "",
        f"rclpy builds the wait set anew, every entity of every node, on each wait. An "
        f"empty `spin_once` costs {idle['base_empty_spin_us']:.0f} µs with those two nodes; "
        f"each idle entity added to the executor adds, per `spin_once` with a message:",
        "",
        "| idle entity | µs per message | µs per empty spin |", "|---|---|---|",
    ]
    labels = {"subscription": "subscription, default QoS event callbacks",
              "subscription_quiet": "subscription, `use_default_callbacks=False`",
              "publisher": "publisher, default QoS event callbacks",
              "publisher_quiet": "publisher, `use_default_callbacks=False`"}
    for kind, label in labels.items():
        lines.append(f"| {label} | {idle[kind]:.1f} | "
                     f"{idle['empty_spin_us_per_entity'][kind]:.1f} |")
    lines += [
        "",
        f"The lockstep run's executor holds {subscriptions} subscriptions and {waitables} "
        "waitables, nearly all of them the QoS event handlers rclpy attaches to each "
        "publisher and subscription created without "
        "`event_callbacks=...(use_default_callbacks=False)` (the scenario recorder already "
        "passes it for its subscriptions).", "",
    ]
    if not rtf_ok:
        lines += [
            "**Target missed: where the time goes.** Sampling profiles (py-spy) of "
            "`vessel_control run` agree with the timing above: most of a step is rclpy's "
            "executor in Python: building and scanning the wait set (the QoS event "
            "handlers' `add_to_wait_set`/`is_ready` alone are about a tenth of the run), "
            "taking and converting each message to Python, creating a task per callback; "
            "then `publish` (message conversion and serialisation) and the message "
            "constructors in the nodes. The control law and the plant's RK4 are a small "
            f"part. At about {cut['executor_us_per_callback']:.0f} µs of executor work per "
            f"callback, {cut['callbacks_per_step']:.0f} callbacks a step cannot reach "
            f"{20 * loop['rate_hz']:.0f} steps/s (20x). Fewer messages per step (internals "
            "and recorder off the per-step path), no QoS event handlers on the nodes' own "
            "entities, and a reference horizon built and parsed more cheaply (the "
            "generator's tick and the controller's parse above, and the horizon's own "
            "transport) are what would move it. A bare two-message ping-pong reaches "
            f"{ping:.0f} steps/s ({ping / loop['rate_hz']:.0f}x), the bound of any "
            "message-driven lockstep loop in rclpy on this machine: at 20x, a step has "
            f"{1e6 / (20 * loop['rate_hz']):.0f} µs, of which the two messages alone take "
            f"{1e6 / ping:.0f} µs, leaving {1e6 / (20 * loop['rate_hz']) - 1e6 / ping:.0f} µs "
            "for the control step, the plant, everything else on the executor and any "
            "recording.", ""]
    lat, jitter = realtime["latency_ms"], realtime["control_period_jitter_ms"]
    lat_ok, jitter_ok = lat["p99"] <= 2.0, jitter["p99"] <= 1.0
    wait, out = realtime["odom_to_control_step_ms"], realtime["control_step_to_receipt_ms"]
    transport, plant = realtime["odom_transport_ms"], realtime["plant_period_jitter_ms"]
    lines += [
        "## 4. Realtime mode: three processes", "",
        "`plant_simulator`, `trajectory_generator` and `adaptive_controller` as separate "
        "processes (`config/ellipse.yaml` with `mode:=realtime`, `use_sim_time:=false`, "
        "100 Hz), a domain of their own, discovery on this host only; a measuring node in "
        "the bench process notes the system clock at each message's receipt. "
        f"{realtime['odometries']} odometries and {realtime['commands']} commands measured.",
        "",
        "| figure | p50 [ms] | p99 [ms] | max [ms] | target |", "|---|---|---|---|---|",
        f"| latency: odometry published → first command computed from it received | "
        f"{lat['p50']:.3f} | {lat['p99']:.3f} | {lat['max']:.3f} | p99 ≤ 2 ms: "
        f"{_verdict(lat_ok)} |",
        f"| part: odometry published → control step (transport + wait for the controller's "
        f"tick) | {wait['p50']:.3f} | {wait['p99']:.3f} | {wait['max']:.3f} | |",
        f"| part: control step → command received (step, publish, transport) | "
        f"{out['p50']:.3f} | {out['p99']:.3f} | {out['max']:.3f} | |",
        f"| one transport: odometry published → received | {transport['p50']:.3f} | "
        f"{transport['p99']:.3f} | {transport['max']:.3f} | |",
        f"| control period jitter \\|Δ − 10 ms\\| between command stamps | {jitter['p50']:.3f} | "
        f"{jitter['p99']:.3f} | {jitter['max']:.3f} | p99 ≤ 1 ms: {_verdict(jitter_ok)} |",
        f"| plant period jitter, between odometry stamps | {plant['p50']:.3f} | "
        f"{plant['p99']:.3f} | {plant['max']:.3f} | |", "",
        "Definitions. The odometry's stamp is the plant's system clock when it publishes "
        "it; a realtime command is stamped with the controller's clock at its step (see "
        "the README, *Stamps*), so the command is matched to the odometry it was computed from "
        "by the controller's internals of the same stamp: the odometry's position is "
        "`eta_d + e`. Latency is the receipt of the first command so matched minus the "
        "odometry's stamp (one clock: one machine). "
        f"{realtime['odometries_answered']} odometries were answered, "
        f"{realtime['odometries_not_used']} were never used (the controller's tick saw a "
        f"newer one), {realtime.get('commands_without_internals', 0)} commands came "
        "without internals (not from a control step: the controller's zero wrench while "
        f"its odometry is stale) and {realtime['unmatched_commands']} had internals that "
        "matched no odometry received."
        + (" Fewer odometries than commands means the plant's timer skipped periods."
           if realtime["odometries"] < 0.98 * realtime["commands"] else ""), "",
    ]
    if not lat_ok:
        lines += [
            "**Latency target missed.** Most of it is by design of the realtime mode: the "
            "controller steps on its own 100 Hz timer, not synchronised with the plant's, "
            "so an odometry waits for the controller's next tick. Both timers have the "
            "same period, so that wait is an offset fixed by when the processes started "
            f"(anywhere in 0-10 ms; {wait['p50']:.1f} ms in this run), plus the jitter of "
            "both. A controller stepping on each odometry's arrival in realtime (as it "
            "does in lockstep) would remove it; what remains is the processing (step, "
            f"publish, transport: p50 {out['p50']:.1f} ms, p99 {out['p99']:.1f} ms here) "
            "and one transport. The controller publishes its six internals before the "
            "command, which puts six `publish` calls in front of the command.", ""]
    if not jitter_ok:
        lines += [
            "**Jitter target missed.** The tail of the period (p99, max) follows the "
            f"machine's load (load average {results['realtime'].get('load_before', [0])[0]:.1f} "
            f"before and {results['realtime'].get('load_after', [0])[0]:.1f} after this "
            "section, on 2 cores shared with other work): a Python timer callback waits "
            "for the core whenever another process holds it; the median is well within "
            "the target.", ""]
    lines += [
        "## 5. Memory", "",
        "| run | steps | wall [s] | RSS before the run | peak RSS | RSS growth per step "
        "| Python heap growth per step |",
        "|---|---|---|---|---|---|---|",
        f"| lockstep `run_scenario('ellipse')`, {memory['duration_s']:g} s simulated, fresh "
        f"process | {memory['steps']} | {memory['wall_s']:.0f} | {_mb(memory['rss_before_run'])} "
        f"| **{_mb(memory['peak_rss'])}** | {memory['growth_per_step'] / 1024:.2f} KiB | |",
    ]
    traced = results.get("memory_traced")
    if traced:
        lines.append(
            f"| the same, {traced['duration_s']:g} s, with tracemalloc | {traced['steps']} | "
            f"{traced['wall_s']:.0f} | {_mb(traced['rss_before_run'])} | "
            f"{_mb(traced['peak_rss'])} | {traced['growth_per_step'] / 1024:.2f} KiB | "
            f"{traced['heap_growth_per_step'] / 1024:.2f} KiB (peak "
            f"{traced['python_heap_peak'] / 2**20:.0f} MiB) |")
    lines += [
        "",
        "Peak RSS is the process's VmHWM after the run (`ru_maxrss` agrees); RSS before "
        "the run is after importing rclpy and the package. Growth per step: from the first "
        "to the last progress report of the run (RSS from /proc, the Python heap from "
        "tracemalloc). What the run keeps per step on the Python heap is the recorder's "
        "rows, from which the metrics come; RSS growth beyond it is memory outside the "
        "Python heap (rclpy, the DDS middleware, the allocator's retention). The peak "
        "comes at the end, where the rows become the result's arrays and the metrics are "
        "computed.", "",
        f"The whole benchmark took {results['bench_wall_s'] / 60:.1f} min.", "",
    ]
    return lines
