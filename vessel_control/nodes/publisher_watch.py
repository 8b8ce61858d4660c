"""
The graph watch behind ``multiple_publishers``: more than one publisher on a topic.

:class:`PublisherWatch` looks at the graph every :data:`PUBLISHER_CHECK_PERIOD` seconds
(steady clock) for the publishers of the topics a node watches, hands their node names
to the core's :class:`~vessel_control.core.safety.single_publisher.SinglePublisherGuard`, logs what
changed naming the nodes, and reports a ``<node>: publishers`` status on ``/diagnostics``
(WARN, or ERROR while refusing) as long as a topic has several, and OK once when it is
over. The node asks :attr:`PublisherWatch.blocked` before it acts.

:class:`LivelinessWatch` learns sooner that a topic's publisher died: the graph keeps a
SIGKILLed node for the DDS participant lease (20 s in Fast DDS), whereas a subscription
that requests a liveliness lease hears within it that a publisher offering one (the
package's odometry and command publishers, :func:`~vessel_control.nodes.qos.
offering_liveliness`) is gone. The core's :class:`~vessel_control.core.safety.liveliness.
PeerLiveliness` reads its events.
"""

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks

from vessel_control.core.safety.liveliness import PeerLiveliness
from vessel_control.core.safety.single_publisher import SinglePublisherGuard
from vessel_control.nodes.diagnostics import DIAGNOSTIC_LEVELS
from vessel_control.nodes.qos import LIVELINESS_LEASE, LIVELINESS_WATCH, QUIET_PUBLISHER

__all__ = ["LivelinessWatch", "PUBLISHER_CHECK_PERIOD", "PublisherWatch"]

#: Seconds (steady clock) between looks at the graph.
PUBLISHER_CHECK_PERIOD = 0.5
#: The node parameter that says whether to refuse (params.schema.MULTIPLE_PUBLISHERS_SPEC).
_PARAMETER = "multiple_publishers"


def _node_name(info):
    """Return the fully qualified node name of a publisher's ``TopicEndpointInfo``."""
    if info.node_name == "_NODE_NAME_UNKNOWN_":
        return "(a node not discovered yet)"      # its participant is known, not its nodes
    return f"{info.node_namespace.rstrip('/')}/{info.node_name}"


class PublisherWatch:
    """
    Watch ``topics`` of ``node`` for more than one publisher each.

    Parameters
    ----------
    node : rclpy.node.Node
        With the ``multiple_publishers`` parameter (``warn`` or ``refuse``), read at
        every look so that it may change while running.
    topics : sequence of str
        Topic names as the node uses them (relative names are resolved).
    what : str
        What refusing means for the node (``"zero thrust"``), for the messages.
    on_change : callable, optional
        Called with :attr:`blocked` whenever it changes.

    """

    def __init__(self, node, topics, what, on_change=None):
        self._node = node
        self._names = {topic: node.resolve_topic_name(topic) for topic in topics}
        self._guard = SinglePublisherGuard(topics, node.get_parameter(_PARAMETER).value, what)
        self._on_change = on_change
        self._pub = node.create_publisher(DiagnosticArray, "/diagnostics", 10,
                                          event_callbacks=QUIET_PUBLISHER)
        node.create_timer(PUBLISHER_CHECK_PERIOD, self.check,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    @property
    def blocked(self):
        """Return whether the node must refuse to act (several publishers, ``refuse``)."""
        return self._guard.blocked

    @property
    def guard(self):
        """Return the core's :class:`SinglePublisherGuard`."""
        return self._guard

    def check(self):
        """Look at the graph now; log, report and tell the node what changed."""
        node, guard = self._node, self._guard
        was = guard.blocked
        guard.action = node.get_parameter(_PARAMETER).value
        changed = False
        for topic, name in self._names.items():
            names = [_node_name(info) for info in node.get_publishers_info_by_topic(name)]
            said = guard.update(topic, names)
            if said is not None:
                changed = True
                level, text = said
                # Two calls: rclpy keys a log call's severity to the line it is on.
                if level == "warn":
                    node.get_logger().warning(text)
                else:
                    node.get_logger().info(text)
        if guard.conflicts or changed or (was != guard.blocked):
            self._publish()
        if was != guard.blocked and self._on_change is not None:
            self._on_change(guard.blocked)

    def _publish(self):
        node = self._node
        level, message = self._guard.status()
        status = DiagnosticStatus(
            level=DIAGNOSTIC_LEVELS[level],
            name=f"{node.get_fully_qualified_name().lstrip('/')}: publishers",
            message=message, hardware_id=node.get_name(),
            values=[KeyValue(key=k, value=v) for k, v in self._guard.values().items()])
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = node.get_clock().now().to_msg()
        self._pub.publish(msg)


class LivelinessWatch:
    """
    Watch ``topic`` of ``node`` for its last live publisher going (and one coming back).

    A subscription of its own (:data:`~vessel_control.nodes.qos.LIVELINESS_WATCH`, raw,
    its messages dropped) whose liveliness events the core's :class:`PeerLiveliness`
    reads; each change is logged (a warning when lost) and handed to ``on_change``.

    Parameters
    ----------
    node : rclpy.node.Node
        The node.
    topic : str
        The topic (as the node uses it) and its message type ``msg_type``.
    msg_type : type
        The topic's message type.
    role : str
        What the publisher is to the node (``"odometry publisher"``), for the messages.
    then : str
        What the node does when it is lost (``"zero thrust"``), for the warning.
    on_change : callable
        Called with ``("lost" | "back" | "alive", text)`` (see :meth:`PeerLiveliness.
        update`).

    """

    def __init__(self, node, topic, msg_type, role, then, on_change):
        self._node, self._then, self._on_change = node, then, on_change
        self.peer = PeerLiveliness(node.resolve_topic_name(topic), role, LIVELINESS_LEASE)
        events = SubscriptionEventCallbacks(liveliness=self._on_event,
                                            use_default_callbacks=False)
        self.subscription = node.create_subscription(msg_type, topic, _drop, LIVELINESS_WATCH,
                                                     raw=True, event_callbacks=events)

    def _on_event(self, event):
        said = self.peer.update(event.alive_count, event.not_alive_count,
                                event.alive_count_change, event.not_alive_count_change)
        if said is None:
            return
        # Two calls: rclpy keys a log call's severity to the line it is on.
        if said[0] == "lost":
            self._node.get_logger().warning(f"{said[1]}: {self._then}")
        else:
            self._node.get_logger().info(said[1])
        self._on_change(*said)


def _drop(_data):
    """Drop a message: the watch only wants the subscription's events."""
