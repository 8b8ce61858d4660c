"""Bags: round trip through rosbags, metadata, SIGINT/SIGTERM and SIGKILL of the recorder."""

import os
from pathlib import Path
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from ruamel.yaml import YAML

from conftest import claim_domain
from vessel_control.bags.rosbag import (bag_summary, BagWriter, qos_profile, read_bag, recover_bag,
                                        typestore)
from vessel_control.commands import cli
from vessel_control.core.errors import ParameterError

HERE = Path(__file__).resolve().parent


def odometry_messages(count):
    """Make rclpy Odometry messages with distinct values, and their rclpy serialization."""
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message

    out = []
    for k in range(count):
        msg = Odometry()
        msg.header.stamp.sec, msg.header.stamp.nanosec = k // 100, (k % 100) * 10_000_000
        msg.header.frame_id = "odom"
        msg.child_frame_id = "base_link"
        msg.pose.pose.position.x = 0.1 * k + 1e-12
        msg.pose.pose.position.y = -3.0 * k
        msg.pose.pose.orientation.z = np.sin(0.01 * k)
        msg.pose.pose.orientation.w = np.cos(0.01 * k)
        msg.twist.twist.linear.x = 1.0 / (k + 1)
        msg.twist.twist.angular.z = np.pi * k
        out.append((msg, serialize_message(msg)))
    return out


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_round_trip_equals_what_was_written(tmp_path, storage):
    """rclpy-serialized messages read back with AnyReader are equal, field by field."""
    messages = odometry_messages(250)
    writer = BagWriter(tmp_path / "bag", storage=storage).open()
    try:
        writer.add_topic("/odom", "nav_msgs/msg/Odometry", qos_profile(reliable=False))
        for k, (_, data) in enumerate(messages):
            writer.write("/odom", 1_000_000 * k + 5, data)
    finally:
        writer.close()
    with AnyReader([tmp_path / "bag"], default_typestore=typestore()) as reader:
        read = [(t, reader.deserialize(raw, c.msgtype)) for c, t, raw in reader.messages()]
    assert len(read) == len(messages)
    for k, ((stamp, got), (sent, _)) in enumerate(zip(read, messages)):
        assert stamp == 1_000_000 * k + 5
        assert got.header.frame_id == "odom" and got.child_frame_id == "base_link"
        assert (got.header.stamp.sec, got.header.stamp.nanosec) == \
            (sent.header.stamp.sec, sent.header.stamp.nanosec)
        assert got.pose.pose.position.x == sent.pose.pose.position.x     # bit for bit
        assert got.pose.pose.position.y == sent.pose.pose.position.y
        assert got.pose.pose.orientation.z == sent.pose.pose.orientation.z
        assert got.twist.twist.linear.x == sent.twist.twist.linear.x
        assert got.twist.twist.angular.z == sent.twist.twist.angular.z


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_metadata_matches_the_bag(tmp_path, storage):
    """metadata.yaml (version 9) states the counts, duration and types the bag holds."""
    messages = odometry_messages(40)
    writer = BagWriter(tmp_path / "bag", storage=storage).open()
    try:
        writer.add_topic("/odom", "nav_msgs/msg/Odometry")
        writer.add_topic("/text", "std_msgs/msg/String")
        store = typestore()
        for k, (_, data) in enumerate(messages):
            writer.write("/odom", 10**9 + 10**7 * k, data)
            if k % 4 == 0:
                text = store.serialize_cdr(store.types["std_msgs/msg/String"](data=f"m{k}"),
                                           "std_msgs/msg/String")
                writer.write("/text", 10**9 + 10**7 * k + 1, text)
    finally:
        writer.close()
    info = YAML(typ="safe").load((tmp_path / "bag" / "metadata.yaml").read_text())
    meta = info["rosbag2_bagfile_information"]
    assert meta["version"] == 9
    assert meta["storage_identifier"] == storage
    assert meta["message_count"] == 50
    assert meta["duration"]["nanoseconds"] == 10**7 * 39
    assert meta["starting_time"]["nanoseconds_since_epoch"] == 10**9
    counts = {t["topic_metadata"]["name"]: (t["topic_metadata"]["type"], t["message_count"])
              for t in meta["topics_with_message_count"]}
    assert counts == {"/odom": ("nav_msgs/msg/Odometry", 40), "/text": ("std_msgs/msg/String", 10)}
    summary = bag_summary(tmp_path / "bag")
    assert summary == counts
    decoded = read_bag(tmp_path / "bag")
    assert [m.data for _, m in decoded["/text"]] == [f"m{k}" for k in range(0, 40, 4)]


