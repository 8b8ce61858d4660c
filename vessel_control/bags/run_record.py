"""
The rows of a closed-loop run keyed by stamp, assembled into a core result.

Filled from the run's topics while it runs (:class:`~vessel_control.nodes.recorder.
ScenarioRecorder`) or from its bag afterwards (:mod:`vessel_control.commands.analyze`); both
assemble the same :class:`~vessel_control.core.loop.sampled.SimulationResult` from the same
values, so metrics computed live and from the bag agree exactly. numpy only.
"""

from array import array
from bisect import bisect_left

import numpy as np

from vessel_control.core.loop.sampled import SimulationResult
from vessel_control.core.reference.grid import unwrap_yaw_sequence
from vessel_control.core.vessel.model import rotation

__all__ = ["LATE_START_TOLERANCE_NS", "RunRecord", "StampedTable", "late_start"]

#: How much later than the reference a bag's odometry may begin without a warning (ns), or
#: two control steps if longer: a plant whose first step comes a little after the
#: generator's first tick (a realtime run) is no news.
LATE_START_TOLERANCE_NS = 100_000_000


class StampedTable:
    """
    Rows of ``width`` floats by integer stamp (ns), kept sorted and compact.

    8 bytes per number and per stamp, so a long run's history costs a few tens of bytes
    per row (a dict of numpy arrays costs about 250). A stamp given twice keeps the last
    row, as a dict would.
    """

    def __init__(self, width):
        self.width = width
        self._stamps = array("q")
        self._values = array("d")

    def __len__(self):
        return len(self._stamps)

    def _find(self, stamp):
        index = bisect_left(self._stamps, stamp)
        return index, index < len(self._stamps) and self._stamps[index] == stamp

    def __setitem__(self, stamp, values):
        values = values.tolist() if isinstance(values, np.ndarray) else list(values)
        if len(values) != self.width:
            raise ValueError(f"a row has {self.width} values, got {len(values)}")
        stamp = int(stamp)
        if not self._stamps or stamp > self._stamps[-1]:    # the usual case: in order
            self._stamps.append(stamp)
            self._values.extend(values)
            return
        index, found = self._find(stamp)
        w = self.width
        if found:
            self._values[index * w:(index + 1) * w] = array("d", values)
        else:
            self._stamps.insert(index, stamp)
            self._values[index * w:index * w] = array("d", values)

    def __contains__(self, stamp):
        return self._find(int(stamp))[1]

    def __getitem__(self, stamp):
        index, found = self._find(int(stamp))
        if not found:
            raise KeyError(stamp)
        return np.array(self._values[index * self.width:(index + 1) * self.width])

    def stamps(self):
        """All stamps, sorted, as an int64 array."""
        return np.array(self._stamps, dtype=np.int64)

    def _matrix(self):
        return np.array(self._values, dtype=float).reshape(-1, self.width)

    def rows(self, stamps):
        """Return the rows of exactly these stamps, (N, width); KeyError if one is missing."""
        keys = self.stamps()
        stamps = np.asarray(stamps, dtype=np.int64)
        index = np.searchsorted(keys, stamps)
        bad = (index >= len(keys)) | (keys[np.minimum(index, len(keys) - 1)] != stamps)
        if len(keys) == 0 or np.any(bad):
            raise KeyError(int(stamps[np.argmax(bad)]) if len(keys) else int(stamps[0]))
        return self._matrix()[index]

    def latest_rows(self, stamps):
        """For each stamp, the row at or before it, (N, width), and which stamps had one."""
        keys = self.stamps()
        index = np.searchsorted(keys, np.asarray(stamps, dtype=np.int64), side="right") - 1
        found = index >= 0
        return self._matrix()[np.maximum(index, 0)] if len(keys) else \
            np.zeros((len(index), self.width)), found


