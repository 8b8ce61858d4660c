"""
``live_bridge``: the graph's topics served over the Foxglove WebSocket protocol.

For an install without ROS's ``foxglove_bridge`` (the PyPI builds): a WebSocket server
of the Foxglove SDK (``foxglove-sdk``, the ``live`` extra) on ``address:port``, so that
the Foxglove app opened on ``ws://localhost:8765`` shows the run live. Each topic is
advertised as a channel of ``cdr`` messages with its ``ros2msg`` schema (the full
message definition, from the rosbags type store), as foxglove_bridge advertises them: the
app decodes them natively. The bytes go out as the middleware carries them.

It never holds the loop up: a topic is subscribed only while a client subscribes to its
channel, through a :class:`~vessel_control.nodes.tap.TopicTap` that no executor serves
(best effort, or reliable and transient local for a latched topic, ``queue_depth``
messages kept), and taken ``poll_rate_hz`` times a second of wall-clock time; what
arrives faster is dropped by the middleware, oldest first, and each client's own
backlog in the SDK is bounded too (the oldest dropped). ``topics: ['all']`` serves every
topic of the graph, looked for every ``discovery_period``.
"""

import time

from rclpy.clock import Clock, ClockType
from rclpy.qos import DurabilityPolicy

from vessel_control.bags.writer import typestore
from vessel_control.core.errors import ParameterError
from vessel_control.nodes.bag_recorder import message_class
from vessel_control.nodes.base import VesselNode
from vessel_control.nodes.executable import run
from vessel_control.nodes.tap import tap_qos, TopicTap
from vessel_control.params.live import BRIDGE_NODE, BRIDGE_PARAMETERS, bridge_settings

__all__ = ["LiveBridge", "SCHEMA_ENCODING", "channel_schema", "main"]

#: How the schemas are written: ROS 2 message definitions, as foxglove_bridge sends them.
SCHEMA_ENCODING = "ros2msg"


def channel_schema(msgtype):
    """
    Return the ``ros2msg`` schema text of ``pkg/msg/Type``: its definition and its fields'.

    Raises
    ------
    KeyError
        For a type the Jazzy type store does not know.

    """
    return typestore().generate_msgdef(msgtype, ros_version=2)[0]


def _foxglove():
    try:
        import foxglove
    except ImportError as exc:
        raise ParameterError("the live bridge needs the Foxglove SDK: pip install "
                             "'vessel_control[live]' (or pip install foxglove-sdk)") from exc
    return foxglove


class LiveBridge(VesselNode, name=BRIDGE_NODE, parameters=BRIDGE_PARAMETERS,
                 build=bridge_settings, diagnostics=False):
    """Serves topics to Foxglove over WebSocket, at a wall-clock rate of its own."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        settings = self.settings
        self._tap = None
        foxglove = _foxglove()
        self._foxglove = foxglove
        self._sdk_context = foxglove.Context()
        try:
            self.server = foxglove.start_server(name="vessel_control", host=settings.address,
                                                port=settings.port, context=self._sdk_context)
        except RuntimeError as exc:
            self.destroy_node()
            raise ParameterError(f"port {settings.port} on {settings.address}: the server "
                                 f"could not start ({exc}); give another port") from exc
        #: The port the server listens on (the one chosen when ``port`` is 0).
        self.port = self.server.port
        self._tap = TopicTap(self, f"{BRIDGE_NODE}_tap")
        #: Channels by full topic name: (channel, message class, latched).
        self.channels = {}
        #: Messages sent to the server, and topics it could not serve (unknown types).
        self.forwarded, self.unserved = 0, set()
        #: Wall-clock time (s) spent taking and forwarding messages.
        self.busy_s = 0.0
        self._wanted = {self.resolve_topic_name(name): msgtype
                        for name, msgtype in settings.topics}
        for name, msgtype in self._wanted.items():
            if msgtype is not None:
                self._advertise(name, msgtype, latched=False)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0 / settings.poll_rate_hz, self._poll, clock=steady)
        if not self._wanted or None in self._wanted.values():
            self._discover()
            self.create_timer(settings.discovery_period, self._discover, clock=steady)
        self.get_logger().info(f"serving on ws://{settings.address}:{self.port} (open it in "
                               f"the Foxglove app)")

    def _advertise(self, name, msgtype, latched):
        try:
            schema = channel_schema(msgtype)
            message = message_class(msgtype)
        except (KeyError, ParameterError) as exc:
            if name not in self.unserved:
                self.unserved.add(name)
                self.get_logger().warning(f"{name}: not served, type {msgtype} unknown "
                                          f"({exc})")
            return
        foxglove = self._foxglove
        channel = foxglove.Channel(name, message_encoding="cdr", context=self._sdk_context,
                                   schema=foxglove.Schema(name=msgtype,
                                                          encoding=SCHEMA_ENCODING,
                                                          data=schema.encode("utf-8")))
        self.channels[name] = (channel, message, latched)

    def _discover(self):
        """Advertise the wanted topics the graph now has publishers for."""
        for name, types in self.get_topic_names_and_types():
            if name in self.channels or name in self.unserved or not types:
                continue
            if self._wanted and name not in self._wanted:
                continue
            publishers = self.get_publishers_info_by_topic(name)
            if not publishers:
                continue
            latched = all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                          for p in publishers)
            self._advertise(name, types[0], latched)

    def _poll(self):
        """Forward what the subscribed channels' topics hold; follow the clients' choice."""
        started = time.perf_counter()
        try:
            self._forward()
        finally:
            self.busy_s += time.perf_counter() - started

    def _forward(self):
        tap, depth = self._tap, self.settings.queue_depth
        for name, (channel, message, latched) in self.channels.items():
            if not channel.has_sinks():
                if name in tap:
                    tap.unsubscribe(name)
                continue
            if name not in tap:
                tap.subscribe(name, message, tap_qos(depth, latched))
            for data in tap.take(name, limit=depth):
                channel.log(data, log_time=time.time_ns())
                self.forwarded += 1

    def destroy_node(self):
        if getattr(self, "_tap", None) is not None:    # none if the parameters were refused
            self._tap.close()
            self._tap = None
            self.server.stop()
        return super().destroy_node()


def main(args=None):
    """Run the live bridge (``ros2 run vessel_control live_bridge``)."""
    return run(LiveBridge, args)
