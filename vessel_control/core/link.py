"""
A link that delays, jitters, loses, duplicates and reorders messages, seeded, no ROS.

The plant simulator puts one on its odometry and one on the commands it takes, so a user
can see what a vessel's radio or network will do to the loop before going to sea. Each
message sent at ``now`` is, in this order of draws:

- **lost** with probability ``loss`` (never delivered);
- **delayed** by ``delay + jitter * u`` seconds, ``u`` uniform on [0, 1): with jitter, a
  later message can overtake an earlier one, as on a real network;
- **held back** with probability ``reorder`` until just after the next message sent is
  delivered (a swap of two neighbours, what ``netem reorder`` does to a stream);
- **duplicated** with probability ``duplicate``: a second copy is delivered right after
  the first.

Every message draws the same four numbers from its own stream whatever the settings, so
changing one impairment does not reshuffle the others. On a lockstep plant the delays are
rounded to whole steps (``step_ns``), and a message is delivered at the first step at or
after its due time.

The offline loop (:func:`~vessel_control.core.loop.sampled.simulate_sampled`) impairs its
link here too, in the form of a whole run: :func:`loop_impairments` checks its delay (in
whole periods, or a latency and jitter in seconds), command loss and odometry noise with
the ranges above, and :func:`impairment_draws` draws them for every sample at once, each
from its own stream of the run's seed (:data:`LOOP_STREAMS`).
"""

from dataclasses import dataclass
import heapq

import numpy as np

from vessel_control.core.errors import ParameterError
from vessel_control.core.validate import NON_NEGATIVE, Range, scalar, vector_in

__all__ = ["IMPAIRMENTS", "IMPAIRMENT_RANGES", "ImpairedLink", "LOOP_STREAMS", "LinkImpairment",
           "PROBABILITY", "impairment_draws", "loop_impairments", "loop_stream"]

#: A probability of the link: in [0, 1) (a link that loses everything carries nothing).
PROBABILITY = Range(0.0, 1.0, high_open=True)
#: The impairments of a link (as the plant's parameters ``link.<direction>.<name>`` name
#: them) and their admissible values: times in s, probabilities.
IMPAIRMENT_RANGES = {"delay": NON_NEGATIVE, "jitter": NON_NEGATIVE, "loss": PROBABILITY,
                     "duplicate": PROBABILITY, "reorder": PROBABILITY}
IMPAIRMENTS = tuple(IMPAIRMENT_RANGES)


@dataclass(frozen=True)
class LinkImpairment:
    """
    What a link does to each message.

    Parameters
    ----------
    delay : float
        Fixed latency (s), >= 0.
    jitter : float
        Extra latency drawn uniformly on [0, jitter) for each message (s), >= 0.
    loss, duplicate, reorder : float
        Probabilities in [0, 1) that a message is lost, delivered twice, or held back until
        after the next one.
    name : str
        Prefix of the parameter names in error messages (e.g. ``"link.odom."``).

    """

    delay: float = 0.0
    jitter: float = 0.0
    loss: float = 0.0
    duplicate: float = 0.0
    reorder: float = 0.0
    name: str = ""

    def __post_init__(self):
        for field, bounds in IMPAIRMENT_RANGES.items():
            # frozen: set the checked float through object.__setattr__
            object.__setattr__(self, field,
                               scalar(f"{self.name}{field}", getattr(self, field), bounds))

    @property
    def active(self):
        """Return whether the link changes anything at all."""
        return any(getattr(self, field) for field in IMPAIRMENTS)

    def describe(self):
        """Return the impairments that are on, as ``"delay 30 ms, loss 10 %"``."""
        parts = []
        if self.delay:
            parts.append(f"delay {1e3 * self.delay:g} ms")
        if self.jitter:
            parts.append(f"jitter {1e3 * self.jitter:g} ms")
        for field in ("loss", "duplicate", "reorder"):
            if getattr(self, field):
                parts.append(f"{field} {100 * getattr(self, field):g} %")
        return ", ".join(parts) or "none"


