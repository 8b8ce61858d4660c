"""
Disturbance models: the unknown ``d_E`` of (1).

A disturbance is an object with ``body_force(t, eta, nu) -> d`` returning the
body-frame force/moment (3,) that enters (1). Models defined in the Earth frame
(the paper's delta of Section 4) rotate themselves, ``d_E = R^T(psi) delta``.
Disturbances compose with ``+``.

Stateful models (the Gauss-Markov force) evolve on a fixed grid of ``dt`` and
hold their value in between, so that a variable-step integrator sees a
deterministic, piecewise-constant signal independent of its step choice.
"""

import math

import numpy as np

from vessel_control.core.errors import ParameterError
from vessel_control.core.validate import as_vector, positive, scalar
from vessel_control.core.vessel.model import rotation

FRAMES = ("earth", "body")


def _check_frame(frame):
    if frame not in FRAMES:
        raise ParameterError(f"frame must be one of {FRAMES}, got {frame!r}")
    return frame


class Disturbance:
    """Base class: zero disturbance; subclasses override :meth:`force`."""

    frame = "body"

    def force(self, t, eta, nu):
        """Return the force in this model's own ``frame``, shape (3,)."""
        return np.zeros(3)

    def body_force(self, t, eta, nu):
        """Return the body-frame disturbance ``d_E`` entering (1), shape (3,)."""
        value = self.force(t, eta, nu)
        if self.frame == "earth":
            return rotation(eta[2]).T @ value
        return value

    def body_force_values(self, t, eta, nu):
        """:meth:`body_force` as a tuple of three floats (the simulator's fast path)."""
        return tuple(self.body_force(t, eta, nu).tolist())

    def earth_force(self, t, eta, nu):
        """Return the same disturbance expressed in the Earth frame (``delta = R d_E``)."""
        value = self.force(t, eta, nu)
        if self.frame == "body":
            return rotation(eta[2]) @ value
        return value

    def reset(self):
        """Return a stateful model to its initial state (no-op by default)."""

    def __add__(self, other):
        return CompositeDisturbance([self, other])


class NoDisturbance(Disturbance):
    """d_E = 0."""

    def body_force_values(self, t, eta, nu):
        return 0.0, 0.0, 0.0


class PaperDisturbance(Disturbance):
    """
    The Earth-frame delta(t, psi) of the paper's Section 4.

    ``delta = [1 + 0.2 sin(0.1t) + cos(psi)/2, 0.25 cos(0.2t) + sin(psi)/2,
    sin(0.1t) cos(0.2t) + 2 sin(psi)]`` (our reading of "cos psi 2" as cos(psi)/2),
    scaled by ``scale``.
    """

    frame = "earth"

    def __init__(self, scale=1.0):
        self.scale = scalar("scale", scale)

    def force(self, t, eta, nu):
        return np.array(self._earth_values(t, float(eta[2])))

    def _earth_values(self, t, psi):
        c, s = math.cos(psi), math.sin(psi)
        k = self.scale
        return (k * (1.0 + 0.2 * math.sin(0.1 * t) + 0.5 * c),
                k * (0.25 * math.cos(0.2 * t) + 0.5 * s),
                k * (math.sin(0.1 * t) * math.cos(0.2 * t) + 2.0 * s))

    def body_force_values(self, t, eta, nu):
        psi = float(eta[2])
        fx, fy, fn = self._earth_values(t, psi)
        c, s = math.cos(psi), math.sin(psi)
        return c * fx + s * fy, -s * fx + c * fy, fn          # R^T(psi) delta


class ConstantDisturbance(Disturbance):
    """A constant force/moment ``value`` (3,) in ``frame`` ('earth' or 'body')."""

    def __init__(self, value, frame="earth"):
        self.value = as_vector("value", value)
        self.frame = _check_frame(frame)

    def force(self, t, eta, nu):
        return self.value.copy()


class SinusoidalDisturbance(Disturbance):
    """
    Sum of sinusoids ``sum_k a_k sin(w_k t + phi_k)`` per axis, in ``frame``.

    Parameters
    ----------
    amplitudes, frequencies, phases : array_like, shape (K, 3)
        Amplitude (N or N m), angular frequency (rad/s) and phase (rad) of each
        of the K components on each axis. ``phases`` defaults to zero.

    """

    def __init__(self, amplitudes, frequencies, phases=None, frame="earth"):
        self.amplitudes = self._table("amplitudes", amplitudes)
        self.frequencies = self._table("frequencies", frequencies)
        if self.frequencies.shape != self.amplitudes.shape:
            raise ParameterError(
                f"frequencies must have the shape of amplitudes {self.amplitudes.shape}, "
                f"got {self.frequencies.shape}")
        if np.any(self.frequencies < 0.0):
            raise ParameterError("frequencies must be >= 0")
        self.phases = (np.zeros_like(self.amplitudes) if phases is None
                       else self._table("phases", phases))
        if self.phases.shape != self.amplitudes.shape:
            raise ParameterError(
                f"phases must have the shape of amplitudes {self.amplitudes.shape}, "
                f"got {self.phases.shape}")
        self.frame = _check_frame(frame)

    @staticmethod
    def _table(name, value):
        try:
            array = np.atleast_2d(np.asarray(value, dtype=float))
        except (TypeError, ValueError) as exc:
            raise ParameterError(f"{name} must be numeric, got {value!r}") from exc
        if array.ndim != 2 or array.shape[1] != 3:
            raise ParameterError(f"{name} must have shape (K, 3), got {array.shape}")
        if not np.all(np.isfinite(array)):
            raise ParameterError(f"{name} must be finite")
        return array

    def force(self, t, eta, nu):
        return np.sum(self.amplitudes * np.sin(self.frequencies * t + self.phases), axis=0)


