"""
Tests of vessel_control.core.reference.trajectories.

The Bezier blend, the three references, their derivatives, and the unwrapped ellipse
yaw in closed loop.
"""

import math

import numpy as np
from numpy.polynomial import Polynomial
import pytest

from vessel_control.core.disturbances import PaperDisturbance
from vessel_control.core.errors import ParameterError
from vessel_control.core.laws.adaptive import AdaptiveController
from vessel_control.core.laws.base import tracking_errors
from vessel_control.core.loop.sampled import simulate_sampled
from vessel_control.core.reference.trajectories import (bezier_blend, EllipseTrajectory,
                                                        RestToRestTrajectory,
                                                        StationKeepingTrajectory,
                                                        TranslatedTrajectory)
from vessel_control.core.vessel.model import VesselModel, wrap_angle

#: Phi of EQUATIONS.md as an independent polynomial.
PHI = Polynomial([0, 0, 0, 0, 0, 252, -1050, 1800, -1575, 700, -126])


# --- sample_values: the offline loop's float path ----------------------------------------
VALUE_CASES = {
    "ellipse": EllipseTrajectory(),
    "ellipse_off_centre": EllipseTrajectory.from_period(
        17.3, semi_axis_x=-3.3, center=(7.1, -2.9), initial_yaw=-0.4, yaw_rate=-0.13),
    "rest_to_rest": RestToRestTrajectory(eta_final=(3.0, -4.0, 1.2), t_final=9.5, t_start=0.5),
    "station": StationKeepingTrajectory((1.5, -2.5, 0.3)),
    "translated": TranslatedTrajectory(EllipseTrajectory(), (4.0, -6.0)),
}


@pytest.mark.parametrize("name", VALUE_CASES)
def test_sample_values_are_sample_to_the_bit(name):
    trajectory = VALUE_CASES[name]
    for t in np.concatenate([np.linspace(-1.0, 60.0, 997), [0.0, 1e-9, 123456.789]]):
        values = trajectory.sample_values(float(t))
        assert all(type(part) is tuple and len(part) == 3 for part in values)
        assert all(type(v) is float for part in values for v in part)
        assert values == tuple(tuple(part.tolist()) for part in trajectory.sample(float(t)))


# --- Bezier blend ----------------------------------------------------------------------
def test_bezier_end_values():
    """Phi(0) = 0 and Phi(1) = 1 with zero first and second derivatives."""
    assert bezier_blend(0.0) == (0.0, 0.0, 0.0)
    assert bezier_blend(1.0) == (1.0, 0.0, 0.0)
    assert PHI(0.0) == 0.0 and PHI(1.0) == pytest.approx(1.0, abs=1e-12)


