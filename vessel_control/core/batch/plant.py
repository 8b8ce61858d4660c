"""
The plants of many trials at once: their states as one (6, n) array, advanced by RK4.

Each trial keeps its own M and D (and, on :class:`~vessel_control.core.vessel.model.
FossenModel`, its Coriolis and quadratic damping), held as arrays with one element per
trial. The right-hand side and the RK4 stages are those of
:meth:`VesselModel.derivative_values` and :func:`~vessel_control.core.vessel.integration.
rk4_plant`, operation for operation, so each trial's state is the float its scalar run
has. A batch shares one model kind (linear or Fossen's), one current and one time grid.
"""

import numpy as np

from vessel_control.core.vessel.model import FossenModel

try:                                     # einsum without its Python dispatcher (2 us a call)
    from numpy._core._multiarray_umath import c_einsum as _einsum
except ImportError:                      # pragma: no cover - another numpy's layout
    _einsum = np.einsum

__all__ = ["BatchCurrent", "BatchPlant", "current_signature"]


def current_signature(current):
    """Return what makes two currents the same (None for still water)."""
    if current is None:
        return None
    return ("current", current.speed, current.direction, current.sigma,
            current.time_constant, current.dt, current.seed, current.changes)


class BatchCurrent:
    """One current shared by the trials of a batch: ``nu_c`` for each yaw."""

    def __init__(self, current):
        self.current = current
        current.reset()

    def body(self, t, c, s):
        """Return ``(u_c, v_c)`` (n,) at ``t`` for the yaw cosines and sines (no yaw part)."""
        cur = self.current
        speed = cur.speed_at(t)
        east_x, east_y = speed * cur._cos, speed * cur._sin
        return c * east_x + s * east_y, -s * east_x + c * east_y


def _rows(matrices):
    """(3, 3, n) from n matrices (3, 3)."""
    return np.ascontiguousarray(np.array(matrices, dtype=float).transpose(1, 2, 0))


class BatchPlant:
    """
    The models of n trials and their right-hand side on a (6, n) state.

    Parameters
    ----------
    models : sequence of VesselModel or FossenModel
        One per trial, all of one kind.
    current : Current, optional
        The one current of the batch; None for still water.

    """

    def __init__(self, models, current=None):
        self.fossen = isinstance(models[0], FossenModel)
        self.m_inv = _rows([m._base._M_inv if self.fossen else m._M_inv for m in models])
        self.d = _rows([m.D for m in models])
        self.current = None if current is None else BatchCurrent(current)
        if self.fossen:
            self.m = _rows([m.M for m in models])
            self.coriolis = np.array([m.coriolis for m in models])
            self.q = np.array([m._q for m in models], dtype=float).T.copy()     # (9, n)

    def take(self, keep):
        """Keep the trials where ``keep`` (bool, n) is true."""
        self.m_inv, self.d = self.m_inv[:, :, keep], self.d[:, :, keep]
        if self.fossen:
            self.m, self.coriolis, self.q = self.m[:, :, keep], self.coriolis[keep], \
                self.q[:, keep]

    def _extra(self, tau, d, u, v, r, nu_c):
        """``tau + d`` with Fossen's extra forces moved to the right-hand side, (3, n)."""
        m, cor = self.m, self.coriolis
        xuu, yvv, yrv, yvr, yrr, nvv, nrv, nvr, nrr = self.q
        if nu_c is None:
            ur, vr, rr = u, v, r
        else:
            ur, vr, rr = u - nu_c[0], v - nu_c[1], r - 0.0
        p_u = cor * m[0, 0] * ur
        p_v = cor * (m[1, 0] * ur + m[1, 1] * vr + m[1, 2] * rr)
        au, av, ar = np.abs(ur), np.abs(vr), np.abs(rr)
        out = np.empty((3, len(u)))
        out[0] = tau[0] + d[0] + rr * p_v + xuu * au * ur
        out[1] = (tau[1] + d[1] - rr * p_u + (yvv * av + yrv * ar) * vr
                  + (yvr * av + yrr * ar) * rr)
        out[2] = (tau[2] + d[2] - (ur * p_v - vr * p_u) + (nvv * av + nrv * ar) * vr
                  + (nvr * av + nrr * ar) * rr)
        if nu_c is not None:                 # the current's Coriolis, c M nu_c_dot
            a_u, a_v = cor * r * nu_c[1], -cor * r * nu_c[0]
            out += m[:, 0] * a_u + m[:, 1] * a_v
        return out

    def rates(self, t, x, tau, disturbance):
        """Return ``x_dot`` (6, n) at ``t`` for states ``x`` (6, n) and commands ``tau``."""
        psi, u, v, r = x[2], x[3], x[4], x[5]
        c, s = np.cos(psi), np.sin(psi)
        d = disturbance.body(t, c, s)
        if self.current is None:
            nu_c, nu_r = None, x[3:6]
        else:
            nu_c = self.current.body(t, c, s)
            nu_r = x[3:6].copy()
            nu_r[0] -= nu_c[0]
            nu_r[1] -= nu_c[1]                  # r - 0: the current has no yaw rate
        force = self._extra(tau, d, u, v, r, nu_c) if self.fossen else tau + d
        # D (nu - nu_c) and M^-1 force row by row, each sum in the order j = 0, 1, 2.
        force -= _einsum("ijn,jn->in", self.d, nu_r)
        out = np.empty_like(x)
        np.multiply(c, u, out=out[0])
        out[0] -= s * v
        np.multiply(s, u, out=out[1])
        out[1] += c * v
        out[2] = r
        _einsum("ijn,jn->in", self.m_inv, force, out=out[3:6])
        return out

    def advance(self, x, tau, t0, t1, substeps, disturbance):
        """RK4 from ``t0`` to ``t1`` in ``substeps`` steps, ``tau`` (3, n) held: (6, n)."""
        h = (t1 - t0) / substeps
        half = 0.5 * h
        sixth = h / 6.0
        f = self.rates
        for k in range(substeps):
            t = t0 + k * h
            a = f(t, x, tau, disturbance)
            y = half * a
            y += x
            b = f(t + half, y, tau, disturbance)
            np.multiply(half, b, out=y)
            y += x
            c = f(t + half, y, tau, disturbance)
            np.multiply(h, c, out=y)
            y += x
            d = f(t + h, y, tau, disturbance)
            # x + h/6 (a + 2 b + 2 c + d), in that order
            np.multiply(2.0, b, out=y)
            y += a
            c *= 2.0
            y += c
            y += d
            y *= sixth
            x = x + y
        return x
