"""
Tests of vessel_control.core.loop.sampled.

The integrators, sampled vs continuous-time runs, and the paper's two experiments
against their targets.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from reference_math import rk4_step
from vessel_control.core import metrics
from vessel_control.core.disturbances import (GaussMarkovDisturbance, NoDisturbance,
                                              PaperDisturbance)
from vessel_control.core.errors import ParameterError
from vessel_control.core.laws.adaptive import AdaptiveController
from vessel_control.core.laws.linearizing import LinearizingController
from vessel_control.core.loop.continuous import simulate_continuous
from vessel_control.core.loop.sampled import simulate_sampled
from vessel_control.core.reference.trajectories import EllipseTrajectory, RestToRestTrajectory
from vessel_control.core.vessel.integration import integrate_plant, rk4_plant
from vessel_control.core.vessel.model import VesselModel

ELLIPSE_ETA0 = (5.0, 7.5, 0.5)
REST_ETA0 = (0.1, 0.1, 0.5)
MODEL = VesselModel()


# --- integrators ---------------------------------------------------------------------------
def test_rk4_step_exact_for_cubic():
    """
    RK4 is exact for a cubic in t and for one step of x_dot = x to degree 4.

    It integrates x_dot = 3 t^2 + 2 t + 1 (a polynomial in t of degree < 4) exactly,
    and x_dot = x to the Taylor polynomial of degree 4 in one step.
    """
    x = rk4_step(lambda t, x: np.array([3 * t * t + 2 * t + 1]), 1.0, np.array([0.0]), 0.5)
    np.testing.assert_allclose(x, [(1.5 ** 3 + 1.5 ** 2 + 1.5) - 3.0], rtol=1e-14)
    h = 0.1
    x = rk4_step(lambda t, x: x, 0.0, np.array([1.0]), h)
    np.testing.assert_allclose(x, [1 + h + h ** 2 / 2 + h ** 3 / 6 + h ** 4 / 24], rtol=1e-15)


def test_rk4_plant_matches_rk4_step_on_derivative():
    """
    The tuple fast path rk4_plant is the same scheme as rk4_step on model.derivative.

    With the disturbance's body_force (1e-12 after 50 substeps).
    """
    disturbance = PaperDisturbance() + GaussMarkovDisturbance([0.5, 0.5, 0.1], 1.0, seed=4)
    tau = np.array([0.7, -0.3, 0.05])
    state = np.array([1.0, 2.0, 0.3, 0.5, -0.2, 0.1])

    def rhs(t, x):
        return MODEL.derivative(t, x, tau, disturbance.body_force(t, x[0:3], x[3:6]))

    x, h = state.copy(), 0.01
    for k in range(50):
        x = rk4_step(rhs, 2.0 + k * h, x, h)
    fast = rk4_plant(MODEL, disturbance, tuple(state.tolist()), tuple(tau.tolist()), 2.0, 2.5,
                     substeps=50)
    np.testing.assert_allclose(fast, x, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(integrate_plant(MODEL, disturbance, state, tau, 2.0, 2.5, "rk4",
                                               substeps=50), x, rtol=1e-12, atol=1e-12)


def test_rk4_order_of_convergence():
    """
    RK4 of the open-loop plant converges with order 4.

    Open-loop plant, constant tau = (1, 0.5, 0.1), paper disturbance, 5 s from rest,
    against DOP853 at rtol = atol = 1e-12 (its own error ~ 1e-11, measured against
    rtol 1e-13): with h = 0.01, 0.005, 0.0025 the errors are ~ 6e-7 ... 2e-9, well above
    the reference's, and the observed orders log2(err(h) / err(h/2)) are in [3.5, 4.5].
    (Larger h are pre-asymptotic: the disturbance's 2 sin(psi) yaw moment spins the
    vessel up to ~ 10 rad/s.)
    """
    tau = np.array([1.0, 0.5, 0.1])
    disturbance = PaperDisturbance()

    def rhs(t, x):
        return MODEL.derivative(t, x, tau, disturbance.body_force(t, x[0:3], x[3:6]))

    reference = solve_ivp(rhs, (0.0, 5.0), np.zeros(6), method="DOP853", rtol=1e-12,
                          atol=1e-12).y[:, -1]
    errors = []
    for h in (0.01, 0.005, 0.0025):
        state = integrate_plant(MODEL, disturbance, np.zeros(6), tau, 0.0, 5.0, "rk4",
                                substeps=int(round(5.0 / h)))
        errors.append(np.abs(state - reference).max())
    errors = np.array(errors)
    assert errors[-1] > 1e-10          # still far above the reference's own error
    orders = np.log2(errors[:-1] / errors[1:])
    assert np.all((orders >= 3.5) & (orders <= 4.5)), orders


def test_integrate_plant_rk4_and_accurate_agree_over_a_period():
    """
    The integrators 'rk4' and 'accurate' agree over a control period.

    Over one 10 ms control period (10 RK4 substeps) from a moving state, 'rk4' and
    'accurate' (DOP853, 1e-10) agree to 1e-8; over 20 ms at 50 Hz too.
    """
    disturbance = PaperDisturbance()
    rng = np.random.default_rng(3)
    for _ in range(10):
        state = np.concatenate([rng.uniform(-10, 10, 2), rng.uniform(-4, 4, 1),
                                rng.normal(size=3) * [1.0, 0.5, 1.0]])
        tau = rng.normal(size=3) * [5.0, 5.0, 1.0]
        t0 = rng.uniform(0, 40)
        for period in (0.01, 0.02):
            fast = integrate_plant(MODEL, disturbance, state, tau, t0, t0 + period, "rk4", 10)
            slow = integrate_plant(MODEL, disturbance, state, tau, t0, t0 + period, "accurate")
            np.testing.assert_allclose(fast, slow, atol=1e-8)
            assert np.abs(fast - state).max() > 1e-4       # the state did move


def test_integrate_plant_refuses_unknown_integrator():
    with pytest.raises(ParameterError, match="integrator"):
        integrate_plant(MODEL, NoDisturbance(), np.zeros(6), np.zeros(3), 0.0, 0.1, "euler")


@pytest.mark.parametrize("kwargs, name", [
    ({"rate_hz": 0.0}, "rate_hz"),
    ({"duration": -1.0}, "duration"),
    ({"substeps": 0}, "substeps"),
    ({"integrator": "euler"}, "integrator"),
    ({"eta0": (1.0, 2.0)}, "eta0"),
    ({"nu0": (0.0, math.nan, 0.0)}, "nu0"),
])
def test_simulate_sampled_refuses_bad_arguments(kwargs, name):
    """Bad run parameters are ParameterErrors naming the argument."""
    with pytest.raises(ParameterError, match=name):
        simulate_sampled(AdaptiveController(), EllipseTrajectory(), MODEL, **kwargs)


def test_simulate_sampled_grid_and_hold():
    """
    Rows are the control samples k / rate, and the logged tau is held over each period.

    So re-integrating the plant with the logged commands reproduces the logged states.
    """
    r = simulate_sampled(AdaptiveController(), EllipseTrajectory(), MODEL, PaperDisturbance(),
                         eta0=ELLIPSE_ETA0, duration=1.0, rate_hz=50.0, substeps=4)
    assert r.t.shape == (51,) and r.eta.shape == (51, 3)
    np.testing.assert_allclose(r.t, np.arange(51) / 50.0, atol=1e-15)
    state = np.r_[r.eta[0], r.nu[0]]
    disturbance = PaperDisturbance()
    for k in range(50):
        state = integrate_plant(MODEL, disturbance, state, r.tau[k], r.t[k], r.t[k + 1], "rk4", 4)
        np.testing.assert_allclose(state, np.r_[r.eta[k + 1], r.nu[k + 1]], atol=1e-12)


def test_simulations_are_reproducible():
    """Two identical sampled runs give identical results (the controller is reset)."""
    controller = AdaptiveController()
    a = simulate_sampled(controller, EllipseTrajectory(), MODEL, PaperDisturbance(),
                         eta0=ELLIPSE_ETA0, duration=2.0, rate_hz=50.0, substeps=4)
    b = simulate_sampled(controller, EllipseTrajectory(), MODEL, PaperDisturbance(),
                         eta0=ELLIPSE_ETA0, duration=2.0, rate_hz=50.0, substeps=4)
    np.testing.assert_array_equal(a.eta, b.eta)
    np.testing.assert_array_equal(a.k_hat, b.k_hat)


# --- continuous-time vs sampled ------------------------------------------------------------
def test_linearizing_sampled_1khz_matches_continuous_rest_to_rest():
    """
    Law L sampled at 1 kHz matches the continuous law on the rest-to-rest.

    With the paper disturbance over 20 s, covering the whole 15 s manoeuvre: on the common
    1 ms grid the tracking errors agree to 1e-3 (measured 4e-4, against an initial yaw
    error of 0.5 rad), the position errors to 2e-4, and I(15), I(20) to 1e-3 relative.
    """
    sampled = simulate_sampled(LinearizingController(), RestToRestTrajectory(), MODEL,
                               PaperDisturbance(), eta0=REST_ETA0, duration=20.0,
                               rate_hz=1000.0, integrator="rk4", substeps=1)
    continuous = simulate_continuous(LinearizingController(), RestToRestTrajectory(), MODEL,
                                     PaperDisturbance(), eta0=REST_ETA0, duration=20.0,
                                     output_rate_hz=1000.0)
    np.testing.assert_allclose(sampled.t, continuous.t, atol=1e-12)
    np.testing.assert_allclose(sampled.e, continuous.e, atol=1e-3)
    np.testing.assert_allclose(sampled.e[:, 0:2], continuous.e[:, 0:2], atol=2e-4)
    i_s = metrics.performance_index(sampled.t, sampled.e, sampled.e_dot)
    i_c = metrics.performance_index(continuous.t, continuous.e, continuous.e_dot)
    for horizon in (15.0, 20.0):
        assert metrics.index_at(sampled.t, i_s, horizon) == pytest.approx(
            metrics.index_at(continuous.t, i_c, horizon), rel=1e-3)


# --- Experiment 1: the ellipse -------------------------------------------------------------
@pytest.fixture(scope="module")
def ellipse_continuous():
    """Experiment 1 with the continuous-time law O (Radau), computed once."""
    return simulate_continuous(AdaptiveController(), EllipseTrajectory(), MODEL,
                               PaperDisturbance(), eta0=ELLIPSE_ETA0, nu0=(0, 0, 0),
                               duration=40.0, output_rate_hz=100.0, method="Radau")


@pytest.fixture(scope="module", params=[50.0, 100.0], ids=["50Hz", "100Hz"])
def ellipse_sampled(request):
    """Experiment 1 with the implicit law O sampled at 50 and 100 Hz, plant by DOP853."""
    return simulate_sampled(AdaptiveController(), EllipseTrajectory(), MODEL,
                            PaperDisturbance(), eta0=ELLIPSE_ETA0, nu0=(0, 0, 0),
                            duration=40.0, rate_hz=request.param, integrator="accurate")


def test_ellipse_continuous_reference_is_sane(ellipse_continuous):
    """The continuous-time reference run is finite, converges and adapts."""
    r = ellipse_continuous
    assert r.t[-1] == pytest.approx(40.0)
    assert np.all(np.isfinite(r.eta)) and np.all(np.isfinite(r.tau))
    assert np.abs(r.e[r.t > 20.0]).max() < 0.05
    assert np.all(r.k_hat > 0.0)


def test_ellipse_sampled_finite(ellipse_sampled):
    """No divergence: every logged signal is finite over the 40 s."""
    for name in ("eta", "nu", "e", "e_dot", "s", "z", "k_hat", "tau", "disturbance"):
        assert np.all(np.isfinite(getattr(ellipse_sampled, name))), name
    assert ellipse_sampled.t[-1] == pytest.approx(40.0)


@pytest.mark.parametrize("axis, limit", [(0, 6.0), (1, 3.0), (2, 1.5)], ids=["x", "y", "psi"])
def test_ellipse_settling_times(ellipse_sampled, axis, limit):
    """
    Settling times (|e| < 0.05 for good): x <= 6 s, y <= 3 s, psi <= 1.5 s.

    The paper reports about 5 s, 2 s and 1 s.
    """
    settling = metrics.settling_times(ellipse_sampled.t, ellipse_sampled.e, tolerance=0.05)
    assert settling[axis] <= limit, settling


def test_ellipse_index_close_to_continuous(ellipse_sampled, ellipse_continuous):
    """I(40 s) of the sampled implicit law is within 20 % of the continuous-time law's."""
    i_s = metrics.performance_index(ellipse_sampled.t, ellipse_sampled.e, ellipse_sampled.e_dot)
    i_c = metrics.performance_index(ellipse_continuous.t, ellipse_continuous.e,
                                    ellipse_continuous.e_dot)
    sampled = metrics.index_at(ellipse_sampled.t, i_s, 40.0)
    continuous = metrics.index_at(ellipse_continuous.t, i_c, 40.0)
    assert math.isfinite(continuous) and continuous > 0.0
    assert sampled == pytest.approx(continuous, rel=0.2)


