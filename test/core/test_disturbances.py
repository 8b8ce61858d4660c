"""
Tests of vessel_control.core.disturbances.

The paper's delta, the other models, frames, composition and the configuration
builder.
"""

import math

import numpy as np
import pytest

from vessel_control.core.disturbances import (CompositeDisturbance, ConstantDisturbance,
                                              Disturbance, GaussMarkovDisturbance, NoDisturbance,
                                              PaperDisturbance, SinusoidalDisturbance)
from vessel_control.core.errors import ParameterError, ShapeError
from vessel_control.core.vessel.model import rotation

NU = np.array([0.3, -0.1, 0.05])


def paper_delta(t, psi):
    """delta(t, psi) of EQUATIONS.md, written out independently."""
    return np.array([1 + 0.2 * np.sin(0.1 * t) + np.cos(psi) / 2,
                     0.25 * np.cos(0.2 * t) + np.sin(psi) / 2,
                     np.sin(0.1 * t) * np.cos(0.2 * t) + 2 * np.sin(psi)])


# --- the paper's disturbance ------------------------------------------------------------
@pytest.mark.parametrize("t, psi, expected", [
    # hand-evaluated: t = 0, psi = 0 -> [1 + 0 + 0.5, 0.25 + 0, 0 + 0]
    (0.0, 0.0, [1.5, 0.25, 0.0]),
    # t = 0, psi = pi/2 -> [1 + 0 + 0, 0.25 + 0.5, 0 + 2]
    (0.0, math.pi / 2, [1.0, 0.75, 2.0]),
    # t = 5 pi (0.1 t = pi/2, 0.2 t = pi), psi = pi -> [1 + 0.2 - 0.5, -0.25 + 0, 1 * -1 + 0]
    (5.0 * math.pi, math.pi, [0.7, -0.25, -1.0]),
])
def test_paper_disturbance_hand_values(t, psi, expected):
    """The PaperDisturbance equals delta(t, psi) at hand-evaluated points."""
    eta = np.array([3.0, -4.0, psi])
    np.testing.assert_allclose(PaperDisturbance().earth_force(t, eta, NU), expected, atol=1e-12)


def test_paper_disturbance_formula_random_points():
    """delta(t, psi) at random (t, psi); it depends on neither x, y nor nu; scale scales."""
    rng = np.random.default_rng(1)
    model = PaperDisturbance()
    doubled = PaperDisturbance(scale=2.0)
    for t, psi in zip(rng.uniform(0, 100, 30), rng.uniform(-10, 10, 30)):
        eta = np.array([*rng.normal(size=2) * 10, psi])
        expected = paper_delta(t, psi)
        np.testing.assert_allclose(model.force(t, eta, rng.normal(size=3)), expected, atol=1e-13)
        np.testing.assert_allclose(doubled.earth_force(t, eta, NU), 2.0 * expected, atol=1e-13)


def test_paper_disturbance_body_force_is_rotated():
    """body_force = R^T(psi) delta: the Earth-frame delta expressed in the body frame."""
    rng = np.random.default_rng(2)
    model = PaperDisturbance()
    assert model.frame == "earth"
    for t, psi in zip(rng.uniform(0, 60, 20), rng.uniform(-7, 7, 20)):
        eta = np.array([1.0, 2.0, psi])
        np.testing.assert_allclose(model.body_force(t, eta, NU),
                                   rotation(psi).T @ paper_delta(t, psi), atol=1e-13)
        np.testing.assert_allclose(rotation(psi) @ model.body_force(t, eta, NU),
                                   model.earth_force(t, eta, NU), atol=1e-13)


def test_paper_disturbance_bounded():
    """(A1) ||d_E|| <= delta_0: over a grid ||delta|| <= sqrt(1.7^2 + 0.75^2 + 3^2)."""
    bound = math.sqrt(1.7 ** 2 + 0.75 ** 2 + 3.0 ** 2)
    model = PaperDisturbance()
    for t in np.linspace(0, 200, 101):
        for psi in np.linspace(-math.pi, math.pi, 25):
            eta = np.array([0.0, 0.0, psi])
            assert np.linalg.norm(model.body_force(t, eta, NU)) <= bound + 1e-12


# --- other models ------------------------------------------------------------------------
def test_no_disturbance_is_zero():
    """Both NoDisturbance and the base class give zeros in both frames."""
    for model in (NoDisturbance(), Disturbance()):
        eta = np.array([1.0, 2.0, 0.7])
        np.testing.assert_array_equal(model.body_force(1.0, eta, NU), np.zeros(3))
        np.testing.assert_array_equal(model.earth_force(1.0, eta, NU), np.zeros(3))


@pytest.mark.parametrize("psi", [0.0, 0.9, -2.5, math.pi])
def test_constant_disturbance_frames(psi):
    """A constant Earth force rotates into the body frame; a body force does not."""
    value = np.array([1.0, -2.0, 0.5])
    eta = np.array([0.0, 0.0, psi])
    earth = ConstantDisturbance(value, frame="earth")
    body = ConstantDisturbance(value, frame="body")
    np.testing.assert_allclose(earth.body_force(3.0, eta, NU), rotation(psi).T @ value, atol=1e-15)
    np.testing.assert_allclose(earth.earth_force(3.0, eta, NU), value, atol=0)
    np.testing.assert_allclose(body.body_force(3.0, eta, NU), value, atol=0)
    np.testing.assert_allclose(body.earth_force(3.0, eta, NU), rotation(psi) @ value, atol=1e-15)


