"""
Tests of vessel_control.core.laws.base and controller O.

Gain validation, the implicit sliding-surface step, controller O in closed loop, the
literal discretisation, actuator limits, the low-pass filter and the linearizing law L.
"""

import math

import numpy as np
import pytest
from scipy.optimize import brentq, root

from numpy_step import step_numpy
from vessel_control.core.disturbances import NoDisturbance, PaperDisturbance
from vessel_control.core.errors import ParameterError, ShapeError
from vessel_control.core.filters import filter_signal, LowPassFilter
from vessel_control.core.laws.adaptive import AdaptiveController
from vessel_control.core.laws.base import signed_power, tracking_errors, unit_saturation
from vessel_control.core.laws.gains import AdaptiveGains, AdaptiveState
from vessel_control.core.laws.implicit import implicit_surface
from vessel_control.core.laws.linearizing import LinearizingController
from vessel_control.core.loop.continuous import simulate_continuous
from vessel_control.core.loop.sampled import simulate_sampled
from vessel_control.core.reference.trajectories import EllipseTrajectory
from vessel_control.core.vessel.model import (PAPER_M, rotation, rotation_derivative, VesselModel,
                                              wrap_angle)

ETA0 = (5.0, 7.5, 0.5)


# --- AdaptiveGains validation ----------------------------------------------------------
def test_default_gains_are_the_papers():
    """
    The default gains are those of the paper.

    Defaults: k_p = 10, k_I = 25, kappa = 0.1, rho = 1, Lambda = diag(1, 2, 2),
    beta_i = 0.01, K_i(0) = 0.1, implicit discretisation.
    """
    g = AdaptiveGains()
    assert (g.k_p, g.k_i, g.kappa, g.rho) == (10.0, 25.0, 0.1, 1.0)
    assert g.lam == (1.0, 2.0, 2.0) and g.beta == (0.01,) * 3 and g.k_hat0 == (0.1,) * 3
    assert g.discretization == "implicit" and g.sign_epsilon == 0.001


@pytest.mark.parametrize("changes, name", [
    ({"rho": 0.0}, "rho"),
    ({"rho": 1.5}, "rho"),
    ({"rho": math.nan}, "rho"),
    ({"rho": -0.5}, "rho"),
    ({"k_p": -1.0}, "k_p"),
    ({"k_p": 0.0}, "k_p"),
    ({"k_p": math.inf}, "k_p"),
    ({"k_i": -1.0}, "k_i"),
    ({"kappa": 0.0}, "kappa"),
    ({"beta": (0.01, -0.01, 0.01)}, "beta"),
    ({"lam": (1.0, 0.0, 2.0)}, "lam"),
    ({"lam": (1.0, 2.0)}, "lam"),
    ({"lam": (1.0, -2.0, 2.0)}, "lam"),
    ({"k_hat0": (0.1, -0.1, 0.1)}, "k_hat0"),
    ({"k_hat0": (0.1, 0.0, 0.1)}, "k_hat0"),
    ({"nominal_inertia": (1.0, 1.0)}, "nominal_inertia"),
    ({"nominal_inertia": (1.0, 1.0, 0.1, 1.0)}, "nominal_inertia"),
    ({"nominal_inertia": (1.0, 0.0, 0.1)}, "nominal_inertia"),
    ({"discretization": "euler"}, "discretization"),
    ({"sigma": "sigmoid"}, "sigma"),
    ({"theta": "speed"}, "theta"),
    ({"proportional": "linear"}, "proportional"),
    ({"tau_max": (1.0, -1.0, 1.0)}, "tau_max"),
    ({"tau_max": (1.0, 1.0)}, "tau_max"),
    ({"sign_epsilon": 0.0}, "sign_epsilon"),
    ({"dead_zone": -0.1}, "dead_zone"),
    ({"k_hat_max": 0.0}, "k_hat_max"),
    ({"k_hat_max": math.nan}, "k_hat_max"),
    ({"k_hat_max": 0.05}, "k_hat_max"),
    ({"z_max": -1.0}, "z_max"),
    ({"predict_sample": "yes"}, "predict_sample"),
    ({"predict_sample": 1}, "predict_sample"),
    ({"predict_sample": True, "discretization": "explicit"}, "predict_sample"),
    ({"observer_time": -0.1}, "observer_time"),
    ({"observer_time": math.nan}, "observer_time"),
    ({"observer_time": math.inf}, "observer_time"),
])
def test_adaptive_gains_refuse_bad_values(changes, name):
    """
    Each bad value raises ParameterError naming the parameter.

    It does so at construction and through with_().
    """
    with pytest.raises(ParameterError, match=name):
        AdaptiveGains(**changes)
    with pytest.raises(ParameterError, match=name):
        AdaptiveGains().with_(**changes)


def test_adaptive_gains_shape_errors_are_shape_errors():
    """Wrong lengths are ShapeError (a ParameterError)."""
    with pytest.raises(ShapeError, match="nominal_inertia"):
        AdaptiveGains(nominal_inertia=(1.0, 1.0))


def test_adaptive_gains_normalised_and_valid_edges():
    """The edges rho = 1, beta = 0, k_i = 0 are valid; vectors become float tuples."""
    g = AdaptiveGains(rho=1, beta=[0, 0, 0], k_i=0, lam=np.array([1, 2, 3]), tau_max=[5, 5, 1])
    assert g.rho == 1.0 and g.beta == (0.0, 0.0, 0.0) and g.lam == (1.0, 2.0, 3.0)
    assert g.tau_max == (5.0, 5.0, 1.0)
    assert AdaptiveGains(rho=0.01).rho == 0.01


