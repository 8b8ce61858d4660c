"""
A call timer for rclpy: every callback, ``publish`` and executor wait of a run, timed.

:class:`CallTimer` patches rclpy's classes while it is active (a context manager) and
restores them on leaving; :func:`benchmarks.dds.lockstep_breakdown` uses it to
split a lockstep step's wall time into the nodes' work, publishing and the executor.
"""

from collections import defaultdict
import time

__all__ = ["CallTimer"]


class CallTimer:
    """
    Time the callbacks and ``publish`` calls of the nodes created while it is active.

    Inside ``with CallTimer() as timer:``, rclpy's ``Node.create_subscription``,
    ``Node.create_timer``, ``Publisher.publish``, ``Executor.add_node`` and the rcl wait
    set's ``wait`` are wrapped at class level, so every node created there is timed.

    Attributes
    ----------
    callbacks : dict
        ``(node name, topic or "timer <period> s")`` to ``[calls, ns]``; a callback's
        time excludes the ``publish`` calls it made.
    publishes : dict
        Topic to ``[calls, ns]``.
    entities : dict
        Node name to its counts of subscriptions, timers, publishers, waitables and guards
        when it was added to an executor.
    waits : list
        ``[calls, ns]`` of the executor's rcl waits (blocked until a message arrives).

    """

    def __init__(self):
        """Start with no calls counted."""
        self.callbacks = defaultdict(lambda: [0, 0])
        self.publishes = defaultdict(lambda: [0, 0])
        self.entities = {}
        self.waits = [0, 0]
        self._publish_ns = 0
        self._saved = []

    def _wrap_callback(self, key, callback):
        clock = time.perf_counter_ns
        entry = self.callbacks[key]

        def timed(*args):
            published = self._publish_ns
            start = clock()
            try:
                return callback(*args)
            finally:
                entry[0] += 1
                # A callback's own time: without the publishing it did.
                entry[1] += clock() - start - (self._publish_ns - published)
        return timed

    def _patch(self, owner, name, replacement):
        self._saved.append((owner, name, getattr(owner, name)))
        setattr(owner, name, replacement)

    def __enter__(self):
        """Wrap rclpy's methods; return the timer."""
        from rclpy.executors import Executor
        from rclpy.impl.implementation_singleton import rclpy_implementation
        from rclpy.node import Node
        from rclpy.publisher import Publisher
        timer = self
        create_subscription, create_timer = Node.create_subscription, Node.create_timer
        publish, add_node = Publisher.publish, Executor.add_node
        wait_set_class = rclpy_implementation.WaitSet
        wait = wait_set_class.wait
        topics = {}
        clock = time.perf_counter_ns

        def subscription(node, msg_type, topic, callback, *args, **kwargs):
            wrapped = timer._wrap_callback((node.get_name(), topic), callback)
            return create_subscription(node, msg_type, topic, wrapped, *args, **kwargs)

        def timer_(node, period, callback, *args, **kwargs):
            wrapped = timer._wrap_callback((node.get_name(), f"timer {period:g} s"), callback)
            return create_timer(node, period, wrapped, *args, **kwargs)

        def timed_publish(publisher, msg):
            name = topics.get(id(publisher))
            if name is None:
                name = topics[id(publisher)] = publisher.topic_name
            start = clock()
            try:
                return publish(publisher, msg)
            finally:
                spent = clock() - start
                entry = timer.publishes[name]
                entry[0] += 1
                entry[1] += spent
                timer._publish_ns += spent

        def counting_add_node(executor, node):
            timer.entities[node.get_name()] = {
                "subscriptions": len(list(node.subscriptions)),
                "timers": len(list(node.timers)),
                "publishers": len(list(node.publishers)),
                "waitables": len(list(node.waitables)),
                "guards": len(list(node.guards))}
            return add_node(executor, node)

        def timed_wait(wait_set, timeout):
            # The executor's rcl wait: blocked until a message is delivered (or timed out).
            start = clock()
            try:
                return wait(wait_set, timeout)
            finally:
                timer.waits[0] += 1
                timer.waits[1] += clock() - start

        self._patch(wait_set_class, "wait", timed_wait)
        self._patch(Executor, "add_node", counting_add_node)
        self._patch(Node, "create_subscription", subscription)
        self._patch(Node, "create_timer", timer_)
        self._patch(Publisher, "publish", timed_publish)
        return self

    def __exit__(self, *exc):
        """Restore rclpy's methods."""
        for owner, name, value in reversed(self._saved):
            setattr(owner, name, value)
        self._saved = []
