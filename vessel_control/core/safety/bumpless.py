"""
A bumpless start: a controller that joins a running vessel continues from what it gets.

A controller started again after its predecessor died finds the vessel moving and, for a
while after, still holding the predecessor's last command (until the vessel's own command
timeout zeroes it). Its law's first command, from z = 0 and K_hat(0), would jump from that.
:class:`StartRule` says when a start joins a running vessel and what command the vessel is
getting then; :class:`Blend` carries the difference between that command and the law's
first one, and fades it out linearly. The adaptive law itself starts from the z that
makes its first command that one as far as it can
(:meth:`~vessel_control.core.laws.adaptive.AdaptiveController.start_from`, which inverts
(22)), so that the blend only carries what its integral term cannot. No ROS; stamps are
integer nanoseconds.
"""

from dataclasses import dataclass

import numpy as np

from vessel_control.core.errors import ParameterError
from vessel_control.core.validate import NON_NEGATIVE, POSITIVE_OR_INF, scalar

__all__ = ["Blend", "INITIAL_COMMANDS", "StartRule", "actuator_limits", "start_law"]

#: Where the first command of a controller that joins a running vessel starts: from the
#: command the vessel is getting (bumpless), or the law's own (from z = 0, K_hat(0)).
INITIAL_COMMANDS = ("last_command", "law")


@dataclass(frozen=True)
class StartRule:
    """
    When a start joins a running vessel, and the command the vessel is getting then.

    ``initial_command``: one of :data:`INITIAL_COMMANDS`. ``blend_time`` (s): how long
    the difference from the law's own command takes to fade out (0: at once, the first
    command only). ``command_age`` (s): a command heard at most this long before the
    first step is what the vessel still gets; older, its command timeout has zeroed the
    thrust (the plant's ``command_timeout``). ``moving_speed``: the vessel counts as
    moving, in realtime, when the norm of its body velocity [u (m/s), v (m/s), r (rad/s)]
    exceeds this (``inf``: never); in lockstep only a command heard counts, so that a
    simulation's fresh start is the offline run's.
    """

    initial_command: str = "last_command"
    blend_time: float = 1.0
    command_age: float = 0.5
    moving_speed: float = 0.05

    def __post_init__(self):
        if self.initial_command not in INITIAL_COMMANDS:
            raise ParameterError(f"initial_command must be one of {INITIAL_COMMANDS}, got "
                                 f"{self.initial_command!r}")
        object.__setattr__(self, "blend_time", scalar("blend_time", self.blend_time,
                                                      NON_NEGATIVE))
        object.__setattr__(self, "command_age", scalar("command_age", self.command_age,
                                                       NON_NEGATIVE))
        object.__setattr__(self, "moving_speed", scalar("moving_speed", self.moving_speed,
                                                        POSITIVE_OR_INF))

    def initial(self, stamp, nu, heard, lockstep):
        """
        Return ``(tau, why)``, the command the vessel is getting at ``stamp``, or None.

        None means a fresh start: the law's own first command. ``nu`` is the body
        velocity of the first odometry, ``heard`` ``(stamp, tau)`` of the last command
        heard from another commander (stamps in ns, ``tau`` body-frame [X, Y, N]) or None.
        A start joins a running vessel when a command was heard within ``command_age``
        (the vessel gets it still) or, in realtime, when the vessel moves (its thrust
        zeroed by then: zero); a vessel at rest whose thrust is zero starts fresh.
        """
        if self.initial_command == "law":
            return None
        if heard is not None:
            heard_ns, tau = heard
            age = (stamp - heard_ns) * 1e-9
            if age <= self.command_age:
                return (np.array(tau, dtype=float),
                        f"the last command on cmd_wrench, {age:.3f} s old")
        speed = float(np.linalg.norm(nu))
        if not lockstep and speed > self.moving_speed:
            if heard is None:
                return (np.zeros(3), f"zero thrust: no command heard and the vessel moving "
                                     f"(|nu| = {speed:.3f} > {self.moving_speed:g})")
            return (np.zeros(3), f"zero thrust: the last command on cmd_wrench is {age:.3f} s "
                                 f"old, more than command_age {self.command_age:g} s, and the "
                                 f"vessel moving (|nu| = {speed:.3f})")
        # At rest with its thrust zeroed (or in lockstep): a fresh start.
        return None


class Blend:
    """
    A body-frame offset added to the law's commands, fading linearly to 0.

    Parameters
    ----------
    offset : array_like, shape (3,)
        The command the vessel was getting minus the law's first command [X (N), Y (N),
        N (N m)].
    start_ns : int
        Stamp (ns) of the first command, at which the whole offset is added.
    duration : float
        Seconds until it is gone (0: the first command only).
    limits : array_like, shape (3,), optional
        Body-frame actuator limits the blended command is clipped to.

    """

    def __init__(self, offset, start_ns, duration, limits=None):
        self.offset = np.array(offset, dtype=float)
        self.start_ns = int(start_ns)
        self.duration = float(duration)
        self.limits = None if limits is None else np.asarray(limits, dtype=float)

    def weight(self, stamp):
        """Return the share of the offset added at ``stamp`` (ns): 1 at the start, then 0."""
        if stamp <= self.start_ns:
            return 1.0
        if self.duration <= 0.0:
            return 0.0
        return max(0.0, 1.0 - (stamp - self.start_ns) * 1e-9 / self.duration)

    def done(self, stamp):
        """Return whether nothing is added any more at ``stamp`` (ns)."""
        return self.weight(stamp) == 0.0

    def apply(self, tau, stamp):
        """Return ``tau`` plus the offset's share at ``stamp``, within the limits."""
        blended = np.asarray(tau, dtype=float) + self.weight(stamp) * self.offset
        if self.limits is not None and np.all(np.isfinite(self.limits)):
            blended = np.clip(blended, -self.limits, self.limits)
        return blended

    def __repr__(self):
        offset = ", ".join(f"{v:.3g}" for v in self.offset)
        return f"Blend([{offset}] over {self.duration:g} s from {self.start_ns * 1e-9:.3f} s)"


def start_law(law, rule, stamp, eta, nu, sample, heard, lockstep):
    """
    At a law's start: the command the vessel is getting and why, or None; z solved for it.

    ``rule`` (a :class:`StartRule`) says whether the start joins a running vessel, from the
    command ``heard`` (``(stamp, tau)`` or None) and the vessel's speed ``nu``; if it does and
    the law can (its ``start_from``), the law's z is solved so that its first command is that
    one, and its adaptation is held while the caller blends out what z cannot carry.
    ``sample`` is the reference ``(eta_d, eta_d_dot, ...)`` of the odometry at ``stamp`` (ns).
    """
    initial = rule.initial(stamp, nu, heard, lockstep)
    start_from = getattr(law, "start_from", None)
    if initial is not None and start_from is not None:
        rest = start_from(eta, nu, sample[0], sample[1], initial[0], stamp=stamp * 1e-9)
        if rule.blend_time > 0.0 and not np.allclose(rest, 0.0, atol=1e-9):
            law.adapting = False         # the commands blended are not the law's
    return initial


def actuator_limits(law):
    """Return a law's body-frame actuator limits, or None."""
    gains = getattr(law, "gains", None)
    return getattr(law if gains is None else gains, "tau_max", None)
