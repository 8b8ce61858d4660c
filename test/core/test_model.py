"""
Tests of vessel_control.core.vessel.model.

Rotation, the robot-like form (3) and its properties, the right-hand side (1)-(2)
and angle wrapping.
"""

import math

import numpy as np
import pytest

from reference_math import j_derivative, rk4_step
from vessel_control.core.disturbances import NoDisturbance
from vessel_control.core.vessel.integration import integrate_plant
from vessel_control.core.vessel.model import (PAPER_D, PAPER_M, rotation, rotation_derivative,
                                              VesselModel, wrap_angle)

ANGLES = np.concatenate([np.linspace(-4.0 * math.pi, 4.0 * math.pi, 73),
                         [0.0, math.pi, -math.pi, 1e3, -1e3, 1e-9]])


@pytest.fixture
def rng():
    return np.random.default_rng(20240714)


@pytest.fixture
def model():
    return VesselModel()


def random_states(rng, count=50):
    """Random (psi, r, u) triples over several turns and a wide range of yaw rates."""
    psi = rng.uniform(-10.0, 10.0, count)
    r = rng.uniform(-3.0, 3.0, count)
    u = rng.normal(size=(count, 3)) * rng.uniform(0.1, 10.0, (count, 1))
    return psi, r, u


# --- R(psi) -----------------------------------------------------------------------------
@pytest.mark.parametrize("psi", ANGLES)
def test_rotation_is_proper_orthogonal(psi):
    """R(psi) R(psi)^T = I and det R = 1 for every angle."""
    rot = rotation(psi)
    np.testing.assert_allclose(rot @ rot.T, np.eye(3), atol=1e-14)
    np.testing.assert_allclose(rot.T @ rot, np.eye(3), atol=1e-14)
    assert np.linalg.det(rot) == pytest.approx(1.0, abs=1e-14)


@pytest.mark.parametrize("psi", ANGLES[::6])
def test_rotation_transpose_is_inverse(psi):
    """R^T = R^-1 (the paper's R^-1 = R^T)."""
    np.testing.assert_allclose(np.linalg.inv(rotation(psi)), rotation(psi).T, atol=1e-14)


def test_rotation_known_values():
    """R(pi/2) maps the body x axis to the Earth y axis and leaves yaw alone."""
    np.testing.assert_allclose(rotation(math.pi / 2) @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0],
                               atol=1e-15)
    np.testing.assert_allclose(rotation(math.pi / 2) @ [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0],
                               atol=1e-15)
    np.testing.assert_allclose(rotation(1.234) @ [0.0, 0.0, 2.5], [0.0, 0.0, 2.5], atol=0)


def test_rotation_derivative_matches_finite_difference(rng):
    """
    dR/dt along psi(t) = sin(1.3 t) + 0.4 t equals a central difference of R(psi(t)).

    Central difference with step 1e-5: truncation ~ h^2 |d3R/dt3| / 6 < 1e-9 here,
    rounding ~ 1e-16 / 1e-5 = 1e-11, so atol 1e-8 is safe and far below |dR/dt| ~ 1.
    """
    def psi(t):
        return math.sin(1.3 * t) + 0.4 * t

    def psi_dot(t):
        return 1.3 * math.cos(1.3 * t) + 0.4

    h = 1e-5
    for t in rng.uniform(-20.0, 20.0, 40):
        numeric = (rotation(psi(t + h)) - rotation(psi(t - h))) / (2.0 * h)
        np.testing.assert_allclose(rotation_derivative(psi(t), psi_dot(t)), numeric, atol=1e-8)


def test_rotation_derivative_is_r_times_s(rng):
    """dR/dt = R S(r) with S(r) skew: R^T dR/dt = [[0, -r, 0], [r, 0, 0], [0, 0, 0]]."""
    for psi, r in zip(rng.uniform(-7, 7, 20), rng.uniform(-3, 3, 20)):
        skew = rotation(psi).T @ rotation_derivative(psi, r)
        np.testing.assert_allclose(skew, [[0.0, -r, 0.0], [r, 0.0, 0.0], [0.0, 0.0, 0.0]],
                                   atol=1e-14)


# --- J, C, F and the two properties -----------------------------------------------------
def test_paper_matrices_are_the_transcribed_ones(model):
    """The default model uses M and D of EQUATIONS.md (negative off-diagonal terms)."""
    np.testing.assert_array_equal(model.M, PAPER_M)
    np.testing.assert_array_equal(model.D, PAPER_D)
    assert PAPER_M[1, 2] == PAPER_M[2, 1] == -0.0744
    assert PAPER_D[1, 2] == PAPER_D[2, 1] == -0.0124


