"""Tests of vessel_control.core.metrics on analytic signals."""

import math

import numpy as np
import pytest

from vessel_control.core.errors import ShapeError
from vessel_control.core.metrics import (chatter, compute_metrics, control_effort, iae, index_at,
                                         performance_index, result_metrics, rms, roughness,
                                         settling_times)


def three(column):
    """Repeat an (N,) signal on the three axes."""
    return np.repeat(np.asarray(column, dtype=float)[:, None], 3, axis=1)


# --- performance index ---------------------------------------------------------------------
@pytest.mark.parametrize("c", [0.0, 0.5, -2.0])
def test_index_of_constant_error(c):
    """
    An error of c on all three axes and e_dot = 0 give I(t) = 3 c^2 at every t.

    The trapezoid is exact here.
    """
    t = np.linspace(0.0, 10.0, 101)
    index = performance_index(t, np.full((101, 3), c), np.zeros((101, 3)))
    np.testing.assert_allclose(index, 3.0 * c * c, rtol=1e-13, atol=1e-15)


def test_index_of_exponential_error():
    """
    The index of e = exp(-t), e_dot = -exp(-t) on three axes is 3 (1 - exp(-2t)) / t.

    The integrand is 6 exp(-2t), so I(t) = 3 (1 - exp(-2t)) / t, and I(0) = 6 (the
    limit). The trapezoid on a 1 ms grid has relative error ~ h^2 (2)^2 / 12 = 3e-7;
    rtol 1e-6.
    """
    t = np.linspace(0.0, 10.0, 10001)
    e = three(np.exp(-t))
    index = performance_index(t, e, -e)
    expected = np.empty_like(t)
    expected[0] = 6.0
    expected[1:] = 3.0 * (1.0 - np.exp(-2.0 * t[1:])) / t[1:]
    np.testing.assert_allclose(index, expected, rtol=1e-6)


def test_index_mixes_error_and_rate():
    """
    The index adds the error and its rate.

    With e = (t, 0, 0), e_dot = (1, 0, 0) on [0, 3] the integrand is t^2 + 1, and
    I(t) = t^2 / 3 + 1 up to the trapezoid's h^2 / 6 on t^2 (h = 1e-3).
    """
    t = np.linspace(0.0, 3.0, 3001)
    e = np.zeros((len(t), 3))
    e[:, 0] = t
    e_dot = np.zeros_like(e)
    e_dot[:, 0] = 1.0
    index = performance_index(t, e, e_dot)
    np.testing.assert_allclose(index[1:], t[1:] ** 2 / 3.0 + 1.0, atol=1e-6)


def test_index_with_time_offset():
    """I uses the elapsed time t - t[0] when the run does not start at 0."""
    t = np.linspace(5.0, 7.0, 201)
    index = performance_index(t, np.ones((201, 3)), np.ones((201, 3)))
    np.testing.assert_allclose(index, 6.0, rtol=1e-13)


def test_index_at_interpolates_and_refuses_outside():
    """index_at interpolates linearly and is nan outside the run."""
    t = np.array([0.0, 1.0, 2.0])
    index = np.array([4.0, 2.0, 1.0])
    assert index_at(t, index, 0.5) == pytest.approx(3.0)
    assert index_at(t, index, 2.0) == pytest.approx(1.0)
    assert math.isnan(index_at(t, index, 2.5))
    assert math.isnan(index_at(t, index, -0.1))


# --- rms, iae ---------------------------------------------------------------------------------
def test_rms_and_iae_of_sine():
    """
    The rms and iae over one period of sines and constants.

    rms(sin) = 1/sqrt(2), rms(2 cos) = sqrt(2), rms(c) = |c|;
    iae(sin) = 4, iae(2 cos) = 8, iae(c) = 2 pi |c|. Trapezoid on 20001 points:
    error ~ h^2 / 12 relative, below 1e-7; rtol 1e-6.
    """
    t = np.linspace(0.0, 2.0 * math.pi, 20001)
    signal = np.column_stack([np.sin(t), 2.0 * np.cos(t), np.full_like(t, -0.3)])
    np.testing.assert_allclose(rms(t, signal), [1 / math.sqrt(2), math.sqrt(2), 0.3], rtol=1e-6)
    np.testing.assert_allclose(iae(t, signal), [4.0, 8.0, 2 * math.pi * 0.3], rtol=1e-6)


