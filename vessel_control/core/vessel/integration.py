"""The plant over one interval with its command held: fixed-step RK4 or scipy's DOP853."""

import math

import numpy as np

from vessel_control.core.disturbances import PaperDisturbance
from vessel_control.core.errors import ParameterError
from vessel_control.core.vessel.model import VesselModel

__all__ = ["INTEGRATORS", "integrate_plant", "plant_stepper", "rk4_plant"]

#: ``integrate_plant``'s methods: fixed-step RK4 on plain floats, or adaptive DOP853.
INTEGRATORS = ("rk4", "accurate")


def rk4_plant(model, disturbance, state, tau, t0, t1, substeps=10, current=None):
    """
    Classical RK4 of the plant on plain floats, ``tau`` held; returns a 6-tuple.

    The same scheme as :func:`rk4_step` on :meth:`VesselModel.derivative`, written on
    tuples because numpy's per-call overhead dominates on 6-vectors. ``current`` (a
    :class:`~vessel_control.core.vessel.current.Current`, or None for still water) gives
    each stage its ``nu_c`` at the stage's time and yaw; still water keeps the loop below
    as it was, to the bit.
    """
    if current is not None:
        return _rk4_in_current(model, disturbance, current, state, tau, t0, t1, substeps)
    rate = _paper_rate(model, disturbance, tau)
    if rate is not None:
        return _rk4_fused(rate, state, t0, t1, substeps)
    h = (t1 - t0) / substeps
    half = 0.5 * h
    sixth = h / 6.0
    f = model.derivative_values
    force = disturbance.body_force_values
    x0, x1, x2, x3, x4, x5 = state
    # Unrolled over the six components (the same operations, in the same order, as
    # the vector form: bit-identical results, without building tuples per stage).
    for k in range(substeps):
        t = t0 + k * h
        a0, a1, a2, a3, a4, a5 = f((x0, x1, x2, x3, x4, x5), tau,
                                   force(t, (x0, x1, x2), (x3, x4, x5)))
        y0, y1, y2 = x0 + half * a0, x1 + half * a1, x2 + half * a2
        y3, y4, y5 = x3 + half * a3, x4 + half * a4, x5 + half * a5
        b0, b1, b2, b3, b4, b5 = f((y0, y1, y2, y3, y4, y5), tau,
                                   force(t + half, (y0, y1, y2), (y3, y4, y5)))
        y0, y1, y2 = x0 + half * b0, x1 + half * b1, x2 + half * b2
        y3, y4, y5 = x3 + half * b3, x4 + half * b4, x5 + half * b5
        c0, c1, c2, c3, c4, c5 = f((y0, y1, y2, y3, y4, y5), tau,
                                   force(t + half, (y0, y1, y2), (y3, y4, y5)))
        y0, y1, y2 = x0 + h * c0, x1 + h * c1, x2 + h * c2
        y3, y4, y5 = x3 + h * c3, x4 + h * c4, x5 + h * c5
        d0, d1, d2, d3, d4, d5 = f((y0, y1, y2, y3, y4, y5), tau,
                                   force(t + h, (y0, y1, y2), (y3, y4, y5)))
        x0 += sixth * (a0 + 2.0 * b0 + 2.0 * c0 + d0)
        x1 += sixth * (a1 + 2.0 * b1 + 2.0 * c1 + d1)
        x2 += sixth * (a2 + 2.0 * b2 + 2.0 * c2 + d2)
        x3 += sixth * (a3 + 2.0 * b3 + 2.0 * c3 + d3)
        x4 += sixth * (a4 + 2.0 * b4 + 2.0 * c4 + d4)
        x5 += sixth * (a5 + 2.0 * b5 + 2.0 * c5 + d5)
    return x0, x1, x2, x3, x4, x5


def _paper_rate(model, disturbance, tau):
    """
    Return the plant's right-hand side in one function, or None where it does not apply.

    For the linear model (1)-(2) under the paper's delta (the default plant): the
    arithmetic of ``VesselModel.derivative_values`` on
    ``PaperDisturbance.body_force_values``, operation for operation (bit-identical), with
    cos and sin of the yaw taken once per stage instead of three times, those of the time
    once instead of twice, and no calls or tuples between the two.
    """
    plant = _paper_plant(model, disturbance)
    if plant is None:
        return None
    rate, hold = plant
    hold(tau)
    return rate


def _paper_plant(model, disturbance):
    """
    Return ``(rate, hold)`` of :func:`_paper_rate`'s stage, or None where it does not apply.

    ``hold(tau)`` sets the command that ``rate(t, psi, u, v, r)`` holds: the model's
    constants are bound once, for every step of a run (:func:`plant_stepper`).
    """
    if type(model) is not VesselModel or type(disturbance) is not PaperDisturbance:
        return None
    (d00, d01, d02), (d10, d11, d12), (d20, d21, d22) = model._D_rows
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = model._M_inv_rows
    k = disturbance.scale
    tau0 = tau1 = tau2 = 0.0
    cos, sin = math.cos, math.sin

    def hold(tau):
        nonlocal tau0, tau1, tau2
        tau0, tau1, tau2 = tau

    def rate(t, psi, u, v, r):
        c, s = cos(psi), sin(psi)
        # The Earth-frame delta of Section 4, then d_E = R^T(psi) delta; sin(0.1 t) and
        # cos(0.2 t) once each (the same values as computed twice).
        s1, c2 = sin(0.1 * t), cos(0.2 * t)
        fx = k * (1.0 + 0.2 * s1 + 0.5 * c)
        fy = k * (0.25 * c2 + 0.5 * s)
        fn = k * (s1 * c2 + 2.0 * s)
        f0 = tau0 + (c * fx + s * fy) - (d00 * u + d01 * v + d02 * r)
        f1 = tau1 + (-s * fx + c * fy) - (d10 * u + d11 * v + d12 * r)
        f2 = tau2 + fn - (d20 * u + d21 * v + d22 * r)
        return (c * u - s * v, s * u + c * v, r,
                m00 * f0 + m01 * f1 + m02 * f2,
                m10 * f0 + m11 * f1 + m12 * f2,
                m20 * f0 + m21 * f1 + m22 * f2)
    return rate, hold


