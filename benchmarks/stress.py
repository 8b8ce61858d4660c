"""
Realtime control under stress: ``python -m benchmarks stress``.

The paper's ellipse in realtime mode (100 Hz, 60 s by default) the ways it is deployed: the
three nodes as three processes (``ros2 run`` each) and as one (``vessel_control run
--mode realtime``), on a quiet machine, beside two or eight CPU-bound processes (eight: with
the threads at the default ``thread_priority`` and on the normal scheduler; the measuring
node's process as the nodes'), and over a link the plant simulator impairs (30 ms or 20 ms
each way, 10 % of the messages lost both ways; the controller's ``gains.loop_delay`` set to
the sum). Each case tabulates the settling
times, I at the end, the chatter of the command after 20 s, the share of the expected
control steps taken, the largest tracking error after 12 s, and the latency from an
odometry's stamp (the plant's clock when it sampled the state) to the receipt of the
command computed from it (the controller stamps its command with the odometry's stamp):
in-process read from the bag's receipt times, across processes by a measuring node.

The figures depend on the machine and on what else runs on it: the report gives the
load average before and after each case. Nothing here is a pass/fail test.
"""

from contextlib import contextmanager
from dataclasses import dataclass, field
import json
import math
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time

import numpy as np
import yaml

from benchmarks.machine import describe, machine_info
from benchmarks.processes import NodeProcesses
from benchmarks.stats import summary
from vessel_control.core.metrics import compute_metrics, format_number
from vessel_control.nodes.priority import DEFAULT_THREAD_PRIORITY, fifo_priority
from vessel_control.params.files import resolve_config

__all__ = ["CASES", "StressCase", "add_arguments", "case_config", "cpu_hogs", "run_case",
           "run_command", "stress_table"]

CONFIG = "ellipse"


@dataclass(frozen=True)
class StressCase:
    """One way of running the realtime ellipse."""

    key: str
    processes: int              # 3: one per node; 1: vessel_control run in one process
    hogs: int = 0               # CPU-bound processes beside it
    link: dict = field(default_factory=dict)   # the plant's link.<direction>.<name>: value
    mode: str = "realtime"
    priority: int = DEFAULT_THREAD_PRIORITY    # thread_priority; 0: the normal scheduler

    @property
    def title(self):
        """Return the case as a table's row label."""
        where = "3 processes" if self.processes == 3 else "1 process"
        if self.mode == "lockstep":
            where = "lockstep (reference)"
        what = [f"{self.hogs} CPU hogs"] if self.hogs else []
        if self.link:
            delay = 1e3 * self.link.get("odom.delay", 0.0)
            loss = 100 * self.link.get("odom.loss", 0.0)
            what.append(f"link {delay:g} ms + {loss:g} % loss each way")
        if self.priority == 0:
            what.append("normal scheduler")
        return f"{where}, {', '.join(what) or 'quiet'}"


def _lossy(delay, loss=0.1):
    return {f"{direction}.{name}": value for direction in ("odom", "cmd")
            for name, value in (("delay", delay), ("loss", loss))}


#: The cases of a full run, in the order of the table.
CASES = (
    StressCase("three_quiet", 3),
    StressCase("one_quiet", 1),
    StressCase("three_hogs", 3, hogs=2),
    StressCase("one_hogs", 1, hogs=2),
    StressCase("three_hogs8", 3, hogs=8),
    StressCase("three_hogs8_normal", 3, hogs=8, priority=0),
    StressCase("one_hogs8", 1, hogs=8),
    StressCase("one_hogs8_normal", 1, hogs=8, priority=0),
    StressCase("three_link20", 3, link=_lossy(0.02)),
    StressCase("one_link20", 1, link=_lossy(0.02)),
    StressCase("three_link30", 3, link=_lossy(0.03)),
    StressCase("one_link30", 1, link=_lossy(0.03)),
    StressCase("lockstep_link20", 1, link=_lossy(0.02), mode="lockstep"),
    StressCase("lockstep_link30", 1, link=_lossy(0.03), mode="lockstep"),
)


def case_config(case, folder):
    """Write the parameters file of ``case`` (the ellipse, its link) into ``folder``."""
    with open(resolve_config(CONFIG), encoding="utf-8") as handle:
        document = yaml.safe_load(handle)
    if case.link:
        link = document["plant_simulator"]["ros__parameters"].setdefault("link", {})
        for key, value in case.link.items():
            direction, name = key.split(".")
            link.setdefault(direction, {})[name] = float(value)
        # The controller bridges the loop delay it is told: both ways.
        document["adaptive_controller"]["ros__parameters"]["gains"]["loop_delay"] = float(
            case.link.get("odom.delay", 0.0) + case.link.get("cmd.delay", 0.0))
    for node in ("plant_simulator", "trajectory_generator", "adaptive_controller"):
        document[node]["ros__parameters"]["thread_priority"] = case.priority
    path = Path(folder) / f"{case.key}.yaml"
    path.write_text(yaml.safe_dump(document, sort_keys=False), encoding="utf-8")
    return str(path)


