"""
The sweep and the offline loop at scale: the batched core against the scalar loop.

``python -m benchmarks sweep [--workers 2] [--samples 50] [--full-scalar] [--json FILE]``
measures, in one run on this machine, each figure beside the one it is compared with:

1. the ``mismatch`` study (1,000 trials of 40 s at 100 Hz) on a LocalCluster of
   ``--workers`` processes, its trials in chunks on the batched core
   (:mod:`vessel_control.core.batch`): the sweep's wall time from the cluster's start to
   ``trials.parquet`` written (the figures not included), as ``vessel_control sweep``
   reports it;
2. the same trials on the scalar loop, one by one (``vessel_control sweep --scalar``, what
   the sweep did before the batched core): ``--full-scalar`` runs all 1,000 (about ten
   minutes here), else the first ``--samples`` scenarios' trials are run both ways, for the
   ratio; their rows are checked equal;
3. the offline closed loop, core only: the ellipse, 60 s at 100 Hz with RK4 one step a
   period (the figure of ``bench``), once on the scalar loop and ``--runs`` times advanced
   together on the batched core (the true inertia scaled from 0.5 to 2 across them), as
   simulated seconds per wall second (trial-seconds for the batch).

``--quick`` is a smoke run (a few short trials). Nothing here is a test: the figures are
for the page (docs/robustness.md), timing never enters a pass/fail check.
"""

from dataclasses import replace
import json
import os
import shutil
import statistics
import tempfile
import time

import numpy as np

from vessel_control.commands.sweep import same_rows
from vessel_control.core.batch import simulate_batch
from vessel_control.core.loop.sampled import simulate_sampled
from vessel_control.core.vessel.model import VesselModel
from vessel_control.params.experiments import ellipse_experiment
from vessel_control.study.runner import run_sweep
from vessel_control.study.spec_file import load_spec

__all__ = ["add_arguments", "format_figures", "measure", "offline_loops", "run_command",
           "sweep_paths"]


def _without_path(rows):
    return [{k: v for k, v in row.items() if k != "path"} for row in rows]


def _sweep(spec, folder, workers, batch):
    shutil.rmtree(folder, ignore_errors=True)
    started = time.perf_counter()
    run = run_sweep(spec, folder, workers=workers, progress=False, batch=batch)
    return time.perf_counter() - started, run


def sweep_paths(spec, workers, scratch, scalar_spec=None):
    """
    Time ``spec`` on the batched core and ``scalar_spec`` (default ``spec``) both ways.

    Returns the figures of each: trials, wall time (s), trials per second, and whether the
    rows of the trials run both ways are equal (the ``path`` column aside).
    """
    scalar_spec = spec if scalar_spec is None else scalar_spec
    out = {}
    wall, run = _sweep(spec, os.path.join(scratch, "batch"), workers, True)
    out["batch"] = {"trials": len(run["rows"]), "wall_s": wall, "workers": run["workers"],
                    "chunks": run["chunks"], "trials_per_s": len(run["rows"]) / wall}
    rows = {r["key"]: r for r in run["rows"]}
    if scalar_spec is not spec:
        wall, small = _sweep(scalar_spec, os.path.join(scratch, "batch_small"), workers, True)
        out["batch_same_trials"] = {"trials": len(small["rows"]), "wall_s": wall,
                                    "trials_per_s": len(small["rows"]) / wall}
        rows.update({r["key"]: r for r in small["rows"]})
    wall, scalar = _sweep(scalar_spec, os.path.join(scratch, "scalar"), workers, False)
    out["scalar"] = {"trials": len(scalar["rows"]), "wall_s": wall,
                     "trials_per_s": len(scalar["rows"]) / wall}
    same = [rows[r["key"]] for r in scalar["rows"]]
    out["rows_equal"] = same_rows(_without_path(same), _without_path(scalar["rows"]))
    reference = out.get("batch_same_trials", out["batch"])
    out["speedup"] = reference["trials_per_s"] / out["scalar"]["trials_per_s"]
    out["paths"] = sorted({r["path"] for r in run["rows"]})
    return out