def plant_stepper(model, disturbance, current=None):
    """
    Return ``advance(state, tau, t0, t1, substeps)``: :func:`rk4_plant` with the plant bound.

    The same floats as ``rk4_plant(model, disturbance, state, tau, t0, t1, substeps,
    current=current)``; for the fused stage the model's constants are unpacked once for
    a whole run instead of once a step (the offline loop's per-step cost).
    """
    plant = None if current is not None else _paper_plant(model, disturbance)
    if plant is None:
        def advance(state, tau, t0, t1, substeps):
            return rk4_plant(model, disturbance, state, tau, t0, t1, substeps, current=current)
        return advance
    rate, hold = plant

    def advance_fused(state, tau, t0, t1, substeps):
        hold(tau)
        return _rk4_fused(rate, state, t0, t1, substeps)
    return advance_fused


def _rk4_fused(rate, state, t0, t1, substeps):
    """:func:`rk4_plant`'s loop on a fused ``rate(t, psi, u, v, r)`` (see _paper_rate)."""
    h = (t1 - t0) / substeps
    half = 0.5 * h
    sixth = h / 6.0
    x0, x1, x2, x3, x4, x5 = state
    for k in range(substeps):
        t = t0 + k * h
        a0, a1, a2, a3, a4, a5 = rate(t, x2, x3, x4, x5)
        b0, b1, b2, b3, b4, b5 = rate(t + half, x2 + half * a2, x3 + half * a3,
                                      x4 + half * a4, x5 + half * a5)
        c0, c1, c2, c3, c4, c5 = rate(t + half, x2 + half * b2, x3 + half * b3,
                                      x4 + half * b4, x5 + half * b5)
        d0, d1, d2, d3, d4, d5 = rate(t + h, x2 + h * c2, x3 + h * c3, x4 + h * c4,
                                      x5 + h * c5)
        x0 += sixth * (a0 + 2.0 * b0 + 2.0 * c0 + d0)
        x1 += sixth * (a1 + 2.0 * b1 + 2.0 * c1 + d1)
        x2 += sixth * (a2 + 2.0 * b2 + 2.0 * c2 + d2)
        x3 += sixth * (a3 + 2.0 * b3 + 2.0 * c3 + d3)
        x4 += sixth * (a4 + 2.0 * b4 + 2.0 * c4 + d4)
        x5 += sixth * (a5 + 2.0 * b5 + 2.0 * c5 + d5)
    return x0, x1, x2, x3, x4, x5


def _rk4_in_current(model, disturbance, current, state, tau, t0, t1, substeps):
    """:func:`rk4_plant` with the current's ``nu_c`` in every stage (the same scheme)."""
    h = (t1 - t0) / substeps
    half = 0.5 * h
    sixth = h / 6.0
    f = model.derivative_values
    force = disturbance.body_force_values
    flow = current.body_velocity_values

    def rate(t, x):
        return f(x, tau, force(t, x[0:3], x[3:6]), flow(t, x[2]))

    x = tuple(state)
    for k in range(substeps):
        t = t0 + k * h
        a = rate(t, x)
        b = rate(t + half, tuple(xi + half * ai for xi, ai in zip(x, a)))
        c = rate(t + half, tuple(xi + half * bi for xi, bi in zip(x, b)))
        d = rate(t + h, tuple(xi + h * ci for xi, ci in zip(x, c)))
        x = tuple(xi + sixth * (ai + 2.0 * bi + 2.0 * ci + di)
                  for xi, ai, bi, ci, di in zip(x, a, b, c, d))
    return x


def integrate_plant(model, disturbance, state, tau, t0, t1, integrator="rk4", substeps=10,
                    rtol=1e-10, atol=1e-10, current=None):
    """
    Advance the plant from ``t0`` to ``t1`` with the command ``tau`` held.

    ``current`` is a :class:`~vessel_control.core.vessel.current.Current` or None (still
    water). Returns the state (6,) at ``t1``.
    """
    if integrator == "rk4":
        return np.array(rk4_plant(model, disturbance, tuple(np.asarray(state, float).tolist()),
                                  tuple(np.asarray(tau, float).tolist()), t0, t1, substeps,
                                  current))
    tau = np.asarray(tau, dtype=float)

    def rhs(t, x):
        nu_c = None if current is None else current.body_velocity(t, x[2])
        return model.derivative(t, x, tau, disturbance.body_force(t, x[0:3], x[3:6]), nu_c)

    if integrator == "accurate":
        from scipy.integrate import solve_ivp   # scipy costs 0.3 s to import; only here
        sol = solve_ivp(rhs, (t0, t1), state, method="DOP853", rtol=rtol, atol=atol)
        if not sol.success:
            raise RuntimeError(f"plant integration failed on [{t0}, {t1}]: {sol.message}")
        return sol.y[:, -1]
    raise ParameterError(f"integrator must be one of {INTEGRATORS}, got {integrator!r}")
