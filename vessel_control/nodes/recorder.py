"""
A node that records a closed-loop run from its topics, for ``vessel_control run``.

It subscribes to the plant's odometry and applied disturbance, the command and the
controller's internals (one ``sensor_msgs/JointState`` a step), and keeps every value by stamp in a
:class:`~vessel_control.bags.run_record.RunRecord`, which assembles the rows of a core
:class:`~vessel_control.core.loop.sampled.SimulationResult`, one per control step.
"""

from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.task import Future
from sensor_msgs.msg import JointState

from vessel_control.bags.run_record import RunRecord
from vessel_control.messages.cdr import joint_state_from_cdr, odometry_from_cdr, wrench_from_cdr
from vessel_control.messages.read import (internal_field_names, internals_from_fields,
                                          odometry_fields_to_state)
from vessel_control.nodes.qos import QUIET_SUBSCRIPTION

__all__ = ["RECORD_QOS", "ScenarioRecorder"]

#: Deep enough that a burst of messages in realtime mode is not lost.
RECORD_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


class ScenarioRecorder(Node):
    """
    Records odometry, commands, disturbance and controller internals by stamp.

    Parameters
    ----------
    internal_names : sequence of str
        The controller's internals (``e``, ``e_dot``, ``s``, ``eta_d`` and, for
        controller O, ``z`` and ``k_hat``).
    internals_topic : str
        Where the controller publishes them (``/adaptive_controller/internals``).
    subscribe : bool
        Subscribe to the topics. ``False`` where another node already takes every
        message's bytes (a :class:`~vessel_control.nodes.bag_recorder.BagRecorder` of the
        same run): that node hands them to :meth:`handlers` instead, one delivery per
        message fewer, and the rows come from the very bytes of the bag.

    """

    def __init__(self, internal_names, internals_topic, subscribe=True, **kwargs):
        super().__init__("scenario_recorder", **kwargs)
        self.record = RunRecord(internal_names)
        record = self.record
        self._target = None
        self._done = None
        self._on_done = None
        check = self._check

        # Every message is read from its serialized bytes (raw subscriptions):
        # the same values, in a fraction of the time rclpy's conversion takes.
        def add_odometry(data):
            stamp, _, _, position, orientation, linear, angular = odometry_from_cdr(data)
            record.add_odometry(*odometry_fields_to_state(
                stamp, position[0:2], orientation, (linear[0], linear[1], angular[2])))
            check(stamp)

        def add_command(data):
            stamp, _, force, torque = wrench_from_cdr(data)
            record.add_command(stamp, (force[0], force[1], torque[2]))
            check(stamp)

        def add_applied(data):
            stamp, _, force, torque = wrench_from_cdr(data)
            record.add_applied(stamp, (force[0], force[1], torque[2]))
            check(stamp)

        names_cache = {}
        expected = internal_field_names(internal_names)

        def add_internals(data):
            stamp, _, fields, position = joint_state_from_cdr(data, names_cache)
            if fields == expected:     # the usual case: the split is known
                position = position.tolist()
                values = {name: position[3 * k:3 * k + 3]
                          for k, name in enumerate(internal_names)}
            else:
                stamp, values = internals_from_fields(stamp, fields, position)
            for name, value in values.items():
                record.add_internal(name, stamp, value)
            check(stamp)

        # odom/truth: the plant's true state when its odometry goes over an impaired link;
        # the odometry that does get through carries the same values for its stamp.
        subscriptions = [(Odometry, "odom", add_odometry),
                         (Odometry, "odom/truth", add_odometry),
                         (WrenchStamped, "cmd_wrench", add_command),
                         (WrenchStamped, "disturbance/applied", add_applied),
                         (JointState, internals_topic, add_internals)]
        self._handlers = {self.resolve_topic_name(topic): (msg_type, callback)
                          for msg_type, topic, callback in subscriptions}
        if subscribe:
            # The topics are the run's own, with matching QoS: no QoS event handlers,
            # which would only add to the executor's work on every wait.
            for topic, (msg_type, callback) in self._handlers.items():
                self.create_subscription(msg_type, topic, callback, RECORD_QOS, raw=True,
                                         event_callbacks=QUIET_SUBSCRIPTION)

    def handlers(self):
        """Return ``{fully qualified topic: callback(bytes)}`` of the recorded topics."""
        return {topic: callback for topic, (_, callback) in self._handlers.items()}

    def _check(self, stamp):
        if stamp == self._target and self._complete(stamp):
            self._target = None
            self._done.set_result(stamp)
            if self._on_done is not None:
                self._on_done()

    def step_recorded(self, stamp, on_done=None, state_only=False):
        """
        Return a Future done once the step ``stamp`` is recorded, state included.

        An executor's ``spin_until_future_complete`` then runs the loop without coming
        back to Python after every message. ``on_done()``, if given, is called right
        after the Future is done (in the same callback). With ``state_only``, the plant's
        state of that instant is enough (over an impaired link, the controller may never
        see it).
        """
        self._done = Future()
        self._on_done = on_done
        self._complete = (lambda s: s in self.record.odometry) if state_only else \
            (lambda s: self.record.has_step(s, with_state=True))
        if self._complete(stamp):
            self._done.set_result(stamp)
            if on_done is not None:
                on_done()
        else:
            self._target = int(stamp)
        return self._done

    def has_step(self, stamp, with_state=False):
        """See :meth:`RunRecord.has_step`."""
        return self.record.has_step(stamp, with_state)

    def command_stamps(self):
        """See :meth:`RunRecord.command_stamps`."""
        return self.record.command_stamps()

    def result(self, stamps, origin_ns, rate_hz=float("nan"), label="", same_stamp=False):
        """See :meth:`RunRecord.result`."""
        return self.record.result(stamps, origin_ns, rate_hz, label, same_stamp)
