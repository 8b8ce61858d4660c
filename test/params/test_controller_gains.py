"""The controller's per-axis gains and bis scaling parameters, and the laws they build."""

import math

import numpy as np
import pytest

from vessel_control.core.errors import ParameterError
from vessel_control.core.laws.adaptive import AdaptiveController
from vessel_control.core.laws.gains import AdaptiveGains
from vessel_control.core.laws.linearizing import LinearizingController
from vessel_control.core.laws.scaling import BisScaling, ScaledController
from vessel_control.core.vessel.model import VesselModel
from vessel_control.params.controller import CONTROLLER_PARAMETERS, controller_settings

SPECS = {item.name: item for item in CONTROLLER_PARAMETERS}


def test_defaults_are_unchanged_and_the_axis_forms_unused():
    """No value given: the paper's scalar gains, no scaling, a plain controller O."""
    settings = controller_settings({})
    assert settings.gains == AdaptiveGains() and settings.scaling is None
    assert type(settings.make_law()) is AdaptiveController
    for name in ("k_p", "k_i", "kappa", "z_max"):
        assert SPECS[f"gains.{name}_axes"].default == [0.0, 0.0, 0.0]
        assert SPECS[f"gains.{name}"].kind == "double"          # files write k_p: 10.0
    assert SPECS["gains.k_hat_max_i"].default == [0.0, 0.0, 0.0]
    assert controller_settings({"gains.k_p_axes": [0.0, 0.0, 0.0]}).gains == AdaptiveGains()
    assert SPECS["gains.scaling"].read_only and SPECS["gains.scaling"].default == "none"


def test_axis_forms_replace_the_scalar_on_every_axis():
    """A set three-value form gives per-axis gains; the scalar then does not count."""
    settings = controller_settings({
        "gains.k_p": 3.0, "gains.k_p_axes": [1.0, 2.0, 30.0], "gains.k_i_axes": [5.0, 5.0, 0.0],
        "gains.kappa_axes": [0.1, 0.2, 0.3], "gains.z_max_axes": [math.inf, 1.0, 0.5],
        "gains.k_hat_max_i": [10.0, math.inf, 1.0]})
    g = settings.gains
    assert g.k_p == (1.0, 2.0, 30.0) and g.k_i == (5.0, 5.0, 0.0) and g.kappa == (0.1, 0.2, 0.3)
    assert g.z_max == (math.inf, 1.0, 0.5) and g.k_hat_max == (10.0, math.inf, 1.0)
    assert settings.make_law().gains == g
    law = controller_settings({"law": "linearizing", "gains.k_p_axes": [1.0, 2.0, 3.0]})
    np.testing.assert_array_equal(law.make_law().k_p, [1.0, 2.0, 3.0])


@pytest.mark.parametrize("values, match", [
    ({"gains.k_p_axes": [1.0, 0.0, 3.0]}, r"gains.k_p_axes\[1\] must be in \(0, inf\), got 0"),
    ({"gains.k_p_axes": [1.0, math.inf, 3.0]}, r"gains.k_p_axes\[1\] must be finite"),
    ({"gains.k_p_axes": [1.0, 2.0]}, "gains.k_p_axes must have 3 elements"),
    ({"gains.k_p_axes": 10.0}, "gains.k_p_axes must be a list of numbers"),
    ({"gains.k_p": [1.0, 2.0, 3.0]}, "gains.k_p must be a number"),
    ({"gains.k_i_axes": [1.0, -1.0, 0.0]}, r"gains.k_i_axes\[1\] must be in \[0, inf\)"),
    ({"gains.kappa_axes": [0.1, 0.1, 0.0]}, r"gains.kappa_axes\[2\] must be in \(0, inf\)"),
    ({"gains.kappa_axes": [0.1, math.nan, 0.1]}, r"gains.kappa_axes\[1\] must be finite"),
    ({"gains.z_max_axes": [1.0, 0.0, 1.0]}, r"gains.z_max_axes\[1\] must be in \(0, inf\]"),
    ({"gains.k_hat_max_i": [1.0, 0.05, 1.0]}, "gains.k_hat0 must not exceed k_hat_max"),
    ({"gains.scaling": "froude"}, "gains.scaling must be one of none, bis"),
    ({"gains.length": 0.0}, r"gains.length must be in \(0, inf\)"),
    ({"gains.mass": -6.0e6}, r"gains.mass must be in \(0, inf\)"),
    ({"gains.mass": math.inf}, "gains.mass must be finite"),
])
def test_bad_axis_and_scaling_values_are_refused_by_name(values, match):
    """Each bad value raises a ParameterError naming the parameter (and the element)."""
    with pytest.raises(ParameterError, match=match):
        controller_settings(values)


def test_bis_scaling_builds_the_scaled_law_with_converted_limits_delay_and_model():
    """
    gains.scaling bis wraps the law; tau_max, the times and model.M, model.D go to bis.

    The gains themselves are taken as bis values, unchanged; the law's period is
    h / sqrt(L / g).
    """
    values = {"gains.scaling": "bis", "gains.length": 76.2, "gains.mass": 6.0e6,
              "tau_max": [2.0e7, 3.0e7, 4.0e9], "gains.loop_delay": 0.05,
              "gains.observer_time": 0.3,
              "gains.k_p_axes": [10.0, 12.0, 8.0]}
    settings = controller_settings(values)
    u = BisScaling(76.2, 6.0e6)
    law = settings.make_law()
    assert isinstance(law, ScaledController) and isinstance(law.law, AdaptiveController)
    assert law.dt == settings.dt and law.law.dt == pytest.approx(settings.dt / u.time)
    assert law.gains.k_p == (10.0, 12.0, 8.0) and law.gains.lam == (1.0, 2.0, 2.0)
    np.testing.assert_allclose(law.gains.tau_max, (2.0e7 / u.force, 3.0e7 / u.force,
                                                   4.0e9 / u.moment), rtol=1e-15)
    assert law.gains.loop_delay == pytest.approx(0.05 / u.time, rel=1e-15)
    assert law.gains.observer_time == pytest.approx(0.3 / u.time, rel=1e-15)
    assert settings.gains.tau_max == (2.0e7, 3.0e7, 4.0e9)     # the settings keep SI
    si_model = u.model_to_si(VesselModel())
    linear = controller_settings(dict(values, law="linearizing",
                                      **{"model.M": si_model.M.ravel().tolist(),
                                         "model.D": si_model.D.ravel().tolist()})).make_law()
    assert isinstance(linear.law, LinearizingController)
    np.testing.assert_allclose(linear.law.model.M, VesselModel().M, rtol=1e-13, atol=1e-16)
    np.testing.assert_allclose(linear.law.model.D, VesselModel().D, rtol=1e-13, atol=1e-16)


def test_bis_settings_step_as_the_core_scaled_law():
    """The law the settings build steps as ScaledController(AdaptiveController) (exactly)."""
    settings = controller_settings({"gains.scaling": "bis", "gains.length": 2.0,
                                    "gains.mass": 30.0})
    core = ScaledController(AdaptiveController(AdaptiveGains()), BisScaling(2.0, 30.0),
                            settings.dt)
    law = settings.make_law()
    rng = np.random.default_rng(11)
    for k in range(10):
        inputs = [rng.normal(0.0, 1.0, 3) for _ in range(4)]
        assert law.step_values(*inputs, stamp=k * settings.dt) == core.step_values(
            *inputs, stamp=k * settings.dt)
