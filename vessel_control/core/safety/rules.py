"""
What the fail-safe supervisor decides, and when an odometry means the vessel restarted.

:class:`~vessel_control.core.safety.supervisor.ControlSupervisor` answers every input and
tick with a :class:`Decision` (one of the actions below), and asks a :class:`RestartRule`
whether an odometry follows the previous one only after a restart of the vessel (time
going backwards, or the position jumping). No ROS; stamps are integer nanoseconds.
"""

from dataclasses import dataclass
import math
from typing import Optional

import numpy as np

from vessel_control.core.laws.base import ControlOutput

__all__ = ["COMMAND", "Decision", "IGNORE", "NOTHING", "REPEAT", "RestartRule", "WAIT", "ZERO"]

#: Decisions: publish a command; publish a zero wrench; publish the previous answer
#: again; log a wait (nothing published); an input was ignored; nothing to do.
COMMAND, ZERO, REPEAT, WAIT, IGNORE, NOTHING = ("command", "zero", "repeat", "wait", "ignore",
                                                "nothing")


@dataclass
class Decision:
    """
    What to do after an input or a tick.

    ``stamp`` (ns) is the stamp of the command or zero wrench. For ``COMMAND``, ``output``
    is the law's :class:`~vessel_control.core.laws.base.ControlOutput` and ``eta_d`` the
    reference pose it tracked; ``resumed`` names the outage it ends, if any. For ``ZERO``,
    ``status`` is the short reason and ``detail`` the log text, ``starts_outage`` whether
    it is the first of an outage. ``WAIT`` and ``IGNORE`` carry the text in ``detail``;
    ``warn`` marks a wait worth a warning rather than an info line. ``restarted``, on the
    Decision for the odometry that revealed a restart of the vessel, says why the law was
    reset; ``started_from``, on the first command of a start that joined a running vessel,
    says what command it continued from.
    """

    action: str
    stamp: Optional[int] = None
    output: Optional[ControlOutput] = None
    eta_d: Optional[np.ndarray] = None
    status: Optional[str] = None
    detail: Optional[str] = None
    starts_outage: bool = False
    resumed: Optional[str] = None
    warn: bool = False
    restarted: Optional[str] = None
    started_from: Optional[str] = None


@dataclass(frozen=True)
class RestartRule:
    """
    When an odometry means that the vessel (or its simulator) restarted.

    ``backward_time`` (s): a stamp older than the newest by more than this is time going
    backwards (a lockstep simulator starting again at t = 0); a smaller step back is only
    out of order. ``position_jump`` (m): a position farther than this from the previous
    one advanced by its Earth-frame velocity over the time between them is a jump of the
    state (a realtime simulator started again from its initial pose). ``inf`` disables
    either.
    """

    backward_time: float = 0.1
    position_jump: float = 1.0

    def check(self, previous, stamp, eta):
        """
        Return why ``(stamp, eta)`` follows ``previous`` only after a restart, or None.

        ``previous`` is ``(stamp, eta, nu)`` of the last accepted odometry (stamps in ns,
        ``eta`` the Earth pose, ``nu`` the body velocity), or None.
        """
        if previous is None:
            return None
        last, eta0, nu0 = previous
        back = (last - stamp) * 1e-9
        if back > self.backward_time:
            return (f"the odometry's time went back by {back:.3f} s (from t = {last * 1e-9:.3f} "
                    f"to {stamp * 1e-9:.3f} s)")
        if stamp <= last or not math.isfinite(self.position_jump):
            return None
        dt = (stamp - last) * 1e-9
        # On floats (math): numpy's per-call cost on scalars, once per odometry, is not needed.
        psi = float(eta0[2])
        c, s = math.cos(psi), math.sin(psi)
        # eta_dot = R(psi) nu, (2): where the previous velocity would have taken the vessel.
        expected = (eta0[0] + dt * (c * nu0[0] - s * nu0[1]),
                    eta0[1] + dt * (s * nu0[0] + c * nu0[1]))
        jump = math.hypot(float(eta[0] - expected[0]), float(eta[1] - expected[1]))
        if jump > self.position_jump:
            return (f"the odometry's position jumped by {jump:.2f} m in {dt:.3f} s (more than "
                    f"{self.position_jump:g} m from where its velocity led)")
        return None
