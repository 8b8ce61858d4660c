"""``adaptive_controller``: controller O (or L) between odometry and wrench commands.

Subscribes ``odom`` (nav_msgs/Odometry) and ``reference`` (the generator's
MultiDOFJointTrajectory horizon). For each control step it takes the reference sample of
exactly the odometry's stamp (the point itself when a point has that stamp, the quintic
interpolation of its neighbours otherwise), runs the core law, and publishes
``cmd_wrench`` (WrenchStamped, body frame) and the law's internals on ``~/e``,
``~/e_dot``, ``~/s``, ``~/eta_d`` and, for controller O, ``~/z`` and ``~/k_hat``
(Vector3Stamped, x/y/psi components, stamped like the command).

Realtime mode steps on a ``rate_hz`` timer with the latest odometry and stamps its
output with the clock. Lockstep mode steps once per odometry message and stamps its
output with the odometry's stamp; an odometry whose stamp it already answered gets the
same answer again, without a second step.

Fail-safe behaviour (README, *Fail-safe behaviour*): once it has commanded, every cycle in which it
cannot compute a command from fresh data (odometry or reference older than
``state_timeout``, no reference covering the odometry, a failed step) sends a zero
wrench instead, with z and K_hat held; inputs that are non-finite, beyond
``input_limits`` or in other frames are dropped, and ones older than the last one used
ignored, each counted; a backward jump of the clock resets the law; a shutdown sends one
zero wrench. The status goes to ``/diagnostics``.
"""

from collections import deque

import numpy as np
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.clock import JumpThreshold
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from trajectory_msgs.msg import MultiDOFJointTrajectory

from vessel_control.params.controller import (CONTROLLER_NODE, CONTROLLER_PARAMETERS,
                                               controller_settings)
from vessel_control.core.adaptive import AdaptiveController
from vessel_control.core.errors import VesselControlError
from vessel_control.nodes.common import DiagnosticsReporter, ValidatedParameters, run
from vessel_control.messages.build import vector_stamped, vector_to_wrench
from vessel_control.messages.read import (MessageError, odometry_to_state,
                                          trajectory_msg_to_reference)
from vessel_control.nodes.trajectory_generator import LATCHED
from vessel_control.core.reference import unwrap_yaw

_THROTTLE = 5.0
#: Lockstep odometry comes from the simulator, reliable, so that no step is lost.
LOCKSTEP_ODOM_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
#: How long (s) a shutdown waits for the subscribers to acknowledge the zero wrench.
SHUTDOWN_ACK_TIMEOUT = 1.0
_ZERO = np.zeros(3)
#: Reference messages held for looking up the sample of an odometry's stamp.
REFERENCES_HELD = 10