def offline_loops(runs=500, duration=60.0, repeats=3):
    """
    Measure simulated seconds per wall second of the ellipse: one run scalar, many batched.

    The median of ``repeats`` of each; the batch's figure counts every run's seconds.
    """
    experiment = ellipse_experiment(duration)
    base = experiment.sampled_arguments("adaptive")
    base.update(rate_hz=100.0, substeps=1)
    scales = np.geomspace(0.5, 2.0, runs)

    def batch_runs():
        model = base["model"]
        return [dict(base, controller=experiment.make_law("adaptive"),
                     model=VesselModel(s * model.M, model.D)) for s in scales]
    scalar, batched = [], []
    for _ in range(repeats):
        started = time.perf_counter()
        simulate_sampled(**dict(base, controller=experiment.make_law("adaptive")))
        scalar.append(time.perf_counter() - started)
        arguments = batch_runs()
        started = time.perf_counter()
        simulate_batch(arguments, record=("e", "e_dot", "tau"))
        batched.append(time.perf_counter() - started)
    return {"duration_s": duration, "runs": runs,
            "scalar_wall_s": statistics.median(scalar),
            "scalar_real_time_factor": duration / statistics.median(scalar),
            "batch_wall_s": statistics.median(batched),
            "batch_real_time_factor": runs * duration / statistics.median(batched),
            "batch_per_run_ms": 1e3 * statistics.median(batched) / runs}


def measure(workers=2, samples=50, full_scalar=False, runs=500, quick=False):
    """Run the three measurements; return their figures (a JSON-ready dict)."""
    spec = load_spec("mismatch")
    if quick:
        spec = replace(spec, duration=2.0, design=dict(spec.design, samples=5))
        samples, runs = 2, 20
    small = None if full_scalar else replace(spec, design=dict(spec.design, samples=samples))
    scratch = tempfile.mkdtemp(prefix="sweep-bench-")
    try:
        figures = {"sweep": sweep_paths(spec, workers, scratch, small)}
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    figures["offline"] = offline_loops(runs, 2.0 if quick else 60.0, 1 if quick else 3)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    figures["machine"] = {"cpus": os.cpu_count(), "load_average_1min": load}
    return figures


def format_figures(figures):
    """Return the figures as the lines the command prints."""
    s, o = figures["sweep"], figures["offline"]
    b = s["batch"]
    lines = [f"machine: {figures['machine']['cpus']} CPUs, load average "
             f"{figures['machine']['load_average_1min']:.1f}",
             f"sweep, batched core: {b['trials']} trials on {b['workers']} workers in "
             f"{b['chunks']} tasks: {b['wall_s']:.1f} s ({b['trials_per_s']:.1f} trials/s)"]
    if "batch_same_trials" in s:
        m = s["batch_same_trials"]
        lines.append(f"sweep, batched core, {m['trials']} trials: {m['wall_s']:.1f} s")
    c = s["scalar"]
    lines += [f"sweep, scalar loop: {c['trials']} trials: {c['wall_s']:.1f} s "
              f"({c['trials_per_s']:.2f} trials/s); batched / scalar {s['speedup']:.1f}x on the "
              f"same trials; rows equal: {'yes' if s['rows_equal'] else 'NO'}; paths "
              f"{', '.join(s['paths'])}",
              f"offline loop, ellipse {o['duration_s']:g} s at 100 Hz: scalar "
              f"{o['scalar_real_time_factor']:.0f}x real time; {o['runs']} runs batched "
              f"{o['batch_real_time_factor']:.0f}x ({o['batch_per_run_ms']:.1f} ms a run)"]
    return lines


def add_arguments(parser):
    parser.add_argument("--workers", type=int, default=2, help="worker processes (2)")
    parser.add_argument("--samples", type=int, default=50,
                        help="scenarios of mismatch run on both paths for the ratio (50: "
                             "200 trials)")
    parser.add_argument("--full-scalar", action="store_true",
                        help="run all 1,000 trials on the scalar loop too (about 10 min)")
    parser.add_argument("--runs", type=int, default=500,
                        help="offline loops advanced together (500)")
    parser.add_argument("--quick", action="store_true", help="a smoke run")
    parser.add_argument("--json", default=None, metavar="FILE", help="also write the figures")
    parser.set_defaults(func=run_command)


def run_command(args):
    figures = measure(args.workers, args.samples, args.full_scalar, args.runs, args.quick)
    for line in format_figures(figures):
        print(line)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as handle:
            json.dump(figures, handle, indent=2)
    return 0 if figures["sweep"]["rows_equal"] else 1
