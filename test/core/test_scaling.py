"""
Froude (bis) scaling of the laws: BisScaling's factors and the ScaledController.

The property: a vessel that is the paper's model Froude-scaled to SI, tracking the paper's
ellipse scaled the same way under the scaled disturbance, with the bis-scaled law and the
paper's gains, gives the paper-model run in normalized units after unscaling.
"""

import math

import numpy as np
import pytest

from vessel_control.core.disturbances import Disturbance, PaperDisturbance
from vessel_control.core.errors import ParameterError
from vessel_control.core.laws.adaptive import AdaptiveController
from vessel_control.core.laws.gains import AdaptiveGains
from vessel_control.core.laws.linearizing import LinearizingController
from vessel_control.core.laws.scaling import BisScaling, ScaledController
from vessel_control.core.loop.sampled import simulate_sampled
from vessel_control.core.reference.trajectories import EllipseTrajectory
from vessel_control.core.vessel.model import PAPER_D, PAPER_M, VesselModel

#: The paper's supply vessel, whose bis M and D Section 4 gives.
LENGTH, MASS, G = 76.2, 6.0e6, 9.81


class SIDisturbance(Disturbance):
    """A disturbance given in bis units, acting on the Froude-scaled vessel in SI."""

    def __init__(self, base, scaling):
        self.base, self.scaling = base, scaling

    def body_force_values(self, t, eta, nu):
        u = self.scaling
        force = self.base.body_force_values(
            t / u.time, (eta[0] / u.length, eta[1] / u.length, eta[2]),
            [x / f for x, f in zip(nu, u.velocity)])
        return tuple(f * unit for f, unit in zip(force, u.generalized_force))

    def body_force(self, t, eta, nu):
        return np.array(self.body_force_values(t, eta, nu))


def test_bis_units_of_the_supply_vessel():
    """Each factor is its analytic value for L = 76.2 m, m = 6e6 kg, g = 9.81 m/s^2."""
    u = BisScaling(LENGTH, MASS)
    time, speed = math.sqrt(LENGTH / G), math.sqrt(G * LENGTH)
    assert u.g == G and u.length == LENGTH and u.mass == MASS
    assert u.time == pytest.approx(2.787, abs=1e-3) and u.time == pytest.approx(time)
    assert u.speed == pytest.approx(speed) and u.angular_rate == pytest.approx(1.0 / time)
    assert u.speed == pytest.approx(LENGTH / time)
    assert u.acceleration == G and u.angular_acceleration == pytest.approx(G / LENGTH)
    assert u.force == pytest.approx(MASS * G) and u.moment == pytest.approx(MASS * G * LENGTH)
    assert u.pose == (LENGTH, LENGTH, 1.0)
    np.testing.assert_allclose(u.velocity, (speed, speed, 1.0 / time), rtol=1e-15)
    np.testing.assert_allclose(u.accelerations, (G, G, G / LENGTH), rtol=1e-15)
    np.testing.assert_allclose(u.generalized_force, (MASS * G, MASS * G, MASS * G * LENGTH),
                               rtol=1e-15)
    # what the paper's k_p = 10 means in SI for this vessel (force per speed)
    assert 10.0 * u.force / u.speed == pytest.approx(2.15e7, rel=2e-3)
    assert 10.0 * u.moment / u.angular_rate == pytest.approx(1.25e11, rel=1e-2)


@pytest.mark.parametrize("kwargs, name", [
    ({"length": 0.0, "mass": MASS}, "length"), ({"length": -1.0, "mass": MASS}, "length"),
    ({"length": LENGTH, "mass": 0.0}, "mass"), ({"length": LENGTH, "mass": math.inf}, "mass"),
    ({"length": LENGTH, "mass": MASS, "g": 0.0}, "g"),
])
def test_bis_scaling_refuses_bad_units(kwargs, name):
    """A non-positive or infinite unit is refused by name."""
    with pytest.raises(ParameterError, match=name):
        BisScaling(**kwargs)