class RunRecord:
    """
    Odometry, commands, applied disturbance and controller internals by stamp (ns).

    Parameters
    ----------
    internal_names : iterable of str
        The internals the controller publishes (``z`` and ``k_hat`` only for law O).

    """

    def __init__(self, internal_names):
        self.odometry = StampedTable(6)      # [x, y, psi, u, v, r]
        self.commands = StampedTable(3)      # [X, Y, N]
        self.applied = StampedTable(3)       # body-frame d_E
        self.internals = {name: StampedTable(3) for name in internal_names}

    def add_odometry(self, stamp, eta, nu):
        self.odometry[stamp] = [*eta, *nu]

    def add_command(self, stamp, tau):
        self.commands[stamp] = tau

    def add_applied(self, stamp, disturbance):
        self.applied[stamp] = disturbance

    def add_internal(self, name, stamp, values):
        self.internals[name][stamp] = values

    def has_step(self, stamp, with_state=False):
        """
        Return whether the command and every internal of the step stamped ``stamp`` arrived.

        With ``with_state``, also whether the odometry and applied disturbance of that stamp
        arrived.
        """
        if with_state and not (stamp in self.odometry and stamp in self.applied):
            return False
        return stamp in self.commands and all(stamp in table for table in self.internals.values())

    def from_first_complete(self, stamps):
        """
        Drop the leading ``stamps`` that have no odometry at or before them.

        Likewise for the applied disturbance, when one was recorded at all: a recording
        that started after the run did (a recorder that came up late, a real vessel's
        bag) begins at its first complete step.
        """
        if not stamps:
            return stamps
        _, complete = self.odometry.latest_rows(stamps)
        if len(self.applied):
            complete = complete & self.applied.latest_rows(stamps)[1]
        first = int(np.argmax(complete)) if np.any(complete) else len(stamps)
        return stamps[first:]

    def command_stamps(self):
        """Stamps (ns) of the recorded commands, sorted."""
        return self.commands.stamps().tolist()

    def result(self, stamps, origin_ns, rate_hz=np.nan, label="", same_stamp=False):
        """
        Build a :class:`SimulationResult` with one row per control step ``stamps`` (ns).

        Each row takes the command and internals of its stamp, and the odometry and
        applied disturbance of the same stamp (``same_stamp``, lockstep) or the latest at
        or before it (realtime, where the controller steps on its own clock).
        ``t`` is counted from ``origin_ns``. Yaw columns are unwrapped along the rows;
        ``eta_d_dot = R(psi) nu - e_dot``.

        Raises
        ------
        ValueError
            If a row has no command, internal or odometry.

        """
        stamps = [int(s) for s in stamps]
        missing = [s for s in stamps if not self.has_step(s, with_state=same_stamp)]
        if missing:
            raise ValueError(f"{len(missing)} control steps were not fully recorded, the first "
                             f"at t = {(missing[0] - origin_ns) * 1e-9:.3f} s")
        n = len(stamps)
        state, found = self.odometry.latest_rows(stamps)
        if not np.all(found):
            first = stamps[int(np.argmin(found))]
            raise ValueError(f"no odometry at or before t = {(first - origin_ns) * 1e-9:.3f} s")
        rows = {name: self.internals[name].rows(stamps) if name in self.internals
                else np.zeros((n, 3)) for name in ("e", "e_dot", "s", "eta_d", "z", "k_hat")}
        eta, nu = state[:, 0:3].copy(), state[:, 3:6].copy()
        eta[:, 2] = unwrap_yaw_sequence(eta[:, 2])
        eta_d = rows["eta_d"].copy()
        eta_d[:, 2] = unwrap_yaw_sequence(eta_d[:, 2])
        eta_dot = np.array([rotation(eta[k, 2]) @ nu[k] for k in range(n)])
        if len(self.applied):
            disturbance, found = self.applied.latest_rows(stamps)
            if not np.all(found):
                first = stamps[int(np.argmin(found))]
                raise ValueError(f"no applied disturbance at or before t = "
                                 f"{(first - origin_ns) * 1e-9:.3f} s")
        else:
            disturbance = np.zeros((n, 3))
        return SimulationResult(
            t=(np.array(stamps, dtype=np.int64) - origin_ns) / 1e9, eta=eta, nu=nu,
            eta_d=eta_d, eta_d_dot=eta_dot - rows["e_dot"], e=rows["e"], e_dot=rows["e_dot"],
            s=rows["s"], z=rows["z"], k_hat=rows["k_hat"], tau=self.commands.rows(stamps),
            disturbance=disturbance, label=label, rate_hz=rate_hz)


def late_start(odometry_ns, rows_ns, reference_ns):
    """
    Say whether a bag's odometry begins after its reference did, or return None.

    Parameters
    ----------
    odometry_ns : array of int
        The stamps of the bag's odometry (ns), sorted.
    rows_ns : list of int
        The stamps of the run's rows (ns), sorted.
    reference_ns : int or None
        When the reference started (ns); None when the bag cannot tell.

    Returns
    -------
    str or None
        The warning, with times counted from the reference's start, or None when the
        odometry begins within two control steps (and at least
        :data:`LATE_START_TOLERANCE_NS`) of the reference.

    """
    if reference_ns is None or len(odometry_ns) == 0 or not rows_ns:
        return None
    step = int(np.median(np.diff(rows_ns))) if len(rows_ns) > 1 else 0
    first = int(odometry_ns[0]) - int(reference_ns)
    if first <= max(LATE_START_TOLERANCE_NS, 2 * step):
        return None
    missed = int(rows_ns[0]) - int(reference_ns)
    return (f"the bag's first odometry is at {first * 1e-9:.2f} s, after the reference starts "
            f"(0.00 s): settling and I miss the first {missed * 1e-9:.2f} s")
