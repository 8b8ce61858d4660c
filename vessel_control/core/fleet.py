"""
A fleet of vessels on one simulated clock: names, places and the lockstep rule, no ROS.

Vessel ``i`` (1-based) lives in the namespace ``vessel<i>``, its frames are prefixed with
``vessel<i>/`` and its start pose and reference are translated by ``((i - 1) d, 0)`` for a
spacing ``d``: the same run, moved along x, so the vessels never meet. A translation
leaves the closed loop unchanged: the model (1)-(2) and the disturbances depend on the
yaw, the velocities and the time, never on the position, and the laws act on the errors
``e = eta - eta_d`` (``theta = ||[e, e_dot]||``). So a fleet of vessels that do not
interact gives, each, the single vessel's result (to rounding).

In lockstep the fleet shares one clock. The rule is the single vessel's, taken over all
of them (:class:`LockstepClock`): step ``k`` ends when every vessel's command answering
its odometry of step ``k`` has arrived (or the wait timed out); then ``/clock`` advances
to step ``k + 1``, once for all. Each plant (:class:`SharedClockStep`) steps when both its
own command has come and the clock has reached its next step, in whichever order the two
arrive.

A fleet may be spread over processes (or machines) in groups: group ``g`` of ``G`` holds
a contiguous share of the vessels (:func:`fleet_group`), the first group also the clock.
The rule is unchanged, so each vessel still gives the single vessel's result.
"""

import math
import numbers

from vessel_control.core.errors import ParameterError
from vessel_control.core.reference.grid import grid_ns

__all__ = ["DEFAULT_SPACING", "LockstepClock", "SharedClockStep", "VESSEL_PREFIX",
           "fleet_group", "fleet_offsets", "frame_prefix", "group_spec", "prefixed_frame",
           "vessel_count", "vessel_names"]

VESSEL_PREFIX = "vessel"
#: Distance (m) between neighbouring vessels' start poses and references, along x:
#: twice the packaged ellipse's width (20 m), so their paths keep 20 m apart.
DEFAULT_SPACING = 40.0


def vessel_count(value, name="vessels"):
    """
    Return the number of vessels ``value`` as an int >= 1.

    Accepts an int or the decimal text of one (a command-line or launch argument).

    Raises
    ------
    ParameterError
        Naming ``name``, for anything else (``0``, ``-2``, ``2.5``, ``"two"``, ``True``).

    """
    count = None
    if isinstance(value, str):
        text = value.strip()
        if text.lstrip("+").isdigit():
            count = int(text)
    elif isinstance(value, numbers.Integral) and not isinstance(value, bool):
        count = int(value)
    if count is None or count < 1:
        raise ParameterError(f"{name} must be an integer >= 1, got {value!r}")
    return count


def vessel_names(count):
    """Return the namespaces of a fleet of ``count`` vessels: ``vessel1`` ... ``vessel<N>``."""
    return [f"{VESSEL_PREFIX}{i}" for i in range(1, vessel_count(count) + 1)]


def fleet_group(count, index, groups):
    """
    Return the 0-based indices of the vessels of group ``index`` (0-based) of ``groups``.

    The fleet's vessels are dealt in contiguous blocks whose sizes differ by at most
    one, the larger first: 10 vessels in 3 groups are 4, 3 and 3.

    Raises
    ------
    ParameterError
        If ``groups`` is not between 1 and ``count``, or ``index`` not below it.

    """
    count = vessel_count(count)
    groups = vessel_count(groups, "the number of groups")
    if groups > count:
        raise ParameterError(f"{groups} groups for {count} vessels: each group needs a vessel "
                             f"(at most {count})")
    if not (isinstance(index, numbers.Integral) and 0 <= index < groups):
        raise ParameterError(f"group index must be an integer in 0..{groups - 1}, got "
                             f"{index!r}")
    size, larger = divmod(count, groups)
    start = index * size + min(index, larger)
    return list(range(start, start + size + (1 if index < larger else 0)))


def group_spec(text):
    """
    Parse a group as given on a command line, ``"I/P"`` (group I of P): ``(I - 1, P)``.

    Raises
    ------
    ParameterError
        For anything but two integers with ``1 <= I <= P`` (``"0/2"``, ``"3/2"``, ``"2"``).

    """
    parts = str(text).split("/")
    if len(parts) != 2 or not all(part.strip().isdigit() for part in parts):
        raise ParameterError(f"a group is I/P, group I of P, with integers 1 <= I <= P "
                             f"(group 2 of 3: 2/3), got {text!r}")
    index, groups = (int(part) for part in parts)
    if not 1 <= index <= groups:
        raise ParameterError(f"a group is I/P, group I of P, with 1 <= I <= P, got {text!r}")
    return index - 1, groups


