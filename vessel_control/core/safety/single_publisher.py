"""
One commander per vessel: topics that must have a single publisher (no ROS).

Nothing in ROS stops a second controller (a stale launch, a fleet namespace mistake) from
publishing ``cmd_wrench`` to the same vessel; the plant then integrates whichever command
came last. The plant watches ``cmd_wrench``, the controller its own ``cmd_wrench`` and its
``odom``; :class:`SinglePublisherGuard` takes what the graph says publishes each topic
and decides what to report and whether to act: with ``refuse`` the node refuses to act
(the plant applies zero thrust, the controller sends no command) while a watched topic
has more than one publisher, and acts again once one remains.
"""

from collections import Counter

__all__ = ["MULTIPLE_PUBLISHER_ACTIONS", "SinglePublisherGuard", "describe_publishers"]

#: What a node does while a watched topic has more than one publisher.
MULTIPLE_PUBLISHER_ACTIONS = ("warn", "refuse")


def describe_publishers(names):
    """Name the nodes of a topic's publishers, in order: ``"/a, /b (2 publishers)"``."""
    counts = Counter(names)
    return ", ".join(name if counts[name] == 1 else f"{name} ({counts[name]} publishers)"
                     for name in sorted(counts))


class SinglePublisherGuard:
    """
    Topics that must have at most one publisher each, and what their publishers are.

    Parameters
    ----------
    topics : sequence of str
        The watched topics (names as the node knows them, for the messages).
    action : {"warn", "refuse"}
        ``refuse``: :attr:`blocked` while a watched topic has more than one publisher.
    what : str
        What refusing means for this node (``"zero thrust"``, ``"no command"``), for
        the messages.

    """

    def __init__(self, topics, action="warn", what="not acting"):
        if action not in MULTIPLE_PUBLISHER_ACTIONS:
            raise ValueError(f"action must be one of {', '.join(MULTIPLE_PUBLISHER_ACTIONS)}, "
                             f"got {action!r}")
        self.action = action
        self.what = what
        self._publishers = {topic: () for topic in topics}
        #: Times a watched topic went from one publisher or none to several.
        self.conflicts_seen = 0

    @property
    def topics(self):
        """Return the watched topics."""
        return tuple(self._publishers)

    @property
    def conflicts(self):
        """Return ``{topic: node names}`` of the watched topics with several publishers."""
        return {topic: names for topic, names in self._publishers.items() if len(names) > 1}

    @property
    def blocked(self):
        """Return whether the node must refuse to act now."""
        return self.action == "refuse" and bool(self.conflicts)

    def update(self, topic, names):
        """
        Take the publishers of ``topic`` (one node name per publisher) from the graph.

        Returns
        -------
        tuple or None
            ``(level, text)`` to log when something worth saying changed: ``"warn"`` when
            the topic has (or still has, with other nodes) more than one publisher,
            ``"info"`` when one or none remains; None when nothing changed.

        """
        names = tuple(sorted(names))
        before = self._publishers[topic]
        if names == before:
            return None
        self._publishers[topic] = names
        if len(names) > 1:
            if len(before) <= 1:
                self.conflicts_seen += 1
            consequence = (f"{self.what} until one remains (multiple_publishers: refuse)"
                           if self.action == "refuse" else
                           "the last message of any of them is taken (multiple_publishers: "
                           "warn; refuse to stop acting)")
            return ("warn", f"{topic} has {len(names)} publishers: {describe_publishers(names)}; "
                            f"{consequence}")
        if len(before) > 1:
            remaining = names[0] if names else "none"
            return ("info", f"{topic} has {len(names)} publisher again ({remaining})"
                    + ("; acting again" if self.action == "refuse" and not self.blocked else ""))
        return None

    def status(self):
        """
        Return the diagnostic level and message of the watch.

        ``("ok", "one publisher per watched topic")``, or ``"warn"`` (action warn) or
        ``"error"`` (action refuse) naming the topics and their publishers.
        """
        conflicts = self.conflicts
        if not conflicts:
            return "ok", "at most one publisher on " + ", ".join(self.topics)
        text = "; ".join(f"{topic}: {describe_publishers(names)}"
                         for topic, names in conflicts.items())
        if self.action == "refuse":
            return "error", f"several publishers ({text}): {self.what}"
        return "warn", f"several publishers ({text})"

    def values(self):
        """Return the publishers of each watched topic, for diagnostics key-values."""
        return {f"publishers.{topic}": describe_publishers(names) or "none"
                for topic, names in self._publishers.items()}
