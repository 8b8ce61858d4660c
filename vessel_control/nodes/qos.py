"""The QoS and event callbacks the package's publishers and subscriptions share."""

from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

__all__ = ["LATCHED", "QUIET_PUBLISHER", "QUIET_SUBSCRIPTION"]

#: QoS of the reference topics: late subscribers get the latest message.
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: Event callbacks of the nodes' own publishers and subscriptions: none. rclpy's default
#: ones (a warning on an incompatible QoS offer) add a waitable per entity that a
#: SingleThreadedExecutor scans on every wait (its cost is in docs/executors.md), and the
#: topics' QoS is the package's own.
QUIET_PUBLISHER = PublisherEventCallbacks(use_default_callbacks=False)
QUIET_SUBSCRIPTION = SubscriptionEventCallbacks(use_default_callbacks=False)
