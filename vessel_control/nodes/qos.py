"""The QoS and event callbacks the package's publishers and subscriptions share."""

import copy

from rclpy.duration import Duration
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.qos import DurabilityPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

__all__ = ["LATCHED", "LIVELINESS_LEASE", "LIVELINESS_WATCH", "QUIET_PUBLISHER",
           "QUIET_SUBSCRIPTION", "offering_liveliness"]

#: QoS of the reference topics: late subscribers get the latest message.
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: Event callbacks of the nodes' own publishers and subscriptions: none. rclpy's default
#: ones (a warning on an incompatible QoS offer) add a waitable per entity that a
#: SingleThreadedExecutor scans on every wait (its cost is in docs/executors.md), and the
#: topics' QoS is the package's own.
QUIET_PUBLISHER = PublisherEventCallbacks(use_default_callbacks=False)
QUIET_SUBSCRIPTION = SubscriptionEventCallbacks(use_default_callbacks=False)

#: Liveliness lease (s) of the loop's odometry and command publishers, and of the
#: subscriptions that watch them: a peer that stops asserting its liveliness (its process
#: killed) is declared gone by its subscribers this long after its last sign, where the
#: graph keeps it for the DDS participant lease (20 s in Fast DDS). Asserted by the
#: middleware's own thread (AUTOMATIC), not by the node's executor.
LIVELINESS_LEASE = 0.5
#: QoS of a subscription that only watches a topic's publishers for liveliness: best
#: effort and volatile (matching any of them) and the lease. A publisher offering no lease
#: (rclpy's default, infinite) does not match it, and so is not watched.
LIVELINESS_WATCH = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT,
                              liveliness=LivelinessPolicy.AUTOMATIC,
                              liveliness_lease_duration=Duration(seconds=LIVELINESS_LEASE))


def offering_liveliness(qos):
    """
    Return ``qos`` (a QoSProfile or a depth) offering AUTOMATIC liveliness with the lease.

    Every subscription matches it (a subscription requests an infinite lease by default),
    and a :data:`LIVELINESS_WATCH` one learns of its loss within :data:`LIVELINESS_LEASE`.
    """
    profile = QoSProfile(depth=qos) if isinstance(qos, int) else copy.copy(qos)
    profile.liveliness = LivelinessPolicy.AUTOMATIC
    profile.liveliness_lease_duration = Duration(seconds=LIVELINESS_LEASE)
    return profile
