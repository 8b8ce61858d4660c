"""A bumpless start: a controller that joins a running vessel (core alone, no ROS)."""

import math

import numpy as np
import pytest

from vessel_control.core.errors import ParameterError
from vessel_control.core.laws.adaptive import AdaptiveController
from vessel_control.core.laws.gains import AdaptiveGains
from vessel_control.core.laws.linearizing import LinearizingController
from vessel_control.core.laws.start import TANH_REACH
from vessel_control.core.reference.grid import ReferenceGrid
from vessel_control.core.reference.trajectories import EllipseTrajectory
from vessel_control.core.safety.bumpless import Blend, StartRule
from vessel_control.core.safety.rules import COMMAND
from vessel_control.core.safety.supervisor import ControlSupervisor
from vessel_control.core.vessel.model import rotation
from vessel_control.core.vessel.plant import HeldCommandPlant
from vessel_control.params.experiments import load_experiment

STEP = 10_000_000                       # 10 ms in ns
H = 0.01
TRAJECTORY = EllipseTrajectory()
GRID = ReferenceGrid(TRAJECTORY, 0, 100.0)
REFERENCE = GRID.window(0, 60 * 10**9)
GAINS = {
    "implicit": AdaptiveGains(),
    "explicit": AdaptiveGains(discretization="explicit"),
    "tanh": AdaptiveGains(sigma="tanh"),
    "delay": AdaptiveGains(loop_delay=0.03, theta="state"),
    "saturated, z_max": AdaptiveGains(proportional="saturated", rho=0.5, z_max=0.7),
    "knee": AdaptiveGains(integral_knee=(2.0, 0.5, 3.0)),
    "one period on": AdaptiveGains(predict_sample=True, loop_delay=0.03),
    "observer": AdaptiveGains(observer_time=0.05, loop_delay=0.03),
    "lead": AdaptiveGains(actuator_lag=1.0, compensated_lag=0.05),
}


