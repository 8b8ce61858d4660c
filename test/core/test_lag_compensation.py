"""The lead that compensates the actuators' lag: exact at the samples, and what it buys."""

import math

import numpy as np
import pytest

from vessel_control.core.errors import ParameterError
from vessel_control.core.filters import LowPassFilter
from vessel_control.core.laws.adaptive import AdaptiveController
from vessel_control.core.laws.gains import AdaptiveGains
from vessel_control.core.laws.lead import LagCompensator
from vessel_control.core.laws.tuning import tune_adaptive
from vessel_control.core.loop.sampled import simulate_sampled
from vessel_control.params.experiments import load_experiment

#: The paper's vessel per Earth axis (bis), and the limits at half the lag-free peak.
PAPER_INERTIA = (1.1274, 1.1274, 0.1274)
PAPER_LIMITS = (183.0, 590.0, 18.3)


def _lag(commands, time_constant, dt):
    """Commands through the exact first-order lag of a held input, from the first one."""
    lag = LowPassFilter(time_constant, dt, initial=commands[0])
    return np.array([lag.advance(c) for c in commands])


@pytest.mark.parametrize("actuator_lag, compensated_lag, dt",
                         [(1.0, 0.5, 0.1), (3.0, 0.5, 0.1), (0.5, 0.05, 0.01), (0.2, 0.2, 0.01)])
def test_the_lead_then_the_actuators_lag_is_the_compensated_lag_at_every_sample(
        actuator_lag, compensated_lag, dt):
    commands = np.random.default_rng(7).normal(size=(400, 3)) * [100.0, 50.0, 10.0]
    lead = LagCompensator(actuator_lag, compensated_lag, dt)
    sent = np.array([lead(*c) for c in commands.tolist()])
    np.testing.assert_allclose(_lag(sent, actuator_lag, dt),
                               _lag(commands, compensated_lag, dt), rtol=0, atol=1e-9)
    if compensated_lag < actuator_lag:
        # Not the identity: the lead moves the command ahead of itself.
        assert np.max(np.abs(sent - commands)) > 1.0


def test_a_steady_command_passes_unchanged_and_a_reset_starts_from_the_next():
    lead = LagCompensator(2.0, 0.5, 0.1)
    for _ in range(5):
        assert lead(3.0, -2.0, 1.0) == pytest.approx((3.0, -2.0, 1.0), abs=1e-12)
    lead(10.0, 0.0, 0.0)
    lead.reset()
    assert lead(-4.0, 5.0, 6.0) == (-4.0, 5.0, 6.0)


@pytest.mark.parametrize("gains, named", [
    ({"actuator_lag": 1.0}, "compensated_lag"),
    ({"actuator_lag": 1.0, "compensated_lag": 2.0}, "compensated_lag"),
    ({"actuator_lag": -1.0, "compensated_lag": 0.5}, "actuator_lag"),
    ({"actuator_lag": math.nan, "compensated_lag": 0.5}, "actuator_lag"),
    ({"actuator_lag": 1.0, "compensated_lag": -0.5}, "compensated_lag"),
])
def test_bad_lags_are_refused_by_name(gains, named):
    with pytest.raises(ParameterError, match=named):
        AdaptiveGains(**gains)


def test_the_lead_starts_bumpless_and_is_off_by_default():
    state = ((1.0, -0.5, 0.2), (0.1, 0.0, 0.05), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    plain = AdaptiveController(AdaptiveGains(), dt=0.01)
    led = AdaptiveController(AdaptiveGains(actuator_lag=0.5, compensated_lag=0.05), dt=0.01)
    # The first command is the law's own; the next differ (the lead acts on the change).
    assert led.step_values(*state)[0] == plain.step_values(*state)[0]
    assert led.step_values(*state)[0] != plain.step_values(*state)[0]
    led.reset()
    plain.reset()
    assert led.step_values(*state)[0] == plain.step_values(*state)[0]


def test_the_rule_compensates_a_lag_longer_than_its_lead_periods():
    tuned = tune_adaptive(PAPER_INERTIA, 0.1, lag=1.0, capacity=PAPER_LIMITS)
    assert tuned.gains["actuator_lag"] == 1.0
    assert tuned.gains["compensated_lag"] == pytest.approx(0.5, rel=1e-12)
    # It designs the loop the lead leaves: the same gains as for a 0.5 s lag.
    bare = tune_adaptive(PAPER_INERTIA, 0.1, lag=0.5, capacity=PAPER_LIMITS)
    assert bare.gains["actuator_lag"] == 0.0 and bare.gains["compensated_lag"] == 0.0
    assert tuned.gains["k_p"] == bare.gains["k_p"] and tuned.bandwidth == bare.bandwidth
    off = tune_adaptive(PAPER_INERTIA, 0.1, lag=1.0, capacity=PAPER_LIMITS, lead_periods=0.0)
    assert off.gains["actuator_lag"] == 0.0 and off.bandwidth < tuned.bandwidth
    with pytest.raises(ParameterError, match="lead_periods"):
        tune_adaptive(PAPER_INERTIA, 0.1, lag=1.0, capacity=PAPER_LIMITS, lead_periods=-1.0)


def _ellipse_behind_a_lag(lag, **options):
    gains = tune_adaptive(PAPER_INERTIA, 0.01, lag=lag, capacity=PAPER_LIMITS,
                          lam_max=(1.0, 2.0, 2.0), **options).gains
    arguments = load_experiment("ellipse", 60.0).sampled_arguments()
    arguments.update(controller=AdaptiveController(AdaptiveGains(**gains)), rate_hz=100.0)
    run = simulate_sampled(**arguments, command_filter=lag, on_divergence="stop",
                           max_error=1e3)
    late = run.t >= 20.0
    return float(np.max(np.hypot(run.e[late, 0], run.e[late, 1])))


def test_the_paper_ellipse_holds_behind_a_half_second_lag_with_the_lead_and_not_without():
    # A first-order lag of 0.5 s on the wrench, limits at half the lag-free peak, 100 Hz:
    # within 0.1 m after 20 s with the lead (8.6 mm here); the rule without it, 2.4 m.
    assert _ellipse_behind_a_lag(0.5) <= 0.1
    assert _ellipse_behind_a_lag(0.5, lead_periods=0.0) > 0.5