def test_constant_disturbance_returns_a_copy():
    """Mutating a returned force does not change the model."""
    model = ConstantDisturbance([1.0, 2.0, 3.0], frame="body")
    out = model.force(0.0, np.zeros(3), NU)
    out[:] = 0.0
    np.testing.assert_array_equal(model.force(0.0, np.zeros(3), NU), [1.0, 2.0, 3.0])


def test_sinusoids_formula():
    """sum_k a_k sin(w_k t + phi_k) per axis, phases default to 0."""
    amplitudes = [[1.0, 0.5, 0.2], [0.3, 0.0, 0.1]]
    frequencies = [[0.1, 0.2, 0.3], [1.0, 2.0, 0.0]]
    phases = [[0.0, 1.0, 0.5], [0.2, 0.0, 1.5]]
    model = SinusoidalDisturbance(amplitudes, frequencies, phases, frame="body")
    no_phase = SinusoidalDisturbance(amplitudes, frequencies, frame="body")
    a, w, p = (np.array(x) for x in (amplitudes, frequencies, phases))
    for t in (0.0, 1.7, 12.0, 100.0):
        np.testing.assert_allclose(model.body_force(t, np.zeros(3), NU),
                                   (a * np.sin(w * t + p)).sum(axis=0), atol=1e-14)
        np.testing.assert_allclose(no_phase.body_force(t, np.zeros(3), NU),
                                   (a * np.sin(w * t)).sum(axis=0), atol=1e-14)
    # One component given as a flat (3,) list is the K = 1 case.
    single = SinusoidalDisturbance([1.0, 2.0, 3.0], [1.0, 1.0, 1.0], frame="body")
    np.testing.assert_allclose(single.force(0.5, np.zeros(3), NU),
                               np.array([1, 2, 3]) * np.sin(0.5))


def gm_series(model, count, eta=np.zeros(3)):
    """Return the Gauss-Markov force on its own grid t_k = k dt, through the public API."""
    return np.array([model.force(k * model.dt, eta, NU) for k in range(count)])


def test_gauss_markov_reproducible_and_seeded():
    """
    The Gauss-Markov force is reproducible for a seed and differs between seeds.

    Same seed -> same sequence (also after reset and in a fresh object); another
    seed -> a different one; linear interpolation between grid points.
    """
    a = GaussMarkovDisturbance([1.0, 0.5, 0.2], 2.0, dt=0.1, seed=7)
    b = GaussMarkovDisturbance([1.0, 0.5, 0.2], 2.0, dt=0.1, seed=7)
    c = GaussMarkovDisturbance([1.0, 0.5, 0.2], 2.0, dt=0.1, seed=8)
    first = gm_series(a, 200)
    np.testing.assert_array_equal(first, gm_series(b, 200))
    assert np.abs(first - gm_series(c, 200)).max() > 0.1
    a.reset()
    np.testing.assert_array_equal(first, gm_series(a, 200))
    # Query order does not matter: values are generated on the grid.
    b.reset()
    late = b.force(15.0, np.zeros(3), NU)
    np.testing.assert_array_equal(late, first[150])
    # Continuous: linear interpolation between grid points, so no integrator stage
    # straddles a jump.
    np.testing.assert_allclose(a.force(1.04, np.zeros(3), NU),
                               0.6 * first[10] + 0.4 * first[11], rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.force(1.0999, np.zeros(3), NU),
                               0.001 * first[10] + 0.999 * first[11], rtol=0, atol=1e-12)


def test_gauss_markov_statistics():
    """
    Stationary std ~ sigma and lag-T autocorrelation ~ exp(-1).

    N = 2e5 samples of the AR(1) b[k+1] = a b[k] + ... with a = exp(-dt/T) = exp(-0.1).
    Standard errors (Bartlett's formulas for an AR(1)): of the sample variance / sigma^2,
    sqrt(2 (1+a^2)/(1-a^2) / N) = 0.010, so of std / sigma about 0.005; of the lag-k
    autocorrelation at a^k = exp(-1), sqrt(((1+a^2)(1-a^2k)/(1-a^2) - 2k a^2k) / N) = 0.0055.
    The tolerances (3 % on std, 0.03 on the correlation, 0.05 sigma on the mean whose
    standard error is sigma sqrt((1+a)/(1-a) / N) = 0.01 sigma) are at least five
    standard errors, and the seed is fixed, so the test is deterministic.
    """
    sigma = np.array([2.0, 0.5, 0.1])
    dt, T = 0.1, 1.0
    model = GaussMarkovDisturbance(sigma, T, dt=dt, seed=3, frame="body")
    series = gm_series(model, 200_000)
    np.testing.assert_allclose(series.std(axis=0), sigma, rtol=0.03)
    np.testing.assert_allclose(series.mean(axis=0), 0.0, atol=0.05 * sigma.max())
    lag = int(round(T / dt))
    centred = series - series.mean(axis=0)
    corr = np.sum(centred[lag:] * centred[:-lag], axis=0) / np.sum(centred * centred, axis=0)
    np.testing.assert_allclose(corr, math.exp(-1.0), atol=0.03)
    # and not white: one step apart the correlation is exp(-dt/T) = 0.905
    corr1 = np.sum(centred[1:] * centred[:-1], axis=0) / np.sum(centred * centred, axis=0)
    np.testing.assert_allclose(corr1, math.exp(-dt / T), atol=0.01)