@contextmanager
def cpu_hogs(count):
    """Run ``count`` CPU-bound Python processes for the duration of the block."""
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            for _ in range(count)]
    try:
        yield hogs
    finally:
        for hog in hogs:
            hog.kill()
            hog.wait()


def _one_process(config, duration, folder, mode="realtime", priority=0):
    """``vessel_control run --mode MODE`` in this process; latency from its bag (realtime)."""
    from vessel_control.bags.rosbag import read_bag
    from vessel_control.runner.engine import run_scenario
    from vessel_control.messages.read import stamp_to_ns

    bag = Path(folder) / "bag"
    run = run_scenario(config, duration=duration, mode=mode, bag=str(bag),
                       thread_priority=priority if mode == "realtime" else 0)
    # In lockstep the bag's receipt times are simulated: no latency to read.
    commands = [] if mode == "lockstep" else \
        read_bag(bag, topics=["/cmd_wrench"]).get("/cmd_wrench", [])
    first, last = run.result.t[0], run.result.t[-1]
    origin = stamp_to_ns(commands[0][1].header.stamp) if commands else 0
    latency = [(received - stamp_to_ns(msg.header.stamp)) / 1e6 for received, msg in commands
               if first <= (stamp_to_ns(msg.header.stamp) - origin) / 1e9 <= last]
    return run.result, run.info["health"]["expected_steps"], latency, run.info["health"]


@dataclass
class _Rows:
    """What the metrics read of a run: times (s), tracking errors, their rates, commands."""

    t: np.ndarray
    e: np.ndarray
    e_dot: np.ndarray
    tau: np.ndarray


def _three_processes(config, duration, warmup=2.0, startup_timeout=60.0):
    """Run the nodes as three processes, with a recorder and a latency probe in this one."""
    from geometry_msgs.msg import WrenchStamped

    from vessel_control.messages.cdr import wrench_from_cdr
    from vessel_control.messages.read import INTERNAL_NAMES
    from vessel_control.nodes.recorder import RECORD_QOS, ScenarioRecorder

    receipts = []
    with NodeProcesses(config=config) as loop:
        recorder = loop.add(ScenarioRecorder(
            INTERNAL_NAMES, "/adaptive_controller/internals", context=loop.context,
            start_parameter_services=False, enable_rosout=False))
        recorder.create_subscription(
            WrenchStamped, "cmd_wrench",
            lambda data: receipts.append((wrench_from_cdr(data)[0], time.time_ns())),
            RECORD_QOS, raw=True)
        loop.start("trajectory_generator")
        loop.start("adaptive_controller")
        # The plant last, once this node hears the controller and the generator: the loop
        # closes with the recorder listening, its first command recorded.
        deadline = time.monotonic() + startup_timeout
        loop.wait_for(lambda: recorder.count_publishers("/cmd_wrench") >= 1
                      and recorder.count_publishers("/reference") >= 1, startup_timeout,
                      "this process did not hear the controller and the generator")
        loop.start("plant_simulator")
        loop.wait_for(lambda: receipts, max(1.0, deadline - time.monotonic()),
                      "the realtime nodes did not close the loop")
        # The run's origin is its first command, as for vessel_control run.
        loop.spin_for(duration + warmup)
        loop.spin_pending()
    stamps = recorder.command_stamps()
    origin, span = stamps[0], int(round(duration * 1e9))
    # The metrics need the controller's own e, e_dot and command only: from its first
    # command on, whether or not this node heard the plant's first odometries (a new
    # process's publisher can take seconds to be discovered by a third one).
    rows = [s for s in stamps if s - origin <= span and recorder.has_step(s)]
    record = recorder.record
    result = _Rows(t=(np.array(rows, dtype=np.int64) - origin) / 1e9,
                   e=record.internals["e"].rows(rows), e_dot=record.internals["e_dot"].rows(rows),
                   tau=record.commands.rows(rows))
    latency = [(received - stamp) / 1e6 for stamp, received in receipts
               if origin <= stamp <= rows[-1]]
    return result, int(round(duration * 100.0)), latency, None


