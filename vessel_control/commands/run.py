"""
Run a scenario from a parameters file: the three nodes over topics, print the metrics.

``vessel_control run CONFIG [--duration S] [--mode lockstep|realtime] [--vessels N
[--processes P | --group I/P]] [--thrusters PRESET|PATH] [--live [--port P]] [--out DIR]``

The nodes run in one process (:func:`~vessel_control.runner.engine.run_scenario`; with
``--vessels N`` a fleet of N in namespaces, :func:`~vessel_control.runner.engine.run_fleet`,
its metrics per vessel; ``--processes P`` spreads the fleet over P processes,
:func:`~vessel_control.runner.spread.run_spread`, and ``--group I/P`` runs one group of it
on the domain in use, for a fleet across machines); this command checks the file, makes
the run folder (bag, ``metrics.json``, the parameter file used, figures) without ever
writing over results or leaving a failed run behind, prints the metrics and exits non-zero
when the run is unhealthy or its record on disk is incomplete (a full disk stops the bag,
never the run).
``--visible`` makes the run's topics reachable by other processes per ``ROS_*`` settings.

SIGINT (Ctrl-C) or SIGTERM stops the run where it is
(:class:`~vessel_control.runner.stop.StopOnSignals`): the controller sends its zero wrench,
the bag is closed, ``metrics.json`` describes what ran with ``"interrupted": true`` and the
signal, and the status is the shell's for that signal (130, 143).
"""

import argparse
import importlib.util
import json
import math
import os
import shutil
import sys
import time

from vessel_control.bags.rosbag import RECORDING_INCOMPLETE_STATUS, WRITE_ERRORS
from vessel_control.commands.arguments import checked_type
from vessel_control.commands.folders import CreatedFolder, output_folder
from vessel_control.core.errors import VesselControlError
from vessel_control.core.fleet import DEFAULT_SPACING, group_spec, vessel_count
from vessel_control.core.laws.base import law_name, LAW_SYMBOLS, LAWS
from vessel_control.core.metrics import format_number, json_ready
from vessel_control.params.files import resolve_config
from vessel_control.params.live import DEFAULT_PORT
from vessel_control.params.schema import MODES
from vessel_control.runner.engine import (check_thread_priority, DEFAULT_EXECUTOR,
                                          DEFAULT_THREAD_PRIORITY, run_fleet,
                                          run_scenario)
from vessel_control.runner.files import DEFAULT_DURATION
from vessel_control.runner.spread import run_spread
from vessel_control.runner.stop import RunInterrupted, RunStop, StopOnSignals

__all__ = ["RECORDING_INCOMPLETE_STATUS", "UNHEALTHY_STATUS", "add_arguments",
           "format_fleet", "format_metrics", "main"]

#: The exit status of a run that completed but whose numbers cannot be trusted.
UNHEALTHY_STATUS = 3


