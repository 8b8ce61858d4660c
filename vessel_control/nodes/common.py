"""
What the package's nodes share.

A base class, parameter declaration, diagnostics and the ``main()`` of their
executables.
"""

import math
import signal
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)
import rclpy
from rclpy.clock import Clock, ClockType, JumpThreshold
from rclpy.duration import Duration
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from vessel_control.core.errors import ParameterError, VesselControlError
from vessel_control.nodes.executors import DEFAULT_EXECUTOR, EXECUTORS, make_executor
from vessel_control.params.check import ALLOW_UNKNOWN, parameter_problems

__all__ = ["DIAGNOSTICS_PERIOD", "DIAGNOSTIC_LEVELS", "DiagnosticsReporter", "EXECUTOR_PARAMETER",
           "FINALIZED_LINGER", "LATCHED",
           "QUIET_PUBLISHER", "QUIET_SUBSCRIPTION", "RCLError", "SHUTDOWN_POLL_PERIOD",
           "STARTUP_ERRORS", "ValidatedParameters", "VesselNode", "WARN_THROTTLE", "descriptor",
           "run"]

_TYPES = {
    "double": ParameterType.PARAMETER_DOUBLE,
    "integer": ParameterType.PARAMETER_INTEGER,
    "bool": ParameterType.PARAMETER_BOOL,
    "string": ParameterType.PARAMETER_STRING,
    "double_array": ParameterType.PARAMETER_DOUBLE_ARRAY,
    "string_array": ParameterType.PARAMETER_STRING_ARRAY,
}

#: What a node constructor raises for parameters it refuses.
#: (InvalidParameterTypeException and InvalidParameterValueException are ParameterExceptions.)
STARTUP_ERRORS = (VesselControlError, ParameterException)

_INT_LIMIT = 2 ** 63 - 1
RCLError = _rclpy.RCLError
#: Wall-clock period (s) at which an executable's executor wakes to notice a shutdown.
SHUTDOWN_POLL_PERIOD = 0.5
#: How long (wall-clock s) a node finalized by a ``shutdown`` service call spins on before
#: its executable ends: the reply is written, but a process that exits at once can take it
#: with it, and the caller (``ros2 lifecycle set``) then waits for it forever.
FINALIZED_LINGER = 1.0


def descriptor(spec):
    """
    Return the ``ParameterDescriptor`` of a parameter spec.

    The spec is a :class:`~vessel_control.params.schema.ParameterSpec`.
    """
    desc = ParameterDescriptor(description=spec.description, type=_TYPES[spec.kind],
                               read_only=spec.read_only,
                               additional_constraints=spec.constraints())
    if spec.kind == "double" and (spec.low is not None or spec.high is not None):
        desc.floating_point_range = [FloatingPointRange(
            from_value=-math.inf if spec.low is None else float(spec.low),
            to_value=math.inf if spec.high is None else float(spec.high), step=0.0)]
    elif spec.kind == "integer" and (spec.low is not None or spec.high is not None):
        desc.integer_range = [IntegerRange(
            from_value=-_INT_LIMIT if spec.low is None else int(spec.low),
            to_value=_INT_LIMIT if spec.high is None else int(spec.high), step=1)]
    return desc


def _plain(value):
    """Parameter values as Python lists/scalars (rclpy may hand arrays as array.array)."""
    if isinstance(value, (str, bool, int, float)):
        return value
    return list(value)


