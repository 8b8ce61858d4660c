"""
Actuator limits: 10 s held in saturation, then released.

The anti-windup of controller O keeps the recovery's overshoot within a stated bound
(core simulation, no ROS).
"""

import numpy as np
import pytest

from vessel_control.core.disturbances import Disturbance
from vessel_control.core.laws.adaptive import AdaptiveController
from vessel_control.core.laws.gains import AdaptiveGains
from vessel_control.core.loop.sampled import simulate_sampled
from vessel_control.core.reference.trajectories import StationKeepingTrajectory
from vessel_control.core.vessel.model import rotation, VesselModel

TAU_MAX = (2.0, 2.0, 0.5)          # N, N, N m: below what the mooring below needs
HOLD = 10.0                        # s held in saturation
ANCHOR = (5.0, -3.0, 0.5)          # where the mooring holds the vessel (m, m, rad)
#: Stated bounds of the recovery after release: overshoot past the set point.
OVERSHOOT_POSITION = 1.0           # m (from an error of 5.8 m)
OVERSHOOT_YAW = 0.05               # rad (from an error of 0.5 rad)


class Mooring(Disturbance):
    """A stiff Earth-frame spring and damper to ``ANCHOR`` until ``HOLD``, then nothing."""

    frame = "earth"

    def force(self, t, eta, nu):
        if t >= HOLD:
            return np.zeros(3)
        eta = np.asarray(eta, dtype=float)
        return -50.0 * (eta - ANCHOR) - 10.0 * (rotation(eta[2]) @ np.asarray(nu))


class ClippedOutside:
    """The same law with the limits applied after it: no anti-windup (the contrast)."""

    def __init__(self, law):
        self.law = law

    dt = property(lambda self: self.law.dt, lambda self, v: setattr(self.law, "dt", v))

    def reset(self):
        self.law.reset()

    def step_values(self, *args, **kwargs):
        values = list(self.law.step_values(*args, **kwargs))
        values[0] = tuple(np.clip(values[0], -np.array(TAU_MAX), TAU_MAX).tolist())
        return tuple(values)


def run(controller):
    return simulate_sampled(controller, StationKeepingTrajectory((0.0, 0.0, 0.0)),
                            VesselModel(), Mooring(), duration=HOLD + 30.0)


def overshoot(result):
    """Per axis, the largest error past zero after release, opposite the held error."""
    release = np.searchsorted(result.t, HOLD)
    held = np.sign(result.e[release])
    return np.max(np.maximum(-held * result.e[release:], 0.0), axis=0)


@pytest.fixture(scope="module")
def runs():
    gains = AdaptiveGains(tau_max=TAU_MAX)
    return run(AdaptiveController(gains)), run(ClippedOutside(AdaptiveController(
        gains.with_(tau_max=None))))


def test_ten_seconds_in_saturation_then_recovery_within_the_stated_overshoot(runs):
    result, _ = runs
    hold = result.t < HOLD
    saturated = np.any(np.isclose(np.abs(result.tau), TAU_MAX, rtol=0, atol=1e-12), axis=1)
    assert saturated[hold][10:].all()                     # held in saturation for 10 s
    assert np.all(np.abs(result.tau) <= np.array(TAU_MAX) + 1e-12)
    # Anti-windup: z and K_hat barely move while the command is clipped.
    assert np.max(np.abs(result.z[hold])) < 0.05
    assert np.max(result.k_hat[hold]) < 0.2
    over = overshoot(result)
    assert over[0] <= OVERSHOOT_POSITION and over[1] <= OVERSHOOT_POSITION, over
    assert over[2] <= OVERSHOOT_YAW, over
    # And it recovers: within 5 cm and 0.01 rad of the set point 20 s after release.
    late = result.t >= HOLD + 20.0
    assert np.max(np.abs(result.e[late, 0:2])) < 0.05 and np.max(np.abs(result.e[late, 2])) < 0.01


def test_without_anti_windup_the_same_hold_winds_up_and_overshoots(runs):
    result, wound = runs
    hold = wound.t < HOLD
    assert np.max(wound.k_hat[hold]) > 100.0 * np.max(result.k_hat[hold])
    assert overshoot(wound)[2] > 10.0 * OVERSHOOT_YAW


def test_z_and_k_hat_bounds_hold_even_without_anti_windup():
    law = ClippedOutside(AdaptiveController(AdaptiveGains(z_max=2.0, k_hat_max=20.0)))
    result = run(law)
    assert np.max(np.abs(result.z)) <= 2.0 and np.max(result.k_hat) <= 20.0
    assert np.max(result.k_hat) == 20.0                  # the bound was reached
    assert np.all(np.isfinite(result.tau))
