"""
Run a sweep's trials on dask.distributed, keep what is done, and write the table.

The trials go to a LocalCluster (one single-threaded worker process per core by
default) or to an existing scheduler. Finished rows are appended to
``DIR/parts/*.parquet`` as they arrive, so a rerun into the same folder skips every
trial whose key is already there, and a stop loses at most the last few seconds. A
worker that dies has its trials run again by the scheduler; rows are kept once per key
whatever happens. At the end ``DIR/trials.parquet`` holds one row per trial of the spec,
in trial order.
"""

import glob
import logging
import math
import os
import sys
import time

__all__ = ["read_rows", "run_sweep", "write_table"]

PARTS = "parts"
TABLE = "trials.parquet"


def _arrow():
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError as exc:                       # pragma: no cover - needs the extra
        raise SystemExit("vessel_control sweep needs pyarrow and dask.distributed: "
                         "pip install 'vessel_control[sweep]'") from exc
    return pa, pq


def read_rows(out):
    """Every row already stored under ``out`` (parts and table), first per key kept."""
    _, pq = _arrow()
    rows = {}
    paths = sorted(glob.glob(os.path.join(out, PARTS, "*.parquet")))
    if os.path.isfile(os.path.join(out, TABLE)):
        paths.append(os.path.join(out, TABLE))
    for path in paths:
        for row in pq.read_table(path).to_pylist():
            rows.setdefault(row["key"], row)
    return rows


def _columns(rows):
    """Return the union of the rows' columns, in first-seen order."""
    names = {}
    for row in rows:
        for name in row:
            names.setdefault(name, None)
    return list(names)


def write_table(path, rows):
    """Write rows (dicts) as one Parquet file; missing values of a column are null."""
    pa, pq = _arrow()
    names = _columns(rows)
    table = pa.Table.from_pylist([{n: row.get(n) for n in names} for row in rows])
    tmp = path + ".tmp"
    pq.write_table(table, tmp)
    os.replace(tmp, path)


class _Progress:
    """One line per few seconds on stderr: done, statuses, elapsed, estimate."""

    def __init__(self, total, skipped, enabled=True, every=2.0):
        self.total, self.skipped, self.enabled, self.every = total, skipped, enabled, every
        self.started = time.perf_counter()
        self.last = -math.inf
        self.counts = {}

    def __call__(self, row, final=False):
        if row is not None:
            self.counts[row["status"]] = self.counts.get(row["status"], 0) + 1
        now = time.perf_counter()
        if not self.enabled or (not final and now - self.last < self.every):
            return
        self.last = now
        done = sum(self.counts.values())
        elapsed = now - self.started
        todo = self.total - self.skipped
        left = (todo - done) * elapsed / done if done else math.nan
        statuses = ", ".join(f"{k} {v}" for k, v in sorted(self.counts.items()))
        sys.stderr.write(f"[sweep] {self.skipped + done}/{self.total} trials"
                         f"{f' ({self.skipped} already done)' if self.skipped else ''}"
                         f"{f': {statuses}' if statuses else ''}; {elapsed:.0f} s"
                         f"{'' if math.isnan(left) else f', about {left:.0f} s left'}\n")
        sys.stderr.flush()


def _client(workers, scheduler):
    """Connect a dask client to ``scheduler``, or to a LocalCluster of ``workers`` processes."""
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError as exc:                       # pragma: no cover - needs the extra
        raise SystemExit("vessel_control sweep needs dask.distributed: "
                         "pip install 'vessel_control[sweep]'") from exc
    if scheduler:
        return Client(scheduler, timeout="30s"), None
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                           host="127.0.0.1", dashboard_address=None,
                           silence_logs=logging.ERROR)
    return Client(cluster), cluster


def run_sweep(spec, out, workers=None, scheduler=None, progress=True, on_row=None,
              flush_every=5.0):
    """
    Run every trial of ``spec`` not yet done under ``out``; write ``trials.parquet``.

    Parameters
    ----------
    spec : SweepSpec
        The validated study: its trials, each with its factors and seed.
    out : str
        Output folder (created).
    workers : int, optional
        Worker processes of the LocalCluster; default one per core. Ignored with
        ``scheduler``.
    scheduler : str, optional
        Address of a running dask scheduler (``tcp://host:port``).
    progress : bool
        Progress lines on stderr.
    on_row : callable, optional
        Called with each new row as it arrives (tests use it to kill a worker).
    flush_every : float
        Seconds between writes of the finished rows to ``out/parts``.

    Returns
    -------
    dict
        ``rows`` (one per trial, in trial order), ``ran`` (trials run now), ``skipped``
        (already done), ``wall_time`` (s), ``workers`` (the cluster's count).

    """
    from vessel_control.study.trial import failed_row, run_trial

    os.makedirs(os.path.join(out, PARTS), exist_ok=True)
    trials = spec.trials()
    done = read_rows(out)
    todo = [t for t in trials if t["key"] not in done]
    report = _Progress(len(trials), len(trials) - len(todo), progress)
    report(None, final=True)
    started = time.perf_counter()
    n_workers = 0
    if todo:
        from dask.distributed import as_completed

        client, cluster = _client(workers or os.cpu_count() or 1, scheduler)
        try:
            n_workers = len(client.scheduler_info()["workers"])
            by_key = {f"trial-{t['key']}": t for t in todo}
            futures = client.map(run_trial, todo, key=[f"trial-{t['key']}" for t in todo],
                                 pure=False)
            pending, last_flush, serial = [], time.perf_counter(), 0
            for future in as_completed(futures):
                try:
                    row = future.result()
                except Exception as exc:  # noqa: BLE001 - e.g. KilledWorker after retries
                    row = failed_row(by_key[future.key], f"{type(exc).__name__}: {exc}")
                if row["key"] in done:
                    continue                     # never twice, whatever the scheduler does
                done[row["key"]] = row
                pending.append(row)
                report(row)
                if on_row is not None:
                    on_row(row)
                if time.perf_counter() - last_flush >= flush_every:
                    serial = _flush(out, pending, serial)
                    pending, last_flush = [], time.perf_counter()
            _flush(out, pending, serial)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    report(None, final=True)
    rows = [done[t["key"]] for t in trials]
    for trial, row in zip(trials, rows):
        row["trial"] = trial["trial"]           # the index in this spec
    write_table(os.path.join(out, TABLE), rows)
    return {"rows": rows, "ran": len(todo), "skipped": len(trials) - len(todo),
            "wall_time": time.perf_counter() - started, "workers": n_workers}


def _flush(out, rows, serial):
    if rows:
        name = f"part-{os.getpid()}-{int(time.time() * 1000)}-{serial:05d}.parquet"
        write_table(os.path.join(out, PARTS, name), rows)
    return serial + 1
