"""
The disturbances of many trials at once: each trial's ``d_E`` at one instant, for all.

Every trial brings its own :class:`~vessel_control.core.disturbances.Disturbance` (its
scale, its seeded Gauss-Markov force). Trials whose disturbances have the same structure
(the same models, composed the same way) form a group, evaluated on arrays with one
element per trial; the arithmetic is each model's own ``body_force_values``, in the same
order, so every trial gets the floats its scalar run gets. What depends on time alone (the
paper's sines, a Gauss-Markov force's place on its grid) is computed once for the group.
"""

import math

import numpy as np

from vessel_control.core.disturbances import (CompositeDisturbance, ConstantDisturbance,
                                              Disturbance, GaussMarkovDisturbance,
                                              NoDisturbance, PaperDisturbance,
                                              ScaledDisturbance, SinusoidalDisturbance)

__all__ = ["BatchDisturbance", "disturbance_signature"]


def disturbance_signature(disturbance):
    """
    Return the structure of a disturbance as a tuple (its models, frames and grid steps).

    Raises
    ------
    TypeError
        For a model the batch cannot evaluate (a subclass of its own, say): such a trial
        takes the scalar path.

    """
    kind = type(disturbance)
    if kind in (NoDisturbance, Disturbance):
        return ("none",)
    if kind is PaperDisturbance:
        return ("paper",)
    if kind is ConstantDisturbance:
        return ("constant", disturbance.frame)
    if kind is SinusoidalDisturbance:
        return ("sinusoidal", disturbance.frame)
    if kind is GaussMarkovDisturbance:
        return ("gauss_markov", disturbance.frame, disturbance.dt)
    if kind is ScaledDisturbance:
        return ("scaled", disturbance_signature(disturbance.part))
    if kind is CompositeDisturbance:
        return ("sum",) + tuple(disturbance_signature(p) for p in disturbance.parts)
    raise TypeError(f"a disturbance of type {kind.__name__}")


def _to_body(frame, f, c, s):
    """``R^T(psi) f`` (3, n) for an Earth-frame force, else ``f``: ``rotation(psi).T @ f``."""
    if frame != "earth":
        return f
    out = np.empty_like(f)
    np.multiply(c, f[0], out=out[0])
    out[0] += s * f[1]                  # c fx + s fy
    np.multiply(c, f[1], out=out[1])
    out[1] -= s * f[0]                  # -s fx + c fy
    out[2] = f[2]
    return out


class _Zero:
    def __init__(self, objects):
        self.n = len(objects)

    def take(self, keep):
        self.n = int(np.count_nonzero(keep))

    def value(self, t, c, s):
        return np.zeros((3, self.n))


class _Paper:
    _WEIGHTS = np.array([[0.5], [0.5], [2.0]])

    def __init__(self, objects):
        self.k = np.array([o.scale for o in objects], dtype=float)
        self.unit = bool(np.all(self.k == 1.0))        # 1.0 * f is f: skipped

    def take(self, keep):
        self.k = self.k[keep]
        self.unit = bool(np.all(self.k == 1.0))

    def value(self, t, c, s):
        # PaperDisturbance.body_force_values on arrays of psi's cosine and sine:
        # (1 + 0.2 sin 0.1t) + 0.5 c, 0.25 cos 0.2t + 0.5 s, sin 0.1t cos 0.2t + 2 s.
        s1, c2 = math.sin(0.1 * t), math.cos(0.2 * t)
        f = np.array((c, s, s))
        f *= self._WEIGHTS
        f += np.array(((1.0 + 0.2 * s1,), (0.25 * c2,), (s1 * c2,)))
        if not self.unit:
            f *= self.k
        return _to_body("earth", f, c, s)


class _Constant:
    def __init__(self, objects, frame):
        self.frame = frame
        self.v = np.array([o.value for o in objects], dtype=float).T.copy()    # (3, n)

    def take(self, keep):
        self.v = self.v[:, keep]

    def value(self, t, c, s):
        return _to_body(self.frame, self.v, c, s)


class _Sinusoidal:
    """Sums of sinusoids: each distinct object evaluated once per instant (time only)."""

    def __init__(self, objects, frame):
        self.frame = frame
        self.objects, self.which = [], []
        seen = {}
        for o in objects:
            if id(o) not in seen:
                seen[id(o)] = len(self.objects)
                self.objects.append(o)
            self.which.append(seen[id(o)])
        self.which = np.array(self.which, dtype=int)

    def take(self, keep):
        self.which = self.which[keep]

    def value(self, t, c, s):
        table = np.array([o.force(t, None, None) for o in self.objects]).T      # (3, m)
        return _to_body(self.frame, table[:, self.which], c, s)


