"""
A hard deadline on stopping: an executable asked to stop by a signal is gone within it.

A node executable stops cleanly on SIGINT or SIGTERM (:mod:`vessel_control.nodes.executable`):
its spin ends, the controller sends its zero wrench, the recorder closes its bag. That
relies on the main thread coming back to Python, and on the executor's and rcl's teardown
returning. When one of them does not (a callback that never returns, a wait inside the
middleware that hangs), a process that ignores its signals is worse than one that dies:
``ros2 launch`` and the operator wait for it, and its peers see it alive for the DDS
lease. So the first stop signal arms a deadline, watched from a thread of its own that
learns of the signal through :func:`signal.set_wakeup_fd` (written by the C-level
handler even while the main thread is blocked in C). At the deadline the process prints
why and the stack of every thread (where it hung), then ends with ``128 + signal``, the
status a shell reports for a process the signal killed. A hang inside C++ that holds the
GIL (seen here in rclpy's ``Node.destroy_node`` and the events executor's ``shutdown``)
lets no Python thread run: a GIL-free backstop (:func:`faulthandler.dump_traceback_later`)
then prints the stacks and ends it half a second later with status 1.
"""

import faulthandler
import os
import signal
import sys
import threading

__all__ = ["STOP_DEADLINE", "StopDeadline"]

#: Wall-clock seconds from the first SIGINT or SIGTERM within which an executable exits.
STOP_DEADLINE = 2.0
#: How much later (s) the GIL-free backstop ends a process the deadline could not.
_BACKSTOP_DELAY = 0.5


class StopDeadline:
    """
    Watch for stop signals; end the process if it has not exited ``seconds`` after the first.

    Install in the main thread after the signals' Python handlers (the wakeup fd is
    written only for signals that have one): ``StopDeadline("plant_simulator",
    (signal.SIGINT, signal.SIGTERM)).start()``. :meth:`arm` also arms it directly (for a
    stop that did not come by signal).
    """

    def __init__(self, name, signals, seconds=STOP_DEADLINE, stream=None):
        if not seconds > 0:
            raise ValueError(f"the stop deadline must be > 0 s, got {seconds!r}")
        self.name, self.seconds = name, float(seconds)
        self._signals = frozenset(int(signum) for signum in signals)
        self._stream = stream
        self._armed = threading.Lock()
        self._timer = None
        self._read_fd = self._write_fd = None

    def start(self):
        """Point the signals' wakeup fd at a pipe and start the thread that reads it."""
        self._read_fd, self._write_fd = os.pipe()
        os.set_blocking(self._write_fd, False)
        signal.set_wakeup_fd(self._write_fd, warn_on_full_buffer=False)
        threading.Thread(target=self._watch, name="stop-deadline", daemon=True).start()
        return self

    def _watch(self):
        while True:
            try:
                data = os.read(self._read_fd, 64)
            except OSError:
                return
            if not data:
                return
            for signum in data:
                if signum in self._signals:
                    self.arm(signum)

    def arm(self, signum=None):
        """
        Start the deadline for a stop asked by ``signum``; later calls change nothing.

        ``signum`` None: a stop that no signal asked for (a ``shutdown`` transition).
        """
        if not self._armed.acquire(blocking=False):
            return
        stream = self._stream or sys.stderr
        faulthandler.dump_traceback_later(self.seconds + _BACKSTOP_DELAY, exit=True,
                                          file=stream)
        self._timer = threading.Timer(self.seconds, self._expire, args=(signum, stream))
        self._timer.daemon = True
        self._timer.start()

    def _expire(self, signum, stream):
        if signum is None:
            cause, status = "its shutdown", 1
        else:
            try:
                cause = signal.Signals(signum).name
            except ValueError:
                cause = f"signal {signum}"
            status = 128 + signum
        try:
            stream.write(f"{self.name}: did not stop within {self.seconds:g} s of {cause}; "
                         f"ending it now (status {status}). Where each thread was:\n")
            stream.flush()
            faulthandler.dump_traceback(file=stream, all_threads=True)
            stream.flush()
        finally:
            os._exit(status)
