"""
Subscriptions that no executor serves: what they hold is taken when the owner asks.

The live view's nodes must never slow the control loop. A subscription on a spun node
wakes its executor for every message and runs Python for it; a :class:`TopicTap`'s
subscriptions belong to a node of their own that is never spun, so the middleware only
keeps each topic's last ``depth`` messages (older ones dropped, KEEP_LAST) until the
owner's timer takes them. The owner's cost is then bounded by its own rate, whatever the
topics' rates.
"""

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from vessel_control.nodes.qos import QUIET_SUBSCRIPTION

__all__ = ["TopicTap", "tap_qos"]


def tap_qos(depth, latched=False):
    """
    Return the QoS of a tap's subscription, keeping the last ``depth`` messages.

    Best effort (a viewer asks no resends of the loop's publishers), or reliable and
    transient local for a latched topic (its last message, however late the tap).
    """
    if latched:
        return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)
    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.BEST_EFFORT)


class TopicTap:
    """
    Topics subscribed on a node that is never spun, taken by :meth:`take` or :meth:`latest`.

    Parameters
    ----------
    owner : rclpy.node.Node
        The node whose names and remappings the topics follow (resolved by it) and
        whose context the tap shares.
    name : str
        The tap's own node name (in the owner's namespace).

    """

    def __init__(self, owner, name):
        self._owner = owner
        # Global arguments (a --remap of the node's name) are the owner's: the topics
        # are resolved by the owner, and the tap keeps the name it is given.
        self.node = Node(name, namespace=owner.get_namespace(), context=owner.context,
                         use_global_arguments=False, start_parameter_services=False,
                         enable_rosout=False)
        self._subscriptions = {}

    def subscribe(self, topic, msg_class, qos, raw=True):
        """Subscribe to ``topic`` (as the owner resolves it); return its full name."""
        name = self._owner.resolve_topic_name(topic)
        if name not in self._subscriptions:
            self._subscriptions[name] = self.node.create_subscription(
                msg_class, name, _never_called, qos, raw=raw,
                event_callbacks=QUIET_SUBSCRIPTION)
        return name

    def unsubscribe(self, name):
        """Drop the subscription of ``name`` (a full name), if any."""
        subscription = self._subscriptions.pop(name, None)
        if subscription is not None:
            self.node.destroy_subscription(subscription)

    def __contains__(self, name):
        return name in self._subscriptions

    def take(self, name, limit=None):
        """Return the messages ``name`` holds, oldest first (at most ``limit``)."""
        subscription = self._subscriptions[self._owner.resolve_topic_name(name)]
        taken = []
        with subscription.handle:
            while limit is None or len(taken) < limit:
                # What rclpy's executors call for a subscription that has data.
                message = subscription.handle.take_message(subscription.msg_type,
                                                           subscription.raw)
                if message is None:
                    break
                taken.append(message[0])
        return taken

    def latest(self, name):
        """Return the newest message ``name`` holds (the others are dropped), or None."""
        taken = self.take(name)
        return taken[-1] if taken else None

    def close(self):
        """Destroy the tap's node and its subscriptions."""
        self._subscriptions.clear()
        self.node.destroy_node()


def _never_called(message):
    """Do nothing: a tap's subscriptions are never spun (their messages are taken)."""
