"""
Loop impairments of the sampled simulation, each against a reference built by hand.

Delay, command loss, odometry noise, and divergence reported as a result.
"""

import collections
import math

import numpy as np
import pytest

from vessel_control.core.disturbances import PaperDisturbance
from vessel_control.core.errors import ParameterError
from vessel_control.core.laws.adaptive import AdaptiveController
from vessel_control.core.laws.linearizing import LinearizingController
from vessel_control.core.link import impairment_draws
from vessel_control.core.loop.sampled import simulate_sampled
from vessel_control.core.reference.trajectories import EllipseTrajectory
from vessel_control.core.vessel.integration import rk4_plant
from vessel_control.core.vessel.model import VesselModel

MODEL = VesselModel()
ETA0 = (5.0, 7.5, 0.5)
FIELDS = ("t", "eta", "nu", "eta_d", "eta_d_dot", "e", "e_dot", "s", "z", "k_hat", "tau",
          "disturbance")


def _run(controller=None, **kwargs):
    return simulate_sampled(controller or AdaptiveController(), EllipseTrajectory(), MODEL,
                            PaperDisturbance(), eta0=ETA0, duration=2.0, rate_hz=50.0,
                            substeps=4, **kwargs)


def _hand_loop(delay=0, lost=None, noise=None, steps=100, rate=50.0, substeps=4):
    """Run the loop written out: commands queued ``delay`` samples, lost ones held."""
    controller = AdaptiveController()
    controller.dt = 1.0 / rate
    controller.reset()
    trajectory, disturbance = EllipseTrajectory(), PaperDisturbance()
    h = 1.0 / rate
    state = tuple(float(v) for v in (*ETA0, 0.0, 0.0, 0.0))
    queue = collections.deque([None] * delay)
    applied = (0.0, 0.0, 0.0)
    taus, states = [], []
    for k in range(steps + 1):
        t = k * h
        eta, nu = state[0:3], state[3:6]
        if noise is not None:
            eta = tuple(a + b for a, b in zip(eta, noise[k][0:3]))
            nu = tuple(a + b for a, b in zip(nu, noise[k][3:6]))
        eta_d, eta_d_dot, eta_d_ddot = trajectory.sample(t)
        queue.append(controller.step_values(eta, nu, eta_d, eta_d_dot, eta_d_ddot)[0])
        due = queue.popleft()
        if due is not None and (lost is None or not lost[k]):
            applied = due
        taus.append(applied)
        states.append(state)
        state = rk4_plant(MODEL, disturbance, state, applied, t, t + h, substeps)
    return np.array(taus), np.array(states)


@pytest.mark.parametrize("kwargs", [
    {}, {"delay": 0, "loss": 0.0, "noise": None, "seed": 7},
    {"noise": (0.0,) * 6}, {"on_divergence": "stop"}, {"max_error": 1e9},
])
def test_zero_impairments_leave_the_run_unchanged_bit_for_bit(kwargs):
    reference, impaired = _run(), _run(**kwargs)
    for name in FIELDS:
        assert np.array_equal(getattr(reference, name), getattr(impaired, name)), name
    assert impaired.info == {}


@pytest.mark.parametrize("delay", [1, 2, 3])
def test_a_delay_of_d_periods_shifts_the_command_sequence(delay):
    r = _run(delay=delay)
    computed = r.info["tau_computed"]
    assert np.array_equal(r.tau[:delay], np.zeros((delay, 3)))
    assert np.array_equal(r.tau[delay:], computed[:-delay])
    taus, states = _hand_loop(delay=delay)
    np.testing.assert_array_equal(r.tau, taus)
    np.testing.assert_array_equal(np.c_[r.eta, r.nu], states)


def test_a_lost_command_holds_the_previous_one():
    r = _run(loss=0.3, seed=11)
    lost, _ = impairment_draws(11, 101, 0.3, None)
    assert 10 < lost.sum() < 50
    taus, states = _hand_loop(lost=lost)
    np.testing.assert_array_equal(r.tau, taus)
    np.testing.assert_array_equal(np.c_[r.eta, r.nu], states)
    held = np.nonzero(lost[1:])[0] + 1
    np.testing.assert_array_equal(r.tau[held], r.tau[held - 1])