@pytest.mark.parametrize("psi", ANGLES[::4])
def test_inertia_J_symmetric_positive_definite_same_spectrum(model, psi):
    """J = R M R^T is symmetric, positive definite, with exactly M's eigenvalues."""
    inertia = model.J(psi)
    np.testing.assert_allclose(inertia, inertia.T, atol=1e-15)
    np.testing.assert_allclose(np.linalg.eigvalsh(inertia), np.linalg.eigvalsh(model.M),
                               rtol=1e-13)
    assert np.linalg.eigvalsh(inertia).min() > 0.0


def test_property_1_bounds(model, rng):
    """
    Property 1: j_L ||u||^2 <= u^T J u <= j_M ||u||^2, the extreme eigenvalues of M.

    With j_L, j_M the extreme eigenvalues of M, for random psi and u; the bounds are
    attained along eigenvectors.
    """
    j_low, j_high = np.linalg.eigvalsh(model.M)[[0, -1]]
    psi_all, _, u_all = random_states(rng, 200)
    for psi, u in zip(psi_all, u_all):
        quad = u @ model.J(psi) @ u
        norm2 = u @ u
        assert j_low * norm2 * (1 - 1e-12) <= quad <= j_high * norm2 * (1 + 1e-12)
    values, vectors = np.linalg.eigh(model.M)
    rot = rotation(0.7)
    for value, vector in zip(values, vectors.T):
        u = rot @ vector
        assert u @ model.J(0.7) @ u == pytest.approx(value, rel=1e-13)


def test_damping_F_positive_definite(model, rng):
    """F = R D R^T is positive definite: u^T F u = (R^T u)^T D (R^T u) > 0."""
    d_low = np.linalg.eigvalsh(0.5 * (model.D + model.D.T)).min()
    psi_all, _, u_all = random_states(rng, 100)
    for psi, u in zip(psi_all, u_all):
        assert u @ model.F(psi) @ u >= d_low * (u @ u) * (1 - 1e-12)
        np.testing.assert_allclose(model.F(psi),
                                   rotation(psi) @ model.D @ rotation(psi).T, atol=1e-15)


def test_coriolis_C_equals_minus_R_M_S_RT(model, rng):
    """C = R M dR^T/dt = -R M S(r) R^T (the identity stated under (3))."""
    for psi, r in zip(rng.uniform(-7, 7, 20), rng.uniform(-3, 3, 20)):
        skew = np.array([[0.0, -r, 0.0], [r, 0.0, 0.0], [0.0, 0.0, 0.0]])
        rot = rotation(psi)
        np.testing.assert_allclose(model.C(psi, r), -rot @ model.M @ skew @ rot.T, atol=1e-13)


def test_property_2_skew_symmetry(model, rng):
    """
    Property 2: u^T (J_dot - 2 C) u = 0 for random psi, r, u.

    To rounding: the individual terms are O(|r| ||M|| ||u||^2), we ask 1e-12 of that.
    """
    psi_all, r_all, u_all = random_states(rng, 200)
    for psi, r, u in zip(psi_all, r_all, u_all):
        matrix = j_derivative(model, psi, r) - 2.0 * model.C(psi, r)
        scale = (abs(r) + 1e-3) * np.abs(model.M).max() * (u @ u)
        assert abs(u @ matrix @ u) <= 1e-12 * scale
        np.testing.assert_allclose(matrix, -matrix.T, atol=1e-13 * (abs(r) + 1.0))


def test_property_2_holds_for_a_random_inertia(rng):
    """The skew symmetry is structural: it holds for another symmetric positive M too."""
    a = rng.normal(size=(3, 3))
    model = VesselModel(M=a @ a.T + 3.0 * np.eye(3), D=np.eye(3))
    for psi, r in zip(rng.uniform(-7, 7, 20), rng.uniform(-3, 3, 20)):
        u = rng.normal(size=3)
        assert abs(u @ (j_derivative(model, psi, r) - 2.0 * model.C(psi, r)) @ u) < 1e-11


def test_j_derivative_matches_finite_difference(model, rng):
    """
    The j_derivative(model, psi, r) equals d/dt J(psi(t)) by a central difference.

    Along psi(t) = 0.5 + 0.8 t - 0.3 t^2, r = psi_dot; central difference, step 1e-5,
    atol 1e-8 (truncation < 1e-9).
    """
    def psi(t):
        return 0.5 + 0.8 * t - 0.3 * t * t

    h = 1e-5
    for t in rng.uniform(-5.0, 5.0, 30):
        numeric = (model.J(psi(t + h)) - model.J(psi(t - h))) / (2.0 * h)
        np.testing.assert_allclose(j_derivative(model, psi(t), 0.8 - 0.6 * t), numeric, atol=1e-8)


