"""
The sweep's progress bar: trials done, statuses, elapsed time and the time left.

Workers report how far each chunk of trials has got (``progress`` events through the
dask scheduler, :func:`chunk_reporter`), so the bar moves while a chunk runs, not only when
it ends. On a terminal the bar is redrawn in place; into a file or a pipe it is a line
every few seconds.
"""

import math
import sys
import time

__all__ = ["Progress", "TOPIC", "chunk_reporter"]

#: The dask event topic of the workers' progress reports.
TOPIC = "vessel_control.sweep.progress"


def chunk_reporter(tag, every=0.5):
    """
    Return a ``progress(done)`` that reports a chunk's share done to the client, or None.

    None outside a dask worker (a chunk run in the client's own process).
    """
    try:
        from dask.distributed import get_worker
        worker = get_worker()
    except (ImportError, ValueError):
        return None
    last = [-math.inf]

    def report(done):
        now = time.monotonic()
        if done >= 1.0 or now - last[0] >= every:
            last[0] = now
            worker.log_event(TOPIC, {"chunk": tag, "done": float(done)})
    return report


class Progress:
    """
    The bar of one sweep on ``stream`` (stderr).

    Parameters
    ----------
    total : int
        Trials of the spec.
    skipped : int
        Trials already done before this run (counted as done).
    enabled : bool
        Draw at all.
    every : float
        Seconds between two lines when the stream is not a terminal.

    """

    def __init__(self, total, skipped, enabled=True, every=2.0, stream=None, width=24):
        self.total, self.skipped, self.enabled, self.every = total, skipped, enabled, every
        self.stream = sys.stderr if stream is None else stream
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.width = width
        self.started = time.perf_counter()
        self.last = -math.inf
        self.counts = {}
        self.running = {}                # chunk tag -> (share done, trials in it)
        self.sizes = {}

    def chunk(self, tag, size):
        """Announce a chunk of ``size`` trials, reported on by ``tag``."""
        self.sizes[tag] = size

    def event(self, event):
        """Take a worker's report (a dask event: ``(time, {"chunk", "done"})``)."""
        message = event[1] if isinstance(event, tuple) else event
        tag = message.get("chunk")
        if tag in self.sizes:
            self.running[tag] = float(message.get("done", 0.0))

    def rows(self, rows, tag=None):
        """Count the finished rows of a chunk (``tag``), now done."""
        for row in rows:
            self.counts[row["status"]] = self.counts.get(row["status"], 0) + 1
        self.running.pop(tag, None)
        self.sizes.pop(tag, None)

    def fraction(self):
        """Return the share of this run's trials done, chunks under way counted in part."""
        todo = self.total - self.skipped
        if todo <= 0:
            return 1.0
        partial = sum(self.running.get(tag, 0.0) * size for tag, size in self.sizes.items())
        return min(1.0, (sum(self.counts.values()) + partial) / todo)

    def line(self, now=None):
        """Return the bar as text."""
        now = time.perf_counter() if now is None else now
        done = sum(self.counts.values())
        elapsed = now - self.started
        share = self.fraction()
        filled = int(round(share * self.width))
        left = elapsed * (1.0 - share) / share if share > 0.0 else math.nan
        statuses = ", ".join(f"{k} {v}" for k, v in sorted(self.counts.items()))
        eta = "ETA --" if math.isnan(left) else f"ETA {_clock(left)}"
        return (f"[sweep] [{'#' * filled}{'-' * (self.width - filled)}] "
                f"{self.skipped + done}/{self.total} trials {100 * share:3.0f} %"
                f"{f' ({self.skipped} already done)' if self.skipped else ''}"
                f"{f'; {statuses}' if statuses else ''}; {_clock(elapsed)} elapsed, {eta}")

    def draw(self, final=False):
        """Draw the bar if it is time to (always when ``final``)."""
        now = time.perf_counter()
        if not self.enabled or (not final and now - self.last < (0.2 if self.tty
                                                                 else self.every)):
            return
        self.last = now
        text = self.line(now)
        if self.tty:
            self.stream.write("\r" + text + ("\n" if final else ""))
        else:
            self.stream.write(text + "\n")
        self.stream.flush()


def _clock(seconds):
    """Return a duration as ``42 s``, ``3 min 05 s`` or ``1 h 02 min``."""
    seconds = max(0.0, seconds)
    if seconds < 60.0:
        return f"{seconds:.0f} s"
    if seconds < 3600.0:
        return f"{int(seconds // 60)} min {int(seconds % 60):02d} s"
    return f"{int(seconds // 3600)} h {int(seconds % 3600 // 60):02d} min"