class ValidatedParameters:
    """
    Declares a node's parameters from specs and keeps them valid.

    At construction every parameter is declared with its descriptor (the ROS layer
    refuses wrong types and out-of-range scalars) and the whole set is built with
    ``build(values)`` from :mod:`vessel_control.params`, which raises a
    ``ParameterError`` naming the parameter. Afterwards every ``set_parameters`` is
    built the same way on the candidate values: a refusal answers
    ``successful=False`` with the reason and keeps the old values; an acceptance
    calls ``apply(settings, changed_names)``.

    ``deferred=True`` (a managed node) declares without building: until :meth:`build`
    succeeds (the node's ``configure``) and after :meth:`release` (its ``cleanup``),
    ``settings`` is None and runtime changes are checked only by ROS (type, range,
    read-only), so that a set refused at ``configure`` can be mended one value at a time.
    """

    def __init__(self, node, specs, build, apply=None, deferred=False):
        self._node = node
        self._specs = specs
        self._build = build
        self._apply = apply
        self._check_overrides()
        node.declare_parameters("", [(spec.name, spec.default, descriptor(spec))
                                     for spec in specs])
        self.values = {spec.name: _plain(node.get_parameter(spec.name).value)
                       for spec in specs}
        self.settings = None if deferred else build(self.values)
        node.add_on_set_parameters_callback(self._on_set)

    def build(self):
        """Build the settings from the values in force (raises ParameterError); return them."""
        self.settings = self._build(self.values)
        return self.settings

    def release(self):
        """Forget the settings: runtime changes are checked by ROS alone until :meth:`build`."""
        self.settings = None

    def _check_overrides(self):
        """
        Refuse misspelt names and numbers of the wrong ROS type before declaring.

        rclpy keeps the values it was given (parameters files, ``-p``) in
        ``_parameter_overrides``; a name no spec declares is most likely a typo, and is
        refused with the closest known name unless ``allow_unknown_parameters`` is true.
        """
        node = self._node
        allow = node.declare_parameter(ALLOW_UNKNOWN, False, ParameterDescriptor(
            description="accept parameters this node does not declare (they are ignored, "
                        "with a warning) instead of refusing to start",
            type=ParameterType.PARAMETER_BOOL, read_only=True)).value
        overrides = getattr(node, "_parameter_overrides", {}) or {}
        values = {name: _plain(parameter.value) for name, parameter in overrides.items()}
        problems = parameter_problems(self._specs, values, allow_unknown=allow)
        if problems:
            raise ParameterError("; ".join(problems))
        unknown = sorted(set(parameter_problems(self._specs, values)) - set(problems))
        if unknown:
            node.get_logger().warning(f"ignoring ({ALLOW_UNKNOWN} is true): "
                                      f"{'; '.join(unknown)}")

    def _on_set(self, parameters):
        ours = {spec.name for spec in self._specs}
        changes = {p.name: _plain(p.value) for p in parameters if p.name in ours}
        if not changes:
            return SetParametersResult(successful=True)
        if self.settings is None:
            self.values.update(changes)     # checked as a whole when it is built
            return SetParametersResult(successful=True)
        candidate = dict(self.values, **changes)
        try:
            settings = self._build(candidate)
        except VesselControlError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self.values = candidate
        self.settings = settings
        if self._apply is not None:
            self._apply(settings, set(changes))
        return SetParametersResult(successful=True)


#: Period (s, steady clock) at which a node's diagnostics are published again unchanged.
DIAGNOSTICS_PERIOD = 1.0
DIAGNOSTIC_LEVELS = {"ok": DiagnosticStatus.OK, "warn": DiagnosticStatus.WARN,
                     "error": DiagnosticStatus.ERROR, "stale": DiagnosticStatus.STALE}


