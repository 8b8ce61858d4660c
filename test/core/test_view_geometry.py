"""The live view's geometry (core.view): hull, arrows, thrusters, trail, errors."""

import math

import numpy as np
import pytest

from vessel_control.core.errors import ParameterError, ShapeError
from vessel_control.core.reference.grid import ReferenceGrid
from vessel_control.core.reference.trajectories import StationKeepingTrajectory
from vessel_control.core.thrusters.layout import Thruster, ThrusterLayout
from vessel_control.core.view import (arrow_length, COLOURS, error_text, hull_outline,
                                      LiveView, to_earth, tracking_error)


def shapes(frame):
    return {shape.name: shape for shape in frame}


@pytest.mark.parametrize("length, beam", [(76.2, 18.0), (1.255, 0.29), (1.0, 0.2362)])
def test_the_hull_spans_its_length_and_beam_about_the_body_origin(length, beam):
    outline = hull_outline(length, beam)
    np.testing.assert_allclose(outline.min(axis=0), [-length / 2, -beam / 2])
    np.testing.assert_allclose(outline.max(axis=0), [length / 2, beam / 2])
    # Symmetric about the centre line, the stem on it.
    np.testing.assert_allclose(sorted(outline[:, 1]), sorted(-outline[:, 1]), atol=1e-12)
    assert [length / 2, 0.0] in outline.tolist()


@pytest.mark.parametrize("length, beam, message", [
    (0.0, 1.0, "length must be in"), (1.0, -1.0, "beam must be in"),
    (math.nan, 1.0, "length must be finite"), ("long", 1.0, "length must be a number")])
def test_a_bad_hull_is_refused_naming_it(length, beam, message):
    with pytest.raises(ParameterError, match=message):
        hull_outline(length, beam)


def test_body_points_are_rotated_by_the_yaw_and_moved_to_the_position():
    np.testing.assert_allclose(to_earth([[1.0, 0.0], [0.0, 2.0]], [10.0, 5.0, math.pi / 2]),
                               [[10.0, 6.0], [8.0, 5.0]], atol=1e-12)


def test_an_arrow_is_proportional_up_to_its_cap_and_nothing_without_a_reference():
    assert arrow_length(5.0, 10.0, 2.0) == 1.0
    assert arrow_length(-5.0, 10.0, 2.0) == 1.0
    assert arrow_length(50.0, 10.0, 2.0) == 3.0                 # capped at 1.5 x
    assert arrow_length(5.0, 0.0, 2.0) == 0.0
    assert arrow_length(math.nan, 10.0, 2.0) == 0.0


def test_the_trail_is_bounded_and_spaced():
    view = LiveView(1.0, 0.3, trail_points=5, trail_spacing=0.5)
    for k in range(40):
        view.record([0.1 * k, 0.0, 0.0])
    trail = np.array(view.trail)
    assert len(trail) == 5
    assert np.all(np.diff(trail[:, 0]) >= 0.5 - 1e-12)
    view.record([math.nan, 0.0, 0.0])                           # ignored
    assert len(view.trail) == 5


def test_without_a_reference_there_is_no_desired_pose_nor_errors():
    frame = shapes(LiveView(2.0, 0.5).frame([0.0, 0.0, 0.0]))
    assert set(frame) == {"hull"}


def test_the_errors_come_from_the_reference_at_the_odometry_stamp():
    hold = StationKeepingTrajectory((1.0, 2.0, 3.0))
    reference = ReferenceGrid(hold, 0, 10.0).window(0, 1_000_000_000)
    eta = np.array([1.5, 1.0, -3.0])
    e = tracking_error(eta, reference, 500_000_000)
    np.testing.assert_allclose(e, [0.5, -1.0, 2 * math.pi - 6.0], atol=1e-12)
    frame = shapes(LiveView(2.0, 0.5).frame(eta, 500_000_000, reference))
    assert frame["errors"].text == error_text(e, 0.5)
    assert "e_psi +16.23 deg" in frame["errors"].text
    assert {"desired", "ahead"} <= set(frame)


def test_without_a_capacity_the_force_arrow_is_scaled_by_the_largest_seen():
    view = LiveView(10.0, 2.0)
    first = shapes(view.frame([0.0, 0.0, 0.0], tau=[100.0, 0.0, 0.0]))["force"]
    np.testing.assert_allclose(first.points, [[0.0, 0.0], [10.0, 0.0]])
    second = shapes(view.frame([0.0, 0.0, 0.0], tau=[0.0, 50.0, 0.0]))["force"]
    np.testing.assert_allclose(second.points, [[0.0, 0.0], [0.0, 5.0]])


def test_a_thruster_astern_points_back_and_one_at_its_limit_is_grey():
    layout = ThrusterLayout([
        Thruster("aft", "fixed", x=-4.0, y=0.0, angle=0.0, k_forward=1.0, n_max=10.0),
        Thruster("bow", "tunnel", x=4.0, y=0.0, angle=math.pi / 2, k_forward=1.0,
                 n_max=10.0)])
    view = LiveView(10.0, 2.0, layout=layout, thruster_length=2.0)
    frame = shapes(view.frame([0.0, 0.0, 0.0], thrusters=([0.0, math.pi / 2], [-50.0, 100.0])))
    np.testing.assert_allclose(frame["thruster/aft"].points, [[-4.0, 0.0], [-5.0, 0.0]],
                               atol=1e-12)
    assert frame["thruster/aft"].colour == COLOURS["thruster"]
    np.testing.assert_allclose(frame["thruster/bow"].points, [[4.0, 0.0], [4.0, 2.0]],
                               atol=1e-12)
    assert frame["thruster/bow"].colour == COLOURS["limit"]
    with pytest.raises(ShapeError, match="thrusts must have shape"):
        view.frame([0.0, 0.0, 0.0], thrusters=([0.0, 0.0], [1.0]))
    with pytest.raises(ParameterError, match="thrusts must be finite"):
        view.frame([0.0, 0.0, 0.0], thrusters=([0.0, 0.0], [1.0, math.nan]))


@pytest.mark.parametrize("kwargs, error, message", [
    ({"tau_max": (1.0, 0.0, 1.0)}, ParameterError, r"tau_max\[1\] must be in"),
    ({"tau_max": (1.0, 1.0)}, ShapeError, "tau_max must have shape"),
    ({"trail_points": 1}, ParameterError, "trail_points must be an integer >= 2"),
    ({"trail_spacing": -1.0}, ParameterError, "trail_spacing must be finite and >= 0"),
])
def test_bad_view_settings_are_refused_naming_them(kwargs, error, message):
    with pytest.raises(error, match=message):
        LiveView(1.0, 0.3, **kwargs)