def test_gauss_markov_mean_and_frame():
    """
    The mean shifts the Gauss-Markov force, and an Earth-frame model is rotated.

    The mean shifts the force; sigma = 0 gives exactly the mean; an Earth-frame model
    is rotated into the body frame.
    """
    model = GaussMarkovDisturbance([0.0, 0.0, 0.0], 1.0, mean=(1.0, 2.0, 3.0), frame="earth")
    eta = np.array([0.0, 0.0, 0.8])
    np.testing.assert_allclose(model.earth_force(4.2, eta, NU), [1.0, 2.0, 3.0])
    np.testing.assert_allclose(model.body_force(4.2, eta, NU), rotation(0.8).T @ [1.0, 2.0, 3.0],
                               atol=1e-15)


# --- composition --------------------------------------------------------------------------
def test_composition_sums_body_forces():
    """
    A sum of disturbances gives the sum of the parts' body forces, whatever their frames.

    (a + b + c).body_force is the sum of the parts' body forces; nested sums are
    flattened; earth_force is R times the body sum.
    """
    a = PaperDisturbance()
    b = ConstantDisturbance([0.5, -0.5, 0.1], frame="body")
    c = SinusoidalDisturbance([[1.0, 1.0, 0.2]], [[0.3, 0.7, 1.1]], frame="earth")
    total = a + b + c
    assert isinstance(total, CompositeDisturbance)
    assert len(total.parts) == 3
    rng = np.random.default_rng(4)
    for t, psi in zip(rng.uniform(0, 50, 20), rng.uniform(-7, 7, 20)):
        eta = np.array([1.0, 1.0, psi])
        expected = sum(part.body_force(t, eta, NU) for part in (a, b, c))
        np.testing.assert_allclose(total.body_force(t, eta, NU), expected, atol=1e-13)
        np.testing.assert_allclose(total.earth_force(t, eta, NU), rotation(psi) @ expected,
                                   atol=1e-13)
    assert len(((a + b) + (c + b)).parts) == 4


def test_composition_reset_propagates():
    """Resetting a sum resets its stateful parts (reproducible runs)."""
    total = PaperDisturbance() + GaussMarkovDisturbance([1.0, 1.0, 1.0], 1.0, seed=5)
    first = np.array([total.body_force(0.01 * k, np.zeros(3), NU) for k in range(100)])
    total.reset()
    again = np.array([total.body_force(0.01 * k, np.zeros(3), NU) for k in range(100)])
    np.testing.assert_array_equal(first, again)


def test_composition_refuses_non_disturbance():
    """Adding something that is not a Disturbance is a ParameterError."""
    with pytest.raises(ParameterError, match="Disturbance"):
        PaperDisturbance() + 3.0
    with pytest.raises(ParameterError, match="Disturbance"):
        CompositeDisturbance([PaperDisturbance(), "wind"])


def test_shape_errors_are_parameter_errors_and_value_errors():
    """A ShapeError is a ParameterError is a ValueError, so callers may catch either."""
    with pytest.raises(ShapeError):
        ConstantDisturbance([1.0, 2.0])
    assert issubclass(ShapeError, ParameterError) and issubclass(ParameterError, ValueError)


def test_body_force_values_match_body_force():
    """The tuple fast path body_force_values equals body_force for every model."""
    rng = np.random.default_rng(6)
    models = [NoDisturbance(), PaperDisturbance(scale=1.5),
              ConstantDisturbance([1.0, -2.0, 0.5], frame="earth"),
              ConstantDisturbance([1.0, -2.0, 0.5], frame="body"),
              SinusoidalDisturbance([[1.0, 0.5, 0.2]], [[0.3, 0.7, 1.1]], frame="earth"),
              GaussMarkovDisturbance([1.0, 0.5, 0.2], 1.0, dt=0.05, seed=2),
              PaperDisturbance() + ConstantDisturbance([0.1, 0.2, 0.3], frame="body")
              + GaussMarkovDisturbance([0.3, 0.3, 0.1], 2.0, seed=9, frame="body")]
    for model in models:
        for t, psi in zip(rng.uniform(0, 30, 20), rng.uniform(-7, 7, 20)):
            eta = (1.0, -1.0, float(psi))
            fast = model.body_force_values(float(t), eta, tuple(NU.tolist()))
            assert len(fast) == 3
            np.testing.assert_allclose(fast, model.body_force(float(t), np.array(eta), NU),
                                       rtol=1e-13, atol=1e-14)
