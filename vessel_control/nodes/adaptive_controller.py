"""
``adaptive_controller``: controller O (or L) between odometry and wrench commands.

Subscribes ``odom`` (nav_msgs/Odometry), ``reference`` (the generator's
MultiDOFJointTrajectory horizon) and, with ``anti_windup.achieved_wrench``, a thrust
allocator's ``achieved_wrench`` (:mod:`vessel_control.nodes.achieved`). For each control
step it takes the reference sample of exactly the odometry's stamp (quintic interpolation
between points), runs the core law, and publishes ``cmd_wrench`` (WrenchStamped, body
frame) and the law's internals on ``~/internals``: one ``sensor_msgs/JointState`` per
step, stamped like the command, whose ``name`` lists the fields ``e.x``, ``e.y``,
``e.psi``, then ``e_dot.*``, ``s.*``, ``eta_d.*`` and, for controller O, ``z.*`` and
``k_hat.0`` .. ``k_hat.2``, and whose ``position`` holds their values.

Lockstep mode steps once per odometry and stamps its output with the odometry's stamp
(an odometry already answered gets the same answer again); realtime mode steps per
odometry or on a ``rate_hz`` timer (``trigger``). The fail-safe rules are the core's
:class:`~vessel_control.core.safety.supervisor.ControlSupervisor`; this node drops
malformed messages and ones in other frames, resets the law on a backward jump of the
clock and reports its status on ``/diagnostics``.

A managed node (:mod:`vessel_control.nodes.lifecycle`): ``configure`` builds the law and
subscribes; **inactive**, it publishes nothing; ``activate`` commands from z = 0, K_hat(0)
or, with ``activate_from: held``, from z and K_hat as held; ``deactivate``, error processing
and a ``shutdown`` from active send one zero wrench. It starts in ``start_state``. A start
that joins a running vessel is bumpless (``restart.initial_command``,
:mod:`vessel_control.core.safety.bumpless`).
"""

from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
import numpy as np
from rclpy.qos import qos_profile_sensor_data, QoSProfile, ReliabilityPolicy
from rclpy.timer import Timer
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import MultiDOFJointTrajectory

from vessel_control.core.laws.adaptive import AdaptiveController
from vessel_control.core.safety.rules import COMMAND, IGNORE, REPEAT, WAIT, ZERO
from vessel_control.core.safety.supervisor import ControlSupervisor
from vessel_control.messages.build import InternalsMessage, vector_to_wrench
from vessel_control.messages.cdr import (JointStateSerializer, odometry_from_cdr,
                                         planar_wrench_to_cdr, wrench_from_cdr)
from vessel_control.messages.horizon_cdr import horizon_from_cdr
from vessel_control.messages.read import (horizon_to_reference, MessageError,
                                          odometry_fields_to_state, wrench_fields_to_vector)
from vessel_control.nodes.achieved import AchievedWrenchInput
from vessel_control.nodes.controller_outputs import ControllerOutputs, SHUTDOWN_ACK_TIMEOUT
from vessel_control.nodes.executable import run
from vessel_control.nodes.lifecycle import ManagedVesselNode
from vessel_control.nodes.publisher_watch import LivelinessWatch, PublisherWatch
from vessel_control.nodes.qos import (LATCHED, offering_liveliness, QUIET_PUBLISHER,
                                      QUIET_SUBSCRIPTION)
from vessel_control.params.controller import (CONTROLLER_NODE, CONTROLLER_PARAMETERS,
                                              controller_settings)

__all__ = ["AdaptiveControllerNode", "LOCKSTEP_ODOM_QOS", "SHUTDOWN_ACK_TIMEOUT", "main"]

#: Lockstep odometry comes from the simulator, reliable, so that no step is lost.
LOCKSTEP_ODOM_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
_ZERO = np.zeros(3)