def format_metrics(run):
    """Format a short human-readable summary of one vessel's run (a ScenarioRun)."""
    info, m = run.info, run.metrics
    settle = m["settling_time"]
    lines = [
        f"{os.path.basename(info['config'])}: {info['mode']}, law {info['law']}, "
        f"{info['duration']:g} s at {info['rate_hz']:g} Hz ({info['steps']} steps)",
        f"  wall time {info['wall_time']:.2f} s ({info['real_time_factor']:.1f}x real time, "
        f"{info['executor']} executor), {info['lockstep_timeouts']} lockstep timeouts",
        f"  settling (|e| < {m['settling_tolerance']:g}): "
        + ", ".join(f"{dof} {_seconds(settle[dof])}" for dof in ("x", "y", "psi")),
    ]
    index = ", ".join(f"I({key} s) = {value:.4f}" if key != "end" else f"I(end) = {value:.4f}"
                      for key, value in m["I"].items())
    lines.append(f"  {index}")
    lines.append("  RMS error: " + ", ".join(f"{k} {v:.4f}" for k, v in m["rms"].items()))
    if info["duration"] > m["chatter_after"]:
        lines.append(f"  chatter after {m['chatter_after']:g} s: "
                     + ", ".join(f"{k} {v:.5f}" for k, v in m["chatter"].items()))
    else:
        lines.append(f"  chatter: not measured (it is read after {m['chatter_after']:g} s; "
                     f"the run is {info['duration']:.4g} s)")
    tail = m["tail"]
    if tail["position"] is None:
        lines.append(f"  tail: not measured (it is read after {tail['after']:g} s)")
    else:
        lines.append(f"  largest error after {tail['after']:g} s: position "
                     f"{tail['position']:.4g} m, heading {math.degrees(tail['heading']):.4g} deg")
    lines.append(f"  effort {m['effort']:.2f} N s, max |tau|: "
                 + ", ".join(f"{k} {v:.3f}" for k, v in m["max_abs_tau"].items()))
    thrusters = info.get("thrusters")
    if thrusters is not None and thrusters["saturation_fraction"] is not None:
        peaks = thrusters["peak_speed_rpm"]
        lines.append(f"  thrusters {thrusters['layout']} ({thrusters['allocation']}): at a limit "
                     f"in {100 * thrusters['saturation_fraction']:.1f} % of the steps, energy "
                     f"{thrusters['energy']:.4g} N^1.5 s; peak speed (RPM) "
                     + ", ".join(f"{name} {value:.0f}" for name, value in peaks.items()))
    health = info.get("health")
    if health is not None:
        sound = health["plant_finite"] and health["state_within_limits"]
        lines.append(f"  plant state finite and within the input limits throughout: "
                     f"{'yes' if sound else 'NO'}; {health['steps']} of "
                     f"{health['expected_steps']} steps")
        lines += [f"  UNHEALTHY: {problem}" for problem in health["problems"]]
    return "\n".join(lines)


def format_fleet(fleet):
    """Format a short summary of a :class:`~vessel_control.runner.result.FleetRun`."""
    info = fleet.info
    spread = f", {info['processes']} processes" if "processes" in info else ""
    if "group" in info:
        spread = f", group {info['group']['index']} of {info['group']['of']}"
    lines = [f"{os.path.basename(info['config'])}: a fleet of {info['fleet_size']} in "
             f"{info['mode']}, {info['duration']:g} s at {info['rate_hz']:g} Hz, "
             f"{info['spacing']:g} m apart",
             f"  wall time {info['wall_time']:.2f} s ({info['real_time_factor']:.1f}x real time "
             f"for the fleet, {info['executor']} executor{spread}), "
             f"{info['clock_timeouts']} clock timeouts"]
    for name, run in fleet.vessels.items():
        vessel = run.info
        lines.append(f"{name}: law {vessel['law']}, {vessel['steps']} steps, offset "
                     f"({vessel['offset'][0]:g}, {vessel['offset'][1]:g}) m, frames "
                     f"{vessel['frame_id']} / {vessel['child_frame_id']}, "
                     f"{vessel['lockstep_timeouts']} lockstep timeouts")
        # The vessel's own metrics; its first two lines (the run, the wall time) are above.
        lines += format_metrics(run).splitlines()[2:]
    return "\n".join(lines)


#: ``--vessels``, ``--processes`` (integers >= 1) and ``--group`` (``I/P``).
_vessels = checked_type(vessel_count, "the number of vessels")
_processes = checked_type(vessel_count, "the number of processes")
_group = checked_type(group_spec)


def _priority(text):
    """Parse ``--thread-priority``: 0 (off) or an integer from 1 to 99."""
    try:
        return check_thread_priority(int(text))
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be 0 (off) or an integer from 1 to 99, got "
                                         f"{text!r}") from None