class DiagnosticsReporter:
    """
    One ``diagnostic_msgs/DiagnosticStatus`` of a node on ``/diagnostics``.

    :meth:`update` publishes at once when the level or message changes; a steady timer
    publishes the latest status every :data:`DIAGNOSTICS_PERIOD` seconds, so that it
    keeps coming when the node's ROS clock (``/clock``) has stopped. ``values`` is
    called at each publication for the key-values (counters and the like).
    """

    def __init__(self, node, values):
        self._node = node
        self._values = values
        self._pub = node.create_publisher(DiagnosticArray, "/diagnostics", 10,
                                          event_callbacks=QUIET_PUBLISHER)
        self.level = "ok"
        self.message = "starting"
        node.create_timer(DIAGNOSTICS_PERIOD, self.publish,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    def update(self, level, message):
        """Set the status; publish it if it changed."""
        if level not in DIAGNOSTIC_LEVELS:
            raise ValueError(f"level must be one of {', '.join(DIAGNOSTIC_LEVELS)}, "
                             f"got {level!r}")
        if (level, message) != (self.level, self.message):
            self.level, self.message = level, message
            self.publish()

    def publish(self):
        """Publish the current status."""
        node = self._node
        status = DiagnosticStatus(
            level=DIAGNOSTIC_LEVELS[self.level],
            name=f"{node.get_fully_qualified_name().lstrip('/')}: fail-safe",
            message=self.message, hardware_id=node.get_name(),
            values=[KeyValue(key=str(k), value=str(v)) for k, v in self._values().items()])
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = node.get_clock().now().to_msg()
        self._pub.publish(msg)


#: QoS of the reference topics: late subscribers get the latest message.
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: Event callbacks of the nodes' own publishers and subscriptions: none. rclpy's default
#: ones (a warning on an incompatible QoS offer) add a waitable per entity that a
#: SingleThreadedExecutor scans on every wait (about 10 µs per entity and message here;
#: ``vessel_control bench``), and the topics' QoS is the package's own.
QUIET_PUBLISHER = PublisherEventCallbacks(use_default_callbacks=False)
QUIET_SUBSCRIPTION = SubscriptionEventCallbacks(use_default_callbacks=False)
#: Throttle (s) of the warnings that a stream of bad messages would repeat.
WARN_THROTTLE = 5.0


class VesselNode(Node):
    """
    A node of this package, with validated parameters, diagnostics and a count of drops.

    Its parameters are declared from its spec table and kept valid, it reports a
    fail-safe status on ``/diagnostics``, and it counts refused messages.

    A subclass names itself, its ParameterSpec table and the builder of its settings
    as class keywords, ``class Plant(VesselNode, name=..., parameters=..., build=...)``
    (``diagnostics=False`` for no status), and may override :meth:`_on_new_settings` and
    :meth:`_diagnostic_values`. A managed node (:mod:`vessel_control.nodes.lifecycle`)
    builds its settings at ``configure``, not here: ``settings`` is None until then.
    """

    NODE_NAME = None
    PARAMETERS = ()
    DIAGNOSTICS = True
    #: Whether the settings are built at ``configure`` (a managed node) rather than here.
    DEFERRED_SETTINGS = False

    def __init_subclass__(cls, name=None, parameters=(), build=None, diagnostics=True,
                          **kwargs):
        super().__init_subclass__(**kwargs)
        cls.NODE_NAME, cls.PARAMETERS, cls.DIAGNOSTICS = name, parameters, diagnostics
        cls.build_settings = staticmethod(build)

    def __init__(self, **kwargs):
        super().__init__(self.NODE_NAME, **kwargs)
        self._params = ValidatedParameters(self, self.PARAMETERS, type(self).build_settings,
                                           self._on_new_settings,
                                           deferred=self.DEFERRED_SETTINGS)
        #: Messages refused (non-finite or out-of-bound values, wrong frames, malformed).
        self.dropped_messages = 0
        if self.DIAGNOSTICS:
            self._diagnostics = DiagnosticsReporter(self, self._diagnostic_values)

    @property
    def settings(self):
        """Return the validated settings in force (built from the parameters)."""
        return self._params.settings

    def _on_new_settings(self, settings, changed):
        """React to an accepted runtime parameter change; ``settings`` are already in force."""

    def _diagnostic_values(self):
        return {"dropped_messages": self.dropped_messages}

    def drop(self, topic, reason):
        """Count a refused message and say why (throttled)."""
        self.dropped_messages += 1
        self.warn_throttled(f"{topic}: dropped a message: {reason}")

    def warn_throttled(self, text):
        """Log a warning at most once per :data:`WARN_THROTTLE` seconds."""
        self.get_logger().warning(text, throttle_duration_sec=WARN_THROTTLE)

    def info_throttled(self, text):
        """Log an info line at most once per :data:`WARN_THROTTLE` seconds."""
        self.get_logger().info(text, throttle_duration_sec=WARN_THROTTLE)

    def on_backward_jump(self, callback):
        """Call ``callback(jump)`` when the node's clock jumps back (a simulation reset)."""
        self._jump_handle = self.get_clock().create_jump_callback(
            JumpThreshold(min_forward=None, min_backward=Duration(nanoseconds=-1),
                          on_clock_change=False),
            post_callback=lambda jump: callback(jump) if jump.delta.nanoseconds < 0 else None)


#: The parameter of every executable that chooses its executor (see :func:`run`).
EXECUTOR_PARAMETER = "executor"


def _declare_executor(node):
    """Declare the executor parameter on ``node`` (read-only) and return its value."""
    if not node.has_parameter(EXECUTOR_PARAMETER):
        node.declare_parameter(EXECUTOR_PARAMETER, DEFAULT_EXECUTOR, ParameterDescriptor(
            description=f"executor this process spins on: {' or '.join(EXECUTORS)} "
                        f"(events: rclpy's experimental EventsExecutor, single: the "
                        f"SingleThreadedExecutor; see docs/executors.md)",
            type=ParameterType.PARAMETER_STRING, read_only=True,
            additional_constraints=f"one of {', '.join(EXECUTORS)}"))
    return node.get_parameter(EXECUTOR_PARAMETER).value


#: The signals that stop an executable.
_STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def _keep_awake():
    """Nothing to do: the timer only wakes the executor."""


def run(node_class, args=None):
    """
    Entry point of a node executable: build, spin, shut down.

    The executor is the node's read-only parameter ``executor``: ``events`` (the
    default: rclpy's ``EventsExecutor``, or the SingleThreadedExecutor where rclpy lacks
    it) or ``single`` (the ``SingleThreadedExecutor``), e.g.
    ``ros2 run vessel_control plant_simulator --ros-args -p executor:=single``.

    SIGINT and SIGTERM end the spin, and so does a managed node's ``shutdown`` transition
    (its ``finished``); the node's ``before_exit()``, if it has one, then
    runs while the context is still up (the managed controller takes its ``shutdown``
    transition there and, if it was active, sends its zero wrench).

    Returns the exit status: 0 after a normal shutdown, 1 when the node refuses its
    parameters at start-up (the reason, naming the parameter, goes to stderr), or the
    node's own ``exit_status`` where it has one (the bag recorder's 4 for an incomplete
    recording).
    """
    # rclpy's own handlers would shut the context down at once, before the node could
    # send anything; these only stop the spin.
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    try:
        node = node_class()
        executor, kind = make_executor(_declare_executor(node))
    except STARTUP_ERRORS as exc:
        print(f"{node_class.NODE_NAME}: invalid parameters: {exc}", file=sys.stderr)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        return 1
    stop = []
    # The events executor supports no guard conditions ("Guard conditions not
    # supported"); it has a wake() of its own.
    wake = executor.wake if kind == "events" else \
        node.create_guard_condition(_keep_awake).trigger

    def on_signal(signum, frame):
        stop.append(signum)
        wake()

    for signum in _STOP_SIGNALS:
        signal.signal(signum, on_signal)
    # A Python signal handler runs only when the executor's wait returns; a steady
    # timer bounds that to a period on a node without other wall-clock work (a
    # sim-time timer whose /clock has stopped with the simulator).
    node.create_timer(SHUTDOWN_POLL_PERIOD, _keep_awake,
                      clock=Clock(clock_type=ClockType.STEADY_TIME))
    executor.add_node(node)
    try:
        # A managed node finalized by a `shutdown` transition ends its executable too.
        while not stop and rclpy.ok() and not getattr(node, "finished", False):
            executor.spin_once(timeout_sec=SHUTDOWN_POLL_PERIOD)
        if not stop and getattr(node, "finished", False):
            linger = time.monotonic() + FINALIZED_LINGER    # let the reply go out
            while not stop and rclpy.ok() and time.monotonic() < linger:
                executor.spin_once(timeout_sec=0.05)
        if rclpy.ok() and hasattr(node, "before_exit"):
            node.before_exit()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RCLError:
        # The context was shut down from elsewhere while a callback or wait was running.
        if rclpy.ok():
            raise
    finally:
        # Shutting down already: a second SIGINT (a terminal's Ctrl-C reaches the whole
        # process group, and ros2 launch forwards one more) or a SIGTERM must neither
        # interrupt the teardown (a KeyboardInterrupt inside destroy_node()) nor kill the
        # process on its way out, so they stay ignored until it exits.
        for signum in _STOP_SIGNALS:
            signal.signal(signum, signal.SIG_IGN)
        # The executor first: an interrupted wait can leave it holding the node's entities,
        # and destroy_node() would then wait for them forever.
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return getattr(node, "exit_status", 0)
