"""Benchmarks: the control step, the offline closed loop (and, with ROS, the loop
over DDS); writes a Markdown table with the machine it ran on.

Every figure in one table is measured in the same run, so ratios between rows
compare like with like on a shared, noisy machine. Timing never enters a pass/fail
test; ``test/test_bench.py`` only checks that the command runs.
"""

import gc
import json
import math
import os
import platform
import statistics
import sys
import time

import numpy as np

from vessel_control.control import AdaptiveController, AdaptiveGains
from vessel_control.experiments import ellipse_experiment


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
        "step_numpy (plain numpy formulation)": (controller.step_numpy, inputs),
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
    from vessel_control.metrics import result_metrics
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


def run_command(args):
    repeats = 1 if args.quick else 5
    results = {"machine": machine_description(),
               "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}
    _say("[1/2] control step ...")
    results["control_step"] = time_control_step(repeats=repeats)
    _say("[2/2] offline closed loop ...")
    results["offline"] = offline_loop(duration=10.0 if args.quick else 60.0,
                                      repeats=1 if args.quick else 3)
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
        "`tools/venv-run vessel_control bench`. All rows of one table come from one run.", "",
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
    return "\n".join(lines)
