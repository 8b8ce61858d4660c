"""
A peer gone from a topic: what its subscriber's liveliness events mean (no ROS).

A SIGKILLed node says nothing: its peers only learn of it when the middleware gives up
on it. Its participant stays on the graph for the DDS lease (Fast DDS: 20 s); a topic's
liveliness is quicker: a publisher that offers ``AUTOMATIC`` liveliness with a lease is
declared not alive by each subscriber that requested one once that lease passes without
a sign of it (its participant asserts it, unseen by the node's own threads).
:class:`PeerLiveliness` takes a subscription's liveliness counts and says when the last
live publisher of the topic is gone and when one is back.
"""

__all__ = ["PeerLiveliness"]


class PeerLiveliness:
    """
    Whether a topic still has a live publisher, from its subscription's liveliness events.

    Parameters
    ----------
    topic : str
        The topic, for the messages.
    role : str
        What its publisher is to this node (``"odometry publisher"``), for the messages.
    lease : float
        The liveliness lease (s) the subscription requested, for the messages.

    """

    def __init__(self, topic, role, lease):
        self.topic, self.role, self.lease = topic, role, float(lease)
        #: Live publishers of the topic, as the last event counted them.
        self.alive = 0
        #: True while the topic has had a live publisher and has none now.
        self.lost = False
        #: Times the last live publisher was lost.
        self.losses = 0

    def update(self, alive_count, not_alive_count, alive_change, not_alive_change):
        """
        Take one liveliness event's counts; return ``(change, text)`` or None.

        ``alive_count`` publishers are alive, ``not_alive_count`` matched but not alive;
        the changes are since the previous event taken (the middleware adds up those in
        between). ``"lost"``: nothing is alive any more and a publisher stopped asserting
        its liveliness (a process killed, a machine gone: ``not_alive_change`` > 0) or
        left (a node stopped: ``alive_change`` < 0); each such event is a publisher of its
        own, even if the one that came alive in between was never seen. ``"alive"``: the
        first live publisher, ``"back"``: one again after a loss.
        """
        was, self.alive = self.alive, int(alive_count)
        if self.alive == 0 and (not_alive_change > 0 or alive_change < 0):
            self.lost = True
            self.losses += 1
            how = (f"no sign of it for its liveliness lease of {self.lease:g} s"
                   if not_alive_change > 0 else "it left the topic")
            return "lost", f"the {self.role} on {self.topic} is gone ({how})"
        if self.alive > 0 and self.lost:
            self.lost = False
            return "back", f"{self.topic} has a live {self.role} again"
        if self.alive > 0 and was == 0:
            return "alive", (f"watching the {self.role} on {self.topic} (liveliness lease "
                             f"{self.lease:g} s)")
        return None
