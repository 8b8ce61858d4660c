"""The plant's odom -> base_link on /tf: sent every step where tf2_msgs exists, else nothing."""

import importlib.util
import math

from nav_msgs.msg import Odometry
import numpy as np
import pytest

from vessel_control.bags.writer import typestore
from vessel_control.messages.cdr import pose_transform_to_cdr
from vessel_control.messages.read import odometry_to_state
from vessel_control.nodes import plant_tf
from vessel_control.nodes.plant_simulator import PlantSimulator

BASE = {"mode": "lockstep", "rate_hz": 50.0, "initial.eta": [1.0, -2.0, 3.1],
        "initial.nu": [0.5, 0.1, 0.2]}


def test_the_transform_s_bytes_are_a_tf_message_of_the_pose():
    message = typestore().deserialize_cdr(
        pose_transform_to_cdr([1.0, -2.0, 3.1], 1_500_000_000, "odom", "base_link"),
        "tf2_msgs/msg/TFMessage")
    (transform,) = message.transforms
    assert (transform.header.frame_id, transform.child_frame_id) == ("odom", "base_link")
    assert (transform.header.stamp.sec, transform.header.stamp.nanosec) == (1, 500_000_000)
    t, q = transform.transform.translation, transform.transform.rotation
    assert (t.x, t.y, t.z) == (1.0, -2.0, 0.0)
    assert (q.x, q.y, q.z, q.w) == (0.0, 0.0, math.sin(1.55), math.cos(1.55))


def test_without_tf2_msgs_the_plant_broadcasts_nothing(ros, monkeypatch):
    monkeypatch.setattr(plant_tf, "TFMessage", None)
    plant = ros.start(PlantSimulator, BASE)
    assert plant._tf is None
    assert "/tf" not in dict(plant.get_publisher_names_and_types_by_node(
        plant.get_name(), plant.get_namespace()))


def test_with_tf2_msgs_faked_each_step_s_pose_goes_out(ros, monkeypatch):
    """tf2_msgs is faked by a type whose publisher carries the bytes as they are."""
    monkeypatch.setattr(plant_tf, "TFMessage", Odometry)
    frames, odometry = [], ros.collect(Odometry, "odom")
    ros.probe.create_subscription(Odometry, "/tf", frames.append, 10, raw=True)
    ros.start(PlantSimulator, BASE)
    assert ros.spin_until(lambda: frames and odometry, timeout=5.0)
    (transform,) = typestore().deserialize_cdr(frames[0], "tf2_msgs/msg/TFMessage").transforms
    stamp, eta, _ = odometry_to_state(odometry[0])
    assert transform.header.stamp.sec * 10**9 + transform.header.stamp.nanosec == stamp
    yaw = 2.0 * math.atan2(transform.transform.rotation.z, transform.transform.rotation.w)
    np.testing.assert_allclose([transform.transform.translation.x,
                                transform.transform.translation.y], eta[0:2], atol=1e-12)
    assert math.remainder(yaw - eta[2], 2 * math.pi) == pytest.approx(0.0, abs=1e-12)


@pytest.mark.skipif(importlib.util.find_spec("tf2_msgs") is None,
                    reason="tf2_msgs is not on PyPI: a ROS 2 install has it")
def test_with_tf2_msgs_the_plant_broadcasts_on_tf(ros):
    from tf2_msgs.msg import TFMessage

    frames = ros.collect(TFMessage, "/tf")
    ros.start(PlantSimulator, BASE)
    assert ros.spin_until(lambda: frames, timeout=5.0)
    assert frames[0].transforms[0].child_frame_id == "base_link"
