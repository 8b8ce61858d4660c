"""
The tuning rule of docs/tuning.md: its loop equation, gains, margins and refusals.

And a closed loop it was made for: the paper's vessel at 10 Hz, where its own gains fail.
"""

import math

import numpy as np
import pytest

from vessel_control.core.disturbances import PaperDisturbance
from vessel_control.core.errors import ParameterError, ShapeError
from vessel_control.core.laws.adaptive import AdaptiveController
from vessel_control.core.laws.gains import AdaptiveGains
from vessel_control.core.laws.tuning import tune_adaptive, TUNING_DEFAULTS
from vessel_control.core.loop.sampled import simulate_sampled
from vessel_control.core.metrics import settling_times, tail_errors
from vessel_control.core.reference.trajectories import EllipseTrajectory
from vessel_control.core.vessel.model import VesselModel

PAPER_INERTIA = (1.1274, 1.1274, 0.1274)
#: What the integral term carries on the paper's vessel when no capacity is given.
REACH = (25.0, 25.0, 25.0)


def _loop_phase_margin(gain, integral, lam, inertia, dead, lag):
    """Phase margin of L(jw) found on a dense grid: an independent check of the bisection."""
    w = np.logspace(-4, 4, 400001)
    p = 1j * w
    loop = (gain + integral / p) * (p + lam) / (inertia * p * p) * np.exp(-p * dead) / (
        1.0 + p * lag)
    k = int(np.argmin(np.abs(np.abs(loop) - 1.0)))
    phase = np.unwrap(np.angle(loop))[k]
    return w[k], math.pi + phase - 2 * math.pi * round((math.pi + phase) / (2 * math.pi))


@pytest.mark.parametrize("period, delay, lag", [
    (0.1, 0.0, 1.0), (0.01, 0.08, 0.0), (0.05, 0.2, 0.5), (0.1, 0.5, 3.0)])
def test_the_rule_leaves_the_phase_margin_asked_for(period, delay, lag):
    tuning = tune_adaptive(PAPER_INERTIA, period, delay, lag, integral_reach=REACH)
    g = tuning.gains
    assert tuning.bandwidth < 1.0 / period
    # The loop sees the lag the law's lead leaves (compensated_lag) when there is one.
    lag = g["compensated_lag"] if g["actuator_lag"] > 0.0 else lag
    for axis in range(3):
        assert tuning.margins.phase_margin[axis] == pytest.approx(math.radians(30.0), abs=1e-6)
        # The same margin read off a dense frequency grid of the loop near the surface.
        w, margin = _loop_phase_margin(g["nominal_inertia"][axis] / period,
                                       g["k_i"][axis] / g["integral_knee"][axis],
                                       g["lam"][axis], PAPER_INERTIA[axis],
                                       delay + period / 2, lag)
        assert w == pytest.approx(tuning.margins.crossover[axis], rel=1e-3)
        assert margin == pytest.approx(tuning.margins.phase_margin[axis], abs=1e-3)
        assert tuning.margins.delay_margin[axis] == pytest.approx(
            tuning.margins.phase_margin[axis] / tuning.margins.crossover[axis])


def test_without_delay_or_lag_the_bandwidth_is_one_sample():
    # The margin asked for is kept at 1 / h: the implicit law's own limit binds.
    tuning = tune_adaptive(PAPER_INERTIA, 0.1, integral_reach=REACH)
    assert tuning.bandwidth == pytest.approx(10.0)
    assert tuning.phase_margin > math.radians(30.0)


