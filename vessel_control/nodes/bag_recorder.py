"""
``bag_recorder``: record topics to a rosbag2 bag (MCAP or sqlite3) with rosbags.

Each message is stored as received (serialized CDR, no decoding) and stamped with
the time it arrived on this node's clock, the simulated time when ``use_sim_time``
is set. Topics are given by name in ``topics``; the type of each is looked up on
the graph when a publisher appears (checked every ``discovery_period``), or given
up front as ``name:pkg/msg/Type`` so that not even the first message is missed.
The subscription's reliability and durability follow the publishers' (reliable
and transient-local when every publisher offers it), as ``ros2 bag record`` does.
``/parameter_events`` is recorded by default, so every node's parameters, as
declared and as changed, are in the bag.

A full disk never stops the node: a write that fails stops the recording (an error in the
log says how many messages were recorded, how many lost and that ``vessel_control
recover`` repairs the bag), and every later message is counted as lost. Below
``min_free_space_mb`` of free space the bag is closed cleanly first, index and metadata
included. Either way the executable exits with status 4 (``RECORDING_INCOMPLETE_STATUS``)
when it is stopped.

Stopped by SIGINT or SIGTERM, it first takes what the middleware still holds for it (a
backlog after a burst, on a busy machine), until nothing comes for 100 ms or
``DRAIN_TIMEOUT`` (2 s) has passed, then closes the bag. Stopped alone while its
publishers go on, it records for those 2 s more.

Run: ``ros2 run vessel_control bag_recorder --ros-args -p output:=run1 -p topics:=[...]``.
"""

import importlib
import math
import time

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from vessel_control.bags.rosbag import (BagWriter, qos_profile, RECORDING_INCOMPLETE_STATUS,
                                        STORAGES)
from vessel_control.core.errors import ParameterError
from vessel_control.nodes.stop_deadline import STOP_DEADLINE

__all__ = ["BagRecorder", "DEFAULT_MIN_FREE_MB", "DRAIN_TIMEOUT", "main",
           "message_class", "parse_topic_spec"]

#: Free space (MiB) below which the recorder closes its bag, by default.
DEFAULT_MIN_FREE_MB = 100.0
#: At most this long (wall-clock s) the stopped recorder takes the messages still queued.
DRAIN_TIMEOUT = 2.0
#: Polls of 10 ms in a row without a message that end that: 100 ms, since a recorder held
#: up (a busy machine, SIGSTOP) can take some tens of ms, once let go, before the middleware
#: hands it the backlog.
_IDLE_POLLS = 10


def message_class(msgtype):
    """Return the Python class of ``pkg/msg/Name`` (the type string of the ROS graph)."""
    try:
        package, kind, name = msgtype.split("/")
        return getattr(importlib.import_module(f"{package}.{kind}"), name)
    except (ValueError, ImportError, AttributeError) as exc:
        raise ParameterError(f"unknown message type {msgtype!r}: {exc}") from exc


def parse_topic_spec(spec):
    """``"name"`` or ``"name:pkg/msg/Type"`` -> ``(name, type or None)``."""
    name, _, msgtype = spec.partition(":")
    name = name.strip()
    if not name:
        raise ParameterError(f"topics: empty topic name in {spec!r}")
    return name, (msgtype.strip() or None)


