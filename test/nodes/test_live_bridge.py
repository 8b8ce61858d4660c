"""live_bridge in-process: a WebSocket client gets /odom and the markers as they were sent."""

import asyncio
import json
import queue
import struct
import threading
import time

from nav_msgs.msg import Odometry
import numpy as np
import pytest
from trajectory_msgs.msg import MultiDOFJointTrajectory

from vessel_control.bags.writer import typestore
from vessel_control.core.reference.grid import ReferenceGrid
from vessel_control.core.reference.trajectories import EllipseTrajectory
from vessel_control.messages.cdr import state_to_odometry_cdr
from vessel_control.messages.horizon_cdr import reference_to_trajectory_cdr
from vessel_control.nodes.live_bridge import LiveBridge
from vessel_control.nodes.qos import LATCHED
from vessel_control.nodes.vessel_markers import VesselMarkers

websockets = pytest.importorskip("websockets", reason="the test extra's websockets")
pytest.importorskip("foxglove", reason="the live extra: pip install 'vessel_control[live]'")

#: The Foxglove WebSocket protocol's subprotocols (the SDK's, the older one).
SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
#: Binary opcode of a message data frame: opcode, subscription id (u32), log time (u64).
MESSAGE_DATA = 1
WANTED = ("/odom", "/markers")


class Client:
    """A Foxglove client on a thread: it subscribes to ``topics`` and queues what comes."""

    def __init__(self, port, topics, seconds=20.0):
        self.port, self.topics, self.seconds = port, topics, seconds
        self.channels, self.received, self.errors = {}, queue.Queue(), []
        self.subscribed = threading.Event()
        #: Set by the test: the client closes.
        self.done = False
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        try:
            asyncio.run(self._session())
        except Exception as exc:                       # reported by the test
            self.errors.append(exc)
            self.subscribed.set()

    async def _session(self):
        deadline = time.monotonic() + self.seconds
        async with websockets.connect(f"ws://127.0.0.1:{self.port}",
                                      subprotocols=SUBPROTOCOLS) as ws:
            subscriptions = {}
            while time.monotonic() < deadline and not self.done:
                try:
                    frame = await asyncio.wait_for(ws.recv(), timeout=0.5)
                except asyncio.TimeoutError:
                    continue
                if isinstance(frame, str):
                    message = json.loads(frame)
                    if message["op"] != "advertise":
                        continue
                    for channel in message["channels"]:
                        self.channels[channel["topic"]] = channel
                    new = [topic for topic in self.topics
                           if topic in self.channels and topic not in subscriptions.values()]
                    for topic in new:
                        subscriptions[len(subscriptions) + 1] = topic
                    if new:
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                            {"id": sid, "channelId": self.channels[topic]["id"]}
                            for sid, topic in subscriptions.items() if topic in new]}))
                    if len(subscriptions) == len(self.topics):
                        self.subscribed.set()
                elif frame[0] == MESSAGE_DATA:
                    sid, log_time = struct.unpack_from("<IQ", frame, 1)
                    self.received.put((subscriptions[sid], log_time, bytes(frame[13:])))