def test_bezier_matches_polynomial_inside():
    """On (0, 1) the returned Phi, Phi', Phi'' are the polynomial's (relative 1e-12)."""
    for tau in np.linspace(0.001, 0.999, 97):
        phi, dphi, ddphi = bezier_blend(tau)
        np.testing.assert_allclose([phi, dphi, ddphi],
                                   [PHI(tau), PHI.deriv(1)(tau), PHI.deriv(2)(tau)],
                                   rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("order", [1, 2, 3, 4])
def test_bezier_first_four_derivatives_vanish_at_both_ends(order):
    """
    Derivatives 1..4 of Phi are zero at 0 and at 1.

    The fifth is not at 0 (so the check would catch a lower-order polynomial).
    """
    derivative = PHI.deriv(order)
    scale = np.abs(derivative.coef).max()
    assert abs(derivative(0.0)) <= 1e-12 * scale
    assert abs(derivative(1.0)) <= 1e-12 * scale
    assert abs(PHI.deriv(5)(0.0)) > 1.0


def test_bezier_third_and_fourth_derivative_by_finite_differences():
    """
    Derivatives 3 and 4 of Phi, by finite differences, vanish at both ends.

    Derivatives 3 and 4 from one-sided differences of the returned Phi'' vanish at
    both ends: the estimates are small against the interior size of the third and
    fourth derivatives (below 5e-3 of their maxima on [0, 1], with step 1e-4 at 0 and
    1e-3 at 1, where rounding of Phi'' is larger), and they shrink at least linearly
    with the step (halving it divides them by at least 1/0.6), as they must when the
    limit is 0: a non-zero derivative would leave them constant. In the interior the
    same estimates follow the polynomial, so the method does detect non-zero values.
    """
    def dd(tau):
        return bezier_blend(tau)[2]

    def at_zero(e):
        return np.array([(dd(e) - dd(0.0)) / e,
                         (dd(2 * e) - 2 * dd(e) + dd(0.0)) / (e * e)])

    def at_one(e):
        return np.array([(dd(1.0) - dd(1.0 - e)) / e,
                         (dd(1.0) - 2 * dd(1.0 - e) + dd(1.0 - 2 * e)) / (e * e)])

    grid = np.linspace(0, 1, 2001)
    scale3 = np.abs(PHI.deriv(3)(grid)).max()
    scale4 = np.abs(PHI.deriv(4)(grid)).max()
    scales = np.array([scale3, scale4])
    for estimate, step in ((at_zero, 1e-4), (at_one, 1e-3)):
        coarse, fine = estimate(step), estimate(step / 2)
        assert np.all(np.abs(coarse) <= 5e-3 * scales)
        assert np.all(np.abs(fine) <= 0.6 * np.abs(coarse))
    e = 1e-4
    for tau in (0.2, 0.5, 0.8):
        third = (dd(tau + e) - dd(tau - e)) / (2 * e)
        fourth = (dd(tau + e) - 2 * dd(tau) + dd(tau - e)) / (e * e)
        np.testing.assert_allclose(third, PHI.deriv(3)(tau), rtol=1e-6, atol=1e-6 * scale3)
        np.testing.assert_allclose(fourth, PHI.deriv(4)(tau), rtol=1e-4, atol=1e-4 * scale4)
    assert abs(PHI.deriv(3)(0.2)) > 1e-2 * scale3


def test_bezier_clamped_and_monotone():
    """
    The blend clamps tau to [0, 1] and is monotone within [0, 1].

    A tau outside [0, 1] is clamped; Phi is non-decreasing and within [0, 1] (to the
    rounding of a sum of terms up to ~ 2e3 in size, 1e-12).
    """
    assert bezier_blend(-3.0) == (0.0, 0.0, 0.0)
    assert bezier_blend(7.0) == (1.0, 0.0, 0.0)
    values = np.array([bezier_blend(tau)[0] for tau in np.linspace(0, 1, 2001)])
    assert np.all(np.diff(values) >= -1e-12)
    assert values.min() >= 0.0 and values.max() <= 1.0 + 1e-12
    slopes = np.array([bezier_blend(tau)[1] for tau in np.linspace(0, 1, 2001)])
    assert slopes.min() >= -1e-12


# --- rest-to-rest --------------------------------------------------------------------------
def test_rest_to_rest_end_values_random_poses():
    """
    Between arbitrary poses and times the rest-to-rest holds its end values.

    eta_d = eta_start, zero rates, at and before t_start; eta_d = eta_final, zero rates,
    at and after t_final.
    """
    rng = np.random.default_rng(10)
    for _ in range(20):
        start, final = rng.uniform(-50, 50, 3), rng.uniform(-50, 50, 3)
        t0 = rng.uniform(-10, 10)
        t1 = t0 + rng.uniform(0.5, 30)
        traj = RestToRestTrajectory(eta_final=final, t_final=t1, eta_start=start, t_start=t0)
        for t, pose in ((t0, start), (t0 - 5.0, start), (t1, final), (t1 + 100.0, final)):
            eta, eta_dot, eta_ddot = traj.sample(t)
            np.testing.assert_allclose(eta, pose, atol=1e-12)
            np.testing.assert_array_equal(eta_dot, np.zeros(3))
            np.testing.assert_array_equal(eta_ddot, np.zeros(3))
        # halfway the blend is PHI(0.5) of the way
        eta, _, _ = traj.sample(0.5 * (t0 + t1))
        np.testing.assert_allclose(eta, start + PHI(0.5) * (final - start), atol=1e-10)


def test_rest_to_rest_paper_defaults():
    """The default is the paper's manoeuvre: 0 -> (10, 15, 0) over [0, 15] s."""
    traj = RestToRestTrajectory()
    np.testing.assert_allclose(traj.sample(0.0)[0], [0.0, 0.0, 0.0])
    np.testing.assert_allclose(traj.sample(15.0)[0], [10.0, 15.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(traj.sample(40.0)[0], [10.0, 15.0, 0.0], atol=1e-12)


@pytest.mark.parametrize("t_start, t_final", [(0.0, 0.0), (5.0, 2.0), (0.0, -1.0)])
def test_rest_to_rest_refuses_empty_interval(t_start, t_final):
    """t_final <= t_start is a ParameterError naming t_final."""
    with pytest.raises(ParameterError, match="t_final"):
        RestToRestTrajectory(t_final=t_final, t_start=t_start)


# --- derivatives by finite differences ----------------------------------------------------
def central_difference_check(traj, times, h, atol, rtol):
    """eta_d_dot ~ (eta_d(t+h) - eta_d(t-h)) / 2h and the same for eta_d_ddot."""
    for t in times:
        _, eta_dot, eta_ddot = traj.sample(t)
        plus, minus = traj.sample(t + h), traj.sample(t - h)
        np.testing.assert_allclose(eta_dot, (plus[0] - minus[0]) / (2 * h), rtol=rtol, atol=atol)
        np.testing.assert_allclose(eta_ddot, (plus[1] - minus[1]) / (2 * h), rtol=rtol, atol=atol)


def test_ellipse_derivatives_finite_differences():
    """
    The ellipse's derivatives agree with finite differences.

    Ellipse (paper's and a faster, off-centre one): h = 1e-5, truncation h^2 a w^3 / 6
    < 1e-9, rounding 1e-16 * 20 / 1e-5 = 2e-10; atol 1e-7.
    """
    times = np.linspace(0.0, 80.0, 41)
    central_difference_check(EllipseTrajectory(), times, 1e-5, atol=1e-7, rtol=0)
    fast = EllipseTrajectory(semi_axis_x=3.0, semi_axis_y=7.0, angular_rate=1.3, yaw_rate=-0.5,
                             initial_yaw=0.1, center=(2.0, -4.0))
    central_difference_check(fast, times, 1e-5, atol=1e-7, rtol=0)


def test_rest_to_rest_derivatives_finite_differences():
    """
    The rest-to-rest derivatives agree with finite differences.

    Rest-to-rest, paper's and random ones: h = 1e-5 span; the blend's third
    derivative is at most ~ 1e2 / span^3, so the truncation is < 1e-6 |delta|;
    rtol 1e-6 and atol 1e-6 (|delta| <= 60) cover it.
    """
    rng = np.random.default_rng(11)
    trajs = [RestToRestTrajectory()]
    for _ in range(5):
        t0 = rng.uniform(-5, 5)
        trajs.append(RestToRestTrajectory(eta_final=rng.uniform(-30, 30, 3),
                                          t_final=t0 + rng.uniform(2, 20),
                                          eta_start=rng.uniform(-30, 30, 3), t_start=t0))
    for traj in trajs:
        span = traj.t_final - traj.t_start
        times = traj.t_start + span * np.linspace(0.01, 0.99, 49)
        central_difference_check(traj, times, 1e-5 * span, atol=1e-6, rtol=1e-6)


def test_station_keeping_constant():
    """Station keeping holds the pose with zero rates (finite differences are zero)."""
    traj = StationKeepingTrajectory((1.0, -2.0, 3.0))
    central_difference_check(traj, np.linspace(0, 10, 11), 1e-5, atol=0, rtol=0)
    np.testing.assert_array_equal(traj.sample(4.0)[0], [1.0, -2.0, 3.0])


def test_sample_many_shapes():
    """sample_many stacks samples into (N, 3) arrays matching sample()."""
    traj = EllipseTrajectory()
    times = np.linspace(0, 5, 7)
    eta, eta_dot, eta_ddot = traj.sample_many(times)
    assert eta.shape == eta_dot.shape == eta_ddot.shape == (7, 3)
    np.testing.assert_array_equal(eta[3], traj.sample(times[3])[0])


def test_ellipse_paper_values():
    """eta_d(t) = [10 sin 0.2t, 15 cos 0.2t, 0.2 t + pi/2] and from_period."""
    traj = EllipseTrajectory()
    t = 3.0
    np.testing.assert_allclose(traj.sample(t)[0], [10 * math.sin(0.6), 15 * math.cos(0.6),
                                                   0.6 + math.pi / 2], atol=1e-14)
    assert EllipseTrajectory.from_period(2 * math.pi / 0.2).angular_rate == pytest.approx(0.2)
    with pytest.raises(ParameterError, match="period"):
        EllipseTrajectory.from_period(0.0)


# --- yaw wrapping -------------------------------------------------------------------------
def test_ellipse_yaw_reference_is_unwrapped():
    """psi_d passes pi at t = (pi - pi/2) / 0.2 = 7.85 s and keeps growing continuously."""
    traj = EllipseTrajectory()
    times = np.linspace(0, 60, 3001)
    psi_d = traj.sample_many(times)[0][:, 2]
    assert psi_d[-1] == pytest.approx(math.pi / 2 + 12.0)
    assert psi_d[-1] > 3 * math.pi
    np.testing.assert_allclose(np.diff(psi_d), 0.2 * (times[1] - times[0]), rtol=1e-9)


def test_tracking_error_wraps_across_pi():
    """
    The yaw tracking error wraps across pi.

    A vessel at psi = pi - 0.01 tracking psi_d = -pi + 0.01 (the same heading after
    wrapping) has e_psi = -0.02, not 2 pi - 0.02; adding turns to either changes nothing.
    """
    eta_d = np.array([0.0, 0.0, -math.pi + 0.01])
    for turns in (-2, 0, 1, 5):
        eta = np.array([0.0, 0.0, math.pi - 0.01 + 2 * math.pi * turns])
        e, _, _ = tracking_errors(eta, np.zeros(3), eta_d, np.zeros(3))
        assert e[2] == pytest.approx(-0.02, abs=1e-9)


@pytest.fixture(scope="module")
def ellipse_60s():
    """Run the paper's Experiment 1 for 60 s, controller O sampled at 50 Hz."""
    return simulate_sampled(AdaptiveController(), EllipseTrajectory(), VesselModel(),
                            PaperDisturbance(), eta0=(5.0, 7.5, 0.5), duration=60.0,
                            rate_hz=50.0, integrator="rk4", substeps=5)


def test_ellipse_yaw_error_continuous_over_60s(ellipse_60s):
    """
    Over 60 s the yaw error stays continuous while psi_d winds past pi and 3 pi.

    Over 60 s psi_d winds to pi/2 + 12 rad (past pi and 3 pi, where a wrapped
    reference would jump) while the yaw error stays continuous: no sample-to-sample
    jump above 0.2 rad anywhere (a wrap would be ~ 2 pi; the largest step, ~ 0.12 rad,
    comes in the first 0.1 s while e_psi converges from its initial -1.07 rad), and none
    above 0.01 rad after 2 s. Every signal is finite and e_psi is the wrapped difference
    of the (unwrapped) plant and reference yaws.
    """
    r = ellipse_60s
    for name in ("eta", "nu", "e", "e_dot", "s", "z", "k_hat", "tau"):
        assert np.all(np.isfinite(getattr(r, name))), name
    assert r.eta_d[-1, 2] > 3 * math.pi
    assert r.eta[-1, 2] > 3 * math.pi             # the vessel itself turned past 3 pi
    steps = np.abs(np.diff(r.e[:, 2]))
    assert steps.max() < 0.2
    assert steps[r.t[1:] > 2.0].max() < 0.01
    np.testing.assert_allclose(r.e[:, 2], wrap_angle(r.eta[:, 2] - r.eta_d[:, 2]), atol=1e-12)
    assert np.abs(r.e[r.t > 10.0, 2]).max() < 0.05
