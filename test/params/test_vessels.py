"""Vessel descriptions: the presets, their numbers, the plant's ``vessel`` and ``current.*``."""

import math

import numpy as np
import pytest
import yaml

from vessel_control.core.errors import ParameterError
from vessel_control.core.vessel.current import Current
from vessel_control.core.vessel.model import (CYBERSHIP2_QUADRATIC, FossenModel, PAPER_D,
                                              PAPER_M, VesselModel)
from vessel_control.params.plant import plant_settings
from vessel_control.params.vessels import load_vessel, PRESETS

SUPPLY_MASS, SUPPLY_LENGTH, G = 6.0e6, 76.2, 9.81


@pytest.mark.parametrize("name", PRESETS)
def test_every_preset_loads_and_is_a_valid_vessel(name):
    vessel = load_vessel(name)
    assert vessel.name == name and vessel.source.endswith(f"vessels/{name}.yaml")
    np.testing.assert_array_equal(vessel.M, vessel.M.T)
    assert np.linalg.eigvalsh(vessel.M).min() > 0.0
    assert np.linalg.eigvalsh(0.5 * (vessel.D + vessel.D.T)).min() >= 0.0
    assert vessel.mass > 0.0 and vessel.length > 0.0
    assert all(x > 0.0 for x in vessel.tau_max)
    model = vessel.model()
    assert type(model) is (FossenModel if vessel.kind == "fossen" else VesselModel)
    # The same preset by path, and by path with the extension.
    assert load_vessel(vessel.source).M.tolist() == vessel.M.tolist()


def test_the_paper_preset_is_todays_default_model_to_the_bit():
    vessel = load_vessel("paper")
    assert (vessel.units, vessel.mass, vessel.length) == ("bis", 1.0, 1.0)
    np.testing.assert_array_equal(vessel.M, PAPER_M)
    np.testing.assert_array_equal(vessel.D, PAPER_D)
    model = plant_settings({"vessel": "paper"}).model
    assert type(model) is VesselModel
    np.testing.assert_array_equal(model.M, plant_settings({}).model.M)
    np.testing.assert_array_equal(model.D, plant_settings({}).model.D)
    assert vessel.tau_max == (math.inf,) * 3


def test_supply_is_the_papers_vessel_in_si():
    """Turned back to bis with m = 6.0e6 kg, L = 76.2 m, g = 9.81, it is VesselModel's."""
    vessel = load_vessel("supply")
    assert (vessel.units, vessel.mass, vessel.length) == ("SI", SUPPLY_MASS, SUPPLY_LENGTH)
    m, L = SUPPLY_MASS, SUPPLY_LENGTH
    # m for the masses, m L off the diagonal, m L^2 for the yaw inertia.
    scale_m = m * np.outer([1.0, 1.0, L], [1.0, 1.0, L])
    frequency = math.sqrt(G / L)
    np.testing.assert_allclose(vessel.M / scale_m, VesselModel().M, rtol=0, atol=1e-12)
    np.testing.assert_allclose(vessel.D / (scale_m * frequency), VesselModel().D, rtol=0,
                               atol=1e-12)
    # The same as Fossen's T^-1 form (PythonVehicleSimulator's supply.py): m T M_bis T.
    T = np.diag([1.0, 1.0, L])
    np.testing.assert_allclose(vessel.M, m * T @ PAPER_M @ T, rtol=1e-14)
    np.testing.assert_allclose(vessel.D, m * frequency * T @ PAPER_D @ T, rtol=1e-14)
    # Its capacities from the six thrusters (four tunnel, two main), each axis alone.
    tunnel, main = 3.2 * 250 ** 2, 31.2 * 160 ** 2
    np.testing.assert_allclose(vessel.tau_max, [2 * main, 4 * tunnel,
                                                tunnel * (30 + 22 + 22 + 30) + main * 2 * 8],
                               rtol=1e-12)


def test_cybership2_is_the_lab_vessel_with_its_quadratic_damping():
    vessel = load_vessel("cybership2")
    m, I_z, x_g = 23.8, 1.76, 0.046
    X_udot, Y_vdot, Y_rdot, N_vdot, N_rdot = -2.0, -10.0, 0.0, 0.0, -1.0
    np.testing.assert_allclose(vessel.M, [[m - X_udot, 0, 0],
                                          [0, m - Y_vdot, m * x_g - Y_rdot],
                                          [0, m * x_g - N_vdot, I_z - N_rdot]], rtol=1e-14)
    X_u, Y_v, Y_r, N_v, N_r = -0.7225, -0.8612, 0.1079, 0.1052, -0.5
    np.testing.assert_array_equal(vessel.D, -np.array([[X_u, 0, 0], [0, Y_v, Y_r],
                                                       [0, N_v, N_r]]))
    assert (vessel.mass, vessel.length) == (23.8, 1.255)
    model = vessel.model()
    assert model.coriolis == 1.0 and model.quadratic == 1.0
    assert model.coefficients == CYBERSHIP2_QUADRATIC       # SI, as identified
    # The plant's scales still apply to a vessel's terms.
    scaled = plant_settings({"vessel": "cybership2", "model.coriolis": 0.5,
                             "model.quadratic_damping": 0.0}).model
    assert (scaled.coriolis, scaled.quadratic) == (0.5, 0.0)