def test_model_to_si_is_the_bis_conversion_entry_by_entry():
    """
    M: masses x m, mixed x m L, yaw inertia x m L^2; D: the same times sqrt(g / L).

    Against the paper's M and D, entry by entry (rtol 1e-14), and model_to_bis inverts it.
    """
    u = BisScaling(LENGTH, MASS)
    si = u.model_to_si(VesselModel())
    damping = MASS * math.sqrt(G / LENGTH)
    want_m = np.array([[MASS * 1.1274, 0.0, 0.0],
                       [0.0, MASS * 1.8902, -MASS * LENGTH * 0.0744],
                       [0.0, -MASS * LENGTH * 0.0744, MASS * LENGTH ** 2 * 0.1274]])
    want_d = np.array([[damping * 0.0358, 0.0, 0.0],
                       [0.0, damping * 0.1183, -damping * LENGTH * 0.0124],
                       [0.0, -damping * LENGTH * 0.0124, damping * LENGTH ** 2 * 0.0308]])
    np.testing.assert_allclose(si.M, want_m, rtol=1e-14, atol=0)
    np.testing.assert_allclose(si.D, want_d, rtol=1e-14, atol=0)
    back = u.model_to_bis(si)
    np.testing.assert_allclose(back.M, PAPER_M, rtol=1e-14, atol=1e-16)
    np.testing.assert_allclose(back.D, PAPER_D, rtol=1e-14, atol=1e-16)


def test_unit_scaling_is_the_wrapped_law_and_dt_is_scaled():
    """With L = m = g = 1 the scaled law is the law itself; its dt is h / sqrt(L / g)."""
    rng = np.random.default_rng(2)
    plain = AdaptiveController(AdaptiveGains(), 0.01)
    scaled = ScaledController(AdaptiveController(AdaptiveGains()), BisScaling(1.0, 1.0, 1.0),
                              0.01)
    for k in range(20):
        inputs = [rng.normal(0.0, 1.0, 3) for _ in range(4)]
        assert scaled.step_values(*inputs, stamp=0.01 * k) == plain.step_values(
            *inputs, stamp=0.01 * k)
    u = BisScaling(LENGTH, MASS)
    law = ScaledController(AdaptiveController(AdaptiveGains()), u, dt=0.05)
    assert law.dt == 0.05 and law.law.dt == pytest.approx(0.05 / u.time, rel=1e-15)
    law.dt = 0.1
    assert law.law.dt == pytest.approx(0.1 / u.time, rel=1e-15)
    assert ScaledController(AdaptiveController(dt=0.01), u).dt == pytest.approx(0.01 * u.time)
    assert law.gains is law.law.gains
    with pytest.raises(ParameterError, match="scaling"):
        ScaledController(AdaptiveController(), {"length": LENGTH})


def _scaled_runs(law, bis_law, duration):
    """Run the paper's ellipse in normalized units, and Froude-scaled to the vessel in SI."""
    u = BisScaling(LENGTH, MASS)
    rate = 100.0
    normalized = simulate_sampled(bis_law, EllipseTrajectory(), VesselModel(),
                                  PaperDisturbance(), eta0=(5.0, 7.5, 0.5), duration=duration,
                                  rate_hz=rate)
    # lengths x L, times x sqrt(L / g): rates / sqrt(L / g); the control rate likewise
    trajectory = EllipseTrajectory(10.0 * LENGTH, 15.0 * LENGTH, 0.2 / u.time, 0.2 / u.time)
    si = simulate_sampled(ScaledController(law, u), trajectory, u.model_to_si(VesselModel()),
                          SIDisturbance(PaperDisturbance(), u),
                          eta0=(5.0 * LENGTH, 7.5 * LENGTH, 0.5), duration=duration * u.time,
                          rate_hz=rate / u.time)
    return u, normalized, si


