"""
Ending a run early: a stop request the spin loops look at, set by SIGINT or SIGTERM.

A :class:`RunStop` is handed to the engine; its spin loops look at it between periods
(0.1 s of wall time in lockstep, each spin in realtime) and end the run there: the rows
recorded so far make its metrics, the controllers send their zero wrench, and the bag is
drained and closed. :class:`StopOnSignals` sets it from signal handlers installed for as
long as it is entered, and restores the handlers it found on exit.
"""

import signal

__all__ = ["RunInterrupted", "RunStop", "StopOnSignals", "STOP_SIGNALS"]

#: The signals that stop a run: Ctrl-C in a terminal, and what process managers send.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class RunInterrupted(RuntimeError):
    """A run stopped before it had a step to keep: nothing to report or record."""

    def __init__(self, signal_name=None):
        by = f" by {signal_name}" if signal_name else ""
        super().__init__(f"the run was interrupted{by} before its first step; nothing was "
                         f"kept")
        self.signal_name = signal_name


class RunStop:
    """A request to end a run at the next look of its spin loop."""

    def __init__(self):
        self._signum = None
        self._set = False

    def request(self, signum=None):
        """Ask the run to stop; ``signum`` is the signal that asked (the first one kept)."""
        if not self._set:
            self._set, self._signum = True, signum

    def is_set(self):
        """Tell whether the run was asked to stop."""
        return self._set

    @property
    def signum(self):
        """Return the number of the signal that stopped the run, or None."""
        return self._signum

    @property
    def signal_name(self):
        """Return the name of the signal that stopped the run (``"SIGINT"``), or None."""
        return None if self._signum is None else signal.Signals(self._signum).name

    @property
    def exit_status(self):
        """Return the shell's status of a process ended by that signal: 128 + its number."""
        return None if self._signum is None else 128 + self._signum


class StopOnSignals:
    """
    Set a :class:`RunStop` on SIGINT and SIGTERM while entered; restore the handlers after.

    Parameters
    ----------
    stop : RunStop
        What the handlers set.
    signals : sequence of signal.Signals
        The signals handled (:data:`STOP_SIGNALS`).

    """

    def __init__(self, stop, signals=STOP_SIGNALS):
        self.stop = stop
        self.signals = tuple(signals)
        self._saved = {}

    def _handle(self, signum, frame):
        # Only a flag: the loop ends the run where it is safe to (between its periods).
        self.stop.request(signum)

    def __enter__(self):
        for signum in self.signals:
            self._saved[signum] = signal.signal(signum, self._handle)
        return self.stop

    def __exit__(self, *exc):
        while self._saved:
            signum, handler = self._saved.popitem()
            signal.signal(signum, handler)