GOOD = {"name": "test", "units": "SI", "mass": 10.0, "length": 2.0,
        "M": [[12.0, 0.0, 0.0], [0.0, 15.0, 0.5], [0.0, 0.5, 3.0]],
        "D": [[1.0, 0.0, 0.0], [0.0, 2.0, 0.1], [0.0, 0.1, 0.5]]}


def write(tmp_path, document):
    path = tmp_path / "boat.yaml"
    path.write_text(yaml.safe_dump(document) if isinstance(document, dict) else document)
    return str(path)


def test_a_description_file_of_ones_own_loads(tmp_path):
    vessel = load_vessel(write(tmp_path, GOOD))
    assert vessel.kind == "paper" and vessel.tau_max == (math.inf,) * 3
    assert vessel.beam is None             # optional: only the live view's hull needs it
    assert load_vessel(write(tmp_path, {**GOOD, "beam": 0.5})).beam == 0.5
    assert type(vessel.model()) is VesselModel


@pytest.mark.parametrize("change, message", [
    ({"M": [[12.0, 0.0, 0.0], [0.0, 15.0, 0.5], [0.0, 0.4, 3.0]]}, "M must be symmetric"),
    ({"M": [[12.0, 0.0, 0.0], [0.0, -15.0, 0.0], [0.0, 0.0, 3.0]]},
     "M must be positive definite"),
    ({"M": [[12.0, 0.0], [0.0, 15.0]]}, "M must be 3 rows of 3 numbers"),
    ({"M": [[12.0, 0.0, 0.0], [0.0, "a", 0.0], [0.0, 0.0, 3.0]]},
     r"M\[1\]\[1\] must be a number, got 'a'"),
    ({"D": [[1.0, 0.0, 0.0], [0.0, 0.5, 7.25], [0.0, 0.0, 1.9]]},
     "D must be positive semi-definite, the smallest eigenvalue of its symmetric part"),
    ({"D": [[1.0, 0.0, 0.0], [0.0, math.nan, 0.0], [0.0, 0.0, 1.0]]},
     r"D\[1\]\[1\] must be finite, got nan"),
    ({"mass": 0.0}, "mass must be > 0, got 0"),
    ({"length": -1.0}, "length must be > 0, got -1"),
    ({"beam": 0.0}, "beam must be > 0, got 0"),
    ({"beam": None}, "beam must be a number, got None"),
    ({"beam": math.inf}, "beam must be finite, got inf"),
    ({"mass": "heavy"}, "mass must be a number, got 'heavy'"),
    ({"units": "imperial"}, "units must be one of SI, bis, got 'imperial'"),
    ({"model": "fosen"}, "model must be one of paper, fossen, got 'fosen'"),
    ({"coriolis": True}, "coriolis and quadratic_damping need model: fossen"),
    ({"model": "fossen", "coriolis": "yes"}, "coriolis must be true or false"),
    ({"model": "fossen", "quadratic_damping": {"Y_|v|vv": 1.0}},
     r"quadratic_damping: unknown coefficient\(s\): Y_\|v\|vv \(did you mean Y_\|v\|v\?\)"),
    ({"model": "fossen", "quadratic_damping": {"X_|u|u": "x"}},
     r"quadratic_damping.X_\|u\|u must be a number"),
    ({"model": "fossen", "M": [[12.0, 1.0, 0.0], [1.0, 15.0, 0.5], [0.0, 0.5, 3.0]]},
     r"M: Fossen's 3-DOF form needs M\[0, 1\] = M\[0, 2\] = 0"),
    ({"tau_max": [1.0, 2.0]}, r"tau_max must be 3 numbers \[X \(N\), Y \(N\), N \(N m\)\]"),
    ({"tau_max": [1.0, 0.0, 1.0]}, r"tau_max\[1\] must be > 0, got 0"),
    ({"masss": 1.0}, r"unknown field\(s\): masss \(did you mean mass\?\)"),
    ({"name": ""}, "name must be a non-empty string"),
])
def test_a_bad_description_is_refused_naming_the_file_and_the_field(tmp_path, change, message):
    path = write(tmp_path, {**GOOD, **change})
    with pytest.raises(ParameterError, match=message) as raised:
        load_vessel(path)
    assert str(raised.value).startswith(path)


