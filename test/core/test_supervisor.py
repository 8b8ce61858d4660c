"""The fail-safe rules of ControlSupervisor, on the core alone (no ROS graph)."""

import math

import numpy as np
import pytest

from vessel_control.core.errors import ParameterError
from vessel_control.core.laws.adaptive import AdaptiveController
from vessel_control.core.laws.gains import AdaptiveGains
from vessel_control.core.reference.grid import ReferenceGrid
from vessel_control.core.reference.trajectories import EllipseTrajectory
from vessel_control.core.safety.rules import COMMAND, IGNORE, NOTHING, REPEAT, WAIT, ZERO
from vessel_control.core.safety.supervisor import ControlSupervisor

STEP = 10_000_000                       # 10 ms in ns
GRID = ReferenceGrid(EllipseTrajectory(), 0, 100.0)
ETA, NU = np.array([5.0, 7.5, 0.5]), np.zeros(3)


def supervisor(lockstep=True, timeout=0.5):
    return ControlSupervisor(AdaptiveController(AdaptiveGains(), dt=0.01), timeout, lockstep)


def horizon(first_k, length=40):
    return GRID.window(first_k * STEP, (first_k + length) * STEP)


def test_lockstep_answers_each_odometry_once_with_its_stamp():
    sup = supervisor()
    assert sup.add_odometry(0, ETA, NU).action == WAIT           # no reference yet
    first = sup.add_reference(horizon(0))                       # answers the pending one
    assert first.action == COMMAND and first.stamp == 0
    reference = AdaptiveController(AdaptiveGains(), dt=0.01)
    expected = reference.step(ETA, NU, *GRID.window(0, 0).sample(0))
    np.testing.assert_array_equal(first.output.tau, expected.tau)
    assert sup.add_odometry(0, ETA, NU).action == REPEAT         # the same stamp again
    assert sup.steps == 1 and sup.out_of_order == 1
    assert sup.add_odometry(STEP, ETA, NU).action == COMMAND
    assert sup.add_odometry(0, ETA, NU).action == IGNORE         # older than answered
    assert sup.steps == 2 and sup.out_of_order == 2


def test_stale_reference_gives_zero_with_the_state_held_and_resumes_from_it():
    sup = supervisor(timeout=0.05)
    sup.add_reference(horizon(0, length=400))
    for k in range(6):
        assert sup.add_odometry(k * STEP, ETA, NU).action == COMMAND
    held = sup.law.state
    # 60 ms after the newest reference: older than the 50 ms timeout.
    zero = sup.add_odometry(6 * STEP, ETA, NU)
    assert zero.action == ZERO and zero.starts_outage
    assert zero.status == "reference older than state_timeout 0.05 s"
    again = sup.add_odometry(7 * STEP, ETA, NU)
    assert again.action == ZERO and not again.starts_outage
    np.testing.assert_array_equal(sup.law.state.z, held.z)
    np.testing.assert_array_equal(sup.law.state.k_hat, held.k_hat)
    sup.add_reference(horizon(8))
    resumed = sup.add_odometry(8 * STEP, ETA, NU)
    assert resumed.action == COMMAND and resumed.resumed == zero.status
    np.testing.assert_array_equal(resumed.output.z, held.z)
    assert sup.zero_wrench_cycles == 2 and sup.holding is None


def test_realtime_sends_nothing_before_its_first_command_and_zero_after():
    sup = supervisor(lockstep=False, timeout=0.1)
    assert sup.tick(0).action == WAIT
    sup.add_reference(horizon(0, length=400))
    assert sup.add_odometry(0, ETA, NU).action == NOTHING
    stale = sup.tick(200 * STEP)                                # 2 s later, never commanded
    assert stale.action == WAIT and stale.warn
    assert sup.tick(STEP).action == COMMAND
    assert sup.tick(200 * STEP).action == ZERO


def test_references_with_a_held_or_older_stamp_are_ignored():
    sup = supervisor()
    assert sup.add_reference(horizon(10)).action == NOTHING
    assert sup.add_reference(horizon(10)).action == IGNORE
    sup.add_odometry(10 * STEP, ETA, NU)
    assert sup.add_reference(horizon(5)).action == IGNORE      # older than the one in use
    assert sup.references_held == 1 and sup.out_of_order == 2


class _Failing(AdaptiveController):
    """Controller O whose step gives a non-finite command from the third call on."""

    calls = 0

    def step(self, *args, **kwargs):
        out = super().step(*args, **kwargs)
        self.calls += 1
        if self.calls >= 3:
            out.tau = np.array([math.nan, 0.0, 0.0])
        return out


def test_a_non_finite_step_gives_zero_and_restores_the_state():
    sup = ControlSupervisor(_Failing(AdaptiveGains(), dt=0.01), math.inf, True)
    sup.add_reference(horizon(0, length=400))
    sup.add_odometry(0, ETA, NU)
    sup.add_odometry(STEP, ETA, NU)
    before = sup.law.state
    failed = sup.add_odometry(2 * STEP, ETA, NU)
    assert failed.action == ZERO and "non-finite" in failed.status
    np.testing.assert_array_equal(sup.law.state.z, before.z)
    np.testing.assert_array_equal(sup.law.state.k_hat, before.k_hat)


class _Refusing(AdaptiveController):
    def step(self, *args, **kwargs):
        raise ParameterError("eta must be finite")


