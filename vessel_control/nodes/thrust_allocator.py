"""
``thrust_allocator``: each body wrench command turned into per-thruster commands.

Subscribes ``cmd_wrench`` (geometry_msgs/WrenchStamped in the body frame ``frame_id``),
``thruster_states`` (sensor_msgs/JointState, the thrusters now: the present speeds and
angles from which the allocation's rate limits count) and ``thruster_faults``
(sensor_msgs/JointState whose ``name`` lists the thrusters failed now; transient local,
so that a late allocator hears the last one). For each command it runs the core's
allocation (:class:`~vessel_control.core.thrusters.qp.QPAllocator`, or the clipped
pseudo-inverse) and publishes, with the command's stamp, ``thruster_cmd`` (JointState,
one joint per thruster: angle, shaft speed in rad/s, thrust;
:mod:`vessel_control.messages.thrusters`) and ``achieved_wrench`` (WrenchStamped in the
body frame: what the allocated thrusts deliver, the demand where it is within the limits).
``/diagnostics`` says which thrusters are saturated or failed and how long the allocation
took.

Failed thrusters are the ``failed`` parameter's (settable at runtime; an unknown name is
refused, naming it) together with the last ``thruster_faults``; they are allocated around
from the next command. Commands that are not finite, in another frame or older than the
last one, and states or faults that do not fit the layout are dropped, counted and warned
about; the last good one stands.

A managed node (:mod:`vessel_control.nodes.lifecycle`) like the controller: ``configure``
loads the layout and builds the allocator; **inactive**, it sends nothing; ``deactivate``,
error processing and a ``shutdown`` from active send one command of zero speeds (the
angles held). It starts in ``start_state``.
"""

import time

from geometry_msgs.msg import WrenchStamped
import numpy as np
from sensor_msgs.msg import JointState

from vessel_control.core.errors import VesselControlError
from vessel_control.messages.build import vector_to_wrench
from vessel_control.messages.cdr import wrench_from_cdr
from vessel_control.messages.read import MessageError, wrench_fields_to_vector
from vessel_control.messages.thrusters import (failed_from_joint_state,
                                               thrusters_from_joint_state,
                                               thrusters_to_joint_state)
from vessel_control.nodes.executable import run
from vessel_control.nodes.lifecycle import ManagedVesselNode
from vessel_control.nodes.qos import (LATCHED, offering_liveliness, QUIET_PUBLISHER,
                                      QUIET_SUBSCRIPTION)
from vessel_control.params.allocator import (ALLOCATOR_NODE, ALLOCATOR_PARAMETERS,
                                             allocator_settings)

__all__ = ["ThrustAllocatorNode", "main"]


