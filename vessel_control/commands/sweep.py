"""
Run a robustness sweep: many trials of O and L on dask.distributed, tables and figures.

    vessel_control sweep mismatch --out results/mismatch            # packaged spec
    vessel_control sweep my_study.yaml --out DIR --workers 2
    vessel_control sweep my_study.yaml --out DIR --scheduler tcp://10.0.0.5:8786
    vessel_control sweep timing --out DIR --timing                  # 1 worker, then 2
    vessel_control sweep mismatch --out DIR --scalar                # no batch: one by one

Writes ``trials.parquet`` (one row a trial), ``summary.md``, ``summary.json`` and the
figures into ``--out``; rerunning into the same folder skips the trials already done.
"""

import os
import shutil
import sys
import time

from vessel_control.commands.arguments import positive_int
from vessel_control.core.errors import ParameterError

__all__ = ["add_arguments", "comparable", "run_command", "same_rows", "timing"]


def add_arguments(parser):
    parser.add_argument("spec", help="sweep spec: a YAML file, or a packaged one "
                                     "(mismatch, mismatch_10k, timing, bound, delay_margin)")
    parser.add_argument("--out", required=True, help="output folder (created; reused)")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", type=positive_int, default=None, metavar="N",
                       help="worker processes of a local cluster (default: one per core)")
    where.add_argument("--scheduler", default=None, metavar="ADDRESS",
                       help="address of a running dask scheduler, e.g. tcp://127.0.0.1:8786")
    parser.add_argument("--samples", type=positive_int, default=None, metavar="N",
                        help="override the spec's number of samples (sampled designs)")
    parser.add_argument("--timing", action="store_true",
                        help="measure: run the trials with 1 worker, then with 2, each into a "
                             "fresh folder, check the rows are identical and print both wall "
                             "times (no figures)")
    parser.add_argument("--chunk", type=positive_int, default=None, metavar="N",
                        help="trials per task (default: an even share per worker, at most "
                             "500); a task advances its trials together on the batched core")
    parser.add_argument("--scalar", action="store_true",
                        help="run every trial on the scalar loop, one by one (the rows are the "
                             "same; for comparison)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(func=run_command)


def _spec(args):
    from dataclasses import replace

    from vessel_control.study.spec_file import load_spec
    spec = load_spec(args.spec)
    if args.samples is not None:
        if spec.design["method"] == "grid":
            raise ParameterError("--samples: the spec's design is a grid")
        spec = replace(spec, design=dict(spec.design, samples=args.samples))
    return spec


def comparable(rows):
    """Rows without their wall times, for bit-for-bit comparison."""
    return [{k: v for k, v in row.items() if k != "wall_time"} for row in rows]


def same_rows(a, b):
    """Tell whether two lists of rows are equal bit for bit (nan equal to nan)."""
    import math

    if len(a) != len(b):
        return False
    for x, y in zip(comparable(a), comparable(b)):
        if set(x) != set(y):
            return False
        for key in x:
            u, v = x[key], y[key]
            if isinstance(u, float) and isinstance(v, float) and math.isnan(u) and math.isnan(v):
                continue
            if u != v or type(u) is not type(v):
                return False
    return True


def timing(spec, out, quiet=False, **options):
    """Run ``spec`` with 1 worker and with 2; return ``(wall_1, wall_2, identical)``."""
    from vessel_control.study.runner import run_sweep
    walls, tables = [], []
    for n in (1, 2):
        folder = os.path.join(out, f"timing_{n}_worker{'s' if n > 1 else ''}")
        shutil.rmtree(folder, ignore_errors=True)
        started = time.perf_counter()
        run = run_sweep(spec, folder, workers=n, progress=not quiet, **options)
        walls.append(time.perf_counter() - started)
        tables.append(run["rows"])
    return walls[0], walls[1], same_rows(*tables)


def run_command(args):
    from vessel_control.study.plots import write_figures
    from vessel_control.study.runner import run_sweep
    from vessel_control.study.summary import (path_counts, summarize, summary_json,
                                              summary_markdown)

    try:
        spec = _spec(args)
    except (ParameterError, FileNotFoundError) as exc:
        print(f"vessel_control sweep: {exc}", file=sys.stderr)
        return 2
    os.makedirs(args.out, exist_ok=True)
    trials = len(spec.trials())
    if args.timing:
        one, two, identical = timing(spec, args.out, args.quiet, chunk=args.chunk,
                                     batch=not args.scalar)
        print(f"{trials} trials of {spec.duration:g} s: 1 worker {one:.1f} s, 2 workers "
              f"{two:.1f} s, speed-up {one / two:.2f}x; rows identical bit for bit: "
              f"{'yes' if identical else 'NO'}")
        return 0 if identical else 1
    started = time.perf_counter()
    run = run_sweep(spec, args.out, workers=args.workers, scheduler=args.scheduler,
                    progress=not args.quiet, chunk=args.chunk, batch=not args.scalar)
    rows = run["rows"]
    summary = summarize(rows, list(spec.factors))
    with open(os.path.join(args.out, "summary.json"), "w", encoding="utf-8") as handle:
        handle.write(summary_json({"spec": spec.path, "trials": len(rows),
                                   "paths": path_counts(rows), "summary": summary}))
    text = summary_markdown(spec, summary, run)
    with open(os.path.join(args.out, "summary.md"), "w", encoding="utf-8") as handle:
        handle.write(text)
    figures = write_figures(spec, rows, args.out)
    print(text)
    print(f"{len(rows)} trials ({run['ran']} run on {run['workers']} workers in "
          f"{run['chunks']} tasks, {run['wall_time']:.1f} s, {run['skipped']} reused); "
          f"wrote trials.parquet, "
          f"summary.md, summary.json and {len(figures)} figures to {args.out} in "
          f"{time.perf_counter() - started:.1f} s")
    return 0
