"""
Bad parameter values, at start-up and at runtime, each refused with a reason naming it.

At runtime the running values stay.
"""

import math
import re

import pytest
from rclpy.parameter import Parameter

from vessel_control.nodes.adaptive_controller import AdaptiveControllerNode
from vessel_control.nodes.parameters import STARTUP_ERRORS
from vessel_control.nodes.trajectory_generator import TrajectoryGenerator

NOT_PD = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, -0.5]          # an eigenvalue -0.5
NOT_SYMMETRIC = [1.0, 0.5, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
LINEARIZING = {"law": "linearizing"}
RESTS = {"trajectory.type": "rest_to_rest"}

# (node, base overrides, parameter, bad value, what the reason must say)
TABLE = [
    (AdaptiveControllerNode, {}, "gains.k_p", -10.0, "gains.k_p"),   # the ROS range says it
    (AdaptiveControllerNode, {}, "gains.k_p", 0.0, r"gains.k_p must be in \(0, inf\)"),
    (AdaptiveControllerNode, {}, "gains.k_p", math.nan, "gains.k_p"),
    (AdaptiveControllerNode, {}, "gains.k_i", -1.0, "gains.k_i"),
    (AdaptiveControllerNode, {}, "gains.kappa", 0.0, "gains.kappa"),
    (AdaptiveControllerNode, {}, "gains.rho", 0.0, "gains.rho"),
    (AdaptiveControllerNode, {}, "gains.rho", 1.5, "gains.rho"),
    (AdaptiveControllerNode, {}, "gains.rho", -0.5, "gains.rho"),
    (AdaptiveControllerNode, {}, "gains.lam", [1.0, -2.0, 2.0], r"gains.lam\[1\] must be in"),
    (AdaptiveControllerNode, {}, "gains.lam", [0.0, 2.0, 2.0], r"gains.lam\[0\] must be in"),
    (AdaptiveControllerNode, {}, "gains.lam", [1.0, 2.0], "gains.lam must have 3 elements"),
    (AdaptiveControllerNode, {}, "gains.lam", [1.0, math.nan, 2.0],
     r"gains.lam\[1\] must be finite"),
    (AdaptiveControllerNode, {}, "gains.beta", [0.01, -0.01, 0.01], r"gains.beta\[1\]"),
    (AdaptiveControllerNode, {}, "gains.nominal_inertia", [1.0, 1.0, 0.0],
     r"gains.nominal_inertia\[2\]"),
    (AdaptiveControllerNode, {}, "gains.z_max", -1.0, "gains.z_max"),
    (AdaptiveControllerNode, {}, "gains.k_hat_max", 0.0, "gains.k_hat_max"),
    (AdaptiveControllerNode, {}, "tau_max", [1.0, 1.0], "tau_max must have 3 elements"),
    (AdaptiveControllerNode, {}, "tau_max", [1.0, -1.0, 1.0], r"tau_max\[1\] must be in"),
    (AdaptiveControllerNode, {}, "tau_max", [1.0, math.nan, 1.0], r"tau_max\[1\] must be finite"),
    (AdaptiveControllerNode, {}, "state_timeout", 0.0, "state_timeout"),
    (AdaptiveControllerNode, {}, "state_timeout", math.nan, "state_timeout"),
    (AdaptiveControllerNode, {}, "input_limits.velocity", -1.0, "input_limits.velocity"),
    (AdaptiveControllerNode, LINEARIZING, "model.M", NOT_PD, "model.M must be positive definite"),
    (AdaptiveControllerNode, LINEARIZING, "model.M", NOT_SYMMETRIC, "model.M must be symmetric"),
    (AdaptiveControllerNode, LINEARIZING, "model.M", [1.0] * 8, "model.M must have 9 elements"),
    (AdaptiveControllerNode, LINEARIZING, "model.D", [math.nan] + [0.0] * 8,
     r"model.D\[0\] must be finite"),
    (AdaptiveControllerNode, LINEARIZING, "gains.k_p", -1.0, "gains.k_p"),
    (TrajectoryGenerator, RESTS, "trajectory.rest_to_rest.t_final", 0.0,
     "trajectory.rest_to_rest.t_final must be greater than t_start"),
    (TrajectoryGenerator, RESTS, "trajectory.rest_to_rest.t_final", -5.0,
     "trajectory.rest_to_rest.t_final must be greater than t_start"),
    (TrajectoryGenerator, RESTS, "trajectory.rest_to_rest.t_start", 20.0,
     "t_final must be greater than t_start"),
    (TrajectoryGenerator, RESTS, "trajectory.rest_to_rest.eta_final", [1.0, 2.0],
     "trajectory.rest_to_rest.eta_final must have 3 elements"),
    (TrajectoryGenerator, {}, "trajectory.ellipse.semi_axis_x", math.nan,
     "trajectory.ellipse.semi_axis_x must be finite"),
    (TrajectoryGenerator, {}, "trajectory.ellipse.center", [0.0], "center must have 2 elements"),
]
# Start-up only: periods fixed for the node's life (read-only at runtime).
STARTUP_ONLY = [
    (TrajectoryGenerator, {}, "publish_rate_hz", -10.0, "publish_rate_hz"),
    (TrajectoryGenerator, {}, "sample_rate_hz", 0.0, r"sample_rate_hz must be in \(0, inf\)"),
    (TrajectoryGenerator, {}, "horizon", -0.3, "horizon"),
    (TrajectoryGenerator, {}, "horizon", 0.1, "horizon must exceed the publish period"),
    (AdaptiveControllerNode, {}, "rate_hz", -100.0, "rate_hz"),
]


def _id(row):
    node_class, base, name, value, _ = row
    variant = "".join(f"-{v}" for v in base.values())
    return f"{node_class.NODE_NAME}{variant}-{name}={value}"


@pytest.mark.parametrize("node_class, base, name, value, message", TABLE + STARTUP_ONLY,
                         ids=[_id(r) for r in TABLE + STARTUP_ONLY])
def test_refused_at_start_up_naming_the_parameter(ros, node_class, base, name, value, message):
    with pytest.raises(STARTUP_ERRORS, match=message):
        ros.start_active(node_class, dict(base, **{name: value}))


@pytest.mark.parametrize("node_class, base, name, value, message", TABLE,
                         ids=[_id(r) for r in TABLE])
def test_refused_at_runtime_and_the_running_values_stay(ros, node_class, base, name, value,
                                                        message):
    node = ros.start_active(node_class, base)
    before = node.get_parameter(name).value
    settings = node.settings
    law = getattr(node, "law", None)
    (result,) = node.set_parameters([Parameter(name, value=value)])
    assert not result.successful
    assert name.split(".")[-1] in result.reason and re.search(message, result.reason), \
        result.reason
    now = node.get_parameter(name).value
    assert list(now) == list(before) if isinstance(before, (list, tuple)) or hasattr(
        before, "tolist") else now == before
    assert node.settings is settings and getattr(node, "law", None) is law


@pytest.mark.parametrize("name", [row[2] for row in STARTUP_ONLY])
def test_periods_are_read_only_at_runtime(ros, name):
    node_class = next(row[0] for row in STARTUP_ONLY if row[2] == name)
    node = ros.start_active(node_class)
    (result,) = node.set_parameters([Parameter(name, value=1.0)])
    assert not result.successful and f"read-only parameter: {name}" in result.reason


def test_a_valid_new_trajectory_at_runtime_keeps_the_time_base(ros):
    node = ros.start(TrajectoryGenerator, RESTS)
    assert ros.spin_until(lambda: node.grid is not None)
    start = node.grid.start_ns
    (result,) = node.set_parameters([Parameter("trajectory.rest_to_rest.t_final", value=30.0)])
    assert result.successful, result.reason
    assert node.grid.start_ns == start and node.grid.trajectory.t_final == 30.0