def _spacing(text):
    """Parse ``--spacing``: metres, finite and >= 0."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"the spacing must be a finite number >= 0 (m), "
                                         f"got {text!r}")
    return value


def _port(text):
    """Parse ``--port``: an integer in [0, 65535]."""
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"the port must be an integer in [0, 65535], got "
                                         f"{text!r}")
    return value


def _seconds(value):
    """Format a settling time: ``5.33 s``, or ``never`` for a run that did not settle."""
    text = format_number(value, "{:.2f}")
    return text if text in ("never", "-") else f"{text} s"


def add_arguments(parser):
    """Arguments of ``vessel_control run``."""
    parser.add_argument("config", help="parameters file (e.g. config/ellipse.yaml, or just "
                                       "'ellipse' for the packaged one)")
    parser.add_argument("--duration", type=float, default=None,
                        help="simulated time in seconds (default: the file's "
                             f"experiment.duration, else {DEFAULT_DURATION:g})")
    parser.add_argument("--mode", choices=MODES[::-1], default="lockstep",
                        help="lockstep: deterministic, faster than real time (default); "
                             "realtime: wall-clock timers")
    parser.add_argument("--thread-priority", type=_priority, default=DEFAULT_THREAD_PRIORITY,
                        metavar="P",
                        help="realtime: the run's threads at SCHED_FIFO priority P (1-99) "
                             "while the loop runs, as the node executables' thread_priority; "
                             "0: the normal scheduler; where the system refuses, the run "
                             "warns and goes on (default %(default)s)")
    parser.add_argument("--law", choices=(*LAWS, *LAW_SYMBOLS.values()), default=None,
                        help="override the controller's law: adaptive (O) or linearizing (L)")
    parser.add_argument("--vessels", type=_vessels, default=1, metavar="N",
                        help="run a fleet of N vessels, each in namespace vessel<i> with its "
                             "own plant, generator and controller, on one clock, its frames "
                             "prefixed vessel<i>/ and its start pose and reference moved "
                             "(i - 1) x --spacing along x; metrics per vessel (default 1: "
                             "the single vessel, no namespace)")
    parser.add_argument("--processes", type=_processes, default=1, metavar="P",
                        help="spread the fleet over P processes of this machine, its vessels "
                             "dealt into P groups, on one lockstep clock over DDS (a domain "
                             "id of the run's own unless --visible); each group records its "
                             "bag into bag/group<i> (default 1: one process; no --live)")
    parser.add_argument("--group", type=_group, default=None, metavar="I/P",
                        help="run only group I of the fleet dealt into P groups, its topics "
                             "visible on the ROS_DOMAIN_ID in use: a fleet across machines, "
                             "each running its groups; group 1 holds the lockstep clock")
    parser.add_argument("--thrusters", metavar="PRESET|PATH", default=None,
                        help="drive the vessel by thrusters: a thruster layout, a preset of "
                             "config/thrusters (supply, cybership2, harbour) or a YAML file; "
                             "a thrust_allocator node goes between the controller and the "
                             "plant (with the file's thrust_allocator section, if any), the "
                             "plant takes per-thruster commands, the bag records thruster_cmd, "
                             "thruster_states and achieved_wrench, and metrics.json gets a "
                             "thrusters section (figures/thrusters.png); with --vessels, one "
                             "allocator per vessel")
    parser.add_argument("--spacing", type=_spacing, default=DEFAULT_SPACING, metavar="M",
                        help=f"distance between neighbouring vessels of a fleet along x "
                             f"(default {DEFAULT_SPACING:g} m)")
    parser.add_argument("--out", metavar="DIR",
                        help="the run folder to create: bag/, metrics.json, params/, figures/ "
                             "(default runs/<config>-<UTC time>); if it already holds "
                             "results, the next free DIR.2, DIR.3 ... is used")
    parser.epilog = ("Exit status: 0 for a healthy run, 1 when it could not run (the reason is "
                     "printed), 3 when it ran but is unhealthy: the plant stopped, messages "
                     "were dropped, zero wrenches were sent, fewer than 95 % of the steps "
                     "happened, or the state left the input limits (metrics.json: health); "
                     f"{RECORDING_INCOMPLETE_STATUS} when it ran healthy but its record on "
                     "disk is incomplete: the bag lost messages (a full disk: the metrics are "
                     "printed anyway, metrics.json: recording) or metrics.json or a figure "
                     "could not be written. 3 wins over 4. Stopped by SIGINT (Ctrl-C) or "
                     "SIGTERM, it keeps and writes what ran (metrics.json: interrupted) "
                     "and exits with 130 or 143.")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace the results already in --out (kept if the run fails)")
    parser.add_argument("--allow-unknown", action="store_true",
                        help="run even if the file has sections or parameters the nodes do "
                             "not know (they are ignored, with a warning); by default such "
                             "a file is refused, naming them")
    parser.add_argument("--no-bag", action="store_true",
                        help="do not record a bag (metrics and figures only)")
    parser.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap",
                        help="bag storage (default mcap, as Jazzy's ros2 bag)")
    parser.add_argument("--no-figures", action="store_true", help="do not draw figures")
    parser.add_argument("--executor", choices=("events", "single"), default=DEFAULT_EXECUTOR,
                        help="the executor the nodes spin on: events (rclpy's experimental "
                             "EventsExecutor, the default) or single (the "
                             "SingleThreadedExecutor); see docs/executors.md")
    parser.add_argument("--live", action="store_true",
                        help="watch the run live: markers of the vessel (vessel_markers) and "
                             "a Foxglove WebSocket server of every topic of the run on "
                             "ws://localhost:PORT (the live extra's foxglove-sdk), beside the "
                             "loop on a thread of their own; see README, Watch a run")
    parser.add_argument("--port", type=_port, default=DEFAULT_PORT,
                        help=f"--live: the WebSocket server's port (default {DEFAULT_PORT}, "
                             f"the Foxglove app's; 0: any free port)")
    parser.add_argument("--visible", action="store_true",
                        help="let other processes see the run's topics (by default they "
                             "stay inside this process)")
    parser.set_defaults(func=main)


def _run_folder(args):
    if args.out:
        return args.out
    stem = os.path.splitext(os.path.basename(str(args.config)))[0]
    return os.path.join("runs", f"{stem}-{time.strftime('%Y%m%d-%H%M%S', time.gmtime())}")


def _write_results(run, folder, figures=True):
    """
    Print the metrics, write ``metrics.json`` and the figures.

    Returns the figures and the files that could not be written (a full disk):
    ``(figures, [sentence, ...])``.
    """
    if sys.stderr.isatty():
        print("\r", end="", file=sys.stderr)
    fleet = hasattr(run, "vessels")
    print(format_fleet(run) if fleet else format_metrics(run))
    unwritten = []
    try:
        with open(os.path.join(folder, "metrics.json"), "w", encoding="utf-8") as stream:
            json.dump(json_ready(run.as_dict(), infinity="null"), stream, indent=2,
                      allow_nan=False)
            stream.write("\n")
    except WRITE_ERRORS as exc:
        unwritten.append(f"metrics.json could not be written ({exc})")
    if not figures:
        return [], unwritten
    from vessel_control.commands.analyze import draw_run
    from vessel_control.commands.thruster_figure import draw_thrusters

    def drawn(vessel, where):
        figures = draw_run(vessel.result, where)
        if "thrusters" in vessel.info:
            figures.append(draw_thrusters(vessel, where))
        return figures
    try:
        if not fleet:
            return drawn(run, os.path.join(folder, "figures")), unwritten
        return [figure for name, vessel in run.vessels.items()
                for figure in drawn(vessel, os.path.join(folder, "figures", name))], unwritten
    except WRITE_ERRORS as exc:
        return [], unwritten + [f"the figures could not be written ({exc})"]


def main(args):
    """``vessel_control run``: returns the exit status."""
    def progress(fraction):
        print(f"\r  {100 * fraction:3.0f} %", end="", file=sys.stderr, flush=True)

    if importlib.util.find_spec("rclpy") is None:
        print("vessel_control run: error: the nodes need rclpy; install the 'ros' extra "
              "(pip install 'vessel_control[ros]') or source a ROS 2 Jazzy installation",
              file=sys.stderr)
        return 1
    if args.live and importlib.util.find_spec("foxglove") is None:
        print("vessel_control run: error: --live needs the Foxglove SDK; install the 'live' "
              "extra (pip install 'vessel_control[live]')", file=sys.stderr)
        return 1
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        print(f"vessel_control run: error: --duration must be a finite number > 0, got "
              f"{args.duration}", file=sys.stderr)
        return 1
    try:
        config_path = resolve_config(args.config)
        folder, note = output_folder(_run_folder(args), overwrite=args.overwrite)
    except (FileNotFoundError, NotADirectoryError) as exc:
        print(f"vessel_control run: error: {exc}", file=sys.stderr)
        return 1
    groups = args.group[1] if args.group is not None else args.processes
    if args.group is not None and args.processes > 1:
        print("vessel_control run: error: --group runs one group of a fleet, --processes "
              "spreads all of it: give one or the other", file=sys.stderr)
        return 1
    if groups > args.vessels:
        print(f"vessel_control run: error: {groups} groups (--processes or --group) for "
              f"{args.vessels} vessels: each needs a vessel of its own (at most --vessels)",
              file=sys.stderr)
        return 1
    if note:
        print(f"vessel_control run: {note}", file=sys.stderr)
    stop = RunStop()
    try:
        # A signal stops the run where it is, and what ran is kept: the handlers are the
        # run's until its results are written. A run that fails (or is stopped before its
        # first step) leaves nothing behind, and an overwritten one is restored.
        with StopOnSignals(stop), CreatedFolder(folder, replace=args.overwrite):
            os.makedirs(os.path.join(folder, "params"))
            shutil.copy2(config_path,
                         os.path.join(folder, "params", os.path.basename(config_path)))
            options = {"duration": args.duration, "mode": args.mode,
                       "isolated": not args.visible,
                       "progress": progress if sys.stderr.isatty() else None,
                       "bag": None if args.no_bag else os.path.join(folder, "bag"),
                       "storage": args.storage,
                       "law": None if args.law is None else law_name(args.law),
                       "allow_unknown": args.allow_unknown, "executor": args.executor,
                       "stop": stop, "thrusters": args.thrusters,
                       "live": args.port if args.live else None,
                       "thread_priority": args.thread_priority if args.mode == "realtime"
                       else 0}
            if args.processes > 1:
                run = run_spread(config_path, args.vessels, args.processes,
                                 spacing=args.spacing, **options)
            elif args.group is not None:
                run = run_fleet(config_path, args.vessels, spacing=args.spacing,
                                group=args.group, **dict(options, isolated=False))
            elif args.vessels > 1:
                run = run_fleet(config_path, args.vessels, spacing=args.spacing, **options)
            else:
                run = run_scenario(config_path, **options)
            figures, unwritten = _write_results(run, folder, figures=not args.no_figures)
    except (FileNotFoundError, VesselControlError, RuntimeError) as exc:
        if sys.stderr.isatty():
            print("\r", end="", file=sys.stderr)
        print(f"vessel_control run: error: {exc}", file=sys.stderr)
        return stop.exit_status if isinstance(exc, RunInterrupted) else 1
    print(f"run folder: {folder} (metrics.json, params/"
          f"{', bag/' if not args.no_bag else ''}"
          f"{f', figures/ ({len(figures)} PNG)' if figures else ''})")
    priority = run.info.get("thread_priority")
    if priority and priority["refused"]:
        print(f"vessel_control run: warning: {priority['refused']}; the loop ran on the normal "
              f"scheduler (--thread-priority 0 runs there without this warning)",
              file=sys.stderr)
    recording = run.info.get("recording")
    if recording is not None and not recording["complete"]:
        unwritten.insert(0, f"the bag: {recording['report']}")
    for problem in unwritten:
        print(f"vessel_control run: recording incomplete: {problem}", file=sys.stderr)
    if run.info.get("interrupted"):
        print(f"vessel_control run: interrupted by {run.info['signal']} after "
              f"{run.info['duration']:g} of {run.info['requested_duration']:g} s; what ran "
              f"is kept (metrics.json: interrupted)", file=sys.stderr)
        return stop.exit_status
    problems = run.problems
    if problems:
        print(f"vessel_control run: the run is unhealthy: {'; '.join(problems)} (metrics.json, "
              f"health)", file=sys.stderr)
        return UNHEALTHY_STATUS
    return RECORDING_INCOMPLETE_STATUS if unwritten else 0