@pytest.mark.parametrize("text, message", [
    ("- a list\n", "a vessel description must be a mapping of fields, got list"),
    ("name: x\nunits: SI\n", "missing field(s): mass, length, M, D"),
    ("name: [unclosed\n", "cannot read a vessel description"),
])
def test_a_file_that_is_no_description_is_refused_naming_it(tmp_path, text, message):
    path = write(tmp_path, text)
    with pytest.raises(ParameterError, match=message.replace("(", r"\(").replace(")", r"\)")):
        load_vessel(path)


def test_the_plant_takes_a_vessel_by_name():
    settings = plant_settings({"vessel": "supply"})
    assert type(settings.model) is VesselModel
    np.testing.assert_array_equal(settings.model.M, load_vessel("supply").M)
    assert type(plant_settings({"vessel": "cybership2"}).model) is FossenModel


@pytest.mark.parametrize("values, message", [
    ({"vessel": "supply", "model.M": [2.0, 0, 0, 0, 2.0, 0, 0, 0, 2.0]},
     r"vessel and model.M are both set \(vessel = 'supply'\)"),
    ({"vessel": "supply", "model.D": [1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0]},
     "vessel and model.D are both set"),
    ({"vessel": "cybership2", "model.kind": "fossen"}, "vessel and model.kind are both set"),
    ({"vessel": "supply", "model.coriolis": 0.5},
     "model.coriolis applies to model.kind fossen only, got model.coriolis = 0.5 with "
     "vessel 'supply', a linear model"),
    ({"vessel": "tanker"}, "vessel: 'tanker' is neither a preset"),
    ({"current.speed": -1.0}, r"current.speed must be in \[0, inf\), got -1"),
    ({"current.speed": 0.1, "current.direction": math.nan},
     "current.direction must be finite, got nan"),
    ({"current.speed": 0.1, "current.variation.sigma": -0.1},
     "current.variation.sigma must be in"),
    ({"current.speed": 0.1, "current.variation.time_constant": 0.0},
     "current.variation.time_constant must be in"),
    ({"current.speed": 0.1, "current.variation.seed": -2}, "current.variation.seed must be"),
])
def test_the_plant_refuses_a_bad_vessel_or_current_naming_the_parameter(values, message):
    with pytest.raises(ParameterError, match=message):
        plant_settings(values)


def test_a_bad_vessel_file_is_refused_by_the_plant_naming_the_file(tmp_path):
    path = write(tmp_path, {**GOOD, "mass": -1.0})
    with pytest.raises(ParameterError, match=f"vessel: {path}: mass must be > 0"):
        plant_settings({"vessel": path})


def test_the_current_is_none_in_still_water_and_built_from_its_parameters():
    assert plant_settings({}).current is None
    current = plant_settings({"current.speed": 0.5, "current.direction": 1.0,
                              "current.variation.sigma": 0.05,
                              "current.variation.time_constant": 30.0,
                              "current.variation.dt": 0.2,
                              "current.variation.seed": 4}).current
    assert isinstance(current, Current)
    assert (current.speed, current.direction, current.sigma, current.time_constant,
            current.dt, current.seed) == (0.5, 1.0, 0.05, 30.0, 0.2, 4)
    # A speed of 0 that varies is a current too.
    assert plant_settings({"current.variation.sigma": 0.1}).current is not None


def _launch_module(name):
    import importlib.util
    import os

    pytest.importorskip("launch_ros", reason="needs launch_ros (the ros2 tools or ROS 2)")
    path = os.path.join(os.path.dirname(__file__), "..", "..", "launch", name)
    spec = importlib.util.spec_from_file_location(name.split(".")[0] + "_launch", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _plant_rules(node):
    from launch_ros.parameter_descriptions import Parameter

    rules = {}
    for item in node._Node__parameters:
        if isinstance(item, Parameter):
            name = "".join(part.text for part in item.name)
            rules[name] = item.value
    return rules


@pytest.mark.parametrize("vessel", ["", "supply"])
def test_the_launchs_vessel_argument_reaches_the_plant_only(vessel):
    launch = _launch_module("vessel.launch.py")
    assert "vessel" in [name for name, _, _ in launch.ARGUMENTS]
    nodes = launch.vessel_nodes("ellipse", "lockstep", vessel=vessel)
    by_name = {node._Node__node_name: node for node in nodes}
    plant = _plant_rules(by_name["plant_simulator"])
    assert ("vessel" in plant) == bool(vessel)
    if vessel:
        assert plant["vessel"] == vessel
    assert "vessel" not in _plant_rules(by_name["adaptive_controller"])


@pytest.mark.parametrize("name, length, beam", [("supply", 76.2, 18.0),
                                                ("cybership2", 1.255, 0.29),
                                                ("paper", 1.0, 0.2362)])
def test_the_presets_give_the_hull_s_length_and_beam(name, length, beam):
    vessel = load_vessel(name)
    assert (vessel.length, vessel.beam) == (length, beam)
