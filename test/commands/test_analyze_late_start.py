"""
vessel_control analyze of a bag that begins after its reference did says so.

The bags are written here, message by message, as a recorder that came up late would
have written them: the latched ``/reference/path`` (stamped at the reference's start)
and the odometry, commands and internals from 2.56 s on.
"""

import json

import numpy as np
import pytest

from vessel_control.bags.rosbag import BagWriter, typestore
from vessel_control.commands import cli
from vessel_control.commands.analyze import load_run, metrics_of
from vessel_control.messages.cdr import (JointStateSerializer, planar_wrench_to_cdr,
                                         state_to_odometry_cdr)
from vessel_control.messages.read import internal_field_names, NS_PER_S

LATE = ("the bag's first odometry is at 2.56 s, after the reference starts (0.00 s): "
        "settling and I miss the first 2.56 s")
INTERNALS = ["e", "e_dot", "s", "eta_d"]


def _path_cdr(start_ns):
    """Serialize a two-pose nav_msgs/Path whose first pose is stamped ``start_ns``."""
    store = typestore()
    types = store.types
    time_type, header_type = types["builtin_interfaces/msg/Time"], types["std_msgs/msg/Header"]
    poses = [types["geometry_msgs/msg/PoseStamped"](
        header=header_type(stamp=time_type(*divmod(stamp, NS_PER_S)), frame_id="odom"),
        pose=types["geometry_msgs/msg/Pose"](
            position=types["geometry_msgs/msg/Point"](x=0.1 * k, y=0.0, z=0.0),
            orientation=types["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)))
        for k, stamp in enumerate((start_ns, start_ns + NS_PER_S // 10))]
    path = types["nav_msgs/msg/Path"](
        header=header_type(stamp=time_type(*divmod(start_ns, NS_PER_S)), frame_id="odom"),
        poses=poses)
    return bytes(store.serialize_cdr(path, "nav_msgs/msg/Path"))


def write_bag(folder, first_odometry_s, reference_start_s=0.0, path=True, seconds=3.0,
              rate_hz=50.0):
    """Write a bag recorded from ``first_odometry_s`` on: odometry, commands, internals."""
    writer = BagWriter(folder).open()
    try:
        writer.add_topic("/odom", "nav_msgs/msg/Odometry")
        writer.add_topic("/cmd_wrench", "geometry_msgs/msg/WrenchStamped")
        writer.add_topic("/adaptive_controller/internals", "sensor_msgs/msg/JointState")
        if path:
            writer.add_topic("/reference/path", "nav_msgs/msg/Path")
            # Latched: a late recorder receives it when it starts, stamped when it was made.
            writer.write("/reference/path", int(first_odometry_s * NS_PER_S),
                         _path_cdr(int(reference_start_s * NS_PER_S)))
        internals = JointStateSerializer("base_link", internal_field_names(INTERNALS))
        for k in range(int(seconds * rate_hz)):
            stamp = int(round((first_odometry_s + k / rate_hz) * NS_PER_S))
            t = stamp / NS_PER_S - reference_start_s
            error = 0.3 * np.exp(-t) * np.ones(3)
            eta_d = np.array([t, 0.0, 0.0])
            writer.write("/odom", stamp, state_to_odometry_cdr(
                eta_d - error, [1.0, 0.0, 0.0], stamp, "odom", "base_link"))
            writer.write("/cmd_wrench", stamp,
                         planar_wrench_to_cdr(2.0 * error, stamp, "base_link"))
            writer.write("/adaptive_controller/internals", stamp, internals.serialize(
                stamp, [*error, *(-error), *(2.0 * error), *eta_d]))
    finally:
        writer.close()
    return folder


def test_a_bag_that_starts_after_its_reference_is_analysed_with_a_warning(tmp_path, capsys):
    bag = write_bag(tmp_path / "late", first_odometry_s=2.56)
    assert cli.main(["analyze", str(bag), "--out", str(tmp_path / "analysis")]) == 0
    captured = capsys.readouterr()
    assert f"vessel_control analyze: warning: {bag}: {LATE}" in captured.err.splitlines()
    saved = json.loads((tmp_path / "analysis" / "metrics.json").read_text())
    assert saved["late"]["warnings"] == [LATE]
    assert LATE in (tmp_path / "analysis" / "metrics.md").read_text()
    assert LATE in captured.out


def test_the_warning_counts_from_the_reference_and_names_the_rows_missed(tmp_path):
    """A reference that starts at 10 s, odometry from 11.5 s: 1.5 s missed."""
    bag = write_bag(tmp_path / "late", first_odometry_s=11.5, reference_start_s=10.0)
    result, info, _ = load_run(bag)
    assert metrics_of(result, info)["warnings"] == [
        "the bag's first odometry is at 1.50 s, after the reference starts (0.00 s): "
        "settling and I miss the first 1.50 s"]


@pytest.mark.parametrize("first_odometry_s, path", [(0.0, True), (0.02, True), (2.56, False)],
                         ids=["from the start", "one step later", "no reference path"])
def test_no_warning_for_a_bag_from_the_start_or_one_that_cannot_tell(
        tmp_path, capsys, first_odometry_s, path):
    bag = write_bag(tmp_path / "bag", first_odometry_s=first_odometry_s, path=path)
    result, info, _ = load_run(bag)
    assert "warnings" not in metrics_of(result, info)
    assert cli.main(["analyze", str(bag), "--out", str(tmp_path / "analysis")]) == 0
    assert "analyze: warning" not in capsys.readouterr().err
    assert "warnings" not in json.loads((tmp_path / "analysis" / "metrics.json").read_text())[
        "bag"]
