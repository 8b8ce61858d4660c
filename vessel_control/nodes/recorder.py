"""
A node that records a closed-loop run from its topics, for ``vessel_control run``.

It subscribes to the plant's odometry and applied disturbance, the command and the
controller's internals, and keeps every value by stamp in a
:class:`~vessel_control.bags.run_record.RunRecord`, which assembles the rows of a core
:class:`~vessel_control.core.simulation.SimulationResult`, one per control step.
"""

from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from vessel_control.bags.run_record import RunRecord
from vessel_control.messages.read import (odometry_to_state, stamp_to_ns, vector3_to_array,
                                          wrench_to_vector)

__all__ = ["RECORD_QOS", "ScenarioRecorder"]

#: Deep enough that a burst of messages in realtime mode is not lost.
RECORD_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


class ScenarioRecorder(Node):
    """
    Records odometry, commands, disturbance and controller internals by stamp.

    Parameters
    ----------
    internal_topics : dict
        ``{name: topic}`` of the controller's internals (``e``, ``e_dot``, ``s``,
        ``eta_d`` and, for controller O, ``z`` and ``k_hat``).

    """

    def __init__(self, internal_topics, **kwargs):
        super().__init__("scenario_recorder", **kwargs)
        self.record = RunRecord(internal_topics)
        record = self.record
        subscriptions = [
            (Odometry, "odom", lambda m: record.add_odometry(*odometry_to_state(m))),
            (WrenchStamped, "cmd_wrench", lambda m: record.add_command(
                stamp_to_ns(m.header.stamp), wrench_to_vector(m)[0])),
            (WrenchStamped, "disturbance/applied", lambda m: record.add_applied(
                stamp_to_ns(m.header.stamp), wrench_to_vector(m)[0]))]
        subscriptions += [
            (Vector3Stamped, topic, lambda m, name=name: record.add_internal(
                name, stamp_to_ns(m.header.stamp), vector3_to_array(m.vector)))
            for name, topic in internal_topics.items()]
        # The topics are the run's own, with matching QoS: no QoS event handlers, which
        # would only add to the executor's work on every wait.
        quiet = SubscriptionEventCallbacks(use_default_callbacks=False)
        for msg_type, topic, callback in subscriptions:
            self.create_subscription(msg_type, topic, callback, RECORD_QOS,
                                     event_callbacks=quiet)

    def has_step(self, stamp, with_state=False):
        """See :meth:`RunRecord.has_step`."""
        return self.record.has_step(stamp, with_state)

    def command_stamps(self):
        """See :meth:`RunRecord.command_stamps`."""
        return self.record.command_stamps()

    def result(self, stamps, origin_ns, rate_hz=float("nan"), label="", same_stamp=False):
        """See :meth:`RunRecord.result`."""
        return self.record.result(stamps, origin_ns, rate_hz, label, same_stamp)