def frame_prefix(namespace):
    """Return the frame prefix of a vessel in ``namespace`` (``vessel1/``; ``""`` for none)."""
    namespace = namespace.strip("/")
    return f"{namespace}/" if namespace else ""


def prefixed_frame(prefix, frame):
    """Return ``frame`` with ``prefix`` in front (``vessel1/`` + ``odom``), once."""
    return frame if not prefix or frame.startswith(prefix) else prefix + frame


def fleet_offsets(count, spacing=DEFAULT_SPACING):
    """
    Return the translation ``[dx, dy]`` (m) of each vessel's start pose and reference.

    Parameters
    ----------
    count : int
        Vessels, >= 1.
    spacing : float
        Distance between neighbours along x (m), finite and >= 0.

    Returns
    -------
    list of list of float
        ``[[0, 0], [spacing, 0], [2 spacing, 0], ...]``: vessel 1 stays where the file
        puts it.

    """
    count = vessel_count(count)
    if not (isinstance(spacing, numbers.Real) and math.isfinite(spacing) and spacing >= 0):
        raise ParameterError(f"spacing must be a finite number >= 0 (m), got {spacing!r}")
    return [[float(i * spacing), 0.0] for i in range(count)]


class LockstepClock:
    """
    The fleet's simulated clock: when it may advance one step.

    Parameters
    ----------
    members : sequence of str
        The vessels (namespaces) whose commands the clock waits for.
    period_ns : float
        Step period (ns), ``1e9 / rate_hz``; stamps are :func:`grid_ns` of it.

    """

    def __init__(self, members, period_ns):
        members = list(members)
        if not members or len(set(members)) != len(members):
            raise ParameterError(f"the lockstep clock needs distinct members, got {members}")
        if not (math.isfinite(period_ns) and period_ns > 0):
            raise ParameterError(f"period_ns must be finite and > 0, got {period_ns!r}")
        self.members = tuple(members)
        self.period_ns = period_ns
        #: The current step: the clock reads ``stamp_ns``.
        self.step_index = 0
        self._waiting = set(self.members)

    @property
    def stamp_ns(self):
        """Return the clock's current time (ns): the stamp of step ``step_index``."""
        return grid_ns(self.step_index, self.period_ns)

    @property
    def pending(self):
        """Return the members whose command for the current step has not come, in order."""
        return [m for m in self.members if m in self._waiting]

    def answer(self, member, stamp_ns):
        """
        Note ``member``'s command of stamp ``stamp_ns``; return True if the step is complete.

        Commands of other steps (late repeats of an earlier one) change nothing.
        """
        if member not in self.members:
            raise ParameterError(f"{member!r} is not a member of the lockstep clock "
                                 f"({', '.join(self.members)})")
        if stamp_ns == self.stamp_ns:
            self._waiting.discard(member)
        return not self._waiting

    def advance(self):
        """Move to the next step, waiting for every member again; return its stamp (ns)."""
        self.step_index += 1
        self._waiting = set(self.members)
        return self.stamp_ns


class SharedClockStep:
    """
    When a plant on the fleet's clock takes its next step.

    Its own rule asks for the command answering its latest odometry; the shared clock
    adds that ``/clock`` has reached the next step. Either may come first.
    """

    def __init__(self):
        #: The command of the current step has come (or its wait timed out).
        self.answered = False
        self.clock_ns = None

    def answer(self, next_ns):
        """Note the current step's command; return True if the plant steps now."""
        self.answered = True
        return self.due(next_ns)

    def tick(self, clock_ns, next_ns):
        """Note a ``/clock`` reading (ns); return True if the plant steps now."""
        if self.clock_ns is None or clock_ns > self.clock_ns:
            self.clock_ns = clock_ns
        return self.due(next_ns)

    def due(self, next_ns):
        """Return whether the plant whose next step has stamp ``next_ns`` steps now."""
        return self.answered and self.clock_ns is not None and self.clock_ns >= next_ns

    def stepped(self):
        """Note that the plant stepped: the next step waits for its own command again."""
        self.answered = False
