"""
A disturbance observer for controller O behind a long loop delay (no ROS).

Behind a loop delay D the surface loop's bandwidth is capped near 1 / D (docs/tuning.md),
and with it the integral term's stiffness against a slowly varying disturbance: on the
paper's ellipse at 100 Hz with 6 periods of delay the heading error after 12 s stays at
0.12 rad, the yaw disturbance 2 sin(psi) over an integral slope that the delay keeps low.
The disturbance itself is slow; what is missing is an estimate of it that does not go
through the delay-capped loop.

The observer estimates, per Earth-frame axis i, the force that the vessel feels beyond
the commands that reached it, from its measured velocity:

    d_raw = J_i (eta_dot_i(t_k) - eta_dot_i(t_k-1)) / h  -  F_i,
    d_hat += (1 - exp(-h / T_o)) (d_raw - d_hat),

with F_i the mean Earth-frame force that the commands sent at or before ``t - D`` gave
over [t_k-1, t_k) (through the actuators' lag ``actuator_lag`` when there is one), J_i the
law's ``model_inertia`` and T_o ``gains.observer_time``. The law subtracts d_hat from its
Earth-frame command: the disturbance-observer structure of Ohnishi (1987), with the
filter as its Q, or time-delay estimation (Youcef-Toumi and Ito, 1990) as T_o -> 0. The
estimate lumps what the law does not model: the environment, damping, Coriolis, and the
inertia J_true - J_i times the acceleration. That last part closes a loop of gain
|1 - J_i / J_true| < 1 for any J_i < 2 J_true, so the observer is stable on its own for
the inertias the implicit law is (``nominal_inertia`` has the same bound).

A command the vessel did not get as sent (:meth:`AdaptiveController.achieved`) leaves
the estimate as it was: otherwise the shortfall would count as a disturbance, be asked
for again, and wind up.
"""

from collections import deque
import math

from vessel_control.core.validate import positive

__all__ = ["DisturbanceObserver"]


class DisturbanceObserver:
    """
    The lumped Earth-frame disturbance d_hat (law units), from velocity and commands.

    Parameters
    ----------
    time_constant : float
        T_o (s), > 0: the estimate's first-order filter.
    inertia : tuple of 3 floats
        J_i per Earth-frame axis (the law's ``model_inertia``).
    delay : float
        The loop delay D (s), >= 0: a command sent at t acts from t + D.
    actuator_lag : float
        The actuators' first-order time constant (s), >= 0 (0: they give the command).

    """

    def __init__(self, time_constant, inertia, delay=0.0, actuator_lag=0.0):
        self.time_constant = positive("observer_time", time_constant)
        self.inertia = tuple(float(j) for j in inertia)
        self.delay = float(delay)
        self.actuator_lag = float(actuator_lag)
        self.reset()

    def reset(self):
        """Forget the estimate, the last sample and the commands."""
        self.estimate = (0.0, 0.0, 0.0)
        self._last = None                   # (stamp, Earth velocity, psi)
        self._now = 0.0                     # the last sample's stamp
        self._sent = deque()                # (stamp, body-frame command), oldest first
        self._thrust = (0.0, 0.0, 0.0)      # the actuators' output at the last sample

    def sent(self, tau):
        """Record the body-frame command ``tau`` sent at the last sample."""
        self._sent.append((self._now, tuple(tau)))

    def update(self, stamp, h, eta_dot, psi, hold=False):
        """
        Take the sample at ``stamp`` (Earth-frame ``eta_dot``, heading ``psi``).

        ``stamp`` None is ``h`` after the last sample (the law's steps without stamps).
        Returns the estimate d_hat; ``hold`` (the last command was not delivered) keeps it.
        """
        if stamp is None:
            stamp = 0.0 if self._last is None else self._last[0] + h
        self._now = stamp
        if self._last is not None and stamp > self._last[0]:
            last_stamp, last_rate, last_psi = self._last
            h = stamp - last_stamp
            x, y, n = self._impulse(last_stamp, stamp)
            # The body-frame impulse into the Earth frame at the interval's mean heading.
            mean = last_psi + 0.5 * math.remainder(psi - last_psi, 2.0 * math.pi)
            c, s = math.cos(mean), math.sin(mean)
            force = ((c * x - s * y) / h, (s * x + c * y) / h, n / h)
            if not hold:
                follow = -math.expm1(-h / self.time_constant)
                self.estimate = tuple(
                    d + follow * (j * (rate - before) / h - f - d)
                    for d, j, rate, before, f in zip(self.estimate, self.inertia, eta_dot,
                                                     last_rate, force))
        self._last = (stamp, tuple(eta_dot), psi)
        return self.estimate

    def _impulse(self, start, end):
        """Return the body-frame impulse the commands in force gave over [start, end)."""
        sent, delay, lag = self._sent, self.delay, self.actuator_lag
        while len(sent) > 1 and sent[1][0] + delay <= start:
            sent.popleft()                  # replaced before the interval opens
        total = [0.0, 0.0, 0.0]
        thrust = list(self._thrust)
        for j, (sent_at, command) in enumerate(sent):
            a = max(sent_at + delay, start)
            b = min(sent[j + 1][0] + delay if j + 1 < len(sent) else end, end)
            if b <= a:
                continue
            span = b - a
            for i in range(3):
                if lag > 0.0:               # the lag's exact response to a held command
                    decay = -math.expm1(-span / lag)
                    total[i] += span * command[i] + (thrust[i] - command[i]) * lag * decay
                    thrust[i] += (command[i] - thrust[i]) * decay
                else:
                    total[i] += span * command[i]
                    thrust[i] = command[i]
        self._thrust = tuple(thrust)
        return total