def test_bad_arguments_are_refused(tmp_path):
    with pytest.raises(ParameterError, match="storage"):
        BagWriter(tmp_path / "x", storage="rosbag1")
    (tmp_path / "exists").mkdir()
    with pytest.raises(ParameterError, match="exists already"):
        BagWriter(tmp_path / "exists")
    with pytest.raises(FileNotFoundError, match="no bag"):
        recover_bag(tmp_path / "missing")
    with pytest.raises(FileNotFoundError, match="vessel_control recover"):
        read_bag(tmp_path / "exists")


def _environment(domain):
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONUNBUFFERED"] = "1"
    return env


def _start_recorder(bag, storage, domain, extra=()):
    return subprocess.Popen(
        [sys.executable, "-m", "vessel_control.nodes.bag_recorder", "--ros-args",
         "-p", f"output:={bag}", "-p", f"storage:={storage}", "-p", "flush_period:=0.25",
         "-p", "topics:=['/numbers:std_msgs/msg/String']", *extra],
        env=_environment(domain), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def _start_publisher(rate, count, domain, depth=1000):
    return subprocess.Popen([sys.executable, str(HERE.parent / "_bag_publisher.py"), str(rate),
                             str(count), str(depth)],
                            env=_environment(domain), stdout=subprocess.PIPE, text=True)


def _published_so_far(publisher, at_least, timeout=60.0):
    """Read the publisher's count lines until it reports ``at_least``; return the last."""
    deadline = time.monotonic() + timeout
    last = 0
    while last < at_least and time.monotonic() < deadline:
        line = publisher.stdout.readline()
        if not line:
            break
        last = int(line)
    assert last >= at_least, f"publisher reached only {last} messages"
    return last


@pytest.mark.parametrize("stop", [signal.SIGINT, signal.SIGTERM])
def test_signal_closes_the_bag_with_every_message(tmp_path, stop):
    """SIGINT or SIGTERM: the bag is closed properly and holds every message published."""
    domain = claim_domain()
    bag = tmp_path / "bag"
    recorder = _start_recorder(bag, "mcap", domain)
    publisher = _start_publisher(200.0, 300, domain)
    try:
        assert publisher.wait(timeout=60) == 0
        time.sleep(0.5)
        recorder.send_signal(stop)
        try:
            output, _ = recorder.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            recorder.kill()
            output, _ = recorder.communicate()
            pytest.fail(f"recorder did not exit within 30 s of signal {stop}:\n{output}")
    finally:
        for process in (recorder, publisher):
            if process.poll() is None:
                process.kill()
    assert (bag / "metadata.yaml").exists(), output
    numbers = [int(m.data) for _, m in read_bag(bag)["/numbers"]]
    assert numbers == list(range(300)), output


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_sigkill_loses_at_most_the_last_second_and_recover_reads_it(tmp_path, storage):
    """
    A bag killed while recording at 200 Hz is recovered, all but at most the last second.

    Killed while recording at 200 Hz, the bag cannot be read as it is, and ``recover``
    turns it into one that holds everything but at most the last second.
    """
    domain = claim_domain()
    bag = tmp_path / "bag"
    rate = 200.0
    recorder = _start_recorder(bag, storage, domain)
    publisher = _start_publisher(rate, 100000, domain)
    try:
        published = _published_so_far(publisher, 800)
        recorder.send_signal(signal.SIGKILL)
        recorder.wait(timeout=10)
    finally:
        for process in (recorder, publisher):
            if process.poll() is None:
                process.kill()
                process.wait(timeout=10)
    assert not (bag / "metadata.yaml").exists()
    with pytest.raises(FileNotFoundError, match="recover"):
        read_bag(bag)
    if storage == "mcap":
        recovered, counts = recover_bag(bag)
    else:   # through the command line
        assert cli.main(["recover", str(bag), "--out", str(tmp_path / "fixed")]) == 0
        recovered = tmp_path / "fixed"
        counts = {topic: count for topic, (_, count) in bag_summary(recovered).items()}
    numbers = [int(m.data) for _, m in read_bag(recovered)["/numbers"]]
    assert numbers == list(range(len(numbers))), "recovered messages must be a gap-free prefix"
    lost = published - len(numbers)      # published is a lower bound (printed every 50)
    assert lost <= rate * 1.0, f"lost {lost} of at least {published} messages"
    assert counts == {"/numbers": len(numbers)}


def test_recorder_survives_a_burst_of_ten_times_the_nominal_rate(tmp_path):
    """
    The recorder takes 1000 messages/s for 10 s, and stopped, what it still had queued.

    1000 messages/s (10x the 100 Hz of odometry) for 10 s, stopped 1 s after the last:
    every message is in the bag, in order, and the recorder reports no loss. Both ends
    keep the whole burst (a depth of 10,000), so a recorder that falls behind on a busy
    machine catches up instead of losing the oldest; how far behind the default depth
    of 1000 may fall is a matter of the machine's speed, not tested here.
    """
    domain = claim_domain()
    bag = tmp_path / "bag"
    recorder = _start_recorder(bag, "mcap", domain, ["-p", "queue_depth:=10000"])
    publisher = _start_publisher(1000.0, 10000, domain, depth=10000)
    try:
        assert publisher.wait(timeout=120) == 0
        time.sleep(1.0)
        recorder.send_signal(signal.SIGINT)
        output, _ = recorder.communicate(timeout=30)
    finally:
        for process in (recorder, publisher):
            if process.poll() is None:
                process.kill()
    received = read_bag(bag)["/numbers"]
    numbers = [int(m.data) for _, m in received]
    span = (received[-1][0] - received[0][0]) * 1e-9
    print(f"burst: {len(numbers)} messages received over {span:.2f} s "
          f"({len(numbers) / span:.0f} per second)")
    dropped = 10000 - len(numbers)
    assert dropped == 0, f"dropped {dropped} of 10000:\n{output}"
    assert numbers == list(range(10000))
    assert "10000 messages recorded, 0 lost" in output


def test_a_stopped_recorder_first_takes_what_is_still_queued(tmp_path):
    """
    SIGINT to a recorder with a backlog: what the middleware still holds is in the bag.

    While 1000 messages/s go out, the recorder is held (SIGSTOP) for 0.3 s, as a busy
    machine holds it; it is let go and stopped 0.2 s later, with the backlog still coming
    in. Every message published before it was let go is recorded before the bag closes,
    gap-free. (Stopped in the same instant it was let go, it recorded none of the backlog
    in 2 of 4 full suites on this machine, and all of it when the test ran alone: the
    middleware hands a process just let go its backlog some time later.)
    """
    domain = claim_domain()
    bag = tmp_path / "bag"
    recorder = _start_recorder(bag, "mcap", domain, ["-p", "queue_depth:=10000"])
    publisher = _start_publisher(1000.0, 3000, domain, depth=10000)
    try:
        held = _published_so_far(publisher, 1000)
        recorder.send_signal(signal.SIGSTOP)
        time.sleep(0.3)
        # Published before the recorder is let go: read from the publisher's lines.
        published = _published_so_far(publisher, held + 250)
        recorder.send_signal(signal.SIGCONT)
        time.sleep(0.2)
        recorder.send_signal(signal.SIGINT)
        output, _ = recorder.communicate(timeout=30)
    finally:
        for process in (recorder, publisher):
            if process.poll() is None:
                process.send_signal(signal.SIGCONT)
                process.kill()
    numbers = [int(m.data) for _, m in read_bag(bag).get("/numbers", [])]
    assert numbers == list(range(len(numbers))), "the bag must hold a gap-free prefix"
    assert len(numbers) >= published, (len(numbers), published, output[-2000:])
    assert f"{len(numbers)} messages recorded, 0 lost" in output, output[-2000:]