def test_ellipse_chatter(ellipse_sampled):
    """After 20 s the command changes by at most 0.01 per axis per step on average."""
    chatter = metrics.chatter(ellipse_sampled.t, ellipse_sampled.tau, after=20.0)
    assert np.all(np.isfinite(chatter))
    assert np.all(chatter <= 0.01), chatter


def test_ellipse_rk4_metrics_match_accurate():
    """
    With rk4 (10 substeps) the plant integration changes the metrics by < 1e-6.

    The faster integrator is interchangeable with 'accurate' for these targets
    (50 Hz, 20 s).
    """
    runs = [simulate_sampled(AdaptiveController(), EllipseTrajectory(), MODEL,
                             PaperDisturbance(), eta0=ELLIPSE_ETA0, duration=20.0,
                             rate_hz=50.0, integrator=integrator, substeps=10)
            for integrator in ("rk4", "accurate")]
    a, b = (metrics.result_metrics(r, horizons=(10.0, 20.0), chatter_after=10.0) for r in runs)
    for key in ("10", "20", "end"):
        assert a["I"][key] == pytest.approx(b["I"][key], abs=1e-6)
    for axis in ("x", "y", "psi"):
        assert a["settling_time"][axis] == b["settling_time"][axis]
        assert a["rms"][axis] == pytest.approx(b["rms"][axis], abs=1e-6)
    for axis in ("X", "Y", "N"):
        assert math.isfinite(a["chatter"][axis])
        assert a["chatter"][axis] == pytest.approx(b["chatter"][axis], abs=1e-6)