class _GaussMarkov:
    """Each trial's seeded force drawn ahead on its grid, read as the model reads it."""

    def __init__(self, objects, frame, dt, horizon):
        self.frame, self.dt = frame, dt
        count = int(math.ceil(horizon / dt)) + 3
        for o in objects:
            o.reset()
        self.table = np.array([[o._value_at_index(i) for o in objects]
                               for i in range(count)]).transpose(0, 2, 1).copy()  # (K, 3, n)
        self.mean = np.array([o.mean for o in objects], dtype=float).T.copy()

    def take(self, keep):
        self.table, self.mean = self.table[:, :, keep], self.mean[:, keep]

    def value(self, t, c, s):
        position = max(0.0, t / self.dt)
        nearest = round(position)
        if abs(position - nearest) <= 1e-9 * max(1.0, position):
            v = self.mean + self.table[nearest]
        else:
            index = int(math.floor(position))
            weight = position - index
            v = self.mean + (1.0 - weight) * self.table[index] + weight * self.table[index + 1]
        return _to_body(self.frame, v, c, s)


class _Scaled:
    def __init__(self, part, objects):
        self.part = part
        self.k = np.array([o.scale for o in objects], dtype=float)

    def take(self, keep):
        self.part.take(keep)
        self.k = self.k[keep]

    def value(self, t, c, s):
        return self.k * self.part.value(t, c, s)


class _Sum:
    def __init__(self, parts):
        self.parts = parts

    def take(self, keep):
        for part in self.parts:
            part.take(keep)

    def value(self, t, c, s):
        total = 0.0                        # CompositeDisturbance's order: 0 + p1 + p2 ...
        for part in self.parts:
            total = total + part.value(t, c, s)
        return total


def _build(signature, objects, horizon):
    kind = signature[0]
    if kind == "none":
        return _Zero(objects)
    if kind == "paper":
        return _Paper(objects)
    if kind == "constant":
        return _Constant(objects, signature[1])
    if kind == "sinusoidal":
        return _Sinusoidal(objects, signature[1])
    if kind == "gauss_markov":
        return _GaussMarkov(objects, signature[1], signature[2], horizon)
    if kind == "scaled":
        return _Scaled(_build(signature[1], [o.part for o in objects], horizon), objects)
    return _Sum([_build(sub, [o.parts[i] for o in objects], horizon)
                 for i, sub in enumerate(signature[1:])])


class BatchDisturbance:
    """
    The body-frame ``d_E`` of n trials, each from its own disturbance object.

    Parameters
    ----------
    objects : sequence of Disturbance
        One per trial (reset here).
    horizon : float
        The last instant (s) any trial is integrated to: how far ahead seeded forces are
        drawn.

    """

    def __init__(self, objects, horizon):
        for o in objects:
            o.reset()
        signatures = [disturbance_signature(o) for o in objects]
        self.groups = []                       # (evaluator, indices or None for all)
        for signature in dict.fromkeys(signatures):
            index = np.array([i for i, g in enumerate(signatures) if g == signature])
            evaluator = _build(signature, [objects[i] for i in index], horizon)
            self.groups.append([evaluator, None if len(index) == len(objects) else index])
        self.n = len(objects)

    def take(self, keep):
        """Keep the trials where ``keep`` (bool, n) is true."""
        position = np.cumsum(keep) - 1
        groups = []
        for evaluator, index in self.groups:
            local = keep if index is None else keep[index]
            if not local.any():
                continue
            evaluator.take(local)
            groups.append([evaluator, None if index is None else position[index[local]]])
        self.groups = groups
        self.n = int(np.count_nonzero(keep))
        if len(self.groups) == 1:
            self.groups[0][1] = None

    def body(self, t, c, s):
        """Return ``d_E`` at ``t`` for yaw cosines ``c`` and sines ``s`` (n,): (3, n)."""
        if len(self.groups) == 1:
            return self.groups[0][0].value(t, c, s)
        out = np.empty((3, self.n))
        for evaluator, index in self.groups:
            out[:, index] = evaluator.value(t, c[index], s[index])
        return out
