"""The plant with Coriolis-centripetal terms and quadratic damping (FossenModel)."""

import numpy as np
import pytest

from vessel_control.core.errors import ParameterError
from vessel_control.core.vessel.model import (bis_quadratic_damping, CYBERSHIP2_QUADRATIC,
                                              FossenModel, PAPER_M, VesselModel)

RNG = np.random.default_rng(20240714)
STATES = RNG.normal(size=(50, 6)) * [10.0, 10.0, 3.0, 2.0, 1.0, 0.5]
FORCES = RNG.normal(size=(50, 2, 3))


def test_without_the_extra_terms_it_is_the_paper_model_bit_for_bit():
    plain, fossen = VesselModel(), FossenModel(coriolis=0.0, quadratic=0.0)
    for x, (tau, d) in zip(STATES, FORCES):
        args = (tuple(x.tolist()), tuple(tau.tolist()), tuple(d.tolist()))
        assert fossen.derivative_values(*args) == plain.derivative_values(*args)
        np.testing.assert_allclose(fossen.derivative(0.0, x, tau, d),
                                   plain.derivative(0.0, x, tau, d), rtol=1e-14, atol=1e-15)


@pytest.mark.parametrize("coriolis, quadratic", [(1.0, 0.0), (0.0, 1.0), (1.0, 1.0), (2.5, 0.3)])
def test_the_float_path_equals_the_matrix_form(coriolis, quadratic):
    model = FossenModel(coriolis=coriolis, quadratic=quadratic)
    for x, (tau, d) in zip(STATES, FORCES):
        nu = x[3:6]
        force = tau + d - model.D @ nu - model.coriolis_matrix(nu) @ nu \
            - model.quadratic_damping(nu) @ nu
        expected = np.linalg.solve(model.M, force)
        fast = model.derivative_values(tuple(x.tolist()), tuple(tau.tolist()),
                                       tuple(d.tolist()))
        np.testing.assert_allclose(fast[3:6], expected, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(model.derivative(0.0, x, tau, d), fast, rtol=1e-12,
                                   atol=1e-12)


def test_the_coriolis_matrix_is_skew_symmetric_and_does_no_work():
    model = FossenModel()
    for x in STATES:
        nu = x[3:6]
        c = model.coriolis_matrix(nu)
        np.testing.assert_array_equal(c, -c.T)
        assert abs(nu @ c @ nu) <= 1e-14 * (1.0 + nu @ nu)


def test_energy_balance():
    """d/dt (nu^T M nu / 2) = nu^T (tau + d - D nu - D_n(nu) nu): C(nu) drops out."""
    model = FossenModel()
    for x, (tau, d) in zip(STATES, FORCES):
        nu = x[3:6]
        nu_dot = model.derivative(0.0, x, tau, d)[3:6]
        power = nu @ (tau + d - model.D @ nu - model.quadratic_damping(nu) @ nu)
        assert nu @ model.M @ nu_dot == pytest.approx(power, rel=1e-11, abs=1e-12)


def test_coriolis_matches_fossen_rigid_body_and_added_mass_split():
    """C(M) = C_RB(M_RB) + C_A(M_A) for CyberShip II's own split (Fossen 2011, (6.43), (6.51))."""
    m, x_g, i_z = 23.8, 0.046, 1.76
    x_ud, y_vd, y_rd, n_rd = -2.0, -10.0, 0.0, -1.0
    m_rb = np.array([[m, 0, 0], [0, m, m * x_g], [0, m * x_g, i_z]])
    m_a = -np.array([[x_ud, 0, 0], [0, y_vd, y_rd], [0, y_rd, n_rd]])
    model = FossenModel(M=m_rb + m_a, D=np.eye(3))
    for x in STATES:
        u, v, r = x[3:6]
        c_rb = np.array([[0, 0, -m * (x_g * r + v)], [0, 0, m * u],
                         [m * (x_g * r + v), -m * u, 0]])
        c_a = np.array([[0, 0, y_vd * v + y_rd * r], [0, 0, -x_ud * u],
                        [-(y_vd * v + y_rd * r), x_ud * u, 0]])
        np.testing.assert_allclose(model.coriolis_matrix(x[3:6]), c_rb + c_a, rtol=1e-13,
                                   atol=1e-13)


def test_bis_scaling_of_the_literature_coefficients():
    bis = bis_quadratic_damping()
    assert bis["X_|u|u"] == pytest.approx(-1.3274 * 1.255 / 23.8)
    assert bis["N_|r|r"] == pytest.approx(-0.75 / (23.8 * 1.255 ** 2))
    assert set(bis) == set(CYBERSHIP2_QUADRATIC)
    # Doubling the length doubles X_|u|u'' and quarters N_|r|r''.
    twice = bis_quadratic_damping(length=2 * 1.255)
    assert twice["X_|u|u"] == pytest.approx(2 * bis["X_|u|u"])
    assert twice["N_|r|r"] == pytest.approx(bis["N_|r|r"] / 4)


@pytest.mark.parametrize("kwargs, match", [
    ({"coriolis": -1.0}, "coriolis"), ({"quadratic": float("nan")}, "quadratic"),
    ({"M": PAPER_M + np.array([[0, 0.1, 0], [0.1, 0, 0], [0, 0, 0]])}, "M"),
    ({"M": -PAPER_M}, "M"), ({"coefficients": {"X_|u|u": 1.0}}, "coefficients"),
])
def test_bad_parameters_are_refused(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        FossenModel(**kwargs)
