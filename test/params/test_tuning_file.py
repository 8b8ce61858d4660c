"""
The tuning rule on a vessel description, and the files it writes.

config/supply_dp.yaml and config/supply_move.yaml are its output; they hold behind the lag.
"""

import math

import numpy as np
import pytest

from vessel_control.core.errors import ParameterError
from vessel_control.core.loop.sampled import simulate_sampled
from vessel_control.params.controller import controller_settings
from vessel_control.params.experiments import load_experiment
from vessel_control.params.files import load_parameters_file, node_parameters, resolve_config
from vessel_control.params.tuning_file import tune_vessel, tuning_document
from vessel_control.params.vessels import load_vessel

G = 9.81


def test_an_si_vessel_is_tuned_in_its_bis_units():
    supply = load_vessel("supply")
    result = tune_vessel(supply, 10.0, 0.2, 1.0)
    time_unit = math.sqrt(76.2 / G)
    assert result.scaling is not None and result.time_unit == pytest.approx(time_unit)
    gains = result.tuning.gains
    # The Earth x and y axes take the smaller of surge and sway inertia, in units of m.
    np.testing.assert_allclose(gains["model_inertia"], [1.1274, 1.1274, 0.1274], rtol=1e-12)
    force = 6.0e6 * G
    np.testing.assert_allclose(gains["tau_max"], np.array(supply.tau_max)
                               / [force, force, force * 76.2], rtol=1e-12)
    assert gains["loop_delay"] == pytest.approx(0.2 / time_unit)
    # The same as the core's rule on bis time directly.
    assert result.tuning.bandwidth == pytest.approx(
        tune_vessel(load_vessel("paper"), 10.0 * time_unit, 0.2 / time_unit,
                    1.0 / time_unit, supply.tau_max).tuning.bandwidth)


def test_the_paper_vessel_is_tuned_in_its_own_units():
    result = tune_vessel(load_vessel("paper"), 10.0)
    assert result.scaling is None and result.time_unit == 1.0
    assert result.tuning.gains["lam"] == [1.0, 2.0, 2.0]       # the paper's, carried
    with pytest.raises(ParameterError, match="scaling bis needs a vessel in SI"):
        tune_vessel(load_vessel("paper"), 10.0, scaling="bis")


@pytest.mark.parametrize("arguments, message", [
    ((0.0,), "rate_hz"), ((10.0, -1.0), "delay"), ((10.0, 0.0, math.nan), "lag"),
    ((10.0, 0.0, 0.0, (1.0, 2.0)), "capacity"), ((10.0, 0.0, 0.0, None, "si"), "scaling"),
])
def test_bad_tuning_inputs_are_refused_by_name(arguments, message):
    with pytest.raises(ParameterError, match=message):
        tune_vessel(load_vessel("supply"), *arguments)


def _written(folder, text):
    path = folder / "rule.yaml"
    path.write_text(text, encoding="utf-8")
    return str(path)


def _controller(path):
    """Build the controller's settings from a parameters file, as the node does."""
    return controller_settings(node_parameters(load_parameters_file(path),
                                               "adaptive_controller"))


def test_a_written_file_gives_the_rules_gains(tmp_path):
    result = tune_vessel(load_vessel("supply"), 10.0, 0.1, 1.0)
    path = tmp_path / "tuned.yaml"
    path.write_text(tuning_document(result), encoding="utf-8")
    settings = _controller(str(path))
    gains = result.tuning.gains
    for name in ("k_p", "k_i", "lam", "nominal_inertia", "model_inertia", "k_hat0"):
        np.testing.assert_allclose(getattr(settings.gains, name), gains[name], rtol=1e-15,
                                   err_msg=name)
    assert settings.gains.kappa == gains["kappa"]
    np.testing.assert_allclose(settings.gains.z_max, gains["integral_knee"], rtol=1e-15)
    np.testing.assert_allclose(settings.gains.integral_knee, gains["integral_knee"],
                               rtol=1e-15)
    assert settings.gains.loop_delay == 0.1 and settings.scaling.length == 76.2
    assert settings.tau_max == load_vessel("supply").tau_max and settings.rate_hz == 10.0
    text = path.read_text(encoding="utf-8")
    assert "delay margin" in text and "bandwidth" in text