def test_rms_iae_of_linear_signal():
    """
    The rms and iae of e = t on [0, 2].

    The iae is exactly 2 (trapezoid exact on linear signals), the rms is sqrt(4/3) up to
    the trapezoid's error on t^2 (h = 1e-3).
    """
    t = np.linspace(0.0, 2.0, 2001)
    np.testing.assert_allclose(iae(t, three(t)), 2.0, rtol=1e-13)
    np.testing.assert_allclose(rms(t, three(t)), math.sqrt(4.0 / 3.0), rtol=1e-6)


# --- settling times ---------------------------------------------------------------------------
def test_settling_never_leaves_band_is_t0():
    """A signal always inside the band settles at t[0] (here 3 s)."""
    t = np.linspace(3.0, 8.0, 51)
    np.testing.assert_array_equal(settling_times(t, np.full((51, 3), 0.01), 0.05),
                                  [3.0, 3.0, 3.0])


def test_settling_outside_at_end_is_inf():
    """
    A signal outside the band at the last sample never settles (inf).

    The band edge |e| = tolerance counts as outside.
    """
    t = np.linspace(0.0, 1.0, 11)
    e = np.zeros((11, 3))
    e[-1, 0] = 0.2
    e[-1, 1] = -0.05          # exactly on the edge
    e[5, 2] = 1.0             # left the band once, came back
    out = settling_times(t, e, 0.05)
    assert out[0] == math.inf and out[1] == math.inf
    assert out[2] == pytest.approx(0.6)


def test_settling_of_exponential():
    """
    Exponential errors settle in the 0.05 band at the first grid point past the crossing.

    The errors e = exp(-t), -exp(-2t) and 3 exp(-t/2) settle at the first grid point
    after ln(20), ln(20)/2 and 2 ln(60).
    """
    t = np.linspace(0.0, 20.0, 20001)
    e = np.column_stack([np.exp(-t), -np.exp(-2 * t), 3.0 * np.exp(-t / 2)])
    out = settling_times(t, e, 0.05)
    expected = [math.log(20.0), math.log(20.0) / 2.0, 2.0 * math.log(60.0)]
    np.testing.assert_allclose(out, expected, atol=1e-3)
    assert np.all(out >= np.array(expected))


