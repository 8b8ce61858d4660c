"""The rows of a closed-loop run keyed by stamp, assembled into a core result.

Filled from the run's topics while it runs (:class:`~vessel_control.nodes.recorder.
ScenarioRecorder`) or from its bag afterwards (:mod:`vessel_control.analysis`); both
assemble the same :class:`~vessel_control.simulation.SimulationResult` from the same
values, so metrics computed live and from the bag agree exactly. numpy only.
"""

import numpy as np

from vessel_control.model import rotation
from vessel_control.reference import unwrap_yaw_sequence
from vessel_control.simulation import SimulationResult



class RunRecord:
    """Odometry, commands, applied disturbance and controller internals by stamp (ns).

    Parameters
    ----------
    internal_names : iterable of str
        The internals the controller publishes (``z`` and ``k_hat`` only for law O).
    """

    def __init__(self, internal_names):
        self.odometry = {}       # stamp -> [x, y, psi, u, v, r]
        self.commands = {}       # stamp -> [X, Y, N]
        self.applied = {}        # stamp -> body-frame d_E
        self.internals = {name: {} for name in internal_names}

    def add_odometry(self, stamp, eta, nu):
        self.odometry[int(stamp)] = np.concatenate([eta, nu])

    def add_command(self, stamp, tau):
        self.commands[int(stamp)] = np.asarray(tau, dtype=float)

    def add_applied(self, stamp, disturbance):
        self.applied[int(stamp)] = np.asarray(disturbance, dtype=float)

    def add_internal(self, name, stamp, values):
        self.internals[name][int(stamp)] = np.asarray(values, dtype=float)

    def has_step(self, stamp, with_state=False):
        """Whether the command and every internal of the step stamped ``stamp`` arrived,
        and with ``with_state`` also the odometry and applied disturbance of that stamp."""
        if with_state and not (stamp in self.odometry and stamp in self.applied):
            return False
        return stamp in self.commands and all(stamp in table for table in self.internals.values())

    def command_stamps(self):
        """Stamps (ns) of the recorded commands, sorted."""
        return sorted(self.commands)

    def result(self, stamps, origin_ns, rate_hz=np.nan, label="", same_stamp=False):
        """A :class:`SimulationResult` with one row per control step ``stamps`` (ns).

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
        odom_stamps = np.array(sorted(self.odometry), dtype=np.int64)
        applied_stamps = np.array(sorted(self.applied), dtype=np.int64)

        def latest(table, keys, stamp, what):
            index = int(np.searchsorted(keys, stamp, side="right")) - 1
            if index < 0:
                raise ValueError(f"no {what} at or before t = {(stamp - origin_ns) * 1e-9:.3f} s")
            return table[int(keys[index])]

        n = len(stamps)
        state = np.array([latest(self.odometry, odom_stamps, s, "odometry") for s in stamps])
        rows = {name: np.array([self.internals[name][s] for s in stamps])
                if name in self.internals else np.zeros((n, 3))
                for name in ("e", "e_dot", "s", "eta_d", "z", "k_hat")}
        eta, nu = state[:, 0:3].copy(), state[:, 3:6].copy()
        eta[:, 2] = unwrap_yaw_sequence(eta[:, 2])
        eta_d = rows["eta_d"].copy()
        eta_d[:, 2] = unwrap_yaw_sequence(eta_d[:, 2])
        eta_dot = np.array([rotation(eta[k, 2]) @ nu[k] for k in range(n)])
        disturbance = (np.array([latest(self.applied, applied_stamps, s, "applied disturbance")
                                 for s in stamps]) if len(applied_stamps) else np.zeros((n, 3)))
        return SimulationResult(
            t=(np.array(stamps, dtype=np.int64) - origin_ns) / 1e9, eta=eta, nu=nu,
            eta_d=eta_d, eta_d_dot=eta_dot - rows["e_dot"], e=rows["e"], e_dot=rows["e_dot"],
            s=rows["s"], z=rows["z"], k_hat=rows["k_hat"],
            tau=np.array([self.commands[s] for s in stamps]), disturbance=disturbance,
            label=label, rate_hz=rate_hz)
