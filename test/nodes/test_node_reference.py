"""
The pure helpers behind the nodes.

Reference grid and interpolation, parameter specs, message conversions.
"""

import math

import numpy as np
import pytest

from vessel_control.core.errors import ParameterError
from vessel_control.core.reference.grid import (grid_ns, quintic_hermite, ReferenceGrid,
                                                SampledReference, unwrap_yaw, unwrap_yaw_sequence)
from vessel_control.core.reference.trajectories import EllipseTrajectory, RestToRestTrajectory
from vessel_control.messages.build import (ns_to_duration, ns_to_stamp,
                                           reference_to_trajectory_msg, state_to_odometry,
                                           yaw_to_quaternion)
from vessel_control.messages.read import (MessageError, odometry_to_state, quaternion_to_yaw,
                                          stamp_to_ns, trajectory_msg_to_reference)
from vessel_control.params.controller import controller_settings
from vessel_control.params.plant import plant_settings
from vessel_control.params.schema import ParameterSpec


def test_quintic_hermite_reproduces_a_quintic_exactly():
    coefficients = np.array([0.3, -1.0, 2.0, 0.5, -0.7, 0.2])     # p(t) = sum c_i t^i

    def p(t, order=0):
        poly = np.polynomial.Polynomial(coefficients)
        return poly.deriv(order)(t) if order else poly(t)

    h, t0 = 0.7, 1.3
    ends = [(p(t), p(t, 1), p(t, 2)) for t in (t0, t0 + h)]
    for s in np.linspace(0.0, 1.0, 11):
        got = quintic_hermite(s, h, *ends[0], *ends[1])
        want = (p(t0 + s * h), p(t0 + s * h, 1), p(t0 + s * h, 2))
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


def test_sampled_reference_is_exact_on_points_and_close_between():
    trajectory = RestToRestTrajectory()
    grid = ReferenceGrid(trajectory, 5_000_000_000, 100.0)
    window = grid.window(7_000_000_000, 8_000_000_000)
    assert window.first_ns == 7_000_000_000 and window.last_ns == 8_000_000_000
    for j in (200, 250, 300):
        got = window.sample(5_000_000_000 + j * 10_000_000)
        for a, b in zip(got, trajectory.sample(j * 0.01)):
            assert np.array_equal(a, b)
    for t_ns in range(7_000_000_000, 8_000_000_000, 3_700_001):
        for a, b in zip(window.sample(t_ns), trajectory.sample((t_ns - 5e9) * 1e-9)):
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-8)
    with pytest.raises(ParameterError, match="outside the reference points"):
        window.sample(8_000_000_001)


def test_grid_before_the_start_holds_the_initial_pose_at_rest():
    grid = ReferenceGrid(EllipseTrajectory(), 1_000_000_000, 10.0)
    eta, eta_dot, eta_ddot = grid.point(-3)
    assert np.array_equal(eta, EllipseTrajectory().sample(0.0)[0])
    assert not eta_dot.any() and not eta_ddot.any()
    assert list(grid.indices(1_050_000_000, 1_250_000_000)) == [0, 1, 2, 3]
    assert grid.stamp(3) == 1_300_000_000


def test_grid_stamps_do_not_drift():
    period = 1e9 / 30.0                      # not an integer number of nanoseconds
    assert grid_ns(3_000_000, period) == 100_000_000_000_000
    assert [grid_ns(k, period) for k in range(4)] == [0, 33_333_333, 66_666_667, 100_000_000]


def test_unwrapping_keeps_values_that_need_none_bit_for_bit():
    assert unwrap_yaw(3.1, -3.1) == pytest.approx(-3.1 + 2 * math.pi)
    assert unwrap_yaw(0.1234567, 0.3) == 0.3
    yaws = np.array([3.0, 3.1, -3.1, -3.0, 3.1])
    np.testing.assert_allclose(unwrap_yaw_sequence(yaws),
                               [3.0, 3.1, 2 * math.pi - 3.1, 2 * math.pi - 3.0, 3.1],
                               rtol=0, atol=1e-15)
    continuous = np.linspace(0.0, 20.0, 50)
    assert np.array_equal(unwrap_yaw_sequence(continuous), continuous)


def test_sampled_reference_refuses_bad_points():
    with pytest.raises(ParameterError, match="strictly increasing"):
        SampledReference([0, 0], np.zeros((2, 3)), np.zeros((2, 3)), np.zeros((2, 3)))
    with pytest.raises(ParameterError, match=r"eta_dot must have shape \(2, 3\)"):
        SampledReference([0, 1], np.zeros((2, 3)), np.zeros((1, 3)), np.zeros((2, 3)))
    with pytest.raises(ParameterError, match="eta must be finite"):
        SampledReference([0], [[0.0, math.nan, 0.0]], np.zeros((1, 3)), np.zeros((1, 3)))


