"""
Controller O under loop delay and missed ticks: the stated margins, both ways.

Deterministic closed loops of the core (ellipse, paper set-up, 100 Hz): the command
computed from sample k acts from sample k + d; with ``loop_delay = d h`` the law predicts
its surface over the commands in flight and tracks, without it the loop diverges beyond
the margin the docs state. The margin itself is checked against the linear model it comes
from.
"""

import math

import numpy as np
import pytest

from vessel_control.core.disturbances import PaperDisturbance
from vessel_control.core.errors import ParameterError
from vessel_control.core.laws.adaptive import AdaptiveController
from vessel_control.core.laws.gains import AdaptiveGains
from vessel_control.core.loop.sampled import simulate_sampled
from vessel_control.core.reference.trajectories import EllipseTrajectory
from vessel_control.core.vessel.model import VesselModel

RATE = 100.0
H = 1.0 / RATE
ETA0 = (5.0, 7.5, 0.5)


def _ellipse(gains, duration=20.0, **impairments):
    return simulate_sampled(AdaptiveController(gains), EllipseTrajectory(), VesselModel(),
                            PaperDisturbance(), eta0=ETA0, duration=duration, rate_hz=RATE,
                            integrator="rk4", substeps=4, on_divergence="stop",
                            max_error=50.0, **impairments)


def _error_after(run, t0=12.0):
    late = run.t >= t0
    return (float(np.max(np.hypot(run.e[late, 0], run.e[late, 1]))),
            float(np.max(np.abs(run.e[late, 2]))))


@pytest.mark.parametrize("delay", [1, 2, 3, 5])
def test_a_known_delay_of_up_to_five_periods_is_tracked(delay):
    run = _ellipse(AdaptiveGains(loop_delay=delay * H), delay=delay)
    assert "diverged_at" not in run.info, run.info.get("message")
    position, yaw = _error_after(run)
    assert position <= 0.05 and yaw <= 0.05, (position, yaw)


@pytest.mark.parametrize("delay", [2, 3, 5])
def test_without_the_prediction_the_same_delay_diverges_and_is_reported(delay):
    run = _ellipse(AdaptiveGains(), delay=delay)
    assert run.info["diverged_at"] < 5.0, run.info
    assert "position error exceeded" in run.info["message"] or "non-finite" in \
        run.info["message"]


def test_one_period_of_delay_without_prediction_tracks_inside_its_margin():
    run = _ellipse(AdaptiveGains(), delay=1)      # m_i / J_i <= 0.89 < 2 sin(pi/6) = 1
    assert "diverged_at" not in run.info
    assert max(_error_after(run)) <= 0.05


@pytest.mark.parametrize("hold", [2, 3])
def test_a_command_held_for_missed_ticks_is_tracked_with_the_elapsed_time(hold):
    run = _ellipse(AdaptiveGains(), hold=hold)
    assert "diverged_at" not in run.info, run.info.get("message")
    assert max(_error_after(run)) <= 0.05


def test_the_elapsed_time_is_what_saves_a_held_command():
    """The same missed ticks with the law told the time of its own period only diverge."""
    class Unaware(AdaptiveController):
        def step_values(self, *args, stamp=None):
            return super().step_values(*args)

    run = simulate_sampled(Unaware(AdaptiveGains()), EllipseTrajectory(), VesselModel(),
                           PaperDisturbance(), eta0=ETA0, duration=10.0, rate_hz=RATE,
                           integrator="rk4", substeps=4, on_divergence="stop",
                           max_error=50.0, hold=3)
    assert run.info["diverged_at"] < 5.0


def test_no_delay_and_no_stamps_leave_the_law_unchanged_bit_for_bit():
    """loop_delay 0 with stamps on the nominal grid is the law of before, exactly."""
    plain = AdaptiveController(AdaptiveGains(), dt=H)
    stamped = AdaptiveController(AdaptiveGains(), dt=H)
    trajectory = EllipseTrajectory()
    rng = np.random.default_rng(3)
    for k in range(200):
        eta_d, eta_d_dot, _ = trajectory.sample(k * H)
        eta = eta_d + rng.normal(scale=0.3, size=3)
        nu = rng.normal(scale=0.2, size=3)
        a = plain.step_values(eta, nu, eta_d, eta_d_dot)
        b = stamped.step_values(eta, nu, eta_d, eta_d_dot, stamp=(k * 10_000_000) * 1e-9)
        assert a == b


def _spectral_radius(r, d, predictor):
    """Return the spectral radius of s+ = s + r v_{k-d}, v_k = -s_k (- the v in flight)."""
    if d == 0:
        return abs(1.0 - r)
    a = np.zeros((d + 1, d + 1))
    a[0, 0], a[0, d] = 1.0, r
    a[1, 0] = -1.0
    if predictor:
        a[1, 1:] = -1.0
    for i in range(2, d + 1):
        a[i, i - 1] = 1.0
    return max(abs(np.linalg.eigvals(a)))


@pytest.mark.parametrize("d", range(6))
def test_the_stated_margins_are_those_of_the_linear_model(d):
    """
    Check the docs' inequalities on the linear near-surface loop, both ways.

    Without prediction it is stable for m/J < 2 sin(pi / (2 (2d + 1))); with it, for
    m/J < 2 whatever d; and not beyond.
    """
    bound = 2.0 * math.sin(math.pi / (2 * (2 * d + 1)))
    assert _spectral_radius(0.98 * bound, d, predictor=False) < 1.0
    assert _spectral_radius(1.02 * bound, d, predictor=False) > 1.0
    assert _spectral_radius(1.98, d, predictor=True) < 1.0
    assert _spectral_radius(2.02, d, predictor=True) > 1.0


