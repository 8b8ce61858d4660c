"""
Run a sweep's trials on dask.distributed, keep what is done, and write the table.

The trials go to a LocalCluster (one single-threaded worker process per core by
default) or to an existing scheduler, in chunks: each task advances its trials together on
the batched core (:mod:`vessel_control.core.batch`) and reports how far it has got, for the
progress bar (:mod:`vessel_control.study.progress`). Finished rows are appended to
``DIR/parts/*.parquet`` as they arrive, so a rerun into the same folder skips every
trial whose key is already there, and a stop loses at most the last few seconds. A
worker that dies has its trials run again by the scheduler; rows are kept once per key
whatever happens. At the end ``DIR/trials.parquet`` holds one row per trial of the spec,
in trial order.
"""

import glob
import hashlib
import logging
import math
import os
import time

__all__ = ["MAX_CHUNK", "chunk_trials", "read_rows", "run_chunk", "run_sweep", "write_table"]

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


#: Trials in one task at most: wide enough for the batch to run near its best speed per
#: trial, small enough that the bar moves and a lost worker costs little.
MAX_CHUNK = 500


def chunk_trials(trials, size):
    """
    Split trials into tasks of at most ``size``, those a batch runs together side by side.

    Sorted by rate and base first (the batch advances trials of one time grid together),
    each in its spec's order; a trial's row does not depend on its chunk.
    """
    def grid(trial):
        rate = trial["factors"].get("rate_hz")
        return (rate is not None, rate or 0.0, trial["base"], trial["trial"])
    order = sorted(trials, key=grid)
    return [order[i:i + size] for i in range(0, len(order), size)]


def run_chunk(trials, batch=True, tag=None):
    """Run a chunk of trials on a worker (reporting its progress); return their rows."""
    from vessel_control.study.progress import chunk_reporter
    from vessel_control.study.trial import run_trials
    return run_trials(trials, batch=batch, progress=chunk_reporter(tag))


def _chunk_key(chunk):
    digest = hashlib.sha256("".join(t["key"] for t in chunk).encode("ascii")).hexdigest()
    return f"chunk-{digest[:16]}"


def run_sweep(spec, out, workers=None, scheduler=None, progress=True, on_row=None,
              flush_every=5.0, chunk=None, batch=True):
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
        The progress bar on stderr.
    on_row : callable, optional
        Called with each new row as it arrives (tests use it to kill a worker).
    flush_every : float
        Seconds between writes of the finished rows to ``out/parts``.
    chunk : int, optional
        Trials per task; default an even share per worker, at most :data:`MAX_CHUNK`.
    batch : bool
        Advance a task's trials together on the batched core (where it computes them);
        False runs each trial on the scalar loop. The rows are the same either way.

    Returns
    -------
    dict
        ``rows`` (one per trial, in trial order), ``ran`` (trials run now), ``skipped``
        (already done), ``wall_time`` (s), ``workers`` (the cluster's count), ``chunks``.

    """
    from vessel_control.study.progress import Progress, TOPIC
    from vessel_control.study.trial import failed_row

    os.makedirs(os.path.join(out, PARTS), exist_ok=True)
    trials = spec.trials()
    done = read_rows(out)
    todo = [t for t in trials if t["key"] not in done]
    report = Progress(len(trials), len(trials) - len(todo), progress)
    report.draw(final=not todo)
    started = time.perf_counter()
    n_workers, n_chunks = 0, 0
    if todo:
        from dask.distributed import wait
        from distributed import TimeoutError as DaskTimeout

        client, cluster = _client(workers or os.cpu_count() or 1, scheduler)
        try:
            n_workers = len(client.scheduler_info()["workers"])
            size = chunk or min(MAX_CHUNK, max(1, math.ceil(len(todo) / max(1, n_workers))))
            chunks = {_chunk_key(c): c for c in chunk_trials(todo, size)}
            n_chunks = len(chunks)
            for tag, members in chunks.items():
                report.chunk(tag, len(members))
            client.subscribe_topic(TOPIC, report.event)
            report.started = time.perf_counter()       # the ETA from the first task on
            futures = [client.submit(run_chunk, members, batch, tag, key=tag, pure=False)
                       for tag, members in chunks.items()]
            pending, last_flush, serial, waiting = [], time.perf_counter(), 0, set(futures)
            while waiting:
                try:
                    finished, waiting = wait(waiting, timeout=0.5, return_when="FIRST_COMPLETED")
                except (DaskTimeout, TimeoutError):
                    finished = set()
                for future in finished:
                    try:
                        rows = future.result()
                    except Exception as exc:  # noqa: BLE001 - e.g. KilledWorker after retries
                        rows = [failed_row(t, f"{type(exc).__name__}: {exc}")
                                for t in chunks[future.key]]
                    rows = [r for r in rows if r["key"] not in done]   # never twice
                    for row in rows:
                        done[row["key"]] = row
                        pending.append(row)
                        if on_row is not None:
                            on_row(row)
                    report.rows(rows, future.key)
                if time.perf_counter() - last_flush >= flush_every:
                    serial = _flush(out, pending, serial)
                    pending, last_flush = [], time.perf_counter()
                report.draw()
            _flush(out, pending, serial)
        finally:
            try:
                client.unsubscribe_topic(TOPIC)
            except Exception:  # noqa: BLE001 - closing anyway
                pass
            client.close()
            if cluster is not None:
                cluster.close()
        report.draw(final=True)
    rows = [done[t["key"]] for t in trials]
    for trial, row in zip(trials, rows):
        row["trial"] = trial["trial"]           # the index in this spec
    write_table(os.path.join(out, TABLE), rows)
    return {"rows": rows, "ran": len(todo), "skipped": len(trials) - len(todo),
            "wall_time": time.perf_counter() - started, "workers": n_workers,
            "chunks": n_chunks}


def _flush(out, rows, serial):
    if rows:
        name = f"part-{os.getpid()}-{int(time.time() * 1000)}-{serial:05d}.parquet"
        write_table(os.path.join(out, PARTS, name), rows)
    return serial + 1