def run_case(case, duration, folder):
    """Run one case; return its figures (JSON-ready)."""
    config = case_config(case, folder)
    load_before = list(os.getloadavg())
    with cpu_hogs(case.hogs):
        if case.processes == 3:
            with fifo_priority(case.priority):
                result, expected, latency, health = _three_processes(config, duration)
        else:
            result, expected, latency, health = _one_process(
                config, duration, Path(folder) / case.key, case.mode, case.priority)
    metrics = compute_metrics(result.t, result.e, result.e_dot, result.tau)
    late = result.t >= 12.0
    finite = bool(np.all(np.isfinite(result.e)))
    error = float(np.max(np.hypot(result.e[late, 0], result.e[late, 1]))) if np.any(late) \
        else math.nan
    yaw = float(np.max(np.abs(result.e[late, 2]))) if np.any(late) else math.nan
    return {"title": case.title, "mode": case.mode, "processes": case.processes,
            "hogs": case.hogs, "thread_priority": case.priority,
            "link": case.link, "duration": float(result.t[-1]), "steps": len(result.t) - 1,
            "expected_steps": expected, "settling_time": metrics["settling_time"],
            "I_end": metrics["I"]["end"], "chatter": metrics["chatter"],
            "max_error_after_12s": {"position": error, "yaw": yaw}, "finite": finite,
            "latency_ms": summary(latency),
            "problems": None if health is None else health["problems"],
            "load_before": load_before, "load_after": list(os.getloadavg())}


def _number(value, fmt="{:.3g}"):
    if value is None:
        return "–"
    return "never" if isinstance(value, float) and math.isinf(value) else \
        format_number(value, fmt)


def stress_table(results, machine, command):
    """Return the Markdown report of ``results`` (``{key: figures}``)."""
    lines = [
        "# Realtime control under stress",
        "",
        f"Measured with `{command}` on {machine}. The ellipse of `config/ellipse.yaml` in "
        "realtime mode at 100 Hz; settling: the error stays within 0.05 after it; chatter: "
        "mean absolute change of the command per step after 20 s; steps: control steps "
        "taken of those the duration asks (over a lossy link, of those whose odometry got "
        "through); latency: odometry stamp to the receipt of the command computed from it "
        "(over an impaired link it includes the odometry's delay on the link).",
        "",
        "| case | settle x, y, psi (s) | I(end) | chatter X, Y, N | steps | max error after "
        "12 s (m, rad) | latency p50 / p99 / max (ms) | load before, after |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for key, row in results.items():
        if "not_measured" in row:
            lines.append(f"| {key} | not measured: {row['not_measured']} |||||||")
            continue
        settle = ", ".join(_number(row["settling_time"][k], "{:.2f}") for k in ("x", "y", "psi"))
        chatter = ", ".join(_number(row["chatter"][k], "{:.3g}") for k in ("X", "Y", "N"))
        latency = row["latency_ms"] or {}
        late = row["max_error_after_12s"]
        lines.append(
            f"| {row['title']} | {settle} | {_number(row['I_end'], '{:.4g}')} | {chatter} | "
            f"{row['steps']} of {row['expected_steps']} | "
            f"{_number(late['position'])}, {_number(late['yaw'])} | "
            f"{_number(latency.get('p50'))} / {_number(latency.get('p99'))} / "
            f"{_number(latency.get('max'))} | "
            f"{row['load_before'][0]:.2f}, {row['load_after'][0]:.2f} |")
    return "\n".join(lines) + "\n"


def add_arguments(parser):
    """Add the options of ``python -m benchmarks stress`` to ``parser``."""
    parser.add_argument("--duration", type=float, default=60.0,
                        help="seconds of realtime control per case, at least 20 (the "
                             "chatter is measured after 20 s; default 60)")
    parser.add_argument("--cases", nargs="+", choices=[case.key for case in CASES],
                        default=None, help="run only these cases (default: all)")
    parser.add_argument("--out", default=None,
                        help="Markdown file for the table (default: print only)")
    parser.add_argument("--json", default=None, help="also write the figures as JSON here")
    parser.set_defaults(func=run_command)


def run_command(args):
    """Run the cases, print the table; 1 if a case could not be measured."""
    if not (math.isfinite(args.duration) and args.duration >= 20.0):
        raise SystemExit("python -m benchmarks stress: --duration must be at least 20 s (the "
                         f"chatter is measured after 20 s), got {args.duration:g}")
    cases = [case for case in CASES if args.cases is None or case.key in args.cases]
    results = {}
    with tempfile.TemporaryDirectory(prefix="vessel_control-stress-") as folder:
        for index, case in enumerate(cases, 1):
            sys.stderr.write(f"[{index}/{len(cases)}] {case.title}: {args.duration:g} s\n")
            sys.stderr.flush()
            try:
                results[case.key] = run_case(case, args.duration, folder)
            except Exception as error:       # reported, and the other cases run
                results[case.key] = {"not_measured": f"{type(error).__name__}: {error}"}
    command = "python -m benchmarks stress" + \
        (f" --duration {args.duration:g}" if args.duration != 60.0 else "") + \
        ("" if args.cases is None else " --cases " + " ".join(args.cases))
    text = stress_table(results, describe(machine_info()), command)
    print(text)
    if args.out:
        os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
        Path(args.out).write_text(text, encoding="utf-8")
        sys.stderr.write(f"table written to {args.out}\n")
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2), encoding="utf-8")
    return 1 if any("not_measured" in row for row in results.values()) else 0