# --- right-hand side (1)-(2) ------------------------------------------------------------
def test_derivative_formula(model, rng):
    """The derivative is [R(psi) nu, M^-1 (tau + d - D nu)], and d enters exactly like tau."""
    for _ in range(20):
        state = rng.normal(size=6) * 3.0
        tau, d = rng.normal(size=3), rng.normal(size=3)
        out = model.derivative(0.0, state, tau, d)
        np.testing.assert_allclose(out[0:3], rotation(state[2]) @ state[3:6], atol=1e-14)
        np.testing.assert_allclose(
            out[3:6], np.linalg.solve(model.M, tau + d - model.D @ state[3:6]), atol=1e-12)
        np.testing.assert_allclose(out, model.derivative(5.0, state, tau + d), atol=1e-14)


def test_derivative_time_invariant_and_pure(model):
    """The model does not depend on t and does not modify its inputs."""
    state = np.array([1.0, 2.0, 0.3, 0.4, -0.1, 0.05])
    tau = np.array([0.2, 0.1, 0.0])
    before = state.copy()
    a = model.derivative(0.0, state, tau)
    b = model.derivative(123.0, state, tau)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(state, before)


def first_order(gain, inertia, damping, t):
    """
    Closed-form response of m v_dot + d v = f from rest.

    The velocity is v = f/d (1 - exp(-d t/m)) and its integral
    f/d (t - m/d (1 - exp(-d t / m))).
    """
    decay = 1.0 - np.exp(-damping * t / inertia)
    return gain / damping * decay, gain / damping * (t - inertia / damping * decay)


def test_constant_surge_sway_from_rest_closed_form():
    """
    A constant surge and sway force from rest gives the closed-form response.

    Diagonal M, D, constant tau = (X, Y, 0) from rest with psi0 = 0.6: psi stays put,
    u and v are first-order responses and x, y their integrals rotated by R(psi0).
    RK4 at h = 0.01 s over 20 s: global error ~ 1e-11, asked 1e-8.
    """
    m, d = np.array([2.0, 3.0, 0.5]), np.array([0.4, 0.9, 0.2])
    model = VesselModel(M=np.diag(m), D=np.diag(d))
    tau = np.array([1.5, -0.7, 0.0])
    psi0 = 0.6
    state = np.array([1.0, -2.0, psi0, 0.0, 0.0, 0.0])
    h, steps = 0.01, 2000
    for k in range(steps):
        state = rk4_step(lambda t, x: model.derivative(t, x, tau), k * h, state, h)
    t = steps * h
    u, x_body = first_order(tau[0], m[0], d[0], t)
    v, y_body = first_order(tau[1], m[1], d[1], t)
    position = np.array([1.0, -2.0]) + rotation(psi0)[0:2, 0:2] @ [x_body, y_body]
    expected = np.array([position[0], position[1], psi0, u, v, 0.0])
    np.testing.assert_allclose(state, expected, atol=1e-8)


def test_constant_yaw_moment_from_rest_closed_form():
    """
    A constant yaw moment from rest gives the closed-form response.

    Diagonal M, D, tau = (0, 0, N): r(t) and psi(t) are the first-order response and
    its integral, x and y stay at rest (integrate_plant, rk4, 100 substeps/s).
    """
    m, d = np.array([2.0, 3.0, 0.5]), np.array([0.4, 0.9, 0.2])
    model = VesselModel(M=np.diag(m), D=np.diag(d))
    tau = np.array([0.0, 0.0, 0.3])
    state = integrate_plant(model, NoDisturbance(), np.zeros(6), tau, 0.0, 10.0, "rk4",
                            substeps=1000)
    r, psi = first_order(tau[2], m[2], d[2], 10.0)
    np.testing.assert_allclose(state, [0.0, 0.0, psi, 0.0, 0.0, r], atol=1e-8)


