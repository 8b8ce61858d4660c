"""
The first-order low-pass G(s) = 1 / (T s + 1) of the paper's control-effort plots.

The paper plots the control effort through it (Figures 4 and 7), and
:func:`~vessel_control.core.loop.sampled.simulate_sampled` can put it in the loop
(``command_filter``).
"""

import math

import numpy as np

from vessel_control.core.validate import as_vector, positive

__all__ = ["LowPassFilter", "filter_signal"]


class LowPassFilter:
    """
    ``G(s) = 1 / (T s + 1)`` per axis, discretised exactly for a zero-order-held input.

    ``y+ = a y + (1 - a) u`` with ``a = exp(-h / T)`` over a step of length ``h``.

    Parameters
    ----------
    time_constant : float
        T (s), > 0.
    dt : float
        Default step h (s), > 0; :meth:`advance` may be given another.
    initial : array_like, shape (3,)
        Output before the first step.

    """

    def __init__(self, time_constant=1.0, dt=0.01, initial=(0.0, 0.0, 0.0)):
        self.time_constant = positive("time_constant", time_constant)
        self.dt = positive("dt", dt)
        self._a = math.exp(-self.dt / self.time_constant)
        self._initial = as_vector("initial", initial)
        self.value = self._initial.copy()

    def reset(self):
        """Back to the initial output."""
        self.value = self._initial.copy()

    def advance(self, u, dt=None):
        """Hold ``u`` (3,) for ``dt`` (default: the filter's ``dt``); return the output."""
        a = self._a if dt is None else math.exp(-dt / self.time_constant)
        self.value = a * self.value + (1.0 - a) * np.asarray(u, dtype=float)
        return self.value.copy()

    __call__ = advance


def filter_signal(times, values, time_constant=1.0):
    """
    Pass a sampled signal (N, 3) through G(s), each value held until the next sample.

    Returns the output at each sample instant (N, 3), starting from 0; the samples may
    be irregular.
    """
    times = np.asarray(times, dtype=float)
    values = np.asarray(values, dtype=float)
    out = np.zeros_like(values)
    if len(times) == 0:
        return out
    lag = LowPassFilter(time_constant, initial=np.zeros(values.shape[1]))
    for k in range(1, len(times)):
        out[k] = lag.advance(values[k - 1], times[k] - times[k - 1])
    return out