def test_a_step_that_raises_gives_zero_naming_the_error():
    sup = ControlSupervisor(_Refusing(AdaptiveGains(), dt=0.01), math.inf, True)
    sup.add_reference(horizon(0))
    failed = sup.add_odometry(0, ETA, NU)
    assert failed.action == ZERO and failed.detail == "control step failed: eta must be finite"


@pytest.mark.parametrize("yaws, expected", [
    ((3.1, -3.1), 3.1 + (2 * math.pi - 6.2)),           # across +pi: continuous
    ((-3.1, 3.1), -3.1 - (2 * math.pi - 6.2)),          # across -pi
    ((0.5, 0.7), 0.7),
])
def test_measured_yaw_is_kept_continuous(yaws, expected):
    sup = supervisor(lockstep=False)
    for k, yaw in enumerate(yaws):
        sup.add_odometry(k * STEP, [0.0, 0.0, yaw], NU)
    assert sup._latest[1][2] == pytest.approx(expected, abs=1e-12)


def _commanded(sup, first_k, steps):
    for k in range(first_k, first_k + steps):
        assert sup.add_odometry(k * STEP, ETA, NU).action == COMMAND, k


@pytest.mark.parametrize("keep_state", [False, True])
def test_restart_commands_from_the_initial_or_the_held_state(keep_state):
    sup = supervisor()
    sup.add_reference(horizon(0, length=400))
    _commanded(sup, 0, 20)
    sup.pause()
    held = sup.law.state
    assert np.any(held.z != 0.0) and np.any(held.k_hat != sup.law.gains.k_hat0)
    sup.restart(keep_state=keep_state)
    first = sup.add_odometry(20 * STEP, ETA, NU)
    assert first.action == COMMAND
    # The step integrates z and K_hat from where the restart left them.
    fresh = AdaptiveController(AdaptiveGains(), dt=0.01)
    if keep_state:
        fresh.state = held
    expected = fresh.step(ETA, NU, *GRID.window(0, 400 * STEP).sample(20 * STEP))
    np.testing.assert_array_equal(first.output.tau, expected.tau)
    np.testing.assert_array_equal(first.output.z, expected.z)


def test_a_paused_supervisor_leaves_no_odometry_for_a_later_reference_to_answer():
    sup = supervisor()
    assert sup.add_odometry(0, ETA, NU).action == WAIT           # pending, no reference yet
    sup.pause()
    assert sup.add_reference(horizon(0)).action == NOTHING       # nothing stepped
    assert sup.steps == 0
    np.testing.assert_array_equal(sup.law.state.z, np.zeros(3))


@pytest.mark.parametrize("keep_state", [True, False])
def test_an_odometry_left_waiting_at_a_pause_is_answered_when_it_comes_again(keep_state):
    # Lockstep: the plant waits for the answer to odometry 50 and sends it again until it
    # comes. Deactivated while that odometry waited for its reference, the controller
    # once took the resent one, after its reactivation, for one already used and ignored
    # it for good: the loop stopped (test_launch.py's lifecycle test, 1 run in ~40).
    sup = supervisor()
    sup.add_reference(horizon(0, length=40))
    _commanded(sup, 0, 20)
    assert sup.add_odometry(50 * STEP, ETA, NU).action == WAIT   # no reference covers it
    sup.pause()
    sup.restart(keep_state=keep_state)
    sup.add_reference(horizon(45))
    answer = sup.add_odometry(50 * STEP, ETA, NU)               # resent by the plant
    assert answer.action == COMMAND and answer.stamp == 50 * STEP
    assert sup.add_odometry(50 * STEP, ETA, NU).action == REPEAT
    assert sup.add_odometry(19 * STEP, ETA, NU).action == IGNORE  # answered before: old


def test_an_odometry_left_waiting_when_its_source_is_lost_is_answered_when_it_comes_again():
    sup = supervisor()
    sup.add_reference(horizon(0, length=40))
    _commanded(sup, 0, 20)
    assert sup.add_odometry(50 * STEP, ETA, NU).action == WAIT
    assert sup.source_lost(50 * STEP, "gone").action == ZERO
    sup.add_reference(horizon(45))
    assert sup.add_odometry(50 * STEP, ETA, NU).action == COMMAND


def test_after_a_restart_nothing_is_sent_before_the_first_command_and_old_stamps_stay_old():
    sup = supervisor(lockstep=False, timeout=0.05)
    sup.add_reference(horizon(0, length=400))
    sup.add_odometry(0, ETA, NU)
    assert sup.tick(STEP).action == COMMAND
    sup.pause()
    sup.restart(keep_state=True)
    assert not sup.commanded
    # Stale and no odometry since the restart: a wait, not a zero wrench.
    assert sup.tick(STEP * 20).action == WAIT
    assert sup.add_odometry(0, ETA, NU).action == IGNORE         # not newer than the last


def test_next_stamp_is_the_grid_stamp_after_the_last_answered_odometry():
    sup = supervisor()
    assert sup.next_stamp(STEP) is None
    sup.add_reference(horizon(0, length=400))
    _commanded(sup, 0, 7)
    assert sup.next_stamp(STEP) == 7 * STEP
    period = 1e9 / 30.0                                # not a whole number of ns
    sup = supervisor(timeout=math.inf)
    sup.add_reference(GRID.window(0, 4_000_000_000))
    stamp = int(round(29 * period))
    assert sup.add_odometry(stamp, ETA, NU).action == COMMAND
    assert sup.next_stamp(period) == int(round(30 * period))