def states(count=20, seed=4):
    """Odometry (eta, nu) and reference samples (eta_d, eta_d_dot) around the ellipse."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        t = rng.uniform(0.0, 50.0)
        eta_d, eta_d_dot, _ = TRAJECTORY.sample(t)
        eta = np.asarray(eta_d) + rng.normal(0.0, [2.0, 2.0, 0.5])
        nu = rng.normal(0.0, [1.0, 0.5, 0.2])
        yield t, eta, nu, np.asarray(eta_d, dtype=float), np.asarray(eta_d_dot, dtype=float)


@pytest.mark.parametrize("name", sorted(GAINS))
def test_the_first_command_after_start_from_is_the_given_one_within_the_integral_reach(name):
    gains = GAINS[name]
    rng = np.random.default_rng(7)
    for t, eta, nu, eta_d, eta_d_dot in states():
        fresh = AdaptiveController(gains, dt=H).step(eta, nu, eta_d, eta_d_dot, stamp=t)
        # A command the integral term can carry: the fresh one plus up to 0.9 k_I per
        # Earth axis (0.9 of the reach), turned into the body frame.
        reach = min(1.0, gains.z_max) if gains.sigma == "saturation" else TANH_REACH
        delta = rng.uniform(-0.9, 0.9, 3) * reach * gains.k_i
        target = fresh.tau + rotation(eta[2]).T @ delta
        law = AdaptiveController(gains, dt=H)
        rest = law.start_from(eta, nu, eta_d, eta_d_dot, target, stamp=t)
        np.testing.assert_allclose(rest, 0.0, atol=1e-9)
        z = law.state.z
        assert np.all(np.abs(z) <= gains.z_max)
        np.testing.assert_array_equal(law.state.k_hat, gains.k_hat0)
        first = law.step(eta, nu, eta_d, eta_d_dot, stamp=t)
        np.testing.assert_allclose(first.tau, target, rtol=0.0, atol=1e-9)
        np.testing.assert_array_equal(first.z, z)


@pytest.mark.parametrize("name", sorted(GAINS))
def test_beyond_the_integral_reach_z_stops_at_its_bound_and_the_rest_is_returned(name):
    gains = GAINS[name]
    for t, eta, nu, eta_d, eta_d_dot in states(8):
        target = np.array([500.0, -400.0, 60.0])        # far more than k_I = 25 can carry
        law = AdaptiveController(gains, dt=H)
        rest = law.start_from(eta, nu, eta_d, eta_d_dot, target, stamp=t)
        knee = np.array(gains.axes("integral_knee"))
        bound = knee * (min(1.0, gains.z_max) if gains.sigma == "saturation" else
                        math.atanh(TANH_REACH))            # z / z_k at sigma's reach
        z = law.state.z
        assert np.all(np.abs(z) <= bound + 1e-12) and np.all(np.abs(z) <= gains.z_max)
        np.testing.assert_array_equal(law.state.k_hat, gains.k_hat0)
        first = law.step(eta, nu, eta_d, eta_d_dot, stamp=t)
        np.testing.assert_allclose(first.tau + rest, target, rtol=0.0, atol=1e-9)
        assert np.linalg.norm(rest) > 1.0


def test_with_actuator_limits_what_the_clip_takes_is_returned_too():
    gains = AdaptiveGains(tau_max=(50.0, 50.0, 5.0))
    for t, eta, nu, eta_d, eta_d_dot in states(8):
        law = AdaptiveController(gains, dt=H)
        target = np.array([40.0, -45.0, 4.0])
        rest = law.start_from(eta, nu, eta_d, eta_d_dot, target, stamp=t)
        first = law.step(eta, nu, eta_d, eta_d_dot, stamp=t)
        assert np.all(np.abs(first.tau) <= gains.tau_max)
        np.testing.assert_allclose(first.tau + rest, target, rtol=0.0, atol=1e-9)


def test_the_blend_adds_its_offset_fading_linearly_and_clips():
    blend = Blend([10.0, -4.0, 1.0], 2 * 10**9, 1.0, limits=(12.0, 12.0, 0.8))
    np.testing.assert_allclose(blend.apply([1.0, 1.0, 0.0], 2 * 10**9), [11.0, -3.0, 0.8])
    np.testing.assert_allclose(blend.apply([1.0, 1.0, 0.0], 2_500_000_000), [6.0, -1.0, 0.5])
    assert not blend.done(2_999_999_999) and blend.done(3 * 10**9)
    np.testing.assert_allclose(blend.apply([1.0, 1.0, 0.0], 4 * 10**9), [1.0, 1.0, 0.0])
    assert Blend(np.ones(3), 0, 0.0).done(1)


@pytest.mark.parametrize("fields, match", [
    ({"initial_command": "held"}, "initial_command"),
    ({"blend_time": -1.0}, "blend_time"), ({"command_age": math.nan}, "command_age"),
    ({"moving_speed": 0.0}, "moving_speed")])
def test_a_bad_start_rule_is_refused_naming_the_field(fields, match):
    with pytest.raises(ParameterError, match=match):
        StartRule(**fields)


def test_the_start_rule_says_what_the_vessel_is_getting():
    rule, moving, still = StartRule(), np.array([1.0, 0.2, 0.0]), np.zeros(3)
    tau, why = rule.initial(10**9, moving, (700_000_000, [3.0, 2.0, 1.0]), lockstep=False)
    np.testing.assert_array_equal(tau, [3.0, 2.0, 1.0])
    assert "last command on cmd_wrench, 0.300 s old" in why
    tau, why = rule.initial(2 * 10**9, moving, (700_000_000, [3.0, 2.0, 1.0]), lockstep=False)
    np.testing.assert_array_equal(tau, np.zeros(3))
    assert "1.300 s old, more than command_age 0.5 s, and the vessel moving" in why
    # At rest, its thrust zeroed by the command timeout: a fresh start, as from rest.
    assert rule.initial(2 * 10**9, still, (700_000_000, [3.0, 2.0, 1.0]), False) is None
    tau, why = rule.initial(0, moving, None, lockstep=False)
    assert not np.any(tau) and "vessel moving" in why
    assert rule.initial(0, still, None, lockstep=False) is None           # a fresh start
    assert rule.initial(0, moving, None, lockstep=True) is None           # a simulation's
    assert StartRule("law").initial(0, moving, (0, np.ones(3)), lockstep=False) is None


def on_the_trajectory(k, offset=(0.0, 0.0, 0.0)):
    eta_d, eta_d_dot, _ = TRAJECTORY.sample(k * H)
    nu = rotation(eta_d[2]).T @ np.asarray(eta_d_dot)
    return np.asarray(eta_d, dtype=float) + offset, nu


@pytest.mark.parametrize("law", ["adaptive", "linearizing"])
def test_a_start_on_a_moving_vessel_continues_from_the_command_heard(law):
    controller = AdaptiveController(AdaptiveGains(), dt=H) if law == "adaptive" else \
        LinearizingController(dt=H)
    sup = ControlSupervisor(controller, math.inf, lockstep=False, per_odometry=True)
    sup.add_reference(REFERENCE)
    heard = np.array([30.0, -12.0, 2.5])
    sup.heard_command(995 * STEP, heard)
    first = sup.add_odometry(1000 * STEP, *on_the_trajectory(1000, (1.5, -2.0, 0.2)))
    assert first.action == COMMAND and "last command on cmd_wrench" in first.started_from
    np.testing.assert_allclose(first.output.tau, heard, rtol=0.0, atol=1e-9)
    taus = [first.output.tau]
    for k in range(1001, 1200):
        taus.append(sup.add_odometry(k * STEP, *on_the_trajectory(k, (1.5, -2.0, 0.2)))
                    .output.tau)
        sup.heard_command(k * STEP, np.zeros(3))            # its own: ignored now
    steps = np.abs(np.diff(taus, axis=0))
    assert np.all(steps.max(axis=0) < [5.0, 5.0, 0.5]), steps.max(axis=0)   # no jump
    assert sup.blending is None                              # faded out after 1 s
    if law == "adaptive":
        assert sup.law.adapting


def test_while_blending_z_and_k_hat_only_leak_then_adapt_again():
    law = AdaptiveController(AdaptiveGains(), dt=H)
    sup = ControlSupervisor(law, math.inf, lockstep=False, per_odometry=True)
    sup.add_reference(REFERENCE)
    first = sup.add_odometry(1000 * STEP, *on_the_trajectory(1000, (4.0, 3.0, 0.0)))
    assert "zero thrust: no command heard and the vessel moving" in first.started_from
    np.testing.assert_allclose(first.output.tau, 0.0, atol=1e-9)
    k_hats = [law.state.k_hat]
    for k in range(1001, 1100):
        sup.add_odometry(k * STEP, *on_the_trajectory(k, (4.0, 3.0, 0.0)))
        k_hats.append(law.state.k_hat)
    assert not law.adapting and np.all(np.diff(k_hats, axis=0) <= 0.0)   # leaking only
    for k in range(1100, 1103):
        sup.add_odometry(k * STEP, *on_the_trajectory(k, (4.0, 3.0, 0.0)))
    assert law.adapting and np.all(law.state.k_hat > k_hats[-1])


@pytest.mark.parametrize("lockstep, nu", [(True, (1.0, 0.5, 0.1)), (False, (0.0, 0.0, 0.0))])
def test_a_fresh_start_is_the_law_own_bit_for_bit(lockstep, nu):
    sup = ControlSupervisor(AdaptiveController(AdaptiveGains(), dt=H), math.inf, lockstep)
    sup.add_reference(REFERENCE)
    eta = np.array([5.0, 7.5, 0.5])
    if not lockstep:
        sup.add_odometry(0, eta, nu)
        decision = sup.tick(0)
    else:
        decision = sup.add_odometry(0, eta, nu)
    expected = AdaptiveController(AdaptiveGains(), dt=H).step(eta, nu, *REFERENCE.sample(0),
                                                              stamp=0.0)
    assert decision.started_from is None
    np.testing.assert_array_equal(decision.output.tau, expected.tau)


def test_a_restart_after_a_reset_or_with_the_state_held_is_not_blended():
    sup = ControlSupervisor(AdaptiveController(AdaptiveGains(), dt=H), math.inf, False, True)
    sup.add_reference(REFERENCE)
    sup.add_odometry(0, *on_the_trajectory(0))
    sup.restart(keep_state=True)
    sup.heard_command(STEP, np.ones(3) * 50.0)
    assert sup.add_odometry(2 * STEP, *on_the_trajectory(2)).started_from is None
    sup.reset(keep_references=True)                       # a restarted vessel
    assert sup.add_odometry(3 * STEP, *on_the_trajectory(3, (3.0, 0, 0))).started_from is None


def _restart_peaks(start_rule, track=10.0, gap=3.6, after=4.0):
    """
    Track the ellipse, lose the controller for ``gap`` s, start a new one: its commands.

    The vessel holds the last command for 0.5 s (its command timeout), then coasts with
    zero thrust, as the plant does in realtime.
    """
    experiment = load_experiment("ellipse", 60.0)
    p = experiment.plant
    plant = HeldCommandPlant(p.model, p.disturbance, np.concatenate([p.eta0, p.nu0]), "rk4",
                             10, H)
    sup = ControlSupervisor(experiment.make_law(), math.inf, False, per_odometry=True)
    sup.add_reference(REFERENCE)
    k = 0
    for k in range(round(track / H)):
        plant.command = sup.add_odometry(k * STEP, plant.state[:3], plant.state[3:]).output.tau
        plant.integrate(k * H, (k + 1) * H)
    killed = k
    for k in range(killed + 1, killed + round(gap / H)):
        if (k - killed) * H > 0.5:
            plant.command = np.zeros(3)
        plant.integrate(k * H, (k + 1) * H)
    sup = ControlSupervisor(experiment.make_law(), math.inf, False, per_odometry=True,
                            start_rule=start_rule)
    sup.add_reference(REFERENCE)
    taus = []
    for k in range(k + 1, k + 1 + round(after / H)):
        taus.append(sup.add_odometry(k * STEP, plant.state[:3], plant.state[3:]).output.tau)
        plant.command = taus[-1]
        plant.integrate(k * H, (k + 1) * H)
    return np.array(taus)


def test_a_bumpless_restart_on_a_coasting_vessel_has_no_peak():
    law = _restart_peaks(StartRule("law"))
    bumpless = _restart_peaks(StartRule())
    np.testing.assert_allclose(bumpless[0], 0.0, atol=1e-9)   # what the vessel was getting
    old, new = np.abs(law).max(axis=0), np.abs(bumpless).max(axis=0)
    print("largest abs(X, Y, N) over 4 s after the restart: law", old, "bumpless", new)
    assert new[:2].max() < 0.2 * old[:2].max() and new[2] < 0.5 * old[2], (old, new)
    # Over the blend (1 s): steps of under 1 N (0.1 N m), against the law's 35 to 190 N.
    jumps = np.abs(np.diff(bumpless[:100], axis=0)).max(axis=0)
    assert np.all(jumps < [1.5, 1.5, 0.15]), jumps
    assert np.all(np.abs(np.diff(law[:100], axis=0)).max(axis=0) > [10.0, 10.0, 1.0])
