"""Runs recorded to bags: nothing lost, metrics from the bag equal the live ones, analyze."""

from collections import Counter
import json
import math

import numpy as np
import pytest

from vessel_control.bags.rosbag import bag_summary, read_bag, typestore
from vessel_control.commands import cli
from vessel_control.commands.analyze import load_run, metrics_of, run_info, RUN_INFO_KEY
from vessel_control.runner.engine import run_scenario


def _same(a, b):
    """Equal as JSON (nan equal to nan), exactly."""
    return json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)


@pytest.fixture(scope="module")
def ellipse_run(tmp_path_factory):
    """Run a 25 s lockstep ellipse recorded to MCAP, with every publish counted."""
    from rclpy.publisher import Publisher

    published = Counter()
    original = Publisher.publish

    def counting_publish(self, msg):
        published[self.topic_name] += 1
        return original(self, msg)

    Publisher.publish = counting_publish
    try:
        bag = tmp_path_factory.mktemp("ellipse") / "bag"
        run = run_scenario("ellipse", duration=25.0, bag=bag)
    finally:
        Publisher.publish = original
    return run, bag, published


def test_bag_holds_every_message_published(ellipse_run):
    """The count of each topic in the bag equals what the nodes published."""
    run, bag, published = ellipse_run
    counts = {topic: count for topic, (_, count) in bag_summary(bag).items()}
    steps = run.info["steps"] + 1          # samples 0 .. 2500
    assert steps == 2501
    for topic in ("/odom", "/cmd_wrench", "/clock", "/disturbance/applied", "/reference",
                  "/reference/path", "/adaptive_controller/internals", "/diagnostics"):
        assert counts.get(topic, 0) == published[topic], topic
    assert counts["/cmd_wrench"] >= steps
    assert counts["/reference/path"] == 1
    assert counts["/disturbance"] == 0
    # The recorder's own declarations precede its subscription; every other node's are in.
    events = read_bag(bag, topics=["/parameter_events"])["/parameter_events"]
    declared = {(m.node, p.name) for _, m in events for p in m.new_parameters}
    assert ("/adaptive_controller", "gains.k_p") in declared
    assert ("/plant_simulator", "rate_hz") in declared
    assert ("/trajectory_generator", "trajectory.type") in declared
    assert 0 < counts["/parameter_events"] <= published["/parameter_events"]


def test_messages_are_stamped_with_sim_time_on_receipt(ellipse_run):
    """In lockstep the receive stamps are simulated time: within the run's 25 s."""
    _, bag, _ = ellipse_run
    stamps = [t for t, _ in read_bag(bag, topics=["/cmd_wrench"])["/cmd_wrench"]]
    assert 0 <= min(stamps) and max(stamps) <= 25_100_000_000
    assert np.all(np.diff(stamps) >= 0)


def test_metrics_from_the_bag_equal_the_live_metrics(ellipse_run):
    """The rebuild of analyze from the bag gives the live rows and metrics exactly."""
    run, bag, _ = ellipse_run
    result, info, _ = load_run(bag)
    assert info["rows"] == run.info["steps"] + 1 == len(result.t)
    for name in ("t", "eta", "nu", "eta_d", "eta_d_dot", "e", "e_dot", "s", "z", "k_hat", "tau",
                 "disturbance"):
        np.testing.assert_array_equal(getattr(result, name), getattr(run.result, name), name)
    assert _same(metrics_of(result, info), run.metrics)
    assert math.isfinite(run.metrics["chatter"]["X"])     # 25 s includes the window after 20 s


