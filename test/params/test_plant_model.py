"""The plant's ``model.kind``: the paper's linear model by default, Fossen's on demand."""

import math

import numpy as np
import pytest

from vessel_control.core.errors import ParameterError
from vessel_control.core.vessel.model import (bis_quadratic_damping, FossenModel, PAPER_D,
                                              PAPER_M, VesselModel)
from vessel_control.params.plant import PLANT_PARAMETERS, plant_settings

FOSSEN = {"model.kind": "fossen"}
COUPLED_SURGE = [1.2, 0.1, 0.0, 0.1, 1.9, -0.07, 0.0, -0.07, 0.13]    # M[0, 1] != 0


def test_by_default_the_plant_is_the_papers_linear_model():
    model = plant_settings({}).model
    assert type(model) is VesselModel
    np.testing.assert_array_equal(model.M, PAPER_M)
    np.testing.assert_array_equal(model.D, PAPER_D)
    paper = plant_settings({"model.kind": "paper"}).model
    assert type(paper) is VesselModel and np.array_equal(paper.M, model.M)


def test_fossen_takes_the_plants_m_and_d_and_the_sweeps_scales():
    model = plant_settings({**FOSSEN, "model.coriolis": 0.5,
                            "model.quadratic_damping": 2.0}).model
    assert type(model) is FossenModel
    assert (model.coriolis, model.quadratic) == (0.5, 2.0)
    np.testing.assert_array_equal(model.M, PAPER_M)
    np.testing.assert_array_equal(model.D, PAPER_D)
    assert model.coefficients == bis_quadratic_damping()
    # The scales' defaults are the physical model, FossenModel's own.
    default = plant_settings(FOSSEN).model
    assert (default.coriolis, default.quadratic) == (1.0, 1.0)
    nu, state = np.array([0.4, -0.2, 0.1]), np.array([1.0, 2.0, 0.3, 0.4, -0.2, 0.1])
    tau, d = np.array([0.3, -0.1, 0.05]), np.zeros(3)
    np.testing.assert_array_equal(default.derivative(0.0, state, tau, d),
                                  FossenModel().derivative(0.0, state, tau, d))
    assert not np.allclose(default.derivative(0.0, state, tau, d),
                           VesselModel().derivative(0.0, state, tau, d))
    assert np.any(default.quadratic_damping(nu) != 0.0)


def test_the_model_parameters_are_read_only():
    by_name = {item.name: item for item in PLANT_PARAMETERS}
    assert all(by_name[name].read_only
               for name in ("model.kind", "model.coriolis", "model.quadratic_damping"))


@pytest.mark.parametrize("values, message", [
    ({"model.kind": "fosen"}, "model.kind must be one of paper, fossen, got 'fosen'"),
    ({"model.kind": "Fossen"}, "model.kind must be one of paper, fossen"),
    ({**FOSSEN, "model.coriolis": -1.0}, r"model.coriolis must be in \[0, inf\), got -1"),
    ({**FOSSEN, "model.coriolis": math.inf}, "model.coriolis must be finite, got inf"),
    ({**FOSSEN, "model.quadratic_damping": math.nan},
     "model.quadratic_damping must be finite, got nan"),
    ({**FOSSEN, "model.quadratic_damping": -0.5}, "model.quadratic_damping must be in"),
    ({**FOSSEN, "model.M": COUPLED_SURGE},
     r"model.M: Fossen's 3-DOF form needs M\[0, 1\] = M\[0, 2\] = 0, got 0.1, 0"),
    ({**FOSSEN, "model.D": [1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 1.0]},
     "model.D must be positive definite"),
    ({"model.coriolis": 0.5},
     "model.coriolis applies to model.kind fossen only, got model.coriolis = 0.5 with "
     "model.kind paper"),
    ({"model.quadratic_damping": 0.0}, "model.quadratic_damping applies to model.kind fossen"),
])
def test_a_bad_model_is_refused_naming_the_parameter(values, message):
    with pytest.raises(ParameterError, match=message):
        plant_settings(values)