def test_the_gains_follow_from_the_bandwidth():
    tuning = tune_adaptive((2.0, 3.0, 0.5), 0.1, 0.0, 1.0, capacity=(10.0, 20.0, 5.0),
                           lam_max=(0.1, 2.0, 2.0))
    omega, g = tuning.bandwidth, tuning.gains
    np.testing.assert_allclose(g["k_p"], [2.0 * omega, 3.0 * omega, 0.5 * omega])
    # nominal_inertia / h is the cap on the law's gain: J omega on each axis.
    np.testing.assert_allclose(np.array(g["nominal_inertia"]) / 0.1, g["k_p"])
    np.testing.assert_allclose(g["model_inertia"], [2.0, 3.0, 0.5])
    assert g["lam"] == [0.1, omega / 4.0, omega / 4.0]
    omega_z = omega / TUNING_DEFAULTS["integral_ratio"]
    assert tuning.integral_zero == pytest.approx(omega_z)
    # The integral term carries the capacity, with the slope J omega omega_z per unit of z.
    assert g["k_i"] == [10.0, 20.0, 5.0]
    np.testing.assert_allclose(np.array(g["k_i"]) / g["integral_knee"],
                               np.array([2.0, 3.0, 0.5]) * omega * omega_z)
    assert g["z_max"] == g["integral_knee"]
    assert g["kappa"] == pytest.approx(omega_z / TUNING_DEFAULTS["leakage_ratio"])
    assert g["k_hat_max"] == 5.0 and g["tau_max"] == [10.0, 20.0, 5.0]
    assert g["k_hat0"] == [0.1] * 3
    AdaptiveGains(**g)                              # what it gives is admissible
    # The x axis's lower lambda gives it more phase than the others.
    assert tuning.margins.phase_margin[0] > tuning.margins.phase_margin[1]


def test_a_longer_lag_or_delay_lowers_the_bandwidth_and_keeps_the_margin():
    by_lag = [tune_adaptive(PAPER_INERTIA, 0.05, 0.0, lag, integral_reach=REACH)
              for lag in (0.1, 0.5, 2.0)]
    by_delay = [tune_adaptive(PAPER_INERTIA, 0.05, delay, integral_reach=REACH)
                for delay in (0.05, 0.2, 0.8)]
    for series in (by_lag, by_delay):
        omegas = [t.bandwidth for t in series]
        assert omegas == sorted(omegas, reverse=True)
        for t in series:
            assert t.phase_margin == pytest.approx(math.radians(30.0), abs=1e-6)


def test_a_low_capacity_lowers_the_first_adaptive_gain_below_its_bound():
    g = tune_adaptive(PAPER_INERTIA, 0.1, capacity=(0.5, 0.2, 0.3)).gains
    assert g["k_hat_max"] == 0.2 and g["k_hat0"] == [pytest.approx(0.02)] * 3


@pytest.mark.parametrize("arguments, options, message", [
    (((1.0, 1.0, 0.1), 0.0), {}, "period"),
    (((1.0, 1.0, 0.1), 0.1, -0.1), {}, "delay"),
    (((1.0, 1.0, 0.1), 0.1, 0.0, math.nan), {}, "lag"),
    (((1.0, 0.0, 0.1), 0.1), {}, "inertia"),
    (((1.0, math.inf, 0.1), 0.1), {}, "inertia"),
    (((1.0, 1.0, 0.1), 0.1, 0.0, 0.0, (1.0, -1.0, 1.0)), {}, "capacity"),
    (((1.0, 1.0, 0.1), 0.1), {"phase_margin": math.pi / 2}, "phase_margin"),
    (((1.0, 1.0, 0.1), 0.1, 0.0, 0.0, (1.0, 1.0, 1.0), (0.0, 1.0, 1.0)), {}, "lam_max"),
    (((1.0, 1.0, 0.1), 0.1), {"integral_ratio": 0.5}, "integral_ratio"),
    (((1.0, 1.0, 0.1), 0.1), {"gain_margin": 2.0}, "unknown tuning option 'gain_margin'"),
    (((1.0, 1.0, 0.1), 0.1, 0.0, 0.0, (1.0, 1.0, 1.0)), {"braking_share": 0.0},
     "braking_share"),
    (((1.0, 1.0, 0.1), 0.1, 0.0, 0.0, (1.0, 1.0, 1.0)), {"braking_share": 1.5},
     "braking_share"),
    (((1.0, 1.0, 0.1), 0.1, 0.0, 0.0, (1.0, 1.0, 1.0), (1.0,) * 3, None, (1.0, 0.0, 1.0)), {},
     "deceleration"),
    (((1.0, 1.0, 0.1), 0.1, 0.0, 0.0, (1.0, 1.0, 1.0), (1.0,) * 3, None, (1.0, math.nan, 1.0)),
     {}, "deceleration"),
])
def test_bad_inputs_are_refused_by_name(arguments, options, message):
    with pytest.raises(ParameterError, match=message):
        tune_adaptive(*arguments, **options)