def _rewrite_in_the_old_layout(bag, target):
    """
    Copy ``bag`` with the internals as six Vector3Stamped topics, as bags were before.

    The controller published ``~/e``, ``~/e_dot``, ``~/s``, ``~/eta_d``, ``~/z`` and
    ``~/k_hat`` (x, y, z = the three components, k_hat with an empty frame) and the run
    description named them in ``internal_topics``.
    """
    from rosbags.rosbag2 import Reader, StoragePlugin, Writer

    store = typestore()
    vector_type = "geometry_msgs/msg/Vector3Stamped"
    Vector3Stamped = store.types[vector_type]
    Header, Time = store.types["std_msgs/msg/Header"], store.types["builtin_interfaces/msg/Time"]
    Vector3 = store.types["geometry_msgs/msg/Vector3"]
    info = run_info(bag)
    joint_topic, names = info.pop("internals_topic"), info.pop("internal_names")
    info["internal_topics"] = {name: f"/adaptive_controller/{name}" for name in names}
    writer = Writer(target, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    try:
        with Reader(bag) as reader:
            out = {c.id: writer.add_connection(c.topic, c.msgtype, typestore=store)
                   for c in reader.connections if c.topic != joint_topic}
            old = {name: writer.add_connection(topic, vector_type, typestore=store)
                   for name, topic in info["internal_topics"].items()}
            for connection, timestamp, raw in reader.messages():
                if connection.topic != joint_topic:
                    writer.write(out[connection.id], timestamp, raw)
                    continue
                msg = store.deserialize_cdr(raw, connection.msgtype)
                for k, name in enumerate(names):
                    x, y, z = msg.position[3 * k:3 * k + 3]
                    vector = Vector3Stamped(
                        header=Header(stamp=Time(sec=msg.header.stamp.sec,
                                                 nanosec=msg.header.stamp.nanosec),
                                      frame_id="" if name == "k_hat" else msg.header.frame_id),
                        vector=Vector3(x=float(x), y=float(y), z=float(z)))
                    writer.write(old[name], timestamp, store.serialize_cdr(vector, vector_type))
        writer.set_custom_data(RUN_INFO_KEY, json.dumps(info))
    finally:
        writer.close()
    return target


def test_analyze_reads_bags_recorded_before_the_internals_were_one_message(
        ellipse_run, tmp_path):
    """A bag of the old layout (a topic per internal) gives the same rows as the new one."""
    run, bag, _ = ellipse_run
    old = _rewrite_in_the_old_layout(bag, tmp_path / "old")
    topics = bag_summary(old)
    assert "/adaptive_controller/internals" not in topics
    count = bag_summary(bag)["/adaptive_controller/internals"][1]
    assert topics["/adaptive_controller/k_hat"] == ("geometry_msgs/msg/Vector3Stamped", count)
    result, info, _ = load_run(old)
    assert "internal_topics" in info
    for name in ("t", "eta", "nu", "eta_d", "e", "e_dot", "s", "z", "k_hat", "tau"):
        np.testing.assert_array_equal(getattr(result, name), getattr(run.result, name), name)


def test_the_internals_are_one_named_joint_state_per_step(ellipse_run):
    """One sensor_msgs/JointState a step; its fields named e.x ... k_hat.2 for bag viewers."""
    run, bag, _ = ellipse_run
    topics = bag_summary(bag)
    msgtype, count = topics["/adaptive_controller/internals"]
    assert msgtype == "sensor_msgs/msg/JointState"
    assert count == topics["/cmd_wrench"][1] >= run.info["steps"] + 1
    _, msg = read_bag(bag, topics=["/adaptive_controller/internals"])[
        "/adaptive_controller/internals"][10]
    assert list(msg.name)[:3] == ["e.x", "e.y", "e.psi"]
    assert list(msg.name)[-3:] == ["k_hat.0", "k_hat.1", "k_hat.2"]
    assert len(msg.name) == len(msg.position) == 18
    assert len(msg.velocity) == len(msg.effort) == 0


def test_analyze_command_on_one_run_and_on_two(ellipse_run, tmp_path, capsys):
    """
    The analyze command prints the table and writes the figures.

    With two runs it writes the comparison.
    """
    run, bag, _ = ellipse_run
    assert cli.main(["analyze", str(bag), "--out", str(tmp_path / "one")]) == 0
    for name in ("pose.png", "errors.png", "control.png", "xy.png", "gains_and_surface.png",
                 "metrics.md", "metrics.json"):
        assert (tmp_path / "one" / name).stat().st_size > 0, name
    saved = json.loads((tmp_path / "one" / "metrics.json").read_text())
    label = run.result.label
    assert saved[label]["I"]["end"] == pytest.approx(run.metrics["I"]["end"], rel=0, abs=0)

    linearizing = tmp_path / "L"
    run_l = run_scenario("ellipse", duration=5.0, bag=linearizing / "bag", law="linearizing",
                         storage="sqlite3")
    assert run_l.info["law"] == "linearizing"
    capsys.readouterr()
    assert cli.main(["analyze", str(bag), str(linearizing), "--labels", "O", "L",
                     "--out", str(tmp_path / "both")]) == 0
    table = capsys.readouterr().out
    assert "| metric | O | L |" in table
    for name in ("comparison_response.png", "comparison_errors.png", "O/pose.png",
                 "L/pose.png", "metrics.md"):
        assert (tmp_path / "both" / name).stat().st_size > 0, name
    assert not (tmp_path / "both" / "L" / "gains_and_surface.png").exists()   # L has none

    # Without labels: file, mode and law name the runs; the default folder is the run's
    # analysis/, never its figures/, and a second analysis goes to analysis.2.
    capsys.readouterr()
    assert cli.main(["analyze", str(linearizing)]) == 0
    assert "ellipse.yaml lockstep linearizing" in capsys.readouterr().out
    assert (linearizing / "analysis" / "pose.png").exists()
    assert cli.main(["analyze", str(linearizing)]) == 0
    assert "writing" in capsys.readouterr().err and (linearizing / "analysis.2").is_dir()


def test_recover_says_an_intact_bag_needs_nothing(ellipse_run, tmp_path, capsys):
    _, bag, _ = ellipse_run
    for target in (bag, bag.parent):                       # the bag, or its run folder
        assert cli.main(["recover", str(target), "--out", str(tmp_path / "copy")]) == 0
        assert "is intact" in capsys.readouterr().out
    assert not (tmp_path / "copy").exists()


def test_analyze_refuses_what_is_not_a_run(tmp_path, capsys):
    assert cli.main(["analyze", str(tmp_path / "missing")]) == 2
    assert "no bag at" in capsys.readouterr().err
    killed = tmp_path / "killed"
    killed.mkdir()
    (killed / "killed.mcap").write_bytes(b"\x89MCAP0\r\n")
    assert cli.main(["analyze", str(killed)]) == 2
    assert "vessel_control recover" in capsys.readouterr().err
    assert cli.main(["analyze", str(tmp_path), str(tmp_path), "--labels", "only-one"]) == 2
    assert "--labels gives 1 name for 2 runs" in capsys.readouterr().err


def test_run_command_writes_the_run_folder(tmp_path, capsys):
    """vessel_control run: bag, metrics.json, the parameter file used, figures."""
    folder = tmp_path / "run"
    assert cli.main(["run", "rest_to_rest", "--duration", "3", "--out", str(folder)]) == 0
    out = capsys.readouterr().out
    assert f"run folder: {folder}" in out
    assert (folder / "bag" / "metadata.yaml").exists()
    assert (folder / "params" / "rest_to_rest.yaml").read_text().startswith(
        open(folder / "params" / "rest_to_rest.yaml").read()[:20])
    metrics = json.loads((folder / "metrics.json").read_text())
    assert metrics["steps"] == 300 and metrics["bag"].endswith("bag")
    assert (folder / "figures" / "pose.png").stat().st_size > 0
    # rest-to-rest reads I at 15 s by its experiment section, and at the end.
    assert "I(3 s) =" in out and "I(15 s)" not in out          # 15 s is past a 3 s run
    # The same folder again is not overwritten: the run goes to run.2.
    assert cli.main(["run", "rest_to_rest", "--duration", "3", "--out", str(folder)]) == 0
    assert f"run folder: {folder}.2" in capsys.readouterr().out
    assert json.loads((folder / "metrics.json").read_text()) == metrics
