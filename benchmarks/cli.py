"""
Benchmarks: the control step, the offline closed loop and the nodes over DDS.

``python -m benchmarks bench`` measures the control step and the offline closed loop
(:mod:`~benchmarks.step`) and, with rclpy, the nodes over DDS: the lockstep
loop, where its time goes and what a message costs (:mod:`~benchmarks.dds`),
the realtime latency (:mod:`~benchmarks.realtime`), the memory of a long
run (:mod:`~benchmarks.memory_probe`) and the real-time factor of a fleet in
lockstep against its size (:mod:`~benchmarks.fleet`). It prints a Markdown table
(:mod:`~benchmarks.report`) with the machine it ran on, as measured
(:mod:`~benchmarks.machine`), and writes it to ``--out``; progress goes to
stderr.

Every figure in one table is measured in the same run, so ratios between rows compare
like with like on a shared, noisy machine. Only a full run in which every section
measured something writes the published table, ``docs/benchmarks.md``: a quick run
(``--quick``), one of some sections only (``--section``) or an incomplete one writes
elsewhere. Timing never enters a pass/fail
test; ``test/bench/test_bench.py`` checks that the command runs and what its report says.
"""

import importlib.util
import json
import os
import sys
import tempfile
import time
import traceback

from benchmarks.machine import describe, machine_info
from benchmarks.report import benchmark_table, missing_sections, SECTIONS
from vessel_control.params.files import package_root

__all__ = ["PUBLISHED", "SECTION_NAMES", "add_arguments", "measure", "output_path",
           "run_command"]

#: The published table, relative to the checkout (and the default of a full run's --out).
PUBLISHED = os.path.join("docs", "benchmarks.md")
#: What ``--section`` may name: the report's sections.
SECTION_NAMES = tuple(key for key, heading in SECTIONS if heading is not None)


def add_arguments(parser):
    """Add the options of ``python -m benchmarks bench`` to ``parser``."""
    parser.add_argument("--out", default=None,
                        help=f"Markdown file for the table (default {PUBLISHED} for a full run; "
                             "a quick run or one with a section not measured never writes "
                             f"{PUBLISHED} but a file in {tempfile.gettempdir()}, named on "
                             "stderr; an empty --out writes no file)")
    parser.add_argument("--json", default=None, help="also write the raw figures as JSON here")
    parser.add_argument("--quick", action="store_true",
                        help="fewer repeats and shorter runs (a smoke run, not for the docs)")
    parser.add_argument("--section", action="append", choices=SECTION_NAMES, default=None,
                        help="run only this section (repeat for more; e.g. --section fleet, "
                             "the real-time factor of a fleet against its size); such a run "
                             f"never writes {PUBLISHED}")
    parser.set_defaults(func=run_command)


def _say(text):
    sys.stderr.write(text + "\n")
    sys.stderr.flush()


def _ros_available():
    return importlib.util.find_spec("rclpy") is not None


