"""
Fixtures for the node tests: a private ROS context per test, isolated from the machine.

Discovery is switched off for this process before any context initialises
(``ROS_AUTOMATIC_DISCOVERY_RANGE=OFF``): nodes in one context still talk to each other,
but not to other contexts, other test runs or other ROS systems on the machine. Tests
that start processes get a domain id of their own from :func:`subprocess_env`.
"""

import atexit
import collections
import itertools
import os
import sys
import tempfile
import time

import pytest

from vessel_control.runner.domains import DOMAIN_POOL, try_claim

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "OFF"

#: The checkout: its benchmarks/ (beside the package, not installed) are tested from here.
CHECKOUT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if CHECKOUT not in sys.path:
    sys.path.insert(0, CHECKOUT)

# The domain ids the tests' processes use, each claimed before use (ROS 2 on Linux takes
# 0..101; the benchmarks use 215..232, and 0 is the default a user's own graph is on).
_POOL = DOMAIN_POOL
_DOMAINS = itertools.cycle(_POOL)
for _ in range(os.getpid() % len(_POOL)):
    next(_DOMAINS)
#: Where the domain claims of every test run on this machine meet: the system's temporary
#: folder as this process started (a test may point TMPDIR elsewhere for its subprocesses).
_LOCK_DIR = tempfile.gettempdir()
#: The domains this test process holds (a lock file each), the newest last.
_CLAIMED = collections.deque()
_KEEP_CLAIMED = 3


def claim_domain():
    """
    Return a domain id no other test run on this machine holds, and hold it.

    Two suites run at once must not meet on a domain: each id is claimed with a lock file
    (:func:`vessel_control.runner.domains.try_claim`, which a fleet spread over processes
    claims its domain with too). A process keeps its last few claims and releases the
    older ones.
    """
    for _ in range(len(_POOL)):
        domain = next(_DOMAINS)
        lock = try_claim(domain, _LOCK_DIR)
        if lock is None:
            continue
        _CLAIMED.append(lock)
        while len(_CLAIMED) > _KEEP_CLAIMED:
            _release(_CLAIMED.popleft())
        return domain
    return next(_DOMAINS)                         # all held: share one rather than fail


def _release(lock):
    try:
        os.remove(lock)
    except FileNotFoundError:
        pass


@atexit.register
def _release_all():
    while _CLAIMED:
        _release(_CLAIMED.popleft())


def subprocess_env(discovery="LOCALHOST"):
    """Environment for a ROS subprocess: its own domain id, discovery on this host only."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(claim_domain())
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = discovery
    return env


class RosHarness:
    """
    A private context, executor and probe node for one test.

    The context spins a SingleThreadedExecutor; the probe node carries the test's own
    publishers and subscriptions.
    """

    def __init__(self, args=None, domain_id=None):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor

        self._rclpy = rclpy
        self.context = Context()
        rclpy.init(context=self.context, args=args, domain_id=domain_id)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.nodes = []
        self.probe = self.add(rclpy.create_node("test_probe", context=self.context))

    def add(self, node):
        """Spin ``node`` with the others; returns it."""
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def start(self, node_class, overrides=None, **kwargs):
        """Construct one of the package's nodes in this context and spin it."""
        from rclpy.parameter import Parameter

        parameters = [Parameter(name, value=value) for name, value in (overrides or {}).items()]
        return self.add(node_class(context=self.context, parameter_overrides=parameters,
                                   **kwargs))

    def start_active(self, node_class, overrides=None, **kwargs):
        """
        Construct and spin a node as the launch files start it.

        A managed node (the controller) with ``start_state: active``, so that it
        configures and activates itself; any other node as :meth:`start` does.
        """
        overrides = dict(overrides or {})
        if any(spec.name == "start_state" for spec in node_class.PARAMETERS):
            overrides.setdefault("start_state", "active")
        return self.start(node_class, overrides, **kwargs)

    def spin_until(self, predicate, timeout=5.0):
        """Spin until ``predicate()`` is true; returns whether it became true in time."""
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                return False
            self.executor.spin_once(timeout_sec=0.01)
        return True

    def spin_for(self, seconds):
        """Spin for ``seconds`` of wall time."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.01)

    def collect(self, msg_type, topic, qos=100):
        """Subscribe the probe to ``topic``; returns the list its messages go to."""
        received = []
        self.probe.create_subscription(msg_type, topic, received.append, qos)
        return received

    def publisher(self, msg_type, topic, qos=10):
        """Return a probe publisher on ``topic``, once a subscriber is matched (or after 2 s)."""
        pub = self.probe.create_publisher(msg_type, topic, qos)
        self.spin_until(lambda: pub.get_subscription_count() > 0, timeout=2.0)
        return pub

    def close(self):
        self.executor.shutdown()
        for node in self.nodes:
            node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)


def localhost_harness(env):
    """
    Return a :class:`RosHarness` that reaches processes started with ``env``.

    It joins their domain, with discovery on this host, while the rest of the tests keep
    discovery off.
    """
    saved = os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE")
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = env["ROS_AUTOMATIC_DISCOVERY_RANGE"]
    try:
        return RosHarness(domain_id=int(env["ROS_DOMAIN_ID"]))
    finally:
        if saved is None:
            os.environ.pop("ROS_AUTOMATIC_DISCOVERY_RANGE", None)
        else:
            os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = saved


@pytest.fixture
def make_ros():
    """
    Yield a factory of :class:`RosHarness` objects, all closed afterwards.

    Call it as ``make_ros(args=[...])``.
    """
    harnesses = []

    def make(args=None, domain_id=None):
        harness = RosHarness(args, domain_id)
        harnesses.append(harness)
        return harness

    yield make
    for harness in harnesses:
        harness.close()


@pytest.fixture
def ros(make_ros):
    """Return a :class:`RosHarness` without command-line arguments."""
    return make_ros()
