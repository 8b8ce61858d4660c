"""
Managed nodes: the ROS 2 node lifecycle around a :class:`~vessel_control.nodes.base.VesselNode`.

The way ros2_control manages its controllers (and ``rclpy.lifecycle`` implements the
states of the ROS 2 design, *Managed nodes*):

* **unconfigured**: the parameters are declared (misspelt names and numbers of the wrong
  type are refused at once, as by every node of the package) but not built; runtime
  changes are checked by ROS alone (type, range, read-only). Given a parameters file
  with no section for it, the node says so in its log and ``configure`` refuses;
* ``configure`` builds the settings from the parameters and what they decide
  (subscriptions, timers, the law). A refused set fails the transition, with the reason
  naming the parameter in the log and on ``/diagnostics``, and the node stays unconfigured;
* **inactive**: configured, sending nothing on its outputs;
* ``activate`` / ``deactivate`` start and stop the output; ``cleanup`` undoes ``configure``;
* an exception in a transition, or in a callback while configured, leads to
  **error processing**: the node makes its output safe and returns to unconfigured;
* ``shutdown`` (from any state, and on SIGINT or SIGTERM through
  :func:`~vessel_control.nodes.executable.run`) makes the output safe if it was active and
  ends in **finalized**, which ends the executable.

The state the node takes by itself at start-up is its read-only ``start_state``
parameter: ``unconfigured`` (the default, as ros2_control's controllers), ``inactive``
or ``active``. A subclass implements ``_configure(settings)``, ``_activate(settings)``,
``_deactivate()``, ``_cleanup()`` and ``_make_safe(reason)``, wraps the callbacks it
creates in :meth:`ManagedVesselNode.guarded`, and calls
:meth:`ManagedVesselNode.take_start_state` at the end of its constructor.
"""

from rclpy.clock import Clock, ClockType
from rclpy.lifecycle import LifecycleNodeMixin, TransitionCallbackReturn

from vessel_control.core.errors import ParameterError, VesselControlError
from vessel_control.nodes.base import VesselNode

__all__ = ["ERROR", "FAILURE", "ManagedVesselNode", "PRIMARY_STATES", "START_STATE", "SUCCESS",
           "WAITING_REPORT_PERIOD"]

SUCCESS = TransitionCallbackReturn.SUCCESS
FAILURE = TransitionCallbackReturn.FAILURE
ERROR = TransitionCallbackReturn.ERROR
#: The name of the read-only parameter that chooses the state taken at start-up.
START_STATE = "start_state"
#: The primary states from which a node can still be shut down.
PRIMARY_STATES = ("unconfigured", "inactive", "active")
#: How often (steady s) an unconfigured or inactive node says which transition it waits for.
WAITING_REPORT_PERIOD = 5.0