def measure(quick=False, say=_say, sections=None):
    """
    Run every benchmark; return the figures (what ``--json`` writes).

    A section that raises is recorded as ``{"not_measured": reason}`` (the traceback
    goes to ``say``) and the run goes on.

    Parameters
    ----------
    quick : bool
        Fewer repeats and shorter runs.
    say : callable
        Takes each progress line.
    sections : sequence of str, optional
        Run only these sections (:data:`SECTION_NAMES`; ``memory`` includes
        ``memory_traced``, ``realtime`` the transport's ``floor``); all by default.

    Returns
    -------
    dict
        ``machine`` (one line), ``machine_info``, ``date``, ``quick``, ``load_average``,
        one entry per section run, ``sections`` (those asked for, or None for all) and
        ``bench_wall_s``.

    """
    from benchmarks import step as bench_step
    info = machine_info()
    results = {"machine": describe(info), "machine_info": info,
               "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
               "quick": quick, "load_average": info["load_average"],
               "sections": None if sections is None else list(sections)}
    started = time.perf_counter()
    ros = _ros_available()
    total = 7 if ros else 2
    chosen = set(SECTION_NAMES if sections is None else sections)
    if "memory" in chosen:
        chosen.add("memory_traced")
    if "lockstep" in chosen:
        chosen.add("lockstep_bag")
    if "realtime" in chosen:
        chosen.add("floor")

    def step(index, text, *keys):
        if chosen & set(keys):
            say(f"[{index}/{total}] {text} ({time.perf_counter() - started:.0f} s so far)")

    def section(key, function, **options):
        if key not in chosen:
            return
        try:
            results[key] = function(**options)
        except Exception as error:      # recorded, reported, and the other sections run
            say(traceback.format_exc().rstrip())
            lines = str(error).strip().splitlines()
            results[key] = {"not_measured": type(error).__name__
                            + (f": {lines[0].rstrip(':;')}" if lines else "")}
    step(1, "control step", "control_step")
    section("control_step", bench_step.time_control_step, repeats=1 if quick else 5)
    step(2, "offline closed loop", "offline")
    section("offline", bench_step.offline_loop, duration=10.0 if quick else 60.0,
            repeats=1 if quick else 3)
    if ros:
        from benchmarks import dds, fleet, floor, live, memory_probe, realtime
        step(3, "lockstep closed loop over DDS", "lockstep", "breakdown", "messages")
        section("lockstep", dds.lockstep_loop, duration=2.0 if quick else 30.0,
                repeats=1 if quick else 3, say=say, floor_steps=200 if quick else 2000)
        if not quick and "lockstep_bag" in chosen:
            say("      the same, recording a bag")
            section("lockstep_bag", dds.lockstep_bag, duration=30.0)
        if "breakdown" in chosen:
            say("      a timed run: where a step's time goes")
        section("breakdown", dds.lockstep_breakdown, duration=1.0 if quick else 10.0,
                executor=dds.EXECUTORS[0])
        if "messages" in chosen:
            say("      the cost of one message")
        section("messages", dds.message_costs, count=100 if quick else 2000)
        step(4, "realtime, three processes", "realtime")
        section("realtime", realtime.realtime_latency, duration=2.0 if quick else 20.0, say=say)
        if "floor" in chosen:
            say("      the transport's floor: one odometry from another process, alone")
        section("floor", floor.transport_floor, count=100 if quick else 1000,
                repeats=1 if quick else 2, say=say)
        memory_duration = 2.0 if quick else 1800.0
        step(5, f"memory of a {memory_duration:g} s lockstep run (in a subprocess)", "memory")
        section("memory", memory_probe.memory_run, duration=memory_duration)
        if "memory_traced" in chosen:
            say("      a shorter run with tracemalloc: how much of it is the Python heap")
        section("memory_traced", memory_probe.memory_run, duration=1.0 if quick else 60.0,
                traced=True)
        step(6, "a fleet in lockstep: the real-time factor against its size", "fleet")
        section("fleet", fleet.fleet_rtf, sizes=(1, 2) if quick else fleet.FLEET_SIZES,
                duration=1.0 if quick else 10.0, repeats=1 if quick else 3, say=say,
                spreads=((2, 2),) if quick else fleet.SPREADS)
        step(7, "the live view's cost: lockstep rate and realtime latency without and with "
                "it", "live")
        section("live", live.live_cost, duration=1.0 if quick else 30.0,
                repeats=1 if quick else 3, realtime_duration=2.0 if quick else 20.0, say=say)
    results["bench_wall_s"] = time.perf_counter() - started
    say(f"done in {results['bench_wall_s']:.0f} s")
    return results


def _is_published(path):
    """Tell whether ``path`` is the published table, here or in the package's checkout."""
    checkout = package_root()
    published = {os.path.realpath(PUBLISHED), os.path.realpath(os.path.join(checkout, PUBLISHED))}
    return os.path.realpath(path) in published


def output_path(requested, quick, missing, partial=False):
    """
    Return where a run's report goes, and why if that is not where it was asked to.

    Parameters
    ----------
    requested : str or None
        ``--out``.
    quick : bool
        ``--quick``.
    missing : list
        The sections that measured nothing (:func:`~benchmarks.report.missing_sections`).
    partial : bool
        Only some sections were run (``--section``).

    Returns
    -------
    tuple
        The path, and None or a line for stderr that says why the published table was
        not written.

    """
    target = requested or PUBLISHED
    if not _is_published(target) or not (quick or missing or partial):
        return target, None
    kind = "quick" if quick else "sections" if partial else "incomplete"
    why = ("a quick run" if quick else "a run of some sections (--section)" if partial else
           "a run with sections not measured (" + ", ".join(key for key, _ in missing) + ")")
    path = os.path.join(tempfile.gettempdir(), f"vessel_control-bench-{kind}.md")
    return path, f"{why} does not write the published {PUBLISHED}; the table goes to {path}"


def run_command(args):
    """
    Run the benchmarks, print the table and write it (and the figures) out.

    Returns
    -------
    int
        0, or 1 where a section raised (its report says ``not measured``).

    """
    sections = getattr(args, "section", None)
    results = measure(args.quick) if sections is None else \
        measure(args.quick, sections=sections)
    missing = missing_sections(results)
    for key, reason in missing:
        _say(f"not measured: {key}: {reason}")
    text = benchmark_table(results)
    print(text)
    if args.out != "":
        path, why = output_path(args.out, args.quick, missing, partial=sections is not None)
        if why:
            _say(why)
        os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
        with open(path, "w", encoding="utf-8") as handle:
            handle.write(text)
        _say(f"table written to {path}")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as handle:
            json.dump(results, handle, indent=2)
    failed = any(isinstance(value, dict) and "not_measured" in value for value in results.values())
    return 1 if failed else 0
