"""The disturbance observer (core/laws/observer.py): exact on a known plant, and behind delays."""

import math

import numpy as np
import pytest

from benchmarks.vessels import _ellipse, _tail
from vessel_control.core.errors import ParameterError
from vessel_control.core.laws.adaptive import AdaptiveController
from vessel_control.core.laws.gains import AdaptiveGains
from vessel_control.core.laws.observer import DisturbanceObserver
from vessel_control.core.laws.tuning import tune_adaptive, TUNING_DEFAULTS
from vessel_control.params.tuning_file import tune_vessel
from vessel_control.params.vessels import load_vessel

INERTIA = (2.0, 3.0, 0.5)
FORCE = (0.7, -0.4, 0.05)                    # the Earth-frame disturbance


def _drive(observer, commands, h=0.1, delay=0.0, lag=0.0, psi=0.0, hold_at=None):
    """
    Run a pure inertia J v_dot = F(t) + d at a fixed heading, exactly.

    ``commands`` are body-frame wrenches sent one per period; each acts from ``delay``
    after it is sent, through a first-order ``lag``; returns the estimates.
    """
    c, s = math.cos(psi), math.sin(psi)
    velocity, thrust, estimates = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], []
    substeps = 400
    for k, command in enumerate(commands):
        stamp = k * h
        estimates.append(observer.update(stamp, h, tuple(velocity), psi,
                                         hold=hold_at is not None and k >= hold_at))
        observer.sent(command)
        for step in range(substeps):         # the plant, finely, over [stamp, stamp + h)
            t = stamp + (step + 0.5) * h / substeps
            due = [j for j in range(k + 1) if j * h + delay <= t + 1e-12]
            applied = commands[due[-1]] if due else (0.0, 0.0, 0.0)
            dt, mean = h / substeps, [0.0, 0.0, 0.0]
            for i in range(3):                # the lag's exact mean over the substep
                if lag > 0.0:
                    decay = -math.expm1(-dt / lag)
                    mean[i] = applied[i] + (thrust[i] - applied[i]) * lag / dt * decay
                    thrust[i] += (applied[i] - thrust[i]) * decay
                else:
                    mean[i] = thrust[i] = applied[i]
            earth = (c * mean[0] - s * mean[1], s * mean[0] + c * mean[1], mean[2])
            for i in range(3):
                velocity[i] += dt * (earth[i] + FORCE[i]) / INERTIA[i]
    return np.array(estimates)


def test_a_constant_disturbance_is_found_through_its_filter_exactly():
    # No commands: each sample's raw estimate is the force itself, so the estimate after
    # n samples is d (1 - exp(-n h / T_o)).
    observer = DisturbanceObserver(0.5, INERTIA)
    estimates = _drive(observer, [(0.0, 0.0, 0.0)] * 20)
    n = np.arange(20)[:, None]
    expected = np.array(FORCE) * -np.expm1(-np.maximum(n, 0) * 0.1 / 0.5)
    np.testing.assert_allclose(estimates, expected, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("delay, lag", [(0.0, 0.0), (0.3, 0.0), (0.25, 0.0), (0.3, 0.8)])
def test_the_commands_in_force_are_not_taken_for_a_disturbance(delay, lag):
    # Commands that change every period, acting after the delay and through the lag, at a
    # heading of 0.6 rad: the estimate is still the disturbance alone.
    rng = np.random.default_rng(3)
    commands = [tuple(v) for v in rng.normal(0.0, 2.0, size=(60, 3))]
    observer = DisturbanceObserver(0.05, INERTIA, delay=delay, actuator_lag=lag)
    estimates = _drive(observer, commands, delay=delay, lag=lag, psi=0.6)
    np.testing.assert_allclose(estimates[-1], FORCE, rtol=0, atol=1e-6)


def test_a_command_the_vessel_did_not_get_holds_the_estimate():
    observer = DisturbanceObserver(0.2, INERTIA)
    estimates = _drive(observer, [(0.0, 0.0, 0.0)] * 12, hold_at=6)
    np.testing.assert_array_equal(estimates[6:], np.repeat(estimates[5:6], 6, axis=0))
    assert np.all(np.abs(estimates[5]) > 0.5 * np.abs(FORCE))


def test_the_observer_refuses_a_time_constant_that_is_not_positive():
    with pytest.raises(ParameterError, match="observer_time"):
        DisturbanceObserver(0.0, INERTIA)


def test_the_rule_observes_only_behind_a_delay():
    inertia, h = (1.1274, 1.1274, 0.1274), 0.01
    behind = tune_adaptive(inertia, h, 0.1, integral_reach=(25.0,) * 3)
    ratio = TUNING_DEFAULTS["observer_ratio"]
    assert behind.gains["observer_time"] == pytest.approx(1.0 / (ratio * behind.bandwidth))
    assert tune_adaptive(inertia, h, integral_reach=(25.0,) * 3).gains["observer_time"] == 0.0
    assert tune_adaptive(inertia, h, 0.1, integral_reach=(25.0,) * 3,
                         observer_ratio=0.0).gains["observer_time"] == 0.0
    with pytest.raises(ParameterError, match="observer_ratio"):
        tune_adaptive(inertia, h, 0.1, integral_reach=(25.0,) * 3, observer_ratio=-1.0)


def _ellipse_behind(periods, **options):
    gains = tune_vessel(load_vessel("paper"), 100.0, periods * 0.01, **options).tuning.gains
    gains.pop("tau_max", None)
    return _tail(_ellipse(AdaptiveGains(**gains), 100.0, delay=periods), 12.0)


@pytest.mark.parametrize("periods", [6, 10])
def test_the_paper_ellipse_holds_behind_a_long_delay_with_the_observer(periods):
    # The rule given the delay, the law told of it: within 0.05 m and 0.05 rad after 12 s
    # (0.0065 m and 0.0036 rad at 6 periods, 0.023 m and 0.025 rad at 10).
    position, heading = _ellipse_behind(periods)
    assert position <= 0.05 and math.radians(heading) <= 0.05
    if periods == 6:
        # Without the observer the heading misses the band (0.12 rad): the test can fail.
        position, heading = _ellipse_behind(periods, observer_ratio=0.0)
        assert math.radians(heading) > 0.05


def test_the_law_with_an_observer_steps_without_stamps_as_with_them():
    gains = AdaptiveGains(observer_time=0.05, model_inertia=(1.1274, 1.1274, 0.1274))
    stamped, unstamped = AdaptiveController(gains, dt=0.01), AdaptiveController(gains, dt=0.01)
    eta, nu = np.array([0.3, -0.2, 0.1]), np.array([0.5, 0.1, 0.02])
    for k in range(30):
        state = (eta + 0.01 * k * nu, nu + 0.001 * k, np.zeros(3), np.zeros(3))
        a = stamped.step_values(*state, stamp=0.01 * k)
        b = unstamped.step_values(*state)
        np.testing.assert_allclose(a[0], b[0], rtol=1e-12, atol=1e-12)