class AdaptiveControllerNode(Node):
    """Runs the core's discrete-time law on odometry and a reference horizon."""

    NODE_NAME = CONTROLLER_NODE

    def __init__(self, **kwargs):
        super().__init__(CONTROLLER_NODE, **kwargs)
        self._params = ValidatedParameters(self, CONTROLLER_PARAMETERS, controller_settings,
                                           self._on_new_settings)
        settings = self._params.settings
        self._law = settings.make_law()
        # Enough horizons (the generator's come at 10 Hz) that odometry up to about
        # state_timeout old still finds its reference sample.
        self._references = deque(maxlen=REFERENCES_HELD)
        self._clear_inputs()
        self._commanded = False
        self._stale_reason = None
        self._warned_period = False
        #: Control steps taken.
        self.steps = 0
        #: Messages refused (non-finite or out-of-bound values, wrong frames, malformed).
        self.dropped_messages = 0
        #: Messages ignored for a stamp older than, or equal to, one already used.
        self.out_of_order_messages = 0
        #: Cycles answered with a zero wrench (stale input, no reference, failed step).
        self.zero_wrench_cycles = 0
        #: Steps that found no received reference covering the odometry's stamp.
        self.missing_reference = 0
        #: Resets of the law and its inputs after a backward jump of the clock.
        self.clock_resets = 0
        #: Messages received per input topic, whatever became of them.
        self.received = {"odom": 0, "reference": 0}

        if settings.mode == "lockstep":
            odom_qos = LOCKSTEP_ODOM_QOS
        elif settings.mode == "realtime":
            # Best effort accepts both sensor-data and reliable publishers.
            odom_qos = qos_profile_sensor_data
        else:
            raise ValueError(f"mode must be realtime or lockstep, got {settings.mode!r}")
        self.create_subscription(Odometry, "odom", self._on_odometry, odom_qos)
        self.create_subscription(MultiDOFJointTrajectory, "reference", self._on_reference,
                                 LATCHED)
        self._cmd_pub = self.create_publisher(WrenchStamped, "cmd_wrench", 10)
        names = ["e", "e_dot", "s", "eta_d"]
        if settings.law == "adaptive":
            names += ["z", "k_hat"]
        self._internal_pubs = {name: self.create_publisher(Vector3Stamped, f"~/{name}", 10)
                               for name in names}
        self._diagnostics = DiagnosticsReporter(self, self._diagnostic_values)
        self._diagnostics.update("ok", "waiting for odometry and a reference")
        # A backward jump (a simulation reset on /clock) invalidates the law's state and
        # every stamp held; rclpy calls this from the executor, as the clock is set.
        self._jump_handle = self.get_clock().create_jump_callback(
            JumpThreshold(min_forward=None, min_backward=Duration(nanoseconds=-1),
                          on_clock_change=False),
            post_callback=self._on_time_jump)
        if settings.mode == "realtime":
            self.create_timer(settings.dt, self._on_tick)

    @property
    def settings(self):
        """The validated :class:`~vessel_control.params.controller.ControllerSettings` in force."""
        return self._params.settings

    @property
    def law(self):
        """The core controller object (its ``state`` holds z and K_i for O)."""
        return self._law

    @property
    def internal_topics(self):
        """``{name: fully qualified topic}`` of the internals this node publishes."""
        return {name: pub.topic_name for name, pub in self._internal_pubs.items()}

    @property
    def odometry_stamp_ns(self):
        """Stamp (ns) of the newest odometry accepted, or None."""
        return self._odom_ns

    @property
    def reference_stamp_ns(self):
        """Stamp (ns) of the newest reference accepted, or None."""
        return self._reference_ns

    @property
    def references_held(self):
        """How many reference messages are held for lookups."""
        return len(self._references)

    @property
    def holding(self):
        """The reason the controller is sending a zero wrench, or None while it commands."""
        return self._stale_reason

    def _on_new_settings(self, settings, changed):
        law = settings.make_law()
        if isinstance(law, AdaptiveController) and isinstance(self._law, AdaptiveController):
            law.state = self._law.state   # new gains, same integrator and adaptive gains
        self._law = law

    def _clear_inputs(self):
        self._references.clear()
        self._reference_ns = None        # newest accepted reference's stamp
        self._used_reference_ns = None   # stamp of the reference of the last step
        self._odom_ns = None             # newest accepted odometry's stamp
        self._yaw = None
        self._latest = None
        self._pending = None
        self._answered_ns = None
        self._answer = ()

    def _diagnostic_values(self):
        settings = self.settings
        return {"mode": settings.mode, "law": settings.law,
                "state_timeout": settings.state_timeout, "steps": self.steps,
                "zero_wrench_cycles": self.zero_wrench_cycles,
                "dropped_messages": self.dropped_messages,
                "out_of_order_messages": self.out_of_order_messages,
                "missing_reference": self.missing_reference,
                "clock_resets": self.clock_resets,
                "odom_received": self.received["odom"],
                "reference_received": self.received["reference"]}

    # --- inputs -----------------------------------------------------------------------
    def _drop(self, topic, reason):
        self.dropped_messages += 1
        self.get_logger().warning(f"{topic}: dropped a message: {reason}",
                                  throttle_duration_sec=_THROTTLE)

    def _ignore(self, topic, reason):
        self.out_of_order_messages += 1
        self.get_logger().warning(f"{topic}: ignored a message: {reason}",
                                  throttle_duration_sec=_THROTTLE)

    def _on_reference(self, msg):
        self.received["reference"] += 1
        if msg.header.frame_id != self.settings.frame_id:
            self._drop("reference", f"header.frame_id must be {self.settings.frame_id!r}, "
                                    f"got {msg.header.frame_id!r}")
            return
        try:
            reference = trajectory_msg_to_reference(msg, self.settings.input_limits)
        except VesselControlError as exc:
            self._drop("reference", str(exc))
            return
        stamp = reference.first_ns
        if any(held.first_ns == stamp for held in self._references):
            self._ignore("reference", f"stamp {stamp * 1e-9:.9f} s is already held")
            return
        if self._used_reference_ns is not None and stamp < self._used_reference_ns:
            self._ignore("reference", f"stamp {stamp * 1e-9:.9f} s is older than the "
                                      f"reference in use")
            return
        self._references.append(reference)
        self._reference_ns = stamp if self._reference_ns is None else max(
            self._reference_ns, stamp)
        if self._pending is not None:
            self._answer_pending()

    def _on_odometry(self, msg):
        self.received["odom"] += 1
        settings = self.settings
        try:
            stamp, eta, nu = odometry_to_state(msg, settings.input_limits)
        except MessageError as exc:
            self._drop("odom", str(exc))
            return
        if msg.header.frame_id != settings.frame_id:
            self._drop("odom", f"header.frame_id must be {settings.frame_id!r}, "
                               f"got {msg.header.frame_id!r}")
            return
        if msg.child_frame_id != settings.body_frame_id:
            self._drop("odom", f"child_frame_id must be {settings.body_frame_id!r}, "
                               f"got {msg.child_frame_id!r}")
            return
        if settings.mode == "lockstep" and self._answered_ns is not None:
            if stamp == self._answered_ns:
                # Answered already (the plant re-sends until it hears): the same answer.
                self.out_of_order_messages += 1
                for publisher, message in self._answer:
                    publisher.publish(message)
                return
            if stamp < self._answered_ns:
                self._ignore("odom", f"stamp {stamp * 1e-9:.9f} s is older than the last "
                                     f"answered one")
                return
            self._check_period(stamp - self._answered_ns)
        if self._pending is not None and self._pending[0] == stamp:
            self.out_of_order_messages += 1
            return    # the same odometry again while waiting for a reference
        if self._odom_ns is not None and stamp <= self._odom_ns:
            self._ignore("odom", f"stamp {stamp * 1e-9:.9f} s is not newer than the last "
                                 f"one, {self._odom_ns * 1e-9:.9f} s")
            return
        self._odom_ns = stamp
        eta[2] = self._unwrap(eta[2])
        if settings.mode == "lockstep":
            self._pending = (stamp, eta, nu)
            self._answer_pending()
        else:
            self._latest = (stamp, eta, nu)

    def _unwrap(self, yaw):
        # Keep the measured yaw continuous, as the plant's own, across +-pi.
        self._yaw = yaw if self._yaw is None else unwrap_yaw(self._yaw, yaw)
        return self._yaw

    def _check_period(self, step_ns):
        expected = 1e9 / self.settings.rate_hz
        if not self._warned_period and abs(step_ns - expected) > 1.0:
            self._warned_period = True
            self.get_logger().warning(
                f"odometry stamps are {step_ns * 1e-9:g} s apart but rate_hz gives a control "
                f"period of {expected * 1e-9:g} s; the discrete law assumes its period "
                f"(warned once)")

    def _reference_at(self, stamp):
        """``(sample, reference stamp)`` of the newest reference covering ``stamp``."""
        for reference in reversed(self._references):
            if reference.covers(stamp):
                return reference.sample(stamp), reference.first_ns
        return None, None

    def _stale(self, now):
        """Why the inputs are too old at ``now`` (ns) to command, or None."""
        timeout = self.settings.state_timeout
        if self._latest is not None:
            age = (now - self._latest[0]) * 1e-9
            if age > timeout:
                return (f"odometry older than state_timeout {timeout:g} s",
                        f"the latest odometry is {age:.3f} s old")
        age = (now - self._reference_ns) * 1e-9
        if age > timeout:
            return (f"reference older than state_timeout {timeout:g} s",
                    f"the latest reference is {age:.3f} s old")
        return None

    # --- stepping ---------------------------------------------------------------------
    def _answer_pending(self):
        stamp, eta, nu = self._pending
        if not self._references:
            self.get_logger().info("waiting for the first reference",
                                   throttle_duration_sec=_THROTTLE)
            return
        stale = self._stale(stamp)
        if stale is not None:
            self._pending = None
            self._answered_ns = stamp
            self._answer = self._hold(stamp, *stale)
            return
        sample, reference_ns = self._reference_at(stamp)
        if sample is None:
            self.missing_reference += 1
            self.get_logger().warning(
                f"no reference covers t = {stamp * 1e-9:.3f} s yet; waiting for one",
                throttle_duration_sec=_THROTTLE)
            return
        self._pending = None
        self._answered_ns = stamp
        self._answer = self._step(stamp, eta, nu, sample, reference_ns)

    def _on_tick(self):
        """Realtime control timer."""
        now = self.get_clock().now().nanoseconds
        if self._latest is None or not self._references:
            missing = "odometry" if self._latest is None else "reference"
            if self._commanded:
                self._hold(now, f"no {missing} received since the last reset",
                           f"no {missing} received since the last reset")
            else:
                self.get_logger().info(f"waiting for {missing}",
                                       throttle_duration_sec=_THROTTLE)
            return
        stamp, eta, nu = self._latest
        stale = self._stale(now)
        if stale is not None:
            if self._commanded:
                self._hold(now, *stale)
            else:
                self.get_logger().warning(f"{stale[1]}; not commanding",
                                          throttle_duration_sec=_THROTTLE)
            return
        sample, reference_ns = self._reference_at(stamp)
        if sample is None:
            self.missing_reference += 1
            reason = f"no reference covers the odometry of t = {stamp * 1e-9:.3f} s"
            if self._commanded:
                self._hold(now, "no reference covers the odometry's stamp", reason)
            else:
                self.get_logger().warning(f"{reason}; not commanding",
                                          throttle_duration_sec=_THROTTLE)
            return
        self._step(now, eta, nu, sample, reference_ns)

    def _hold(self, stamp, status, detail):
        """Send a zero wrench stamped ``stamp``, z and K_hat untouched; ``[(pub, msg)]``."""
        self.zero_wrench_cycles += 1
        if self._stale_reason is None:
            self.get_logger().warning(
                f"{detail}: sending a zero wrench until fresh data arrives "
                f"(z and K_hat held)")
        self._stale_reason = status
        self._diagnostics.update("warn", f"zero wrench: {status}")
        msg = vector_to_wrench(_ZERO, stamp, self.settings.body_frame_id)
        self._cmd_pub.publish(msg)
        return [(self._cmd_pub, msg)]

    def _step(self, stamp, eta, nu, sample, reference_ns):
        """One step of the core law; publishes and returns ``[(publisher, message)]``."""
        settings = self.settings
        adaptive = isinstance(self._law, AdaptiveController)
        before = self._law.state if adaptive else None
        try:
            out = self._law.step(eta, nu, *sample)
        except VesselControlError as exc:
            return self._hold(stamp, "the control step failed", f"control step failed: {exc}")
        values = {"e": out.e, "e_dot": out.e_dot, "s": out.s, "eta_d": sample[0],
                  "z": out.z, "k_hat": out.k_hat}
        after = self._law.state if adaptive else None
        if not (np.all(np.isfinite(out.tau)) and all(
                np.all(np.isfinite(v)) for v in values.values()) and (
                not adaptive or np.all(np.isfinite(after.z)) and
                np.all(np.isfinite(after.k_hat)))):
            if adaptive:
                self._law.state = before
            return self._hold(stamp, "the control step gave non-finite values",
                              f"control step gave a non-finite command {out.tau}; "
                              f"state restored")
        if self._stale_reason is not None:
            self.get_logger().info(
                f"fresh data again ({self._stale_reason} before); commanding, with z and "
                f"K_hat as held")
            self._stale_reason = None
        self._diagnostics.update("ok", "commanding")
        answer = []
        for name, publisher in self._internal_pubs.items():
            frame = "" if name == "k_hat" else settings.frame_id
            answer.append((publisher, vector_stamped(values[name], stamp, frame)))
        answer.append((self._cmd_pub, vector_to_wrench(out.tau, stamp, settings.body_frame_id)))
        for publisher, message in answer:
            publisher.publish(message)
        self.steps += 1
        self._commanded = True
        self._used_reference_ns = reference_ns
        return answer

    # --- clock jumps and shutdown -----------------------------------------------------
    def _on_time_jump(self, jump):
        """A backward jump of the node's clock: reset the law and forget every stamp."""
        delta = jump.delta.nanoseconds
        if delta >= 0:
            return
        self._law.reset()
        self._clear_inputs()
        self.clock_resets += 1
        self.get_logger().warning(
            f"the clock jumped back by {-delta * 1e-9:.3f} s: controller state reset "
            f"(z = 0, K_hat = K_hat(0)) and held odometry and references discarded")
        self._diagnostics.update("warn", "clock jumped back: state reset")

    def on_shutdown(self):
        """Send one zero wrench and wait (bounded) for its subscribers to have it."""
        msg = vector_to_wrench(_ZERO, self.get_clock().now().nanoseconds,
                               self.settings.body_frame_id)
        self._cmd_pub.publish(msg)
        self._cmd_pub.wait_for_all_acked(Duration(seconds=SHUTDOWN_ACK_TIMEOUT))
        self.get_logger().info("shutting down: sent a zero wrench")


def main(args=None):
    """Run the controller (``ros2 run vessel_control adaptive_controller``)."""
    return run(AdaptiveControllerNode, args)