def test_the_supply_vessels_braking_is_half_the_least_deceleration_of_each_axis():
    vessel = load_vessel("supply")
    braking = tune_vessel(vessel, 10.0, 0.0, 3.0).tuning.gains["braking"]
    g = 9.81                                     # bis acceleration: g (the law's units)
    surge, sway, yaw = (c / vessel.M[i][i] for i, c in enumerate(vessel.tau_max))
    length = vessel.length
    assert braking[0] == braking[1] == pytest.approx(0.5 * min(surge, sway) / g, rel=1e-3)
    assert braking[2] == pytest.approx(0.5 * yaw * length / g, rel=1e-3)
    assert tune_vessel(load_vessel("paper"), 10.0).tuning.gains["braking"] == [math.inf] * 3


@pytest.mark.parametrize("config", ["supply_dp", "supply_move"])
def test_the_shipped_supply_files_are_the_rules_output(config, tmp_path):
    written = _controller(resolve_config(config))
    result = tune_vessel(load_vessel("supply"), 10.0, 0.0, 3.0)
    rule = _controller(_written(tmp_path, tuning_document(result, "lockstep")))
    assert written.gains == rule.gains and written.tau_max == rule.tau_max
    assert written.mode == "lockstep" and written.rate_hz == 10.0


def test_supply_station_keeping_holds_behind_a_one_second_lag():
    # The vessel's own shaft time constant, T_n = 1 s, as a first-order lag on the wrench,
    # 0.5 m/s current towards 45 deg, 10 Hz: within 0.1 m and 0.5 deg after 60 s.
    experiment = load_experiment("supply_dp", 120.0)
    run = simulate_sampled(**experiment.sampled_arguments(), command_filter=1.0)
    late = run.t >= 60.0
    assert np.max(np.hypot(run.e[late, 0], run.e[late, 1])) < 0.1
    assert np.degrees(np.max(np.abs(run.e[late, 2]))) < 0.5


@pytest.mark.parametrize("lag, tracking", [(None, 0.5), (1.0, 1.0)])
def test_the_supply_move_tracks_and_stops_on_the_final_pose(lag, tracking):
    # Ideal actuators: within 0.5 m of the moving reference (0.47 m here); behind the 1 s
    # lag within 1 m (0.53 m); either way on the final pose 10 s after it stops.
    experiment = load_experiment("supply_move", 80.0)
    run = simulate_sampled(**experiment.sampled_arguments(), command_filter=lag)
    assert np.max(np.hypot(run.e[:, 0], run.e[:, 1])) < tracking
    late = run.t >= 70.0
    assert np.max(np.hypot(run.e[late, 0], run.e[late, 1])) < 0.1
    assert np.degrees(np.max(np.abs(run.e[late, 2]))) < 0.5


@pytest.mark.parametrize("extra, k_hat_max, z_max", [
    ({}, 0.5, 1.0),                                     # from the capacity and the knee
    ({"integral_knee": 2.0}, 0.5, 2.0),
    ({"k_hat_max": 7.0, "z_max": 3.0}, 7.0, 3.0),       # given bounds are kept
    ({"k_hat0": [0.9, 0.9, 0.9]}, 0.9, 1.0),            # not below K_hat(0)
])
def test_a_known_capacity_bounds_z_and_k_hat_by_default(extra, k_hat_max, z_max):
    values = {"tau_max": [2.0, 0.5, 1.0]}
    values.update({f"gains.{name}": value for name, value in extra.items()})
    gains = controller_settings(values).gains
    assert gains.axes("k_hat_max") == (k_hat_max,) * 3 and gains.axes("z_max") == (z_max,) * 3
    unbounded = controller_settings({}).gains
    assert math.isinf(unbounded.k_hat_max) and math.isinf(unbounded.z_max)
