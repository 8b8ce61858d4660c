"""
The actuators' first-order lag, compensated by a lead on the command (no ROS).

Thrusters answer a command with a lag: a propeller's shaft speed follows its command
with a time constant T_a (0.1-3 s on a supply vessel), and the thrust with it. Inside
the loop that lag costs phase at the crossover: designed around it, the loop's
bandwidth, and so its stiffness against a slowly varying disturbance, falls with 1/T_a
(the paper's ellipse at 100 Hz behind a 0.5 s lag: 2.4 m after 20 s). The lead

    C(p) = (1 + T_a p) / (1 + T_r p),      0 < T_r <= T_a

cancels the lag's pole and puts a faster one, T_r, in its place: the actuator then
answers the law's command as a first-order lag of T_r. Its price is a high-frequency
gain T_a / T_r, bounded by the actuators' limits (the command is clipped after it).

Discretised exactly for a command held over each period h. With a = 1 - exp(-h / T_r)
and b = 1 - exp(-h / T_a), the lead's state x (the command through the faster lag) and
its output are

    x_+ = x + a (tau - x),     out = x + (a / b) (tau - x):

the actuators' lag, given ``out`` held over the period, moves its thrust f by
b (out - f) = a (tau - f) while f = x, which is the faster lag's step. So at every sample
the thrust is the law's command through the lag T_r exactly (a / b tends to T_a / T_r as
h -> 0). ``out`` is ``tau`` in steady state. The state starts at the first command it is
given, so the first output equals it (no jump at a start or a bumpless restart).
"""

import math

from vessel_control.core.errors import ParameterError
from vessel_control.core.validate import positive

__all__ = ["LagCompensator"]


class LagCompensator:
    """
    The lead ``(1 + T_a p) / (1 + T_r p)`` on a body-frame command, per axis.

    Parameters
    ----------
    actuator_lag : float
        The actuators' time constant T_a (s), > 0.
    compensated_lag : float
        The lag T_r (s) the actuators show through the lead, in (0, T_a].
    dt : float
        The control period h (s), > 0.

    """

    def __init__(self, actuator_lag, compensated_lag, dt):
        self.actuator_lag = positive("actuator_lag", actuator_lag)
        self.compensated_lag = positive("compensated_lag", compensated_lag)
        if self.compensated_lag > self.actuator_lag:
            raise ParameterError(f"compensated_lag must not exceed actuator_lag "
                                 f"({self.actuator_lag:g} s), got {self.compensated_lag:g}")
        self.dt = positive("dt", dt)
        self._follow = -math.expm1(-self.dt / self.compensated_lag)       # a
        self._gain = self._follow / -math.expm1(-self.dt / self.actuator_lag)  # a / b
        self.reset()

    def reset(self):
        """Forget the commands: the next one is passed as it is and starts the state."""
        self._state = None

    def __call__(self, x, y, n):
        """Return the command ``(X, Y, N)`` after the lead, and advance its state."""
        if self._state is None:
            self._state = (x, y, n)
        s0, s1, s2 = self._state
        k, f = self._gain, self._follow
        out = (s0 + k * (x - s0), s1 + k * (y - s1), s2 + k * (n - s2))
        self._state = (s0 + f * (x - s0), s1 + f * (y - s1), s2 + f * (n - s2))
        return out