# --- Experiment 2: rest-to-rest, O against L -----------------------------------------------
@pytest.fixture(scope="module", params=[50.0, 100.0], ids=["50Hz", "100Hz"])
def rest_to_rest_pair(request):
    """Experiment 2 for 40 s with O and with L at the same rate, plant by DOP853."""
    runs = {}
    for name, controller in (("O", AdaptiveController()), ("L", LinearizingController())):
        runs[name] = simulate_sampled(controller, RestToRestTrajectory(), MODEL,
                                      PaperDisturbance(), eta0=REST_ETA0, duration=40.0,
                                      rate_hz=request.param, integrator="accurate")
    return runs


@pytest.mark.parametrize("horizon", [15.0, 40.0], ids=["I15", "I40"])
def test_rest_to_rest_adaptive_beats_linearizing(rest_to_rest_pair, horizon):
    """
    Law O beats the model-based L on the rest-to-rest.

    I_O < I_L at the end of the manoeuvre (15 s) and at the end of the run (40 s), at 50
    and 100 Hz.
    """
    values = {}
    for name, r in rest_to_rest_pair.items():
        assert np.all(np.isfinite(r.e)) and np.all(np.isfinite(r.tau))
        index = metrics.performance_index(r.t, r.e, r.e_dot)
        values[name] = metrics.index_at(r.t, index, horizon)
    assert math.isfinite(values["O"]) and math.isfinite(values["L"])
    assert values["O"] < values["L"], values