def test_robot_form_3(model, rng):
    """
    Form (3): J eta_ddot + C eta_dot + F eta_dot = R (tau + d) for random states.

    With eta_ddot = dR/dt nu + R nu_dot from model.derivative, cross-checked by a central
    difference of eta_dot along the flow (step 1e-6, atol 1e-6).
    """
    for _ in range(50):
        state = np.concatenate([rng.uniform(-20, 20, 2), rng.uniform(-7, 7, 1),
                                rng.normal(size=3) * [2.0, 1.0, 1.5]])
        tau, d = rng.normal(size=3) * 2.0, rng.normal(size=3)
        psi, nu = state[2], state[3:6]
        x_dot = model.derivative(0.0, state, tau, d)
        eta_dot, nu_dot = x_dot[0:3], x_dot[3:6]
        eta_ddot = rotation_derivative(psi, nu[2]) @ nu + rotation(psi) @ nu_dot

        h = 1e-6
        plus, minus = state + h * x_dot, state - h * x_dot
        numeric = (model.derivative(0.0, plus, tau, d)[0:3]
                   - model.derivative(0.0, minus, tau, d)[0:3]) / (2.0 * h)
        np.testing.assert_allclose(eta_ddot, numeric, atol=1e-6)

        r = eta_dot[2]
        lhs = model.J(psi) @ eta_ddot + model.C(psi, r) @ eta_dot + model.F(psi) @ eta_dot
        np.testing.assert_allclose(lhs, rotation(psi) @ (tau + d), atol=1e-12)


# --- wrap_angle --------------------------------------------------------------------------
@pytest.mark.parametrize("angle, expected", [
    (0.0, 0.0),
    (math.pi, math.pi),
    (-math.pi, math.pi),
    (3.0 * math.pi, math.pi),
    (-3.0 * math.pi, math.pi),
    (2.0 * math.pi, 0.0),
    (math.pi / 2 + 2.0 * math.pi, math.pi / 2),
    (-math.pi / 2 - 4.0 * math.pi, -math.pi / 2),
    (math.pi + 0.1, -math.pi + 0.1),
    (-math.pi + 1e-9, -math.pi + 1e-9),
])
def test_wrap_angle_known_values(angle, expected):
    """wrap_angle maps to (-pi, pi]: pi stays pi, -pi and 3 pi become pi."""
    result = wrap_angle(angle)
    assert isinstance(result, float)
    assert result == pytest.approx(expected, abs=1e-12)


def test_wrap_angle_pi_exact():
    """The closed end is exactly +pi, never -pi."""
    assert wrap_angle(math.pi) == math.pi
    assert wrap_angle(-math.pi) == math.pi
    assert wrap_angle(3.0 * math.pi) == math.pi


def test_wrap_angle_arrays_interval_and_congruence(rng):
    """
    On arrays wrap_angle keeps the shape and maps into (-pi, pi] by whole turns.

    Same shape, every value in (-pi, pi], and angle - wrap(angle) a multiple of 2 pi
    (to 1e-9 for |angle| <= 1e3).
    """
    angles = np.concatenate([rng.uniform(-1e3, 1e3, 1000),
                             np.arange(-9, 10) * math.pi])
    wrapped = wrap_angle(angles)
    assert isinstance(wrapped, np.ndarray) and wrapped.shape == angles.shape
    assert np.all(wrapped > -math.pi) and np.all(wrapped <= math.pi)
    turns = (angles - wrapped) / (2.0 * math.pi)
    np.testing.assert_allclose(turns, np.round(turns), atol=1e-9)
    odd = np.arange(-9, 10)[np.arange(-9, 10) % 2 != 0] * math.pi
    np.testing.assert_allclose(wrap_angle(odd), math.pi, atol=1e-12)
    grid = wrap_angle(rng.uniform(-3, 3, (4, 5)))
    assert grid.shape == (4, 5)


def test_wrap_angle_identity_inside_interval(rng):
    """Angles already in (-pi, pi] come back unchanged."""
    angles = rng.uniform(-math.pi + 1e-12, math.pi, 500)
    np.testing.assert_allclose(wrap_angle(angles), angles, atol=1e-15)


def test_derivative_values_matches_derivative(model, rng):
    """The pure-float right-hand side used by the RK4 fast path equals derivative()."""
    other = VesselModel(M=np.diag([2.0, 3.0, 0.5]), D=[[0.4, 0.1, 0.0], [0.0, 0.9, 0.05],
                                                       [0.0, -0.05, 0.2]])
    for m in (model, other):
        for _ in range(50):
            state = rng.normal(size=6) * [10, 10, 5, 2, 1, 1]
            tau, d = rng.normal(size=3) * 3, rng.normal(size=3)
            fast = m.derivative_values(tuple(state.tolist()), tuple(tau.tolist()),
                                       tuple(d.tolist()))
            assert isinstance(fast, tuple) and len(fast) == 6
            np.testing.assert_allclose(fast, m.derivative(0.0, state, tau, d), rtol=1e-13,
                                       atol=1e-14)
