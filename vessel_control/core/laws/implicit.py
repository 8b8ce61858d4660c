"""
The implicit (backward-Euler) step of the switching and proportional terms of (22).

Solves ``s_+ + A (phi(s_+) + G Sign(s_+)) = s_k`` for ``s_+`` (``A = diag(h / m_i)``,
``G = sum_i K_i theta^i``, ``Sign`` the set-valued vector sign), the discrete form of the
law that :mod:`vessel_control.core.laws.adaptive` uses; after Acary & Brogliato (2010) and
Huber, Acary & Brogliato (2016). The operator is maximal monotone, so ``s_+`` is unique.
"""

import math

import numpy as np

__all__ = ["implicit_surface", "implicit_surface_linear"]


def implicit_surface_linear(s0, s1, s2, a, c, gain):
    """
    :func:`implicit_surface` for rho = 1 and the power law, on floats.

    ``a`` (the diagonal of A = h / m) and ``c = 1 + a k_p`` (``k_p`` one value or one per
    axis) are per-axis tuples; returns
    ``s_+`` as three floats. Given ``r = ||s_+||`` each axis has the closed form
    ``x_i = s_i r / (c_i r + b_i)`` with ``b_i = a_i G``, so only ``r`` is solved for.
    """
    a0, a1, a2 = a
    w0, w1, w2 = s0 / a0, s1 / a1, s2 / a2
    if w0 * w0 + w1 * w1 + w2 * w2 <= gain * gain:
        return 0.0, 0.0, 0.0
    c0, c1, c2 = c
    if gain == 0.0:
        return s0 / c0, s1 / c1, s2 / c2
    b0, b1, b2 = a0 * gain, a1 * gain, a2 * gain
    # Newton on h(r) = sum (s_i / (c_i r + b_i))^2 - 1, convex and decreasing: from r = 0
    # it converges monotonically to r = ||s_+||.
    r = 0.0
    for _ in range(60):
        m0, m1, m2 = c0 * r + b0, c1 * r + b1, c2 * r + b2
        q0, q1, q2 = s0 / m0, s1 / m1, s2 / m2
        value = q0 * q0 + q1 * q1 + q2 * q2 - 1.0
        slope = -2.0 * (q0 * q0 * c0 / m0 + q1 * q1 * c1 / m1 + q2 * q2 * c2 / m2)
        step = -value / slope
        r += step
        if step <= 1e-15 * r:
            break
    return s0 * r / (c0 * r + b0), s1 * r / (c1 * r + b1), s2 * r / (c2 * r + b2)


def _illinois(func, low, high, f_low, f_high, tol=1e-14, max_iter=100):
    """Root of a monotone ``func`` bracketed by [low, high] (regula falsi, Illinois)."""
    side = 0
    x = low
    for _ in range(max_iter):
        x = (low * f_high - high * f_low) / (f_high - f_low)
        fx = func(x)
        if abs(fx) <= tol or (high - low) <= tol * max(1.0, abs(x)):
            break
        if (fx > 0.0) == (f_high > 0.0):
            high, f_high = x, fx
            if side == -1:
                f_low *= 0.5
            side = -1
        else:
            low, f_low = x, fx
            if side == 1:
                f_high *= 0.5
            side = 1
    return x


def implicit_surface(s, a, k_p, gain, rho=1.0, proportional="power"):
    """
    Solve the backward-Euler step ``s_+ + A (phi(s_+) + G Sign(s_+)) = s`` for ``s_+``.

    Parameters
    ----------
    s : ndarray, shape (3,)
        Sliding surface measured at this sample.
    a : ndarray, shape (3,)
        Diagonal of A = h / m (s/kg per axis).
    k_p : float or ndarray, shape (3,)
        Proportional gain, one for the three axes or one per axis.
    gain : float
        Switching gain ``G = sum K_i theta^i`` (>= 0), one for all axes: ``Sign`` is the
        vector sign, so the axes are coupled through ``||s_+||``.
    rho, proportional
        ``phi(x) = k_p [x]^rho`` ("power") or ``k_p sigma[x]`` ("saturated").

    Returns
    -------
    ndarray, shape (3,)
        ``s_+``; the operator is maximal monotone, so the solution is unique.

    """
    k_p = np.broadcast_to(np.asarray(k_p, dtype=float), (3,))
    scaled_norm = math.sqrt(float(np.sum((s / a) ** 2)))
    if scaled_norm <= gain:
        return np.zeros(3)    # s_+ = 0, Sign(0) selects A^-1 s / G, inside the unit ball

    if proportional == "power" and rho == 1.0:
        c = 1.0 + a * k_p
        return np.array(implicit_surface_linear(float(s[0]), float(s[1]), float(s[2]),
                                                tuple(a.tolist()), tuple(c.tolist()), gain))

    def component(si, ai, kpi, r):
        # x (1 + ai G / r) + ai phi(x) = si, monotone in x, sign(x) = sign(si).
        target = abs(si)
        slope = 1.0 + ai * gain / r
        if proportional == "saturated":
            knee = slope + ai * kpi
            x = target / knee if target <= knee else (target - ai * kpi) / slope
        else:
            def f(x):
                return slope * x + ai * kpi * x ** rho - target
            x = _illinois(f, 0.0, target / slope, -target, f(target / slope))
        return math.copysign(x, si)

    def residual(r):
        x = [component(s[i], a[i], k_p[i], r) for i in range(3)]
        return math.sqrt(sum(v * v for v in x)) / r - 1.0

    upper = float(np.linalg.norm(s))
    r_high = upper
    f_high = residual(r_high)
    if f_high >= 0.0:
        r = r_high
    else:
        # residual -> ||A^-1 s|| / G - 1 > 0 as r -> 0+
        r_low = upper * 1e-12
        r = _illinois(residual, r_low, r_high, residual(r_low), f_high)
    return np.array([component(s[i], a[i], k_p[i], r) for i in range(3)])