def test_controller_refuses_bad_arguments():
    """The AdaptiveController needs AdaptiveGains and a positive dt; step needs dt."""
    with pytest.raises(ParameterError, match="gains"):
        AdaptiveController(gains={"k_p": 10})
    with pytest.raises(ParameterError, match="dt"):
        AdaptiveController(dt=0.0)
    with pytest.raises(ParameterError, match="dt"):
        AdaptiveController().step(np.zeros(3), np.zeros(3), np.ones(3), np.zeros(3))


# --- VesselModel validation (what LinearizingController relies on) -----------------------
@pytest.mark.parametrize("kwargs, name, error", [
    ({"M": [[1.0, 0.1, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]}, "symmetric", ParameterError),
    ({"M": np.diag([1.0, -1.0, 1.0])}, "positive definite", ParameterError),
    ({"M": [[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]]}, "positive definite",
     ParameterError),
    ({"M": np.zeros((3, 3))}, "positive definite", ParameterError),
    ({"M": np.eye(2)}, "M must have shape", ShapeError),
    ({"M": np.eye(4)}, "M must have shape", ShapeError),
    ({"M": [1.0, 2.0, 3.0]}, "M must have shape", ShapeError),
    ({"M": np.full((3, 3), math.nan)}, "M must be finite", ParameterError),
    ({"M": [[1.0, 0.0, 0.0], [0.0, math.inf, 0.0], [0.0, 0.0, 1.0]]}, "M must be finite",
     ParameterError),
    ({"M": "heavy"}, "M must be numeric", ParameterError),
    ({"D": -np.eye(3)}, "D must be positive definite", ParameterError),
    ({"D": np.eye(2)}, "D must have shape", ShapeError),
])
def test_vessel_model_refuses_bad_matrices(kwargs, name, error):
    """
    The VesselModel refuses bad matrices, naming the matrix.

    It refuses non-symmetric / indefinite M, bad D, wrong shapes, NaN and inf, so
    LinearizingController can never be given such a model.
    """
    with pytest.raises(error, match=name):
        VesselModel(**kwargs)
    with pytest.raises(error, match=name):
        LinearizingController(model=VesselModel(**kwargs))


def test_vessel_model_accepts_flat_and_nonsymmetric_damping():
    """Nine elements are reshaped; D needs only a positive definite symmetric part."""
    model = VesselModel(M=PAPER_M.ravel(), D=[[1.0, 0.5, 0.0], [-0.5, 1.0, 0.0], [0, 0, 1.0]])
    np.testing.assert_array_equal(model.M, PAPER_M)


def test_linearizing_controller_refuses_bad_gains():
    """k_p > 0, every lambda > 0, tau_max > 0."""
    with pytest.raises(ParameterError, match="k_p"):
        LinearizingController(k_p=0.0)
    with pytest.raises(ParameterError, match="lam"):
        LinearizingController(lam=(1.0, 0.0, 1.0))
    with pytest.raises(ParameterError, match="tau_max"):
        LinearizingController(tau_max=(1.0, 1.0, -1.0))


# --- implicit_surface ---------------------------------------------------------------------
def phi(x, k_p, rho, proportional):
    if proportional == "saturated":
        return k_p * np.clip(x, -1.0, 1.0)
    return k_p * np.sign(x) * np.abs(x) ** rho


def potential(x, s, a, k_p, gain, rho, proportional):
    """
    Return the convex function whose minimiser solves the inclusion.

    The function is sum (x - s)^2 / 2a + sum Phi(x_i) + G ||x||, with Phi' = phi.
    """
    if proportional == "saturated":
        ax = np.abs(x)
        prop = np.where(ax <= 1.0, 0.5 * ax * ax, ax - 0.5)
    else:
        prop = np.abs(x) ** (rho + 1.0) / (rho + 1.0)
    return float(np.sum((x - s) ** 2 / (2.0 * a)) + k_p * np.sum(prop)
                 + gain * np.linalg.norm(x))


def random_cases(seed, count=150):
    """
    Draw cases (s, a, k_p, G) in which both branches occur.

    The scales of s go from 1e-3 to 10, A = h / m for h in [5 ms, 20 ms] and m around the
    paper's nominal inertia, G from 0 to 60.
    """
    rng = np.random.default_rng(seed)
    cases = []
    for k in range(count):
        s = rng.normal(size=3) * 10.0 ** rng.uniform(-3, 1)
        a = rng.uniform(0.005, 0.02) / (np.array([1.0, 1.0, 0.1]) * rng.uniform(0.5, 2.0, 3))
        k_p = rng.uniform(1.0, 20.0)
        gain = 0.0 if k % 10 == 0 else rng.uniform(0.0, 60.0)
        cases.append((s, a, k_p, gain))
    return cases


def lhs_slope(x, a, k_p, gain, rho, proportional):
    """
    Per-axis derivative of the left-hand side x_i + a_i (phi(x_i) + G x_i / r) at fixed r.

    It tells how much an error of the solver in x_i shows up in the residual.
    """
    r = np.linalg.norm(x)
    if proportional == "saturated":
        dphi = np.where(np.abs(x) < 1.0, k_p, 0.0)
    else:
        with np.errstate(divide="ignore"):
            dphi = k_p * rho * np.abs(x) ** (rho - 1.0)
    return 1.0 + a * (dphi + gain / r)


def check_inclusion(s, a, k_p, gain, rho, proportional, result, atol):
    """
    s_+ + A (phi(s_+) + G s_+/||s_+||) = s when s_+ != 0, ||A^-1 s|| <= G when s_+ = 0.

    The residual may be as large as the solver's absolute accuracy in x (1e-14) times
    the slope of the left-hand side, which is unbounded at x_i -> 0 for rho < 1.
    """
    norm = np.linalg.norm(result)
    if norm == 0.0:
        assert np.linalg.norm(s / a) <= gain * (1 + 1e-12)
        return "zero"
    residual = result + a * (phi(result, k_p, rho, proportional) + gain * result / norm) - s
    allowed = atol * (1.0 + np.linalg.norm(s)) + 2e-14 * lhs_slope(result, a, k_p, gain, rho,
                                                                   proportional)
    assert np.all(np.abs(residual) <= allowed), (residual, allowed)
    return "nonzero"


def reference_surface(s, a, k_p, gain, rho, proportional):
    """
    Solve the inclusion independently, by brute force with scipy.optimize.brentq.

    For a trial r = ||s_+|| each axis solves the scalar monotone equation
    x (1 + a G / r) + a phi(x) = |s_i|, and r is the root of ||x(r)|| / r - 1.
    """
    if np.linalg.norm(s / a) <= gain:
        return np.zeros(3)

    def axis(si, ai, r):
        slope = 1.0 + ai * gain / r if gain > 0 else 1.0

        def f(x):
            return slope * x + ai * phi(np.array([x]), k_p, rho, proportional)[0] - abs(si)

        if si == 0.0:
            return 0.0
        return math.copysign(brentq(f, 0.0, abs(si), xtol=5e-324, rtol=1e-15,
                                    maxiter=500), si)

    if gain == 0.0:
        return np.array([axis(s[i], a[i], 1.0) for i in range(3)])

    def outer(r):
        return np.linalg.norm([axis(s[i], a[i], r) for i in range(3)]) / r - 1.0

    r = brentq(outer, 1e-100, np.linalg.norm(s), xtol=5e-324, rtol=1e-15, maxiter=2000)
    return np.array([axis(s[i], a[i], r) for i in range(3)])


@pytest.mark.parametrize("rho, proportional", [(1.0, "power"), (0.5, "power"),
                                               (0.2, "power"), (1.0, "saturated")])
def test_implicit_surface_against_brute_force_brentq(rho, proportional):
    """
    Every path equals the nested-brentq brute-force solution.

    Both paths (closed form and general) agree with it to 1e-13 absolute + 1e-9 relative,
    including the ill-conditioned tiny components.
    """
    for s, a, k_p, gain in random_cases(40 + int(10 * rho), count=60):
        result = implicit_surface(s, a, k_p, gain, rho, proportional)
        expected = reference_surface(s, a, k_p, gain, rho, proportional)
        np.testing.assert_allclose(result, expected, rtol=1e-9, atol=1e-13)


def test_implicit_surface_rho1_against_scipy_root():
    """
    The closed form (power, rho = 1) equals a brute-force scipy.optimize.root solve.

    The solve is of x + A (k_p x + G x / ||x||) = s started from s, on the cases with
    s_+ != 0 (atol 1e-9 relative to ||s||).
    """
    solved = 0
    for s, a, k_p, gain in random_cases(21):
        result = implicit_surface(s, a, k_p, gain, 1.0, "power")
        if np.linalg.norm(s / a) <= gain:
            np.testing.assert_array_equal(result, np.zeros(3))
            continue

        def equation(x):
            return x + a * (k_p * x + gain * x / max(np.linalg.norm(x), 1e-300)) - s

        sol = root(equation, s.copy(), method="hybr", tol=1e-14)
        if not sol.success:
            sol = root(equation, s / (1.0 + a * k_p), method="lm", tol=1e-14)
        assert sol.success, sol.message
        np.testing.assert_allclose(result, sol.x, atol=1e-9 * np.linalg.norm(s))
        solved += 1
    assert solved > 50


def test_implicit_surface_general_path_agrees_with_closed_form_at_rho1():
    """
    The general per-axis path equals the rho = 1 closed form where the equations coincide.

    They coincide for proportional="saturated" with every |s_+_i| < 1, and for "power"
    with rho = 1 - 1e-12 (which takes the general path). Agreement to 1e-9.
    """
    compared = 0
    for s, a, k_p, gain in random_cases(33):
        closed = implicit_surface(s, a, k_p, gain, 1.0, "power")
        nearly = implicit_surface(s, a, k_p, gain, 1.0 - 1e-12, "power")
        np.testing.assert_allclose(nearly, closed, atol=1e-9 * (1 + np.linalg.norm(s)))
        if np.all(np.abs(closed) < 0.99):
            saturated = implicit_surface(s, a, k_p, gain, 1.0, "saturated")
            np.testing.assert_allclose(saturated, closed, atol=1e-9 * (1 + np.linalg.norm(s)))
            compared += 1
    assert compared > 50


def test_implicit_surface_special_cases():
    """
    The special cases of implicit_surface have exact solutions.

    G = 0: s_+ = s / (1 + A k_p) exactly; s = 0 gives 0; ||A^-1 s|| = G is on the
    zero branch; the saturated form beyond the knee is x = (s - a k_p) / (1 + a G / r).
    """
    s = np.array([0.3, -0.2, 0.05])
    a = np.array([0.01, 0.01, 0.1])
    np.testing.assert_allclose(implicit_surface(s, a, 10.0, 0.0), s / (1.0 + a * 10.0),
                               rtol=1e-15)
    np.testing.assert_array_equal(implicit_surface(np.zeros(3), a, 10.0, 5.0), np.zeros(3))
    gain = np.linalg.norm(s / a)
    np.testing.assert_array_equal(implicit_surface(s, a, 10.0, gain), np.zeros(3))
    assert np.linalg.norm(implicit_surface(s, a, 10.0, 0.999 * gain)) > 0.0
    big = np.array([50.0, -40.0, 30.0])
    out = implicit_surface(big, a, 10.0, 2.0, 1.0, "saturated")
    r = np.linalg.norm(out)
    np.testing.assert_allclose(out, np.sign(big) * (np.abs(big) - a * 10.0) / (1 + a * 2.0 / r),
                               rtol=1e-10)


def test_step_command_is_the_implicit_law():
    """
    The command of step is the implicit law.

    The command is tau_n = -(s - s_+)/A - k_I sigma[z] with s_+ from implicit_surface; far
    from the surface this is the paper's -k_p s_+ - G s_+/||s_+|| - k_I sigma[z] at the
    predicted s_+; near it the switching part is the linear -A^-1 s; tau = R^T tau_n.
    """
    h = 0.01
    gains = AdaptiveGains()
    a = h / np.array(gains.nominal_inertia)
    traj = EllipseTrajectory()
    eta_d, eta_d_dot, _ = traj.sample(1.0)
    z = np.array([0.5, -2.0, 0.1])
    k_hat = np.array([0.3, 0.2, 0.1])
    for eta, nu in ((np.array([5.0, 7.5, 0.5]), np.zeros(3)),
                    (eta_d + [1e-4, -2e-4, 1e-4], rotation(eta_d[2]).T @ eta_d_dot)):
        c = AdaptiveController(gains, dt=h)
        c.state = AdaptiveState(z.copy(), k_hat.copy())
        out = c.step(eta, nu, eta_d, eta_d_dot)
        e, e_dot, s, theta, _ = c.surface(eta, nu, eta_d, eta_d_dot)
        gain = k_hat[0] + k_hat[1] * theta + k_hat[2] * theta ** 2
        s_plus = implicit_surface(s, a, gains.k_p, gain)
        integral = gains.k_i * np.clip(z, -1, 1)
        np.testing.assert_allclose(out.tau_n, -(s - s_plus) / a - integral, atol=1e-10)
        np.testing.assert_allclose(out.tau, rotation(eta[2]).T @ out.tau_n, atol=1e-12)
        np.testing.assert_allclose(out.s, s, atol=0)
        if np.linalg.norm(s_plus) > 0:
            paper = (-gains.k_p * s_plus - gain * s_plus / np.linalg.norm(s_plus) - integral)
            np.testing.assert_allclose(out.tau_n, paper, rtol=1e-9, atol=1e-9)
        else:
            np.testing.assert_allclose(out.tau_n, -s / a - integral, atol=1e-10)


@pytest.mark.parametrize("rho, proportional", [(1.0, "power"), (0.5, "power"),
                                               (1.0, "saturated")])
def test_implicit_command_tends_to_continuous_law(rho, proportional):
    """
    As h -> 0 the implicit command tends to the continuous law with the exact sign.

    At s away from 0, |tau_n(h) - tau_n_cont| shrinks at least 5x per decade of h and is
    below 1e-3 (relative) at h = 1e-6; the continuous law uses sign_epsilon = 1e-12.
    """
    gains = AdaptiveGains(rho=rho, proportional=proportional, sign_epsilon=1e-12)
    traj = EllipseTrajectory()
    eta_d, eta_d_dot, _ = traj.sample(2.0)
    eta = eta_d + np.array([0.8, -0.5, 0.3])
    nu = np.array([0.2, -0.1, 0.05])
    z = np.array([0.3, -0.4, 2.0])
    k_hat = np.array(gains.k_hat0)
    continuous = AdaptiveController(gains).continuous_law(eta, nu, eta_d, eta_d_dot, z, k_hat)[0]
    errors = []
    for h in (1e-3, 1e-4, 1e-5, 1e-6):
        c = AdaptiveController(gains, dt=h)
        c.state = AdaptiveState(z.copy(), k_hat.copy())
        errors.append(np.linalg.norm(c.step(eta, nu, eta_d, eta_d_dot).tau_n - continuous))
    errors = np.array(errors)
    assert np.all(errors[1:] <= errors[:-1] / 5.0)
    assert errors[-1] <= 1e-3 * np.linalg.norm(continuous)


def test_continuous_law_pieces():
    """
    The continuous law is made of the pieces of (22)-(23).

    continuous_law: tau_n = -k_p s - G s/(||s|| + eps) - k_I sigma[z],
    z_dot = s - kappa z, K_dot = ||s|| [1, theta, theta^2] - beta K, theta = ||[e, e_dot]||;
    with theta="state" theta = ||[eta, eta_dot]||; inside the dead zone K_dot = -beta K.
    """
    traj = EllipseTrajectory()
    eta_d, eta_d_dot, _ = traj.sample(3.0)
    eta = eta_d + np.array([0.2, -0.1, 0.05])
    nu = np.array([0.1, 0.2, -0.1])
    z = np.array([2.0, -0.5, 0.0])
    k_hat = np.array([0.4, 0.3, 0.2])
    for theta_kind in ("error", "state"):
        g = AdaptiveGains(theta=theta_kind, sigma="tanh")
        tau_n, z_dot, k_dot, s = AdaptiveController(g).continuous_law(eta, nu, eta_d, eta_d_dot,
                                                                      z, k_hat)
        e, e_dot, eta_dot = tracking_errors(eta, nu, eta_d, eta_d_dot)
        np.testing.assert_allclose(s, e_dot + np.array([1, 2, 2]) * e, atol=1e-15)
        theta = (np.linalg.norm(np.r_[e, e_dot]) if theta_kind == "error"
                 else np.linalg.norm(np.r_[eta, eta_dot]))
        gain = k_hat @ [1, theta, theta ** 2]
        ns = np.linalg.norm(s)
        np.testing.assert_allclose(
            tau_n, -10 * s - gain * s / (ns + 0.001) - 25 * np.tanh(z), atol=1e-12)
        np.testing.assert_allclose(z_dot, s - 0.1 * z, atol=1e-15)
        np.testing.assert_allclose(k_dot, ns * np.array([1, theta, theta ** 2]) - 0.01 * k_hat,
                                   atol=1e-12)
    g = AdaptiveGains(dead_zone=10.0)
    _, _, k_dot, _ = AdaptiveController(g).continuous_law(eta, nu, eta_d, eta_d_dot, z, k_hat)
    np.testing.assert_allclose(k_dot, -0.01 * k_hat)
    g = AdaptiveGains(rho=0.5, proportional="power")
    tau_n, _, _, s = AdaptiveController(g).continuous_law(eta, nu, eta_d, eta_d_dot, z, k_hat)
    e, e_dot, _ = tracking_errors(eta, nu, eta_d, eta_d_dot)
    theta = np.linalg.norm(np.r_[e, e_dot])
    gain = k_hat @ [1, theta, theta ** 2]
    np.testing.assert_allclose(
        tau_n, -10 * signed_power(s, 0.5) - gain * s / (np.linalg.norm(s) + 0.001)
        - 25 * unit_saturation(z), atol=1e-12)


def test_state_updates_implicit_and_explicit():
    """
    The state updates, implicit and explicit, are the stated formulas.

    Implicit: z+ = (z + h s)/(1 + h kappa), K+ = (K + h ||s|| theta^i)/(1 + h beta);
    explicit: forward Euler. The output reports the state used for the command.
    """
    traj = EllipseTrajectory()
    eta_d, eta_d_dot, _ = traj.sample(0.0)
    eta, nu = np.array(ETA0), np.zeros(3)
    h = 0.02
    for kind in ("implicit", "explicit"):
        c = AdaptiveController(AdaptiveGains(discretization=kind), dt=h)
        z0, k0 = np.array([0.1, 0.2, -0.3]), np.array([0.5, 0.4, 0.3])
        c.state = AdaptiveState(z0.copy(), k0.copy())
        out = c.step(eta, nu, eta_d, eta_d_dot)
        np.testing.assert_array_equal(out.z, z0)
        np.testing.assert_array_equal(out.k_hat, k0)
        _, _, s, theta, _ = c.surface(eta, nu, eta_d, eta_d_dot)
        growth = np.linalg.norm(s) * np.array([1, theta, theta ** 2])
        if kind == "implicit":
            z1, k1 = (z0 + h * s) / (1 + h * 0.1), (k0 + h * growth) / (1 + h * 0.01)
        else:
            z1, k1 = z0 + h * (s - 0.1 * z0), k0 + h * (growth - 0.01 * k0)
        np.testing.assert_allclose(c.state.z, z1, rtol=1e-14)
        np.testing.assert_allclose(c.state.k_hat, k1, rtol=1e-14)
        c.reset()
        np.testing.assert_array_equal(c.state.z, np.zeros(3))
        np.testing.assert_array_equal(c.state.k_hat, [0.1, 0.1, 0.1])


# --- closed loop ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def ellipse_run():
    """Experiment 1, controller O at 50 Hz, 20 s."""
    return simulate_sampled(AdaptiveController(), EllipseTrajectory(), VesselModel(),
                            PaperDisturbance(), eta0=ETA0, duration=20.0, rate_hz=50.0,
                            integrator="rk4", substeps=5)


def test_closed_loop_gains_positive_and_z_bounded(ellipse_run):
    """
    In closed loop K_i stays > 0 (and does adapt), and z stays within its exact bound.

    Every |z_i| <= max_k |s_i[k]| / kappa: the implicit update
    z+ = (z + h s)/(1 + h kappa) maps that interval into itself, so the bound is exact,
    not approximate.
    """
    r = ellipse_run
    assert np.all(np.isfinite(r.k_hat)) and np.all(r.k_hat > 0.0)
    assert r.k_hat[:, 0].max() > 0.1 + 1e-3
    bound = np.abs(r.s).max(axis=0) / 0.1
    assert np.all(np.abs(r.z) <= bound * (1 + 1e-12))
    # and the loop is settled: late errors are small
    assert np.abs(r.e[r.t > 10.0]).max() < 0.05


def test_closed_loop_z_max_and_k_hat_max_clamp():
    """z_max and k_hat_max bound z and K_i in closed loop (and are active here)."""
    g = AdaptiveGains(z_max=0.2, k_hat_max=0.5)
    r = simulate_sampled(AdaptiveController(g), EllipseTrajectory(), VesselModel(),
                         PaperDisturbance(), eta0=ETA0, duration=5.0, rate_hz=50.0,
                         integrator="rk4", substeps=5)
    assert np.all(np.abs(r.z) <= 0.2) and np.isclose(np.abs(r.z).max(), 0.2)
    assert np.all(r.k_hat <= 0.5) and np.isclose(r.k_hat.max(), 0.5)
    assert np.all(r.k_hat > 0.0)


def test_explicit_discretization_diverges_on_the_ellipse():
    """
    The literal law diverges on the paper's ellipse, where the implicit form does not.

    The literal law (22)-(23) with sign ~ s/(||s|| + 0.001), sampled at 100 Hz on the
    paper's ellipse, blows up within 0.1 s (FloatingPointError from simulate_sampled or
    non-finite values), while the implicit form over the same 0.1 s stays finite with
    commands below 1e4 (the largest, ~ 1.2e3, is the first response to the initial
    error). This is the problem the implicit form solves.
    """
    def run(kind):
        return simulate_sampled(AdaptiveController(AdaptiveGains(discretization=kind)),
                                EllipseTrajectory(), VesselModel(), PaperDisturbance(),
                                eta0=ETA0, duration=0.1, rate_hz=100.0)

    with np.errstate(all="ignore"):
        try:
            result = run("explicit")
        except FloatingPointError:
            diverged = True
        else:
            diverged = not (np.all(np.isfinite(result.eta)) and np.all(np.isfinite(result.tau))
                            and np.abs(result.tau).max() < 1e6)
    assert diverged
    implicit = run("implicit")
    assert np.all(np.isfinite(implicit.eta)) and np.all(np.isfinite(implicit.tau))
    assert np.abs(implicit.tau).max() < 1e4


def test_tau_max_clips_and_freezes_state():
    """
    With actuator limits the command is clipped and the state only leaks.

    The body-frame command is the clipped unlimited command, tau_n = R tau, saturated is
    reported, and z, K_i only leak: z+ = z / (1 + h kappa), K+ = K / (1 + h beta).
    """
    h = 0.01
    limits = np.array([0.5, 0.4, 0.05])
    traj = EllipseTrajectory()
    eta_d, eta_d_dot, _ = traj.sample(0.0)
    eta, nu = np.array(ETA0), np.zeros(3)
    z0, k0 = np.array([0.3, -0.2, 0.1]), np.array([0.2, 0.2, 0.2])
    free = AdaptiveController(AdaptiveGains(), dt=h)
    limited = AdaptiveController(AdaptiveGains(tau_max=tuple(limits)), dt=h)
    for c in (free, limited):
        c.state = AdaptiveState(z0.copy(), k0.copy())
    unlimited = free.step(eta, nu, eta_d, eta_d_dot)
    out = limited.step(eta, nu, eta_d, eta_d_dot)
    assert np.any(np.abs(unlimited.tau) > limits) and not unlimited.saturated
    assert out.saturated
    np.testing.assert_allclose(out.tau, np.clip(unlimited.tau, -limits, limits), atol=1e-12)
    assert np.all(np.abs(out.tau) <= limits)
    np.testing.assert_allclose(out.tau_n, rotation(eta[2]) @ out.tau, atol=1e-14)
    np.testing.assert_allclose(limited.state.z, z0 / (1 + h * 0.1), rtol=1e-14)
    np.testing.assert_allclose(limited.state.k_hat, k0 / (1 + h * 0.01), rtol=1e-14)
    assert np.abs(free.state.z - z0).max() > 1e-3      # without the limit z does move


def test_tau_max_in_closed_loop_and_for_L():
    """In a closed-loop run with limits, no command exceeds them (O and L)."""
    limits = (2.0, 2.0, 0.5)
    for c in (AdaptiveController(AdaptiveGains(tau_max=limits)),
              LinearizingController(tau_max=limits)):
        r = simulate_sampled(c, EllipseTrajectory(), VesselModel(), PaperDisturbance(),
                             eta0=ETA0, duration=3.0, rate_hz=50.0, integrator="rk4",
                             substeps=5)
        assert np.all(np.abs(r.tau) <= np.array(limits) + 1e-12)
        assert np.isclose(np.abs(r.tau[:, 0]).max(), 2.0)


# --- low-pass filter -----------------------------------------------------------------------
@pytest.mark.parametrize("time_constant, dt", [(1.0, 0.01), (0.3, 0.02), (2.0, 0.1)])
def test_low_pass_step_response(time_constant, dt):
    """
    The unit step response of G(s) = 1/(T s + 1) is exact at the sample instants.

    With the input held, y(k dt) = 1 - exp(-k dt / T) at the sample instants (1e-12).
    """
    lp = LowPassFilter(time_constant, dt)
    outputs = np.array([lp(np.ones(3)) for _ in range(500)])
    k = np.arange(1, 501)
    expected = 1.0 - np.exp(-k * dt / time_constant)
    np.testing.assert_allclose(outputs, np.repeat(expected[:, None], 3, axis=1), atol=1e-12)
    lp.reset()
    np.testing.assert_array_equal(lp.value, np.zeros(3))


def test_filter_signal_held_pulse_response():
    """
    The output of filter_signal for a held pulse with irregular sampling is exact.

    Each value is held from its sample to the next, so with u = 1 before sample j and 0
    from it, out(t_k) = 1 - exp(-t_k/T) for k <= j and
    (1 - exp(-t_j/T)) exp(-(t_k - t_j)/T) after.
    """
    rng = np.random.default_rng(8)
    times = np.concatenate([[0.0], np.cumsum(rng.uniform(0.005, 0.05, 300))])
    j = 150
    pulse = (np.arange(len(times)) < j).astype(float)
    values = pulse[:, None] * [1.0, 2.0, -1.0]
    out = filter_signal(times, values, time_constant=0.7)
    rise = 1.0 - np.exp(-times / 0.7)
    expected = np.where(np.arange(len(times)) <= j, rise,
                        rise[j] * np.exp(-(times - times[j]) / 0.7))
    np.testing.assert_allclose(out, expected[:, None] * [1.0, 2.0, -1.0], atol=1e-12)


def test_low_pass_refuses_bad_parameters():
    with pytest.raises(ParameterError, match="time_constant"):
        LowPassFilter(0.0, 0.01)
    with pytest.raises(ParameterError, match="dt"):
        LowPassFilter(1.0, -0.01)


# --- linearizing law L ---------------------------------------------------------------------
def test_linearizing_command_formula():
    """tau_n = J eta_r_ddot + C eta_r_dot + F eta_dot - k_p s and tau = R^T tau_n."""
    model = VesselModel()
    c = LinearizingController(model)
    eta_d, eta_d_dot, eta_d_ddot = EllipseTrajectory().sample(4.0)
    eta = eta_d + np.array([0.3, -0.2, 0.1])
    nu = np.array([0.5, 0.1, 0.2])
    tau, tau_n, e, e_dot, s = c.command(eta, nu, eta_d, eta_d_dot, eta_d_ddot)
    lam = np.array([1.0, 2.0, 2.0])
    eta_dot = rotation(eta[2]) @ nu
    r_dot, r_ddot = eta_d_dot - lam * e, eta_d_ddot - lam * e_dot
    expected = (model.J(eta[2]) @ r_ddot + model.C(eta[2], eta_dot[2]) @ r_dot
                + model.F(eta[2]) @ eta_dot - 10.0 * s)
    np.testing.assert_allclose(tau_n, expected, atol=1e-12)
    np.testing.assert_allclose(tau, rotation(eta[2]).T @ tau_n, atol=1e-12)
    np.testing.assert_allclose(s, e_dot + lam * e, atol=1e-15)


def test_linearizing_on_reference_is_feedforward():
    """
    Exactly on the reference the command makes the plant follow it.

    The resulting eta_ddot (model.derivative) equals eta_d_ddot.
    """
    model = VesselModel()
    c = LinearizingController(model)
    for t in (0.0, 3.0, 11.0):
        eta_d, eta_d_dot, eta_d_ddot = EllipseTrajectory().sample(t)
        nu = rotation(eta_d[2]).T @ eta_d_dot
        tau = c.command(eta_d, nu, eta_d, eta_d_dot, eta_d_ddot)[0]
        nu_dot = model.derivative(t, np.r_[eta_d, nu], tau)[3:6]
        eta_ddot = rotation_derivative(eta_d[2], nu[2]) @ nu + rotation(eta_d[2]) @ nu_dot
        np.testing.assert_allclose(eta_ddot, eta_d_ddot, atol=1e-12)


def test_linearizing_tracks_ellipse_with_decaying_error():
    """
    Law L on the exact model without disturbance tracks the ellipse, its error decaying.

    With eta_r_dot = eta_dot - s the law (31) cancels F eta_dot exactly, so
    J s_dot + (C + k_p) s = 0 and, by property 2,
    V = s^T J s obeys V_dot = -2 k_p ||s||^2 <= -(2 k_p / j_max) V.
    Continuous run (Radau, rtol 1e-10): V(t) - V(0) = -2 k_p int_0^t ||s||^2 (trapezoid
    on a 2 ms grid, relative error < 1e-4), V non-increasing and below
    V(0) exp(-2 k_p t / j_max) (1 + 1e-6) + 1e-16; ||s|| has fallen by 1e-8 after 5 s
    and e (which obeys e_dot = -Lambda e + s) is below 1e-6 at 20 s.
    """
    model = VesselModel()
    r = simulate_continuous(LinearizingController(model), EllipseTrajectory(), model,
                            NoDisturbance(), eta0=ETA0, duration=20.0, output_rate_hz=500.0,
                            rtol=1e-10, atol=1e-12)
    V = np.array([s @ model.J(psi) @ s for s, psi in zip(r.s, r.eta[:, 2])])
    j_max = np.linalg.eigvalsh(model.M).max()
    assert V[0] > 1.0
    power = np.sum(r.s * r.s, axis=1)
    dissipated = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1])
                                                  * np.diff(r.t))])
    np.testing.assert_allclose(V - V[0], -2.0 * 10.0 * dissipated, atol=1e-4 * V[0])
    assert np.all(V <= V[0] * np.exp(-2.0 * 10.0 * r.t / j_max) * (1 + 1e-6) + 1e-16)
    big = V > 1e-14
    assert np.all(np.diff(V[big]) <= 0.0)
    norms = np.linalg.norm(r.s, axis=1)
    assert norms[r.t >= 5.0].max() < 1e-8 * norms[0]
    assert np.linalg.norm(r.e[-1]) < 1e-6


