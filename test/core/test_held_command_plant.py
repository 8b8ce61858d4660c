"""The plant as the simulator node steps it (core, no ROS): split commands, watchdog, stop."""

import numpy as np
import pytest

from vessel_control.core.disturbances import ConstantDisturbance, PaperDisturbance
from vessel_control.core.errors import ParameterError
from vessel_control.core.vessel.integration import integrate_plant
from vessel_control.core.vessel.model import FossenModel, VesselModel
from vessel_control.core.vessel.plant import HeldCommandPlant

STATE = np.array([1.0, 2.0, 0.3, 0.1, 0.0, 0.05])
TAU = np.array([2.0, -1.0, 0.3])
MS = 1_000_000


def plant():
    return HeldCommandPlant(VesselModel(), PaperDisturbance(), STATE, "rk4", 10, 0.01)


def test_one_period_is_the_offline_step_exactly():
    p = plant()
    p.command = TAU
    assert p.integrate(0.2, 0.2 + 0.01)
    expected = integrate_plant(VesselModel(), PaperDisturbance(), STATE, TAU, 0.2, 0.21,
                               "rk4", 10)
    np.testing.assert_allclose(p.state, expected, rtol=0, atol=1e-15)


def test_a_command_acts_from_the_instant_it_arrives():
    p = plant()
    p.start(0)
    assert p.apply(TAU, 4 * MS)                    # zero thrust for 4 ms, then TAU
    assert p.catch_up(10 * MS)
    model, disturbance = VesselModel(), PaperDisturbance()
    first = integrate_plant(model, disturbance, STATE, np.zeros(3), 0.0, 0.004, "rk4", 4)
    both = integrate_plant(model, disturbance, first, TAU, 0.004, 0.010, "rk4", 6)
    np.testing.assert_allclose(p.state, both, rtol=0, atol=1e-15)
    assert p.state_ns == 10 * MS


def test_the_watchdog_zeroes_an_old_command_only():
    p = plant()
    p.start(0)
    p.apply(TAU, 0)
    assert not p.command_expired(400 * MS, 0.5)
    assert p.command_expired(600 * MS, 0.5) and not np.any(p.command)
    assert not p.command_expired(700 * MS, 0.5)            # already zero


def test_a_non_finite_state_stops_the_plant_and_keeps_the_last_state():
    wild = STATE.copy()
    wild[2] = np.inf                               # cos(inf) raises inside the step
    p = HeldCommandPlant(VesselModel(), ConstantDisturbance([0.0, 0.0, 0.0]), wild, "rk4",
                         10, 0.01)
    assert not p.integrate(0.0, 0.01)
    assert not p.running
    np.testing.assert_array_equal(p.state, wild)
    p.start(0)
    assert not p.catch_up(10 * MS) and not p.apply(TAU, 20 * MS)


def test_the_fossen_model_is_stepped_as_the_offline_integration_steps_it():
    model = FossenModel(coriolis=1.0, quadratic=2.0)
    p = HeldCommandPlant(model, PaperDisturbance(), STATE, "rk4", 10, 0.01)
    p.command = TAU
    assert p.integrate(0.2, 0.21)
    expected = integrate_plant(model, PaperDisturbance(), STATE, TAU, 0.2, 0.21, "rk4", 10)
    np.testing.assert_allclose(p.state, expected, rtol=0, atol=1e-15)
    linear = integrate_plant(VesselModel(), PaperDisturbance(), STATE, TAU, 0.2, 0.21, "rk4",
                             10)
    assert np.max(np.abs(p.state - linear)) > 1e-6       # the extra terms do act


@pytest.mark.parametrize("model", [None, "paper", np.eye(3)])
def test_a_plant_needs_one_of_the_core_models(model):
    with pytest.raises(ParameterError, match="model must be a VesselModel or a FossenModel"):
        HeldCommandPlant(model, PaperDisturbance(), STATE, "rk4", 10, 0.01)