def test_froude_scaled_vessel_with_the_bis_law_is_the_paper_run():
    """
    The ellipse on the paper's vessel Froude-scaled to SI with the bis law is the paper run.

    The bis law has the paper's gains; the run matches the normalized one to 1e-9.
    20 s of normalized time (past psi_d winding through pi at 7.9 s) at 100 Hz, RK4 on both
    sides: e, e_dot, s (SI, unscaled), z, K_hat (the law's, bis) and tau (unscaled) equal
    the paper-model run's to 1e-9 absolute (the values reach 1e3), the SI run's samples at
    the normalized instants times sqrt(L / g).
    """
    u, normalized, si = _scaled_runs(AdaptiveController(AdaptiveGains()),
                                     AdaptiveController(AdaptiveGains()), 20.0)
    assert len(si.t) == len(normalized.t) == 2001
    np.testing.assert_allclose(si.t / u.time, normalized.t, rtol=1e-12, atol=1e-12)
    ones = (1.0, 1.0, 1.0)
    for name, unit in (("e", u.pose), ("e_dot", u.velocity), ("s", u.velocity), ("z", ones),
                       ("k_hat", ones), ("tau", u.generalized_force), ("eta", u.pose),
                       ("nu", u.velocity)):
        np.testing.assert_allclose(getattr(si, name) / np.array(unit),
                                   getattr(normalized, name), rtol=0, atol=1e-9,
                                   err_msg=name)
    assert np.abs(normalized.tau).max() > 100.0       # the comparison saw large commands
    assert np.abs(si.tau[:, 2]).max() > 1e11          # and the SI run its yaw moments


def test_froude_scaled_vessel_with_the_bis_linearizing_law_is_the_paper_run():
    """
    Law L in bis units (its model the SI vessel's converted back) gives the normalized run.

    5 s at 100 Hz, to 1e-9 on e, s and tau unscaled: L uses the reference's acceleration,
    scaled by (g, g, g / L).
    """
    u = BisScaling(LENGTH, MASS)
    bis_model = u.model_to_bis(u.model_to_si(VesselModel()))
    u, normalized, si = _scaled_runs(LinearizingController(bis_model),
                                     LinearizingController(VesselModel()), 5.0)
    for name, unit in (("e", u.pose), ("s", u.velocity), ("tau", u.generalized_force)):
        np.testing.assert_allclose(getattr(si, name) / np.array(unit),
                                   getattr(normalized, name), rtol=0, atol=1e-9,
                                   err_msg=name)


@pytest.mark.parametrize("k_i_axes", [None, (25.0, 10.0, 0.0)])
def test_a_scaled_law_starts_bumplessly_from_an_si_command(k_i_axes):
    """start_from through the scaling: the first SI command is the one the vessel gets."""
    units = BisScaling(76.2, 6.0e6)
    gains = AdaptiveGains() if k_i_axes is None else AdaptiveGains(k_i=k_i_axes)
    law = ScaledController(AdaptiveController(gains), units, dt=0.01 * units.time)
    rng = np.random.default_rng(7)
    eta = rng.normal(size=3) * (5.0, 5.0, 0.3)
    nu = rng.normal(size=3) * (0.5, 0.5, 0.01)
    eta_d, eta_d_dot = eta + (0.5, -0.3, 0.02), np.array([0.4, 0.1, 0.005])
    tau = np.array([2.0e4, -1.5e4, 3.0e5])                 # N, N, N m
    rest = law.start_from(eta, nu, eta_d, eta_d_dot, tau, stamp=12.0)
    first = law.step(eta, nu, eta_d, eta_d_dot, stamp=12.0).tau
    np.testing.assert_allclose(first + rest, tau, rtol=1e-9, atol=1e-6)
    if k_i_axes is None:
        np.testing.assert_allclose(rest, 0.0, atol=1e-6)     # within the integral's reach
    assert not hasattr(ScaledController(LinearizingController(), units), "start_from")