def test_linearizing_sampled_tracks_ellipse():
    """
    Law L sampled at 100 Hz tracks the ellipse too.

    On the exact model without disturbance the tracking error decays: below 1e-2 after
    10 s (the remaining error is the zero-order hold's).
    """
    model = VesselModel()
    r = simulate_sampled(LinearizingController(model), EllipseTrajectory(), model,
                         NoDisturbance(), eta0=ETA0, duration=15.0, rate_hz=100.0,
                         integrator="rk4", substeps=2)
    norms = np.linalg.norm(r.e, axis=1)
    assert norms[0] > 1.0
    assert norms[r.t >= 10.0].max() < 1e-2


# --- the pure-Python step against the numpy formulation ------------------------------------
@pytest.mark.parametrize("changes", [
    {},
    {"discretization": "explicit"},
    {"rho": 0.5},
    {"proportional": "saturated"},
    {"sigma": "tanh", "theta": "state"},
    {"dead_zone": 0.5, "beta": (0.0, 0.0, 0.0)},
    {"tau_max": (3.0, 3.0, 0.5)},
    {"z_max": 0.3, "k_hat_max": 0.4},
], ids=["default", "explicit", "rho0.5", "saturated", "tanh-state", "dead-zone",
        "tau-max", "clamps"])
def test_step_matches_step_numpy_along_a_run(changes):
    """
    The methods step (pure Python) and step_numpy (numpy) agree along a run.

    They give the same command, internals and state, sample after sample, fed the states
    of a 5 s closed-loop run at 50 Hz (rtol 1e-10; the explicit form only over its first
    0.06 s, before it diverges).
    """
    gains = AdaptiveGains(**changes)
    h = 0.02
    duration = 0.06 if gains.discretization == "explicit" else 5.0
    run = simulate_sampled(AdaptiveController(gains), EllipseTrajectory(), VesselModel(),
                           PaperDisturbance(), eta0=ETA0, duration=duration, rate_hz=1 / h,
                           integrator="rk4", substeps=5)
    fast, slow = AdaptiveController(gains, dt=h), AdaptiveController(gains, dt=h)
    traj = EllipseTrajectory()
    saturated_seen = False
    for k in range(len(run.t)):
        eta_d, eta_d_dot, eta_d_ddot = traj.sample(run.t[k])
        a = fast.step(run.eta[k], run.nu[k], eta_d, eta_d_dot, eta_d_ddot)
        b = step_numpy(slow, run.eta[k], run.nu[k], eta_d, eta_d_dot, eta_d_ddot)
        for name in ("tau", "tau_n", "e", "e_dot", "s", "z", "k_hat"):
            np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-10,
                                       atol=1e-10, err_msg=name)
        assert a.saturated == b.saturated
        saturated_seen |= a.saturated
        np.testing.assert_allclose(fast.state.z, slow.state.z, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(fast.state.k_hat, slow.state.k_hat, rtol=1e-10)
        # and the run itself logged what step computes
        np.testing.assert_allclose(run.tau[k], a.tau, rtol=1e-10, atol=1e-10)
    assert saturated_seen == ("tau_max" in changes)


def test_linearizing_step_values_match_step():
    """LinearizingController.step_values is step as tuples, with zero z and K."""
    c = LinearizingController(tau_max=(5.0, 5.0, 1.0))
    traj = EllipseTrajectory()
    rng = np.random.default_rng(12)
    for t in rng.uniform(0, 30, 10):
        eta_d, eta_d_dot, eta_d_ddot = traj.sample(t)
        eta = eta_d + rng.normal(size=3)
        nu = rng.normal(size=3)
        out = c.step(eta, nu, eta_d, eta_d_dot, eta_d_ddot)
        values = c.step_values(eta, nu, eta_d, eta_d_dot, eta_d_ddot)
        for got, name in zip(values[:5], ("tau", "tau_n", "e", "e_dot", "s")):
            np.testing.assert_allclose(got, getattr(out, name), rtol=1e-14, err_msg=name)
        assert values[5] == (0.0, 0.0, 0.0) and values[6] == (0.0, 0.0, 0.0)
        assert values[7] == out.saturated


def test_step_yaw_error_wrapped_like_wrap_angle():
    """The step's yaw error is wrap_angle(psi - psi_d) in (-pi, pi], including the ends."""
    c = AdaptiveController(dt=0.01)
    for psi, psi_d in ((math.pi, 0.0), (-math.pi, 0.0), (3 * math.pi, 0.0),
                       (0.3, 0.3 + 4 * math.pi), (math.pi - 0.01, -math.pi + 0.01),
                       (10.0, -10.0)):
        out = c.step([0.0, 0.0, psi], np.zeros(3), [0.0, 0.0, psi_d], np.zeros(3))
        expected = wrap_angle(psi - psi_d)
        assert -math.pi < out.e[2] <= math.pi
        assert out.e[2] == pytest.approx(expected, abs=1e-12)
