"""A node that records a closed-loop run from its topics, for ``vessel_control run``.

It subscribes to the plant's odometry and applied disturbance, the command and the
controller's internals, keeps every message by stamp, and assembles the rows of a core
:class:`~vessel_control.simulation.SimulationResult`, one per control step.
"""

import numpy as np
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from vessel_control.model import rotation
from vessel_control.nodes.conversions import (odometry_to_state, stamp_to_ns,
                                              vector3_to_array, wrench_to_vector)
from vessel_control.reference import unwrap_yaw_sequence
from vessel_control.simulation import SimulationResult

#: Deep enough that a burst of messages in realtime mode is not lost.
RECORD_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


class ScenarioRecorder(Node):
    """Records odometry, commands, disturbance and controller internals by stamp.

    Parameters
    ----------
    internal_topics : dict
        ``{name: topic}`` of the controller's internals (``e``, ``e_dot``, ``s``,
        ``eta_d`` and, for controller O, ``z`` and ``k_hat``).
    """

    def __init__(self, internal_topics, **kwargs):
        super().__init__("scenario_recorder", **kwargs)
        self.odometry = {}
        self.commands = {}
        self.applied = {}
        self.internals = {name: {} for name in internal_topics}
        subscriptions = [(Odometry, "odom", self._on_odometry),
                         (WrenchStamped, "cmd_wrench", self._store_wrench(self.commands)),
                         (WrenchStamped, "disturbance/applied", self._store_wrench(self.applied))]
        subscriptions += [(Vector3Stamped, topic, self._store_vector(name))
                          for name, topic in internal_topics.items()]
        # The topics are the run's own, with matching QoS: no QoS event handlers, which
        # would only add to the executor's work on every wait.
        quiet = SubscriptionEventCallbacks(use_default_callbacks=False)
        for msg_type, topic, callback in subscriptions:
            self.create_subscription(msg_type, topic, callback, RECORD_QOS,
                                     event_callbacks=quiet)

    def _on_odometry(self, msg):
        stamp, eta, nu = odometry_to_state(msg)
        self.odometry[stamp] = np.concatenate([eta, nu])

    @staticmethod
    def _store_wrench(table):
        def callback(msg):
            table[stamp_to_ns(msg.header.stamp)] = wrench_to_vector(msg)[0]
        return callback

    def _store_vector(self, name):
        table = self.internals[name]

        def callback(msg):
            table[stamp_to_ns(msg.header.stamp)] = vector3_to_array(msg.vector)
        return callback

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