# --- the loop delay in seconds: fractional periods, jitter, loss ------------------------

def test_a_latency_of_whole_periods_is_the_delay_in_periods_bit_for_bit():
    periods = _ellipse(AdaptiveGains(loop_delay=3 * H), duration=5.0, delay=3)
    seconds = _ellipse(AdaptiveGains(loop_delay=3 * H), duration=5.0, latency=3 * H)
    for name in ("eta", "nu", "tau", "s", "z", "k_hat"):
        assert np.array_equal(getattr(periods, name), getattr(seconds, name)), name
    assert np.array_equal(periods.info["tau_computed"], seconds.info["tau_computed"])


@pytest.mark.parametrize("latency", [0.025, 0.045])
def test_a_known_fractional_delay_is_tracked(latency):
    run = _ellipse(AdaptiveGains(loop_delay=latency), latency=latency)
    assert "diverged_at" not in run.info, run.info.get("message")
    assert max(_error_after(run)) <= 0.05


def test_a_jittery_lossy_delay_is_tracked_with_its_mean_predicted():
    # 30 to 50 ms, uniform per command, 10 % of the commands lost: the prediction takes
    # the mean, 40 ms.
    run = _ellipse(AdaptiveGains(loop_delay=0.04), latency=0.03, jitter=0.02, loss=0.1,
                   seed=1)
    assert "diverged_at" not in run.info, run.info.get("message")
    assert max(_error_after(run)) <= 0.05
    # Jitter of 20 ms at 10 ms periods: some commands overtook the one before them.
    again = _ellipse(AdaptiveGains(loop_delay=0.04), latency=0.03, jitter=0.02, loss=0.1,
                     seed=1)
    assert np.array_equal(run.eta, again.eta)               # seeded: the same run


@pytest.mark.parametrize("latency, jitter", [(0.015, 0.0), (0.02, 0.01)])
def test_a_fractional_delay_without_the_prediction_diverges_and_is_reported(latency, jitter):
    run = _ellipse(AdaptiveGains(), latency=latency, jitter=jitter)
    assert run.info["diverged_at"] < 5.0, run.info
    assert "position error exceeded" in run.info["message"]


def test_past_five_periods_even_the_predicted_loop_stops_tracking():
    """The measured edge of the margin: 50 ms tracks, 60 ms does not (docs/equations.md)."""
    inside = _ellipse(AdaptiveGains(loop_delay=0.05), latency=0.05)
    assert max(_error_after(inside)) <= 0.05
    outside = _ellipse(AdaptiveGains(loop_delay=0.06), latency=0.06)
    assert _error_after(outside)[0] > 1.0, _error_after(outside)


def test_past_five_periods_the_edge_moves_with_the_nominal_inertia():
    """55 ms: lost with the paper's nominal_inertia, tracked with the vessel's own diagonal."""
    paper = _ellipse(AdaptiveGains(loop_delay=0.055), latency=0.055)
    assert _error_after(paper)[0] > 0.5, _error_after(paper)
    vessel = tuple(float(m) for m in np.diag(VesselModel().M))
    matched = _ellipse(AdaptiveGains(loop_delay=0.055, nominal_inertia=vessel), latency=0.055)
    assert "diverged_at" not in matched.info, matched.info.get("message")
    assert max(_error_after(matched)) <= 0.05, _error_after(matched)


@pytest.mark.parametrize("kwargs, message", [
    ({"latency": -0.01}, "latency must be in [0, inf), got -0.01"),
    ({"jitter": float("nan")}, "jitter must be finite, got nan"),
    ({"latency": "late"}, "latency must be a number, got 'late'"),
    ({"latency": 0.02, "delay": 2}, "give the loop delay either in periods (delay = 2) or in "
                                    "seconds (latency = 0.02, jitter = 0), not both"),
])
def test_bad_latencies_are_refused_naming_the_argument(kwargs, message):
    with pytest.raises(ParameterError) as caught:
        _ellipse(AdaptiveGains(), duration=1.0, **kwargs)
    assert str(caught.value) == message


# --- sampling jitter: a realtime plant's timer ---------------------------------------------

def _chatter_with_sample_jitter(sample_jitter):
    from vessel_control.core.metrics import chatter
    run = _ellipse(AdaptiveGains(), duration=30.0, sample_jitter=sample_jitter, seed=2)
    return chatter(run.t, run.tau, 20.0), run


def test_a_timer_jitter_does_not_reach_the_command():
    on_grid, _ = _chatter_with_sample_jitter(0.0)
    jittered, run = _chatter_with_sample_jitter(0.0005)
    assert np.all(jittered <= 0.01), jittered
    np.testing.assert_allclose(jittered, on_grid, rtol=0.05)
    offsets = run.t - np.arange(len(run.t)) * H
    assert offsets[0] == 0.0 and 0.0004 < np.max(np.abs(offsets)) <= 0.0005


def test_sized_for_each_jittered_interval_the_command_chatters(monkeypatch):
    """The same jitter with every elapsed time taken as a period of its own (the law before)."""
    import vessel_control.core.laws.adaptive as adaptive
    monkeypatch.setattr(adaptive, "PERIOD_TOLERANCE", 1e-9)
    jittered, _ = _chatter_with_sample_jitter(0.0005)
    assert np.all(jittered[:2] > 0.01), jittered


@pytest.mark.parametrize("value, message", [
    (0.005, "sample_jitter must be below half a period (0.005 s), got 0.005"),
    (-1e-3, "sample_jitter must be in [0, inf), got -0.001"),
])
def test_a_bad_sample_jitter_is_refused(value, message):
    with pytest.raises(ParameterError) as caught:
        _ellipse(AdaptiveGains(), duration=1.0, sample_jitter=value)
    assert str(caught.value) == message