class AdaptiveControllerNode(ControllerOutputs, ManagedVesselNode, name=CONTROLLER_NODE,
                             parameters=CONTROLLER_PARAMETERS, build=controller_settings):
    """Runs the core's discrete-time law on odometry and a reference horizon."""

    IN_THE_LOOP = True

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._supervisor = None
        self._active = False
        self._warned_period = False
        self._answer = ()
        self._inputs = []
        self._achieved = None           # the achieved_wrench input (anti_windup.*), if any
        #: Resets of the law and its inputs after a backward jump of the clock.
        self.clock_resets = 0
        #: Messages received per input topic, whatever became of them.
        self.received = {"odom": 0, "reference": 0}
        # The outputs exist in every state, so that a zero wrench can always go out and
        # the subscribers are matched before the first command.
        # Offering a liveliness lease: a plant that watches it learns of this node's
        # death within the lease, not the graph's 20 s.
        self._cmd_pub = self.create_publisher(WrenchStamped, "cmd_wrench",
                                              offering_liveliness(10),
                                              event_callbacks=QUIET_PUBLISHER)
        self._internals_pub = self.create_publisher(JointState, "~/internals", 10,
                                                    event_callbacks=QUIET_PUBLISHER)
        # Another controller on this cmd_wrench, another source on this odom: seen on the
        # graph; refused by multiple_publishers.
        self._commanders = PublisherWatch(self, ["cmd_wrench", "odom"], "no command")
        self.on_backward_jump(self._on_time_jump)
        self.take_start_state()

    # --- lifecycle ----------------------------------------------------------------------
    def _configure(self, settings):
        """Build the law under its fail-safe supervisor, subscribe, start the timer."""
        lockstep = settings.mode == "lockstep"
        per_odometry = lockstep or settings.trigger == "odometry"
        self._supervisor = ControlSupervisor(settings.make_law(), settings.state_timeout,
                                             lockstep, per_odometry, settings.restart_rule,
                                             settings.start_rule)
        names = ["e", "e_dot", "s", "eta_d"] + (["z", "k_hat"] if settings.law == "adaptive"
                                                else [])
        self._internals = InternalsMessage(names, settings.frame_id)
        self._internals_bytes = JointStateSerializer(settings.frame_id, self._internals.fields)
        # In realtime best effort accepts both sensor-data and reliable publishers.
        # Odometry and references are read from their serialized bytes: the fields the law
        # needs, checked as odometry_to_state and trajectory_msg_to_reference do, without
        # rclpy building the whole message (a 31-point horizon took 630 µs to convert).
        self._inputs = [
            self.create_subscription(Odometry, "odom", self.guarded(self._on_odometry),
                                     LOCKSTEP_ODOM_QOS if lockstep else qos_profile_sensor_data,
                                     raw=True, event_callbacks=QUIET_SUBSCRIPTION),
            self.create_subscription(MultiDOFJointTrajectory, "reference",
                                     self.guarded(self._on_reference), LATCHED, raw=True,
                                     event_callbacks=QUIET_SUBSCRIPTION)]
        if settings.achieved_wrench:
            self._achieved = AchievedWrenchInput(self, lambda: self._supervisor.law,
                                                 settings.body_frame_id)
            self._inputs.append(self._achieved.subscription)
        if not lockstep:
            # What the vessel is getting before this node commands: the last command on
            # cmd_wrench (a previous instance's), for a bumpless start. Best effort and
            # volatile match any commander. Not in lockstep, where it would take every
            # one of the node's own commands at the loop's rate.
            self._inputs.append(self.create_subscription(
                WrenchStamped, "cmd_wrench", self.guarded(self._on_command_heard),
                qos_profile_sensor_data, raw=True, event_callbacks=QUIET_SUBSCRIPTION))
            # The odometry's publisher gone (its process killed): known within the
            # liveliness lease, where the graph keeps it for the DDS lease.
            self._inputs.append(LivelinessWatch(
                self, "odom", Odometry, "odometry publisher",
                "a zero wrench until fresh odometry arrives (z and K_hat held)",
                self.guarded(self._on_source)).subscription)
            # Stepping per odometry, the timer only watches the odometry's age.
            self._inputs.append(self.create_timer(settings.dt, self.guarded(
                self._on_watchdog if per_odometry else self._on_tick)))

    def _activate(self, settings):
        """Command from z = 0, K_hat(0), or from z and K_hat as held (``activate_from``)."""
        held = settings.activate_from == "held"
        self._supervisor.restart(keep_state=held)
        self._answer = ()
        self._active = True
        self.get_logger().info(f"active: commanding from "
                               f"{'z and K_hat as held' if held else 'z = 0, K_hat(0)'} "
                               f"(t = {self.get_clock().now().nanoseconds * 1e-9:.3f} s)")
        self._diagnostics.update("ok", "active: waiting for odometry and a reference")

    def _deactivate(self):
        """Stop commanding: one zero wrench; z and K_hat are held."""
        self._supervisor.pause()
        self._make_safe("deactivated")

    def _cleanup(self):
        """Destroy the subscriptions, the timer and the law."""
        self._active = False
        for entity in self._inputs:
            (self.destroy_timer if isinstance(entity, Timer) else self.destroy_subscription)(
                entity)
        self._inputs = []
        self._supervisor, self._achieved = None, None
        self._answer = ()

    # --- state --------------------------------------------------------------------------
    @property
    def supervisor(self):
        """Return the core's :class:`ControlSupervisor`: the law, its inputs, the counts."""
        return self._supervisor

    @property
    def law(self):
        """Return the core controller object (its ``state`` holds z and K_i for O)."""
        return self._supervisor.law

    @property
    def internal_names(self):
        """Return the internals this node publishes, in order (``z``, ``k_hat``: law O only)."""
        return self._internals.names

    @property
    def internals_topic(self):
        """Return the fully qualified topic of the internals (``~/internals``)."""
        return self._internals_pub.topic_name

    def _on_new_settings(self, settings, changed):
        law, old = settings.make_law(), self._supervisor.law
        # A bis-scaled law (core.laws.scaling) holds controller O as its .law.
        if all(isinstance(getattr(x, "law", x), AdaptiveController) for x in (law, old)):
            law.state = old.state   # new gains, same integrator and adaptive gains
        self._supervisor.law = law
        self._supervisor.state_timeout = settings.state_timeout
        self._supervisor.restart_rule = settings.restart_rule
        self._supervisor.start_rule = settings.start_rule

    def _diagnostic_values(self):
        values = {"lifecycle_state": self.lifecycle_state,
                  "dropped_messages": self.dropped_messages, "clock_resets": self.clock_resets,
                  "odom_received": self.received["odom"],
                  "reference_received": self.received["reference"]}
        settings, supervisor = self.settings, self._supervisor
        if settings is not None and supervisor is not None:
            values.update({"mode": settings.mode, "law": settings.law,
                           "state_timeout": settings.state_timeout, "steps": supervisor.steps,
                           "zero_wrench_cycles": supervisor.zero_wrench_cycles,
                           "out_of_order_messages": supervisor.out_of_order,
                           "missing_reference": supervisor.missing_reference,
                           "vessel_restarts": supervisor.restarts})
        return values

    # --- inputs -----------------------------------------------------------------------
    def _on_reference(self, data):
        self.received["reference"] += 1
        try:
            stamp, frame_id, joint_names, offsets, values = horizon_from_cdr(data)
        except MessageError as exc:
            self.drop("reference", str(exc))
            return
        if frame_id != self.settings.frame_id:
            self.drop("reference", f"header.frame_id must be {self.settings.frame_id!r}, "
                                   f"got {frame_id!r}")
            return
        try:
            reference = horizon_to_reference(stamp, joint_names, offsets, values,
                                             self.settings.input_limits)
        except MessageError as exc:
            self.drop("reference", str(exc))
            return
        self._act(self._supervisor.add_reference(reference), "reference")

    def _on_command_heard(self, data):
        """Hold the last command on cmd_wrench until this node's first (a bumpless start)."""
        if self._supervisor.commanded:
            return                 # its own from now on
        try:
            stamp, frame_id, force, torque = wrench_from_cdr(data)
            tau, _ = wrench_fields_to_vector(force, torque, "wrench")
        except MessageError:
            return                 # not a command the vessel takes: the plant drops it too
        if frame_id == self.settings.body_frame_id:
            self._supervisor.heard_command(stamp, tau)

    def _on_source(self, change, text):
        """Answer the odometry's publisher gone with a zero wrench at once."""
        if change == "lost":
            self._diagnostics.update("warn", "odometry publisher gone: zero wrench")
            if self._active:
                decision = self._supervisor.source_lost(self.get_clock().now().nanoseconds,
                                                        text)
                decision.starts_outage = False     # the watch has said so
                self._act(decision, "odom")

    def _on_odometry(self, data):
        self.received["odom"] += 1
        if not self._active:
            return                 # inactive: the law does not step
        settings = self.settings
        try:
            stamp, frame_id, child_frame_id, position, orientation, linear, angular = \
                odometry_from_cdr(data)
            stamp, eta, nu = odometry_fields_to_state(
                stamp, position[0:2], orientation, (linear[0], linear[1], angular[2]),
                settings.input_limits)
        except MessageError as exc:
            self.drop("odom", str(exc))
            return
        for field, frame, expected in (("header.frame_id", frame_id, settings.frame_id),
                                       ("child_frame_id", child_frame_id,
                                        settings.body_frame_id)):
            if frame != expected:
                self.drop("odom", f"{field} must be {expected!r}, got {frame!r}")
                return
        answered = self._supervisor.answered_ns
        if settings.mode == "lockstep" and answered is not None and stamp > answered:
            self._check_period(stamp - answered)
        if self._commanders.blocked:
            return                 # refusing to act: the law is not stepped, z and K_hat held
        self._act(self._supervisor.add_odometry(stamp, eta, nu), "odom")

    def _check_period(self, step_ns):
        expected = 1e9 / self.settings.rate_hz
        if not self._warned_period and abs(step_ns - expected) > 1.0:
            self._warned_period = True
            self.get_logger().warning(
                f"odometry stamps are {step_ns * 1e-9:g} s apart but rate_hz gives a control "
                f"period of {expected * 1e-9:g} s; the discrete law assumes its period "
                f"(warned once)")

    def _on_tick(self):
        """Realtime control timer (``trigger: timer``)."""
        if self._active and not self._commanders.blocked:
            self._act(self._supervisor.tick(self.get_clock().now().nanoseconds), "tick")

    def _on_watchdog(self):
        """Realtime, stepping on each odometry: zero wrenches while the odometry is stale."""
        if self._active and not self._commanders.blocked:
            self._act(self._supervisor.watchdog(self.get_clock().now().nanoseconds),
                      "watchdog")

    # --- outputs ----------------------------------------------------------------------
    def _act(self, decision, topic):
        """Publish, log or do nothing, as the supervisor decided (nothing while inactive)."""
        action = decision.action
        if decision.restarted is not None:
            self._on_vessel_restart(decision.restarted)
        if not self._active:
            return
        if action == COMMAND:
            # The command goes out first; the internals, the logs and the diagnostics after.
            out, stamp = decision.output, decision.stamp
            command = planar_wrench_to_cdr(out.tau, stamp, self.settings.body_frame_id)
            refused = self._commanders.blocked    # several publishers, multiple_publishers
            if not refused:
                self._cmd_pub.publish(command)
            self._answer = [(self._cmd_pub, command), self._internals_of(decision)]
            if not refused:
                self._internals_pub.publish(self._answer[1][1])
            return
        if action == ZERO:
            if decision.starts_outage:
                self.get_logger().warning(
                    f"{decision.detail}: sending a zero wrench until fresh data arrives "
                    f"(z and K_hat held)")
            self._diagnostics.update("warn", f"zero wrench: {decision.status}")
            self._answer = [(self._cmd_pub, vector_to_wrench(
                _ZERO, decision.stamp, self.settings.body_frame_id))]
        elif action == REPEAT:
            pass                   # the same answer again, below
        elif action == IGNORE:
            self.warn_throttled(f"{topic}: ignored a message: {decision.detail}")
            return
        elif action == WAIT:
            (self.warn_throttled if decision.warn else self.info_throttled)(decision.detail)
            return
        else:
            return
        if self._commanders.blocked:
            return                 # several publishers, multiple_publishers: refuse
        for publisher, message in self._answer:
            publisher.publish(message)

    # --- clock jumps -------------------------------------------------------------------
    def _on_time_jump(self, jump):
        """Handle a backward jump of the node's clock: reset the law and forget every stamp."""
        if self._supervisor is None:
            return                 # unconfigured: no law, no stamps
        self._supervisor.reset()
        self._answer = ()
        self.clock_resets += 1
        self.get_logger().warning(
            f"the clock jumped back by {-jump.delta.nanoseconds * 1e-9:.3f} s: controller "
            f"state reset (z = 0, K_hat = K_hat(0)) and held odometry and references "
            f"discarded")
        self._diagnostics.update("warn", "clock jumped back: state reset")

    def _on_vessel_restart(self, reason):
        """Say that an odometry revealed a restart of the vessel and the law was reset."""
        self._answer = ()
        self.get_logger().warning(
            f"{reason}: the vessel or its simulator restarted; controller state reset "
            f"(z = 0, K_hat = K_hat(0))")
        self._diagnostics.update("warn", "vessel restarted: state reset")


def main(args=None):
    """Run the controller (``ros2 run vessel_control adaptive_controller``)."""
    return run(AdaptiveControllerNode, args)