class BagRecorder(Node):
    """Subscribe to the listed topics and write every message to a bag."""

    NODE_NAME = "bag_recorder"
    #: Stopped by a signal, it drains for up to DRAIN_TIMEOUT and then closes the bag:
    #: its deadline (vessel_control.nodes.stop_deadline) adds that to every node's.
    STOP_DEADLINE = DRAIN_TIMEOUT + STOP_DEADLINE

    def __init__(self, **kwargs):
        super().__init__(self.NODE_NAME, **kwargs)
        self.declare_parameter("output", "", ParameterDescriptor(
            description="bag folder to create (must not exist); empty: bag_<unix time>",
            read_only=True))
        self.declare_parameter("storage", "mcap", ParameterDescriptor(
            description="storage plugin: mcap or sqlite3", read_only=True))
        self.declare_parameter("topics", ["/parameter_events"], ParameterDescriptor(
            description="topics to record: name or name:pkg/msg/Type", read_only=True))
        self.declare_parameter("flush_period", 0.5, ParameterDescriptor(
            description="wall-clock seconds between flushes to disk (bounds the loss on a "
                        "kill)", read_only=True))
        self.declare_parameter("discovery_period", 0.2, ParameterDescriptor(
            description="seconds between looks at the graph for publishers of unresolved "
                        "topics", read_only=True))
        # Typed without a value (unset means none): rclpy would type an empty list default
        # as a byte array and then refuse a list of strings for it.
        self.declare_parameter("gate_topics", Parameter.Type.STRING_ARRAY, ParameterDescriptor(
            description="topics of topics subscribed to last: once every other topic given "
                        "with its type (name:pkg/msg/Type) has matched a publisher, or after "
                        "gate_timeout. Lockstep plants waiting for their odometry's "
                        "subscribers then start once the recorder hears them all; unset for "
                        "none", read_only=True))
        self.declare_parameter("gate_timeout", 30.0, ParameterDescriptor(
            description="seconds (steady) after which gate_topics are subscribed to anyway, "
                        "with a warning naming the typed topics still unmatched",
            read_only=True))
        self.declare_parameter("queue_depth", 1000, ParameterDescriptor(
            description="subscription queue depth (messages held while the writer is busy)",
            read_only=True))
        self.declare_parameter("min_free_space_mb", DEFAULT_MIN_FREE_MB, ParameterDescriptor(
            description="stop recording cleanly (bag closed, index and metadata written) when "
                        "the bag's filesystem has less free space than this (MiB), looked at "
                        "every flush_period; 0 never stops", read_only=True))

        storage = self.get_parameter("storage").value
        if storage not in STORAGES:
            raise ParameterError(f"storage must be one of {sorted(STORAGES)}, got {storage!r}")
        output = self.get_parameter("output").value or \
            f"bag_{self.get_clock().now().nanoseconds // 1_000_000_000}"
        self._depth = int(self.get_parameter("queue_depth").value)
        if self._depth < 1:
            raise ParameterError(f"queue_depth must be >= 1, got {self._depth}")
        self._wanted = {self.resolve_topic_name(name): msgtype for name, msgtype in
                        map(parse_topic_spec, self.get_parameter("topics").value)}
        # Checked before the bag is created: a refused start leaves no folder behind.
        self._gates = []
        for gate in self.get_parameter_or("gate_topics").value or ():
            resolved = self.resolve_topic_name(gate) if gate else None
            if resolved not in self._wanted:
                raise ParameterError(f"gate_topics: {gate!r} is not one of topics")
            self._gates.append(resolved)
        self._typed = [t for t, msgtype in self._wanted.items()
                       if msgtype is not None and t not in self._gates]
        gate_timeout = float(self.get_parameter("gate_timeout").value)
        if not gate_timeout >= 0.0:
            raise ParameterError(f"gate_timeout must be >= 0 (s), got {gate_timeout}")
        self._gate_deadline = time.monotonic() + gate_timeout
        min_free = float(self.get_parameter("min_free_space_mb").value)
        if not min_free >= 0.0:
            raise ParameterError(f"min_free_space_mb must be >= 0, got {min_free}")
        self.writer = BagWriter(output, storage, float(self.get_parameter("flush_period").value),
                                min_free_bytes=int(min_free * 1024 * 1024))
        self.writer.open()
        self._stop_reported = self._closed = False
        self.received = {}
        self.lost = {}
        self._listeners = {}
        self._subscriptions_by_topic = {}
        for topic, msgtype in self._wanted.items():
            if msgtype is not None and topic not in self._gates:
                self._subscribe(topic, msgtype)
        # On the steady clock: with use_sim_time the node's clock stands still until the
        # simulation's /clock moves, and a vessel that waits for this recorder never moves it.
        self._discovery = self.create_timer(
            float(self.get_parameter("discovery_period").value), self._discover,
            clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f"recording to {output} ({storage})")

    @property
    def bag_path(self):
        return self.writer.path

    def add_topic(self, topic, msgtype, reliable=True, latched=False):
        """
        Record ``topic`` of ``msgtype`` from now on, with the QoS its publishers offer.

        For topics whose publishers do not exist yet (a run being set up), so that even
        their first message is recorded; the bag stores the fully qualified name.
        """
        name = self.resolve_topic_name(topic)
        if name not in self._subscriptions_by_topic:
            self._wanted.setdefault(name, msgtype)
            self._subscribe(name, msgtype, reliable=reliable, latched=latched)

    def add_listener(self, topic, callback):
        """
        Also hand every message of ``topic`` (recorded) to ``callback(serialized bytes)``.

        After it is written to the bag, in the same callback.
        """
        self._listeners.setdefault(self.resolve_topic_name(topic), []).append(callback)

    def set_run_info(self, key, value):
        """Store a string in the bag's ``metadata.yaml`` under ``custom_data``."""
        self.writer.set_custom_data(key, value)

    def _subscribe(self, topic, msgtype, publishers=(), reliable=None, latched=None):
        if reliable is None:
            reliable = all(p.qos_profile.reliability == ReliabilityPolicy.RELIABLE
                           for p in publishers) if publishers else topic != "/clock"
        if latched is None:
            latched = bool(publishers) and all(
                p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                for p in publishers)
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=self._depth,
            reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
            durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                        else DurabilityPolicy.VOLATILE))
        self.writer.add_topic(topic, msgtype, qos_profile(reliable, latched))
        self.received[topic] = 0
        self.lost[topic] = 0
        # The middleware tells of samples it dropped before they reached this node (a
        # full queue, a best-effort gap): counted per topic and reported on close.
        events = SubscriptionEventCallbacks(
            message_lost=lambda status, t=topic: self._on_lost(t, status))
        self._subscriptions_by_topic[topic] = self.create_subscription(
            message_class(msgtype), topic, lambda data, t=topic: self._on_message(t, data), qos,
            raw=True, event_callbacks=events)

    def _discover(self):
        """Subscribe to wanted topics whose type the graph now knows; the gate topics last."""
        pending = [t for t in self._wanted if t not in self._subscriptions_by_topic]
        if not pending:
            self._discovery.cancel()
            return
        gated = [t for t in pending if t in self._gates]
        opens = bool(gated) and self._gate_opens(gated)
        for topic in gated:
            if opens and self._wanted[topic] is not None:
                self._subscribe(topic, self._wanted[topic])
                pending.remove(topic)
        known = dict(self.get_topic_names_and_types())
        for topic in pending:
            types = known.get(topic)
            if types and (topic not in self._gates or opens):
                self._subscribe(topic, types[0], self.get_publishers_info_by_topic(topic))

    def _gate_opens(self, gated):
        """Return whether the gate topics ``gated`` may be subscribed to now (``gate_topics``)."""
        unmatched = [t for t in self._typed
                     if self._subscriptions_by_topic[t].get_publisher_count() == 0]
        if not unmatched:
            return True
        if time.monotonic() < self._gate_deadline:
            return False
        self.get_logger().warning(
            f"gate_timeout: subscribing to {', '.join(gated)} though {', '.join(unmatched)} "
            f"matched no publisher yet; the bag may miss their first messages")
        self._gate_deadline = math.inf      # warned once; the gate stays open
        self._typed = []
        return True

    @property
    def exit_status(self):
        """Return 0, or ``RECORDING_INCOMPLETE_STATUS`` once messages were not written."""
        status = self.writer.status()
        return 0 if status["complete"] else RECORDING_INCOMPLETE_STATUS

    def _on_message(self, topic, data):
        self.received[topic] += 1
        if not self.writer.write(topic, self.get_clock().now().nanoseconds, data) and \
                not self._stop_reported and self.writer.stop_reason is not None:
            self._stop_reported = True
            self.get_logger().error(self.writer.report())
        # The listeners (a run's own record) get every message, written or not.
        for listener in self._listeners.get(topic, ()):
            listener(data)

    def _on_lost(self, topic, status):
        self.lost[topic] += status.total_count_change
        self.get_logger().warning(
            f"{topic}: {status.total_count_change} messages lost before recording "
            f"({self.lost[topic]} in all)", throttle_duration_sec=1.0)

    def close(self):
        """
        Close the bag (index and metadata.yaml), reporting what was recorded and lost.

        It is safe to call twice.
        """
        writer = self.writer
        if writer.is_open or not self._closed:
            self._closed = True
            writer.close()
            lost = sum(self.lost.values())
            before = (f"; {lost} lost before recording (middleware: {self.lost})"
                      if lost else "")
            log = self.get_logger().info if writer.status()["complete"] else \
                self.get_logger().error
            log(f"closed {writer.path}: {writer.report()}{before}")

    def before_exit(self):
        """Record what the middleware still holds, once stopped (the bag closes on destroy)."""
        executor, idle = self.executor, 0
        deadline = time.monotonic() + DRAIN_TIMEOUT
        while executor is not None and idle < _IDLE_POLLS and time.monotonic() < deadline:
            before = sum(self.received.values())
            executor.spin_once(timeout_sec=0.01)
            idle = idle + 1 if sum(self.received.values()) == before else 0

    def destroy_node(self):
        self.close()
        return super().destroy_node()


def main(args=None):
    from vessel_control.nodes.executable import run

    return run(BagRecorder, args)


if __name__ == "__main__":
    raise SystemExit(main())