def test_the_braking_is_a_share_of_the_deceleration_and_none_without_one():
    capacity = (0.5, 0.2, 0.3)
    deceleration = (0.2, 0.2, 2.0)
    g = tune_adaptive(PAPER_INERTIA, 0.1, capacity=capacity, deceleration=deceleration).gains
    assert g["braking"] == [TUNING_DEFAULTS["braking_share"] * a for a in deceleration]
    g = tune_adaptive(PAPER_INERTIA, 0.1, capacity=capacity, deceleration=deceleration,
                      braking_share=1.0).gains
    assert g["braking"] == list(deceleration)
    assert tune_adaptive(PAPER_INERTIA, 0.1, capacity=capacity).gains["braking"] == \
        [math.inf] * 3                                       # the paper's surface
    AdaptiveGains(**{k: v for k, v in g.items() if k != "tau_max"})   # the law takes it


def test_without_a_capacity_the_integral_reach_must_be_given():
    with pytest.raises(ParameterError, match="give a finite capacity or integral_reach"):
        tune_adaptive(PAPER_INERTIA, 0.1)
    with pytest.raises(ParameterError, match="integral_reach must be finite"):
        tune_adaptive(PAPER_INERTIA, 0.1, integral_reach=(1.0, 0.0, 1.0))


def test_an_inertia_of_the_wrong_size_is_refused():
    with pytest.raises((ShapeError, ParameterError), match="inertia"):
        tune_adaptive((1.0, 1.0), 0.1)


def test_tail_errors_take_the_largest_errors_from_the_instant_on():
    t = np.arange(0.0, 10.01, 1.0)
    e = np.zeros((t.size, 3))
    e[2] = (3.0, 4.0, -0.5)                 # before: left out
    e[6] = (0.3, -0.4, 0.01)
    e[8, 2] = -0.02
    expected = {"after": 5.0, "position": pytest.approx(0.5), "heading": pytest.approx(0.02)}
    assert tail_errors(t, e, 5.0) == expected
    assert tail_errors(t, e, 11.0) == {"after": 11.0, "position": None, "heading": None}


def test_the_paper_vessel_at_10_hz_settles_with_the_tuned_gains():
    # The paper's own gains at 10 Hz run away (K_hat into the millions); tuned they settle.
    tuned = tune_adaptive(PAPER_INERTIA, 0.1, lam_max=(1.0, 2.0, 2.0), integral_reach=REACH).gains
    runs = {}
    for name, gains in (("paper", AdaptiveGains()), ("tuned", AdaptiveGains(**tuned))):
        runs[name] = simulate_sampled(AdaptiveController(gains), EllipseTrajectory(),
                                      VesselModel(), PaperDisturbance(), eta0=(0.5, 0.5, 0.5),
                                      duration=40.0, rate_hz=10.0, on_divergence="stop",
                                      max_error=1e3)
    tuned_run = runs["tuned"]
    assert np.all(np.isfinite(settling_times(tuned_run.t, tuned_run.e)))
    assert tail_errors(tuned_run.t, tuned_run.e, 35.0)["position"] < 0.02
    assert np.max(np.abs(runs["paper"].e[-50:, :2])) > 1.0