def test_stamps_and_orientation_round_trip():
    for ns in (0, 1, 999_999_999, 1_000_000_000, 1_797_274_000_123_456_789):
        assert stamp_to_ns(ns_to_stamp(ns)) == ns
        assert stamp_to_ns(ns_to_duration(ns)) == ns
    for psi in np.linspace(-3 * math.pi, 3 * math.pi, 37):
        assert abs(math.remainder(quaternion_to_yaw(yaw_to_quaternion(psi)) - psi,
                                  2 * math.pi)) < 1e-15
    eta, nu = np.array([1.5, -2.25, 0.75]), np.array([0.1, -0.2, 0.3])
    stamp, eta_back, nu_back = odometry_to_state(state_to_odometry(eta, nu, 42, "odom", "bl"))
    assert stamp == 42 and np.array_equal(nu_back, nu) and np.array_equal(eta_back[0:2], eta[0:2])
    assert abs(eta_back[2] - eta[2]) < 1e-15


def test_trajectory_message_round_trip_and_refusals():
    window = ReferenceGrid(EllipseTrajectory(), 0, 100.0).window(0, 200_000_000)
    msg = reference_to_trajectory_msg(window, "odom", "base_link")
    back = trajectory_msg_to_reference(msg)
    assert np.array_equal(back.times_ns, window.times_ns)
    np.testing.assert_allclose(back.eta, window.eta, rtol=0, atol=1e-15)
    assert np.array_equal(back.eta_dot, window.eta_dot)
    assert np.array_equal(back.eta_ddot, window.eta_ddot)
    msg.points[3].velocities = []
    with pytest.raises(MessageError, match=r"points\[3\].velocities must hold one entry"):
        trajectory_msg_to_reference(msg)
    msg = reference_to_trajectory_msg(window, "odom", "base_link")
    msg.points[5].accelerations[0].linear.y = math.inf
    with pytest.raises(MessageError, match=r"points\[5\].accelerations must be finite"):
        trajectory_msg_to_reference(msg)
    msg.joint_names = ["a", "b"]
    with pytest.raises(MessageError, match="joint_names must name one joint"):
        trajectory_msg_to_reference(msg)


@pytest.mark.parametrize("spec, value, message", [
    (ParameterSpec("a", 1.0, "d", low=0.0, low_open=True), 0.0, r"a must be in \(0, inf\)"),
    (ParameterSpec("a", 1.0, "d", low=0.0, high=1.0), 1.5, r"a must be in \[0, 1\]"),
    (ParameterSpec("a", 1.0, "d"), math.inf, "a must be finite"),
    (ParameterSpec("a", 1.0, "d"), "1.0", "a must be a number"),
    (ParameterSpec("a", 1.0, "d"), True, "a must be a number"),
    (ParameterSpec("n", 1, "d", low=1), 0, r"n must be in \[1, inf\)"),
    (ParameterSpec("n", 1, "d"), 1.0, "n must be an integer"),
    (ParameterSpec("s", "x", "d", choices=("x", "y")), "z", "s must be one of x, y"),
    (ParameterSpec("v", [1.0, 2.0], "d", length=2), [1.0], "v must have 2 elements"),
    (ParameterSpec("v", [1.0, 2.0, 3.0], "d", multiple_of=3), [1.0] * 4, "multiple of 3"),
    (ParameterSpec("v", [1.0], "d", low=0.0), [1.0, -1.0], r"v\[1\] must be in \[0, inf\)"),
    (ParameterSpec("l", ["x"], "d", choices=("x",)), ["x", "q"], "l entries must be among x"),
])
def test_parameter_specs_refuse_bad_values(spec, value, message):
    with pytest.raises(ParameterError, match=message):
        spec.check(value)


def test_builders_refuse_unknown_names_and_build_the_core_objects():
    with pytest.raises(ParameterError, match="unknown parameter.*gains.kp"):
        controller_settings({"gains.kp": 1.0})
    settings = controller_settings({"tau_max": [5.0, 5.0, 1.0], "gains.k_p": 3.0})
    assert settings.gains.tau_max == (5.0, 5.0, 1.0) and settings.gains.k_p == 3.0
    assert controller_settings({}).tau_max is None
    plant = plant_settings({"disturbance.models": ["paper", "constant"],
                            "disturbance.constant.value": [1.0, 0.0, 0.0]})
    assert [type(p).__name__ for p in plant.disturbance.parts] == ["PaperDisturbance",
                                                                   "ConstantDisturbance"]


@pytest.mark.parametrize("field", ["pose.pose.position.y", "twist.twist.angular.z",
                                   "pose.pose.orientation.w"])
def test_non_finite_odometry_fields_are_named(field):
    msg = state_to_odometry([1.0, 2.0, 0.3], [0.1, 0.0, 0.0], 0, "odom", "base_link")
    *path, last = field.split(".")
    target = msg
    for part in path:
        target = getattr(target, part)
    setattr(target, last, math.nan)
    expected = "pose.pose.orientation" if "orientation" in field else field
    with pytest.raises(MessageError, match=f"{expected} must be finite"):
        odometry_to_state(msg)


def test_a_zero_quaternion_is_refused():
    msg = state_to_odometry([1.0, 2.0, 0.3], [0.1, 0.0, 0.0], 0, "odom", "base_link")
    msg.pose.pose.orientation.z = 0.0
    msg.pose.pose.orientation.w = 0.0
    with pytest.raises(MessageError, match="zero quaternion"):
        odometry_to_state(msg)