def test_delay_and_loss_together_match_the_hand_loop():
    r = _run(delay=2, loss=0.2, seed=3)
    lost, _ = impairment_draws(3, 101, 0.2, None)
    taus, states = _hand_loop(delay=2, lost=lost)
    np.testing.assert_array_equal(r.tau, taus)
    np.testing.assert_array_equal(np.c_[r.eta, r.nu], states)


def test_odometry_noise_is_seeded_and_seen_only_by_the_controller():
    sigma = (0.05, 0.05, 0.01, 0.02, 0.02, 0.005)
    r = _run(noise=sigma, seed=5)
    _, noise = impairment_draws(5, 101, 0.0, np.array(sigma))
    np.testing.assert_allclose(noise.std(axis=0), sigma, rtol=0.35)
    taus, states = _hand_loop(noise=noise.tolist())
    np.testing.assert_array_equal(r.tau, taus)
    np.testing.assert_array_equal(np.c_[r.eta, r.nu], states)
    # e is the true error; the controller saw the noisy one.
    np.testing.assert_allclose(r.e[:, 0:2], r.eta[:, 0:2] - r.eta_d[:, 0:2], atol=1e-12)
    np.testing.assert_allclose(r.info["e_measured"][:, 0:2] - r.e[:, 0:2], noise[:, 0:2],
                               atol=1e-12)
    again = _run(noise=sigma, seed=5)
    assert np.array_equal(again.tau, r.tau)
    assert not np.array_equal(_run(noise=sigma, seed=6).tau, r.tau)


def test_loss_and_noise_streams_are_independent():
    lost_a, _ = impairment_draws(9, 50, 0.1, None)
    lost_b, noise = impairment_draws(9, 50, 0.1, np.ones(6))
    assert np.array_equal(lost_a, lost_b) and noise.shape == (50, 6)


def test_divergence_is_reported_with_its_time():
    """Controller O with a delay of 3 periods at 50 Hz diverges; stop returns the run so far."""
    r = simulate_sampled(AdaptiveController(), EllipseTrajectory(), MODEL, PaperDisturbance(),
                         eta0=ETA0, duration=10.0, rate_hz=100.0, delay=3,
                         on_divergence="stop", max_error=100.0)
    at = r.info["diverged_at"]
    assert 0.0 < at < 10.0 and "exceeded 100 m" in r.info["message"]
    assert len(r.t) == round(at * 100.0) and np.all(np.isfinite(r.eta))
    assert np.hypot(*(r.eta[-1, 0:2] - r.eta_d[-1, 0:2])) <= 100.0
    with pytest.raises(FloatingPointError, match="exceeded 100 m"):
        simulate_sampled(AdaptiveController(), EllipseTrajectory(), MODEL, PaperDisturbance(),
                         eta0=ETA0, duration=10.0, rate_hz=100.0, delay=3, max_error=100.0)


def test_non_finite_state_is_a_divergence_too():
    """The literal explicit law diverges to non-finite values within 0.1 s."""
    from vessel_control.core.laws.gains import AdaptiveGains

    controller = AdaptiveController(AdaptiveGains(discretization="explicit"))
    r = simulate_sampled(controller, EllipseTrajectory(), MODEL, PaperDisturbance(), eta0=ETA0,
                         duration=2.0, rate_hz=100.0, on_divergence="stop")
    assert "non-finite" in r.info["message"] and r.info["diverged_at"] < 1.0


def test_linearizing_law_takes_the_same_impairments():
    """L gets the same delayed command; at 50 Hz one period of delay is already too much."""
    r = _run(LinearizingController(), delay=1, on_divergence="stop", max_error=100.0)
    assert np.array_equal(r.tau[1:], r.info["tau_computed"][:-1])
    assert np.array_equal(r.tau[0], np.zeros(3))


@pytest.mark.parametrize("kwargs, name", [
    ({"delay": -1}, "delay"), ({"delay": 1.5}, "delay"), ({"loss": 1.0}, "loss"),
    ({"loss": -0.1}, "loss"), ({"noise": (0.1,) * 5}, "noise"), ({"noise": (-0.1,) * 6}, "noise"),
    ({"on_divergence": "ignore"}, "on_divergence"), ({"max_error": 0.0}, "max_error"),
    ({"seed": -1}, "seed"), ({"max_error": math.nan}, "max_error"),
])
def test_bad_impairments_are_refused_naming_the_argument(kwargs, name):
    with pytest.raises(ParameterError, match=name):
        _run(**kwargs)