class ImpairedLink:
    """
    Messages in flight on one impaired link.

    Parameters
    ----------
    impairment : LinkImpairment
        What the link does.
    seed : int or sequence of int
        Seed of the link's draws (``numpy.random.SeedSequence``).
    step_ns : float, optional
        Lockstep: delays are rounded to whole multiples of this period (ns).

    """

    def __init__(self, impairment, seed=0, step_ns=None):
        self.impairment = impairment
        self._rng = np.random.default_rng(np.random.SeedSequence(seed))
        self._step_ns = step_ns
        self._in_flight = []          # heap of (due_ns, order, item)
        self._order = 0               # tie-breaker: delivery order among equal due times
        self._held = None             # a message held back until the next one: (due, item)
        #: Counters: messages sent, lost, duplicated, held back, and delivered (copies too).
        self.sent = self.lost = self.duplicated = self.reordered = self.delivered = 0

    def _latency_ns(self, u_jitter):
        imp = self.impairment
        latency = (imp.delay + imp.jitter * u_jitter) * 1e9
        if self._step_ns is not None:
            return round(latency / self._step_ns) * self._step_ns
        return latency

    def _push(self, due_ns, item):
        heapq.heappush(self._in_flight, (due_ns, self._order, item))
        self._order += 1

    def send(self, item, now_ns):
        """Put ``item`` on the link at ``now_ns``; it comes out of :meth:`deliver`."""
        imp = self.impairment
        u_loss, u_jitter, u_reorder, u_duplicate = self._rng.random(4)
        self.sent += 1
        held, self._held = self._held, None
        if u_loss < imp.loss:
            self.lost += 1
            due = None
        else:
            due = now_ns + self._latency_ns(u_jitter)
            if held is None and u_reorder < imp.reorder:
                self.reordered += 1
                self._held = (due, item)
            else:
                self._push(due, item)
                if u_duplicate < imp.duplicate:
                    self.duplicated += 1
                    self._push(due, item)
        if held is not None:
            # Released behind the message sent after it (or at its own time if that one
            # was lost).
            self._push(held[0] if due is None else max(held[0], due), held[1])

    def deliver(self, now_ns):
        """Return the items due at or before ``now_ns``, in delivery order."""
        out = []
        while self._in_flight and self._in_flight[0][0] <= now_ns:
            out.append(heapq.heappop(self._in_flight)[2])
        self.delivered += len(out)
        return out

    @property
    def in_flight(self):
        """Return the number of messages sent and not yet delivered (a held one too)."""
        return len(self._in_flight) + (self._held is not None)

    def counts(self):
        """Return the counters as a dict (for diagnostics and metrics)."""
        return {"sent": self.sent, "lost": self.lost, "duplicated": self.duplicated,
                "reordered": self.reordered, "delivered": self.delivered,
                "in_flight": self.in_flight}


# --- the offline loop's link: a whole run's draws at once ---------------------------------

#: The seeded streams of an offline run, in the order they are spawned from
#: ``numpy.random.SeedSequence(seed)``: command losses, odometry noise, the latency's
#: jitter, and the jitter of the sampling instants (the plant's timer, not the link).
LOOP_STREAMS = ("loss", "noise", "jitter", "sample_jitter")


def loop_stream(seed, name):
    """Return the ``numpy.random.SeedSequence`` of stream ``name`` (:data:`LOOP_STREAMS`)."""
    return np.random.SeedSequence(seed).spawn(len(LOOP_STREAMS))[LOOP_STREAMS.index(name)]


def loop_impairments(delay=0, loss=0.0, noise=None, seed=0, latency=0.0, jitter=0.0):
    """
    Check the link impairments of an offline run, in this module's ranges.

    Parameters
    ----------
    delay : int
        Loop delay in whole control periods, >= 0.
    loss : float
        Probability that a command is lost, in [0, 1) (:data:`PROBABILITY`).
    noise : array_like, shape (6,), optional
        Standard deviations of the odometry noise on ``[x, y, psi, u, v, r]`` (m, m, rad,
        m/s, m/s, rad/s), each >= 0.
    seed : int
        Seed of the draws, >= 0.
    latency, jitter : float
        The loop delay in seconds instead (the link's ``delay`` and ``jitter``), >= 0;
        not with ``delay``.

    Returns
    -------
    tuple
        ``(delay, loss, noise, seed, latency, jitter)``: int, float, an ndarray (6,) or
        None when every element is 0, int, float (s), float (s).

    Raises
    ------
    ParameterError
        Naming the argument.

    """
    if isinstance(delay, bool) or not float(delay).is_integer() or int(delay) < 0:
        raise ParameterError(f"delay must be a whole number of control periods >= 0, got {delay}")
    loss = scalar("loss", loss, IMPAIRMENT_RANGES["loss"])
    if noise is not None:
        noise = vector_in("noise", noise, NON_NEGATIVE, size=6)
        if not np.any(noise > 0.0):
            noise = None
    if isinstance(seed, bool) or int(seed) != seed or int(seed) < 0:
        raise ParameterError(f"seed must be an integer >= 0, got {seed}")
    latency = scalar("latency", latency, IMPAIRMENT_RANGES["delay"])
    jitter = scalar("jitter", jitter, IMPAIRMENT_RANGES["jitter"])
    if (latency > 0.0 or jitter > 0.0) and delay > 0:
        raise ParameterError(f"give the loop delay either in periods (delay = {delay}) or in "
                             f"seconds (latency = {latency:g}, jitter = {jitter:g}), not both")
    return int(delay), loss, noise, int(seed), latency, jitter


def impairment_draws(seed, samples, loss, noise, jitter=0.0):
    """
    Draw the seeded impairments of a run: ``(lost, noise)``, with jitter a third array.

    With ``jitter`` > 0 the draws are ``(lost, noise, extra latency)``. ``lost`` is a
    bool array (samples,) or None, ``noise`` an array (samples, 6) of odometry errors or
    None, the extra latency an array (samples,) uniform on ``[0, jitter)`` (s). Each from
    its own stream of :data:`LOOP_STREAMS`, so turning one impairment on does not change
    the draws of another.
    """
    loss_seq, noise_seq, jitter_seq, _ = np.random.SeedSequence(seed).spawn(len(LOOP_STREAMS))
    lost = None if loss == 0.0 else np.random.default_rng(loss_seq).random(samples) < loss
    errors = None if noise is None else (
        np.random.default_rng(noise_seq).standard_normal((samples, 6)) * noise)
    if jitter == 0.0:
        return lost, errors
    return lost, errors, np.random.default_rng(jitter_seq).random(samples) * jitter