def test_a_websocket_client_gets_the_odometry_and_the_markers_sent(ros):
    eta = np.array([3.0, -2.0, 0.7])
    window = ReferenceGrid(EllipseTrajectory(), 0, 100.0).window(900_000_000, 1_300_000_000)
    ros.start(VesselMarkers, {"rate_hz": 20.0, "vessel": "cybership2"})
    bridge = ros.start(LiveBridge, {"port": 0, "poll_rate_hz": 50.0,
                                    "topics": ["odom:nav_msgs/msg/Odometry",
                                               "markers:visualization_msgs/msg/MarkerArray"]})
    assert bridge.port > 0                              # a free port, not 8765
    reference = ros.probe.create_publisher(MultiDOFJointTrajectory, "reference", LATCHED)
    reference.publish(reference_to_trajectory_cdr(window, "odom", "base_link"))
    odom = ros.probe.create_publisher(Odometry, "odom", 10)
    client = Client(bridge.port, WANTED)
    assert ros.spin_until(client.subscribed.is_set, timeout=10.0) and not client.errors, \
        client.errors
    for topic in WANTED:
        channel = client.channels[topic]
        assert (channel["encoding"], channel["schemaEncoding"]) == ("cdr", "ros2msg")
    assert client.channels["/odom"]["schemaName"] == "nav_msgs/msg/Odometry"
    assert client.channels["/odom"]["schema"].startswith("std_msgs/Header header\n")
    sent, got = {}, {topic: [] for topic in WANTED}
    deadline = time.monotonic() + 15.0
    k = 0
    while not all(got.values()) and time.monotonic() < deadline:
        stamp = 1_000_000_000 + k * 10_000_000
        data = state_to_odometry_cdr(eta + [0.01 * k, 0.0, 0.0], [0.5, 0.0, 0.1], stamp,
                                     "odom", "base_link")
        sent[stamp] = data
        odom.publish(data)
        k += 1
        ros.spin_for(0.02)
        while not client.received.empty():
            topic, _, payload = client.received.get()
            got[topic].append(payload)
    client.done = True
    assert all(got.values()), {topic: len(payloads) for topic, payloads in got.items()}
    store = typestore()
    for payload in got["/odom"]:
        message = store.deserialize_cdr(payload, "nav_msgs/msg/Odometry")
        stamp = message.header.stamp.sec * 1_000_000_000 + message.header.stamp.nanosec
        assert payload == sent[stamp]                   # the bytes as published
        assert message.pose.pose.position.x == pytest.approx(eta[0] + 0.01 * (
            (stamp - 1_000_000_000) // 10_000_000))
        assert message.twist.twist.linear.x == 0.5
    markers = store.deserialize_cdr(got["/markers"][-1], "visualization_msgs/msg/MarkerArray")
    by_name = {marker.ns: marker for marker in markers.markers[1:]}
    assert {"hull", "desired", "ahead", "errors"} <= set(by_name)
    hull = by_name["hull"]
    assert hull.header.frame_id == "odom"
    # CyberShip II's hull, 1.255 m by 0.29 m, at the pose of the odometry of its stamp.
    stamp = hull.header.stamp.sec * 1_000_000_000 + hull.header.stamp.nanosec
    pose = eta + [0.01 * ((stamp - 1_000_000_000) // 10_000_000), 0.0, 0.0]
    c, s = np.cos(pose[2]), np.sin(pose[2])
    d = np.array([[p.x, p.y] for p in hull.points]) - pose[0:2]
    outline = np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]])
    np.testing.assert_allclose(outline.min(axis=0), [-1.255 / 2, -0.29 / 2], atol=1e-9)
    np.testing.assert_allclose(outline.max(axis=0), [1.255 / 2, 0.29 / 2], atol=1e-9)


def test_a_topic_nobody_subscribes_to_is_not_subscribed(ros):
    bridge = ros.start(LiveBridge, {"port": 0, "topics": ["odom:nav_msgs/msg/Odometry"]})
    odom = ros.probe.create_publisher(Odometry, "odom", 10)
    ros.spin_for(0.3)
    assert "/odom" in bridge.channels and odom.get_subscription_count() == 0


def test_every_topic_of_the_graph_is_advertised_with_all(ros):
    bridge = ros.start(LiveBridge, {"port": 0, "discovery_period": 0.1})
    ros.probe.create_publisher(Odometry, "odom", 10)
    assert ros.spin_until(lambda: "/odom" in bridge.channels, timeout=5.0)


def test_a_port_in_use_is_refused_naming_it(ros):
    first = ros.start(LiveBridge, {"port": 0})
    with pytest.raises(Exception, match=f"port {first.port} .* give another port"):
        ros.start(LiveBridge, {"port": first.port})
