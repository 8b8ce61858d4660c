"""The base class of the package's nodes: validated parameters, diagnostics, counted drops."""

from rclpy.clock import JumpThreshold
from rclpy.duration import Duration
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node

from vessel_control.nodes.diagnostics import DiagnosticsReporter
from vessel_control.nodes.parameters import given_parameters_files, ValidatedParameters

__all__ = ["RCLError", "VesselNode", "WARN_THROTTLE"]

#: The error rclpy raises from its C layer (a context shut down under a wait, ...).
RCLError = _rclpy.RCLError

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

    A node given parameters files refuses one that has no section for it (it would run on
    its defaults); a node that a program builds with all its values as overrides, in a
    context whose file is for other nodes, opts out with ``check_parameters_files=False``
    (or a class with ``CHECKS_PARAMETERS_FILES = False``).
    """

    NODE_NAME = None
    PARAMETERS = ()
    DIAGNOSTICS = True
    #: Whether the settings are built at ``configure`` (a managed node) rather than here.
    DEFERRED_SETTINGS = False
    #: Whether a parameters file with no section for the node is refused.
    CHECKS_PARAMETERS_FILES = True
    #: Whether the node is part of the control loop, whose executable raises its threads
    #: to realtime priority when it runs on wall-clock time (``thread_priority``).
    IN_THE_LOOP = False

    def __init_subclass__(cls, name=None, parameters=(), build=None, diagnostics=True,
                          **kwargs):
        super().__init_subclass__(**kwargs)
        cls.NODE_NAME, cls.PARAMETERS, cls.DIAGNOSTICS = name, parameters, diagnostics
        cls.build_settings = staticmethod(build)

    def __init__(self, check_parameters_files=None, **kwargs):
        super().__init__(self.NODE_NAME, **kwargs)
        if check_parameters_files is None:
            check_parameters_files = self.CHECKS_PARAMETERS_FILES
        files = given_parameters_files(
            self.context, kwargs.get("cli_args"), kwargs.get("use_global_arguments", True)) \
            if check_parameters_files else ()
        try:
            self._params = ValidatedParameters(self, self.PARAMETERS, type(self).build_settings,
                                               self._on_new_settings,
                                               deferred=self.DEFERRED_SETTINGS, files=files)
        except Exception:
            # Its name would stay taken in this process until garbage collection.
            self.destroy_node()
            raise
        #: Messages refused (non-finite or out-of-bound values, wrong frames, malformed).
        self.dropped_messages = 0
        if self.DIAGNOSTICS:
            self._diagnostics = DiagnosticsReporter(self, self._diagnostic_values)

    @property
    def settings(self):
        """Return the validated settings in force (built from the parameters)."""
        return self._params.settings

    def paced_by_wall_clock(self):
        """
        Return whether the node is in the loop and runs on wall-clock time (realtime).

        Not on sim time, and in ``mode: realtime`` where it has a mode: a lockstep plant
        is on the system clock but steps as fast as its commands come.
        """
        if not self.IN_THE_LOOP or self.get_parameter("use_sim_time").value:
            return False
        return not self.has_parameter("mode") or self.get_parameter("mode").value == "realtime"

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