class GaussMarkovDisturbance(Disturbance):
    """
    First-order Gauss-Markov force, seeded: ``b_dot = -b / T + w``.

    Discretised exactly on a grid of ``dt``:
    ``b[k+1] = a b[k] + sigma sqrt(1 - a^2) n[k]``, ``a = exp(-dt / T)``, so that
    ``sigma`` (3,) is the stationary standard deviation per axis and ``T`` the
    correlation time (s). Between grid points the force is interpolated linearly,
    so it is continuous and an integrator's stages never straddle a jump.
    """

    def __init__(self, sigma, time_constant, dt=0.01, seed=0, frame="earth", mean=(0.0, 0.0, 0.0)):
        self.sigma = as_vector("sigma", sigma)
        if np.any(self.sigma < 0.0):
            raise ParameterError(f"sigma must be >= 0, got {self.sigma.tolist()}")
        self.time_constant = positive("time_constant", time_constant)
        self.dt = positive("dt", dt)
        self.seed = int(seed)
        self.mean = as_vector("mean", mean)
        self.frame = _check_frame(frame)
        self._a = math.exp(-self.dt / self.time_constant)
        self.reset()

    def reset(self):
        self._rng = np.random.default_rng(self.seed)
        # Start in the stationary distribution so no transient is injected at t = 0.
        self._values = [self.sigma * self._rng.standard_normal(3)]

    def _value_at_index(self, index):
        gain = math.sqrt(1.0 - self._a * self._a)
        while len(self._values) <= index:
            noise = self._rng.standard_normal(3)
            self._values.append(self._a * self._values[-1] + self.sigma * gain * noise)
        return self._values[index]

    def force(self, t, eta, nu):
        position = max(0.0, t / self.dt)
        nearest = round(position)
        if abs(position - nearest) <= 1e-9 * max(1.0, position):
            return self.mean + self._value_at_index(nearest)   # on the grid (k dt)
        index = int(math.floor(position))
        weight = position - index
        low = self._value_at_index(index)
        return self.mean + (1.0 - weight) * low + weight * self._value_at_index(index + 1)


class ScaledDisturbance(Disturbance):
    """``scale`` times another disturbance, in that one's frame."""

    def __init__(self, part, scale):
        if not isinstance(part, Disturbance):
            raise ParameterError(f"part must be a Disturbance, got {part!r}")
        self.part, self.scale = part, scalar("scale", scale)
        self.frame = "body"

    def body_force(self, t, eta, nu):
        return self.scale * self.part.body_force(t, eta, nu)

    def body_force_values(self, t, eta, nu):
        k = self.scale
        fx, fy, fn = self.part.body_force_values(t, eta, nu)
        return k * fx, k * fy, k * fn

    def force(self, t, eta, nu):
        return self.body_force(t, eta, nu)

    def reset(self):
        self.part.reset()


class CompositeDisturbance(Disturbance):
    """The sum of several disturbances, each in its own frame."""

    def __init__(self, parts):
        flat = []
        for part in parts:
            if not isinstance(part, Disturbance):
                raise ParameterError(f"disturbance parts must be Disturbance objects, "
                                     f"got {part!r}")
            flat.extend(part.parts if isinstance(part, CompositeDisturbance) else [part])
        self.parts = flat

    def body_force(self, t, eta, nu):
        total = np.zeros(3)
        for part in self.parts:
            total += part.body_force(t, eta, nu)
        return total

    def body_force_values(self, t, eta, nu):
        fx = fy = fn = 0.0
        for part in self.parts:
            px, py, pn = part.body_force_values(t, eta, nu)
            fx, fy, fn = fx + px, fy + py, fn + pn
        return fx, fy, fn

    def earth_force(self, t, eta, nu):
        return rotation(eta[2]) @ self.body_force(t, eta, nu)

    def force(self, t, eta, nu):
        return self.body_force(t, eta, nu)

    def reset(self):
        for part in self.parts:
            part.reset()


__all__ = [
    "Disturbance", "NoDisturbance", "PaperDisturbance", "ConstantDisturbance",
    "SinusoidalDisturbance", "GaussMarkovDisturbance", "CompositeDisturbance", "FRAMES",
    "ScaledDisturbance",
]
