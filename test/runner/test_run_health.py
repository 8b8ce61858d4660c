"""A run says when its numbers cannot be trusted: the health section and the exit status."""

import math

import numpy as np
import pytest

from vessel_control.params.controller import InputLimits
from vessel_control.params.experiments import ellipse_experiment, rest_to_rest_experiment
from vessel_control.runner.engine import run_scenario
from vessel_control.runner.health import run_health


@pytest.fixture(scope="module")
def result():
    return rest_to_rest_experiment(1.0).run("adaptive", 100.0, integrator="rk4", substeps=2)


HEALTHY = {"plant_running": True, "plant_finite": True, "dropped": 0, "zero_wrenches": 0,
           "expected_steps": 100, "limits": InputLimits()}


@pytest.mark.parametrize("changes, problem", [
    ({"plant_running": False}, "the plant stopped on a non-finite state"),
    ({"plant_finite": False}, "the plant stopped on a non-finite state"),
    ({"dropped": 4}, "4 message(s) were dropped"),
    ({"zero_wrenches": 12}, "12 zero wrench(es) were sent"),
    ({"expected_steps": 200}, "only 100 of the 200 control steps happened (50 %"),
    ({"limits": InputLimits(position=0.05)}, "the state left the input limits"),
    ({"limits": InputLimits(velocity=0.01)}, "the state left the input limits"),
])
def test_each_fault_is_named(result, changes, problem):
    health = run_health(result, **dict(HEALTHY, **changes))
    assert len(health["problems"]) == 1 and problem in health["problems"][0], health


def test_a_healthy_run_has_no_problem_and_96_percent_of_the_steps_is_enough(result):
    assert run_health(result, **HEALTHY)["problems"] == []
    assert run_health(result, **dict(HEALTHY, expected_steps=104))["problems"] == []
    assert run_health(result, **dict(HEALTHY, expected_steps=106))["problems"]


def test_a_non_finite_state_is_unhealthy_even_if_the_rows_are_cut(result):
    broken = rest_to_rest_experiment(1.0).run("adaptive", 100.0, integrator="rk4", substeps=2)
    broken.nu[-1, 0] = math.nan
    assert "the state left the input limits" in run_health(broken, **HEALTHY)["problems"][0]


def test_a_diverging_lockstep_run_stops_and_says_why(tmp_path):
    """The literal law diverges: the controller drops the odometry, the run is abandoned."""
    bad = tmp_path / "explicit.yaml"
    text = open(ellipse_experiment().path, encoding="utf-8").read()
    bad.write_text(text.replace("discretization: implicit", "discretization: explicit")
                   .replace("timeout: 1.0", "timeout: 0.2")
                   .replace("on_timeout: wait", "on_timeout: hold"))
    with pytest.raises(RuntimeError, match="unhealthy run: the controller stopped answering"):
        run_scenario(str(bad), duration=5.0)


def test_a_healthy_lockstep_run_reports_its_health():
    run = run_scenario("ellipse", duration=1.0)
    health = run.info["health"]
    assert health["problems"] == [] and health["steps"] == health["expected_steps"] == 100
    assert np.isclose(health["step_share"], 1.0)
