"""vessel_control view: the live view's frame rebuilt from a recorded run's bag."""

import math

import numpy as np
import pytest

from vessel_control.bags.rosbag import read_bag
from vessel_control.commands.cli import main
from vessel_control.commands.view import draw_frame, frame_at
from vessel_control.messages.read import odometry_to_state, stamp_to_ns
from vessel_control.params.live import marker_settings
from vessel_control.runner.engine import run_scenario


@pytest.fixture(scope="module")
def recorded_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("run")
    run_scenario("supply_move", duration=3.0, bag=folder / "bag", thrusters="supply")
    return folder


def test_the_frame_is_the_marker_node_s_at_the_odometry_of_that_time(recorded_run):
    view = marker_settings({"vessel": "supply", "thrusters": "supply"}).view()
    shapes, path = frame_at(recorded_run / "bag", 2.0, view)
    by_name = {shape.name: shape for shape in shapes}
    odometry = read_bag(recorded_run / "bag", ("/odom",))["/odom"]
    first = stamp_to_ns(odometry[0][1].header.stamp)
    at = next(msg for _, msg in odometry if stamp_to_ns(msg.header.stamp) == first + 2 * 10**9)
    _, eta, _ = odometry_to_state(at)
    c, s = math.cos(eta[2]), math.sin(eta[2])
    d = by_name["hull"].points - eta[0:2]
    outline = np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]])
    np.testing.assert_allclose(outline.max(axis=0), [76.2 / 2, 18.0 / 2], atol=1e-9)
    assert {"desired", "ahead", "errors", "force"} <= set(by_name)
    assert sum(name.startswith("thruster/") for name in by_name) == 6
    assert len(view.trail) == 21                                # 0 to 2 s at 10 Hz
    assert path is not None and len(path) > 2


def test_view_writes_a_picture(recorded_run, tmp_path):
    out = tmp_path / "frame.png"
    assert main(["view", str(recorded_run), "--time", "1.5", "--vessel", "supply",
                 "--thrusters", "supply", "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    shapes, _ = frame_at(recorded_run / "bag", 1.5,
                         marker_settings({"vessel": "supply"}).view())
    figure = draw_frame(shapes, title="t")
    assert "e_x" in figure.axes[0].get_title()


@pytest.mark.parametrize("arguments, message", [
    (["--time", "100"], "t = 100 s is after the run's last odometry, 3"),
    (["--time", "-1"], "--time must be a finite number >= 0"),
    (["--vessel", "tanker"], "vessel: 'tanker' is neither a preset"),
])
def test_bad_requests_are_refused_naming_them(recorded_run, tmp_path, capsys, arguments,
                                              message):
    assert main(["view", str(recorded_run), *arguments, "--out",
                 str(tmp_path / "x.png")]) == 1
    assert message in capsys.readouterr().err


def test_a_folder_without_a_bag_is_refused(tmp_path, capsys):
    assert main(["view", str(tmp_path), "--out", str(tmp_path / "x.png")]) == 1
    assert "no bag at" in capsys.readouterr().err