def test_settling_takes_last_exit():
    """A signal that enters the band and leaves again settles at the last re-entry."""
    t = np.arange(10.0)
    column = np.array([1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(settling_times(t, column, 0.5), [4.0])


# --- effort and chatter ----------------------------------------------------------------------
def test_control_effort_held_signal_exact():
    """
    The control effort of a held signal is exact.

    effort = sum ||tau_k|| (t_{k+1} - t_k), the last sample is not held:
    tau = (3, 4, 0) for 1.5 s then (0, 0, 2) for 0.5 s gives 5 * 1.5 + 2 * 0.5 = 8.5.
    """
    t = np.array([0.0, 0.5, 1.5, 1.75, 2.0])
    tau = np.array([[3.0, 4.0, 0.0], [3.0, 4.0, 0.0], [0.0, 0.0, 2.0], [0.0, 0.0, 2.0],
                    [1e6, 1e6, 1e6]])
    assert control_effort(t, tau) == pytest.approx(8.5, rel=1e-15)


def test_chatter_of_sawtooth():
    """
    The chatter of a sawtooth, a constant and a square wave.

    A sawtooth stepping +0.1 three times then -0.3 has a mean |step| of 0.15; a
    constant has 0; a square wave of amplitude 1 alternating each sample has 2.
    Only samples at or after `after` count; too few samples give nan.
    """
    t = np.arange(0.0, 40.0, 0.5)
    k = np.arange(len(t))
    tau = np.column_stack([0.1 * (k % 4), np.full(len(t), 7.0), np.where(k % 2, 1.0, -1.0)])
    tau[t < 20.0, 0] = 100.0 * np.sin(t[t < 20.0])        # ignored: before `after`
    late = t >= 20.0
    # the samples at t >= 20 start at k = 40 (k % 4 = 0), a whole number of teeth
    assert k[late][0] % 4 == 0 and late.sum() % 4 == 0
    out = chatter(t, tau, after=20.0)
    steps = late.sum() - 1
    expected_saw = (0.1 * 3 * (late.sum() // 4) + 0.3 * (late.sum() // 4 - 1)) / steps
    np.testing.assert_allclose(out, [expected_saw, 0.0, 2.0], rtol=1e-12)
    assert abs(expected_saw - 0.15) < 0.01
    assert np.all(np.isnan(chatter(t, tau, after=39.5)))


def test_compute_metrics_and_result_metrics():
    """compute_metrics gathers the metrics consistently with the single functions."""
    t = np.linspace(0.0, 30.0, 3001)
    e = three(np.exp(-t))
    tau = three(np.cos(t))

    class Result:
        pass

    result = Result()
    result.t, result.e, result.e_dot, result.tau = t, e, -e, tau
    m = compute_metrics(t, e, -e, tau, horizons=(10.0, 50.0))
    assert m == result_metrics(result, horizons=(10.0, 50.0))
    assert m["finite"] is True
    assert math.isnan(m["I"]["50"])
    assert m["I"]["10"] == pytest.approx(3.0 * (1 - math.exp(-20.0)) / 10.0, rel=1e-4)
    assert m["I"]["end"] == pytest.approx(3.0 * (1 - math.exp(-60.0)) / 30.0, rel=1e-4)
    assert m["effort"] == pytest.approx(control_effort(t, tau))
    assert m["settling_time"]["x"] == pytest.approx(math.log(20.0), abs=0.01)
    assert m["max_abs_tau"]["X"] == pytest.approx(1.0)
    bad = tau.copy()
    bad[5, 1] = math.nan
    assert compute_metrics(t, e, -e, bad)["finite"] is False


# --- shapes --------------------------------------------------------------------------------
@pytest.mark.parametrize("func", [
    lambda t, x: performance_index(t, x, x),
    rms, iae, settling_times, control_effort, chatter, roughness,
])
def test_bad_shapes_raise_shape_error(func):
    """
    Bad shapes of time or signals raise ShapeError.

    Time not 1-D, fewer than two samples, not strictly increasing, or signals whose
    row count differs from len(t): ShapeError.
    """
    good = np.zeros((5, 3))
    with pytest.raises(ShapeError, match="t must be"):
        func(np.zeros((5, 1)), good)
    with pytest.raises(ShapeError, match="t must be"):
        func(np.array([0.0]), np.zeros((1, 3)))
    with pytest.raises(ShapeError, match="increasing"):
        func(np.array([0.0, 1.0, 1.0, 2.0, 3.0]), good)
    with pytest.raises(ShapeError, match="increasing"):
        func(np.array([0.0, 2.0, 1.0, 3.0, 4.0]), good)
    with pytest.raises(ShapeError, match="rows"):
        func(np.arange(4.0), good)


def test_one_dimensional_signal_is_a_column():
    """A 1-D signal of length N is treated as one column."""
    t = np.linspace(0.0, 1.0, 11)
    np.testing.assert_allclose(iae(t, np.ones(11)), [1.0])


def test_roughness_of_known_signals():
    """
    The roughness of a ramp, a parabola and a square wave.

    Mean |second difference| after `after`: 0 for a ramp, 2 h^2 for t^2 on a grid of
    step h, 4 for a +-1 square wave alternating each sample; nan with < 3 samples.
    """
    h = 0.1
    t = np.arange(0.0, 30.0, h)
    tau = np.column_stack([3.0 * t - 1.0, t * t, np.where(np.arange(len(t)) % 2, 1.0, -1.0)])
    out = roughness(t, tau, after=20.0)
    np.testing.assert_allclose(out, [0.0, 2.0 * h * h, 4.0], atol=1e-9)
    assert np.all(np.isnan(roughness(t, tau, after=t[-2])))
    assert np.all(np.isnan(roughness(t, tau, after=100.0)))