class ThrustAllocatorNode(ManagedVesselNode, name=ALLOCATOR_NODE,
                          parameters=ALLOCATOR_PARAMETERS, build=allocator_settings):
    """Allocates each ``cmd_wrench`` to the thrusters of a layout."""

    IN_THE_LOOP = True

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._allocator = None
        self._active = False
        self._inputs = []
        self._states = None
        self._topic_failed = ()
        self._last_stamp = None
        #: Allocations made; commands refused as older than the last one.
        self.allocations = self.stale_commands = 0
        #: The last allocation (an AllocationResult) and its wall time (s), or None.
        self.last, self.allocation_time = None, None
        #: Per allocation, when kept (``keep_rows``): (stamp ns, at_limit) rows.
        self.rows = None
        # The outputs exist in every state, so that a stop can always go out.
        self._cmd_pub = self.create_publisher(JointState, "thruster_cmd",
                                              offering_liveliness(10),
                                              event_callbacks=QUIET_PUBLISHER)
        self._achieved_pub = self.create_publisher(WrenchStamped, "achieved_wrench", 10,
                                                   event_callbacks=QUIET_PUBLISHER)
        self.take_start_state()

    def keep_rows(self):
        """Keep each allocation's stamp and saturated thrusters in :attr:`rows` (a run)."""
        self.rows = []

    # --- lifecycle ----------------------------------------------------------------------
    def _configure(self, settings):
        """Build the allocator on the layout and subscribe."""
        self._allocator = settings.make_allocator()
        self._names = settings.layout.names
        self._states, self._topic_failed, self._last_stamp = None, (), None
        # thruster_states before cmd_wrench: the executor takes ready subscriptions in
        # their order, so the state published with an odometry is in hand when the
        # command answering it comes.
        self._inputs = [
            self.create_subscription(JointState, "thruster_states",
                                     self.guarded(self._on_states), 10,
                                     event_callbacks=QUIET_SUBSCRIPTION),
            self.create_subscription(WrenchStamped, "cmd_wrench",
                                     self.guarded(self._on_command), 10, raw=True,
                                     event_callbacks=QUIET_SUBSCRIPTION),
            self.create_subscription(JointState, "thruster_faults",
                                     self.guarded(self._on_faults), LATCHED,
                                     event_callbacks=QUIET_SUBSCRIPTION)]
        self.get_logger().info(
            f"thrusters {settings.layout.name} ({', '.join(self._names)}), allocation "
            f"{settings.method}, period {settings.period:g} s")

    def _activate(self, settings):
        self._active = True
        self._diagnostics.update("ok", "active: waiting for cmd_wrench")

    def _deactivate(self):
        self._make_safe("deactivated")

    def _cleanup(self):
        self._active = False
        for subscription in self._inputs:
            self.destroy_subscription(subscription)
        self._inputs, self._allocator = [], None

    def _make_safe(self, reason):
        """Send one command of zero speeds, the angles held; stop allocating."""
        self._active = False
        if self._allocator is None:
            return
        settings = self.settings
        frame = settings.frame_id if settings is not None else \
            self.get_parameter("frame_id").value
        angles = self._allocator.last.angles
        # A lockstep plant takes only the answer to its odometry: the last command's stamp.
        stamp = self._last_stamp if self._last_stamp is not None else \
            self.get_clock().now().nanoseconds
        n = len(self._names)
        self._cmd_pub.publish(thrusters_to_joint_state(self._names, stamp, frame,
                                                       np.zeros(n), angles, np.zeros(n)))
        self.get_logger().info(f"{reason}: sent zero shaft speeds")

    # --- state --------------------------------------------------------------------------
    @property
    def allocator(self):
        """Return the core allocator, or None unless configured."""
        return self._allocator

    @property
    def failed(self):
        """Return the names of the failed thrusters now: the parameter's and the topic's."""
        settings = self.settings
        given = () if settings is None else settings.failed
        return tuple(dict.fromkeys(given + self._topic_failed))

    def _apply_failed(self):
        self._allocator.failed = list(self.failed)
        self.get_logger().info(f"failed thrusters: {', '.join(self.failed) or 'none'}; "
                               f"allocated around from the next command")

    def _on_new_settings(self, settings, changed):
        if "failed" in changed and self._allocator is not None:
            self._apply_failed()

    def _diagnostic_values(self):
        values = {"lifecycle_state": self.lifecycle_state,
                  "dropped_messages": self.dropped_messages,
                  "stale_commands": self.stale_commands, "allocations": self.allocations}
        if self._allocator is not None:
            last = self.last
            saturated = [] if last is None else [
                name for name, flag in zip(self._names, last.at_limit) if flag]
            values.update({
                "failed_thrusters": ", ".join(self.failed) or "none",
                "saturated_thrusters": ", ".join(saturated) or "none",
                "allocation_time_ms": "-" if self.allocation_time is None
                else f"{1e3 * self.allocation_time:.3f}"})
        return values

    # --- inputs -------------------------------------------------------------------------
    def _on_states(self, msg):
        try:
            self._states = thrusters_from_joint_state(msg, self._names, "thruster_states")
        except MessageError as exc:
            self.drop("thruster_states", f"{exc}; the last good state is held")

    def _on_faults(self, msg):
        try:
            failed = failed_from_joint_state(msg, self._names)
        except MessageError as exc:
            self.drop("thruster_faults", f"{exc}; the failed thrusters are unchanged")
            return
        if failed != self._topic_failed:
            self._topic_failed = failed
            self._apply_failed()

    def _on_command(self, data):
        if not self._active:
            return
        settings = self.settings
        try:
            stamp, frame_id, force, torque = wrench_from_cdr(data)
            tau, _ = wrench_fields_to_vector(force, torque, "wrench")
        except MessageError as exc:
            self.drop("cmd_wrench", str(exc))
            return
        if frame_id != settings.frame_id:
            self.drop("cmd_wrench", f"header.frame_id must be the body frame "
                                    f"{settings.frame_id!r}, got {frame_id!r}")
            return
        if self._last_stamp is not None and stamp < self._last_stamp:
            self.stale_commands += 1
            self.drop("cmd_wrench", f"stamp {stamp * 1e-9:.3f} s is older than the last "
                                    f"command's ({self._last_stamp * 1e-9:.3f} s)")
            return
        started = time.perf_counter()
        try:
            result = self._allocator.allocate(tau, previous=self._states, dt=settings.period)
        except VesselControlError as exc:
            self.drop("cmd_wrench", f"the allocation refused it: {exc}")
            return
        self.allocation_time = time.perf_counter() - started
        self.last, self._last_stamp = result, stamp
        self.allocations += 1
        if self.rows is not None:
            self.rows.append((stamp, result.at_limit.copy()))
        self._cmd_pub.publish(thrusters_to_joint_state(
            self._names, stamp, settings.frame_id, result.speeds, result.angles,
            result.thrusts))
        self._achieved_pub.publish(vector_to_wrench(result.wrench, stamp, settings.frame_id))
        if result.at_limit.any():
            self._diagnostics.update("warn", "allocating: saturated " + ", ".join(
                name for name, flag in zip(self._names, result.at_limit) if flag))
        else:
            self._diagnostics.update("ok", "allocating")


def main(args=None):
    """Run the allocator (``ros2 run vessel_control thrust_allocator``)."""
    return run(ThrustAllocatorNode, args)