class ManagedVesselNode(LifecycleNodeMixin, VesselNode):
    """A :class:`VesselNode` with the ROS 2 lifecycle; its settings are built at ``configure``."""

    DEFERRED_SETTINGS = True

    def __init__(self, **kwargs):
        VesselNode.__init__(self, **kwargs)
        spec = next(s for s in self.PARAMETERS if s.name == START_STATE)
        try:
            #: The state this node takes by itself (:meth:`take_start_state`).
            self.start_state = spec.check(self.get_parameter(START_STATE).value)
        except ParameterError:
            self.destroy_node()
            raise
        LifecycleNodeMixin.__init__(self)
        #: The reason of the last refused ``configure``, or None.
        self.refusal = None
        self._refused = None
        self._fault = None
        self._configured = False

    @property
    def lifecycle_state(self):
        """Return the label of the current lifecycle state (``'active'``, ...)."""
        return self._state_machine.current_state[1]

    @property
    def finished(self):
        """Return whether the node is finalized (its executable then ends)."""
        return self.lifecycle_state == "finalized"

    def destroy_node(self):
        """Destroy the node, and its lifecycle state machine, which holds the node's handle."""
        super().destroy_node()
        if not hasattr(self, "_state_machine"):
            return
        # rclpy 7.1.6 leaves the state machine, and through it the rcl node and its /rosout
        # publisher, alive until garbage collection: the log lines of the next node of the
        # same name in this process went out through that dead publisher.
        self._state_machine.destroy_when_not_in_use()

    def take_start_state(self):
        """
        Configure, and activate, as ``start_state`` asks.

        Raises ParameterError, naming the parameter, when ``configure`` refuses the
        parameters, and RuntimeError when a transition fails otherwise; the node is then
        destroyed (its name would otherwise stay taken in this process until garbage
        collection, and the log lines of the next node of that name lost).
        """
        self._diagnostics.update("ok", "unconfigured: waiting for configure")
        # A node left waiting for a transition says so, and how to give it, now and then:
        # otherwise an unconfigured controller sends nothing and says nothing.
        self.create_timer(WAITING_REPORT_PERIOD, self.report_waiting,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        steps = {"unconfigured": (), "inactive": ("configure",),
                 "active": ("configure", "activate")}[self.start_state]
        for step in steps:
            if getattr(self, f"trigger_{step}")() != SUCCESS:
                refused = self._refused
                self.destroy_node()
                if refused is not None:
                    raise refused           # each problem, as configure named them
                raise RuntimeError(f"{self.get_name()}: {step} failed (start_state "
                                   f"{self.start_state}); see the log above")
        self.report_waiting()

    def report_waiting(self):
        """Say which transition an unconfigured or inactive node waits for, and how to give it."""
        state, name = self.lifecycle_state, self.get_fully_qualified_name()
        if state == "unconfigured":
            self.get_logger().info(
                f"unconfigured: waiting for `ros2 lifecycle set {name} configure` (or start "
                f"with -p start_state:=active)")
        elif state == "inactive":
            self.get_logger().info(
                f"inactive: waiting for `ros2 lifecycle set {name} activate` (or start with "
                f"-p start_state:=active)")

    def before_exit(self):
        """Take the ``shutdown`` transition (SIGINT, SIGTERM): the output is made safe."""
        if self.lifecycle_state in PRIMARY_STATES:
            self.trigger_shutdown()

    def guarded(self, callback):
        """Return ``callback`` with an unexpected exception sent to error processing."""
        def run(*args):
            try:
                return callback(*args)
            except Exception as exc:    # a fault of this node: fail safe, do not die
                if not self.context.ok():
                    raise
                self.fail(exc, getattr(callback, "__name__", "a callback"))
        return run

    def fail(self, exc, where):
        """Go to error processing from a callback's exception ``exc`` (logged with ``where``)."""
        self.get_logger().error(f"{where}: {type(exc).__name__}: {exc}; going to error "
                                f"processing")
        self._fault = exc
        state = self.lifecycle_state
        # The lifecycle has no transition into error processing of its own: a transition
        # whose callback reports ERROR leads there.
        if state == "active":
            self.trigger_deactivate()
        elif state == "inactive":
            self.trigger_cleanup()

    # --- transitions --------------------------------------------------------------------
    def _transition(self, name, step):
        """Run one transition's work: SUCCESS, or ERROR (logged) on an exception."""
        try:
            step()
        except Exception as exc:
            # rclpy turns an exception into ERROR without a word; say what it was.
            self.get_logger().error(f"{name} failed: {type(exc).__name__}: {exc}")
            self._fault = exc
            return ERROR
        return SUCCESS

    def on_configure(self, state):
        """Build the settings from the parameters (refused: FAILURE, naming the parameter)."""
        try:
            settings = self._params.build()
        except VesselControlError as exc:
            self.refusal, self._refused = str(exc), exc
            self.get_logger().error(f"configure refused the parameters: {exc}")
            self._diagnostics.update("error", f"configure refused: {exc}")
            return FAILURE
        self.refusal = self._refused = None

        def configure():
            self._configure(settings)
            self._configured = True
        result = self._transition("configure", configure)
        if result == SUCCESS:
            self.get_logger().info("configured: inactive, waiting for activate")
            self._diagnostics.update("ok", "inactive: configured, waiting for activate")
        return result

    def on_activate(self, state):
        """Start the output."""
        return self._transition("activate", lambda: self._activate(self.settings))

    def on_deactivate(self, state):
        """Stop the output (or, after a fault, report ERROR for error processing)."""
        if self._fault is not None:
            return ERROR
        result = self._transition("deactivate", self._deactivate)
        if result == SUCCESS:
            self._diagnostics.update("ok", "inactive: deactivated, waiting for activate")
        return result

    def on_cleanup(self, state):
        """Undo ``configure``."""
        if self._fault is not None:
            return ERROR
        result = self._transition("cleanup", self._release)
        if result == SUCCESS:
            self._diagnostics.update("ok", "unconfigured: waiting for configure")
        return result

    def on_shutdown(self, state):
        """Make the output safe if it was active, release everything: finalized."""
        def shutdown():
            if state.label == "active":
                self._make_safe("shutting down")
            self._release()
        result = self._transition("shutdown", shutdown)
        self._diagnostics.update("ok", "finalized")
        return result

    def on_error(self, state):
        """Make the output safe, release everything and return to unconfigured."""
        fault, self._fault = self._fault, None
        try:
            self._make_safe(f"error processing ({type(fault).__name__}: {fault})")
            self._release()
        except Exception as exc:
            self.get_logger().error(f"error processing failed: {type(exc).__name__}: {exc}; "
                                    f"finalized")
            return FAILURE          # to finalized
        self._diagnostics.update("error", f"error processing after {type(fault).__name__}: "
                                          f"{fault}; unconfigured")
        return SUCCESS

    def _release(self):
        """Undo ``configure`` if it was done, and forget the settings."""
        if self._configured:
            self._configured = False
            self._cleanup()
        self._params.release()

    # --- what a subclass implements -----------------------------------------------------
    def _configure(self, settings):
        """Create what the settings decide (subscriptions, timers, the law)."""

    def _activate(self, settings):
        """Start the output."""

    def _deactivate(self):
        """Stop the output."""

    def _cleanup(self):
        """Destroy what :meth:`_configure` created."""

    def _make_safe(self, reason):
        """Send the safe output (the controller: one zero wrench)."""
