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
"""

from collections import deque

import numpy as np
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from trajectory_msgs.msg import MultiDOFJointTrajectory

from vessel_control.config import CONTROLLER_NODE, CONTROLLER_PARAMETERS, controller_settings
from vessel_control.control import AdaptiveController
from vessel_control.errors import VesselControlError
from vessel_control.nodes.common import ValidatedParameters, run
from vessel_control.nodes.conversions import (MessageError, odometry_to_state,
                                              trajectory_msg_to_reference, vector_stamped,
                                              vector_to_wrench)
from vessel_control.nodes.trajectory_generator import LATCHED
from vessel_control.reference import unwrap_yaw

_THROTTLE = 5.0
#: Lockstep odometry comes from the simulator, reliable, so that no step is lost.
LOCKSTEP_ODOM_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


class AdaptiveControllerNode(Node):
    """Runs the core's discrete-time law on odometry and a reference horizon."""

    NODE_NAME = CONTROLLER_NODE

    def __init__(self, **kwargs):
        super().__init__(CONTROLLER_NODE, **kwargs)
        self._params = ValidatedParameters(self, CONTROLLER_PARAMETERS, controller_settings,
                                           self._on_new_settings)
        settings = self._params.settings
        self._law = settings.make_law()
        self._references = deque(maxlen=2)
        self._yaw = None
        self._latest = None
        self._pending = None
        self._answered_ns = None
        self._answer = ()
        self._warned_period = False
        #: Control steps taken.
        self.steps = 0
        #: Messages refused (non-finite values, wrong frames, malformed reference).
        self.dropped_messages = 0
        #: Steps that found no received reference covering the odometry's stamp.
        self.missing_reference = 0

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
        if settings.mode == "realtime":
            self.create_timer(settings.dt, self._on_tick)

    @property
    def settings(self):
        """The validated :class:`~vessel_control.config.ControllerSettings` in force."""
        return self._params.settings

    @property
    def law(self):
        """The core controller object (its ``state`` holds z and K_i for O)."""
        return self._law

    @property
    def internal_topics(self):
        """``{name: fully qualified topic}`` of the internals this node publishes."""
        return {name: pub.topic_name for name, pub in self._internal_pubs.items()}

    def _on_new_settings(self, settings, changed):
        law = settings.make_law()
        if isinstance(law, AdaptiveController) and isinstance(self._law, AdaptiveController):
            law.state = self._law.state   # new gains, same integrator and adaptive gains
        self._law = law

    # --- inputs -----------------------------------------------------------------------
    def _drop(self, topic, reason):
        self.dropped_messages += 1
        self.get_logger().warning(f"{topic}: dropped a message: {reason}",
                                  throttle_duration_sec=_THROTTLE)

    def _on_reference(self, msg):
        if msg.header.frame_id != self.settings.frame_id:
            self._drop("reference", f"header.frame_id must be {self.settings.frame_id!r}, "
                                    f"got {msg.header.frame_id!r}")
            return
        try:
            reference = trajectory_msg_to_reference(msg)
        except VesselControlError as exc:
            self._drop("reference", str(exc))
            return
        self._references.append(reference)
        if self._pending is not None:
            self._answer_pending()

    def _on_odometry(self, msg):
        settings = self.settings
        try:
            stamp, eta, nu = odometry_to_state(msg)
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
                for publisher, message in self._answer:
                    publisher.publish(message)
                return
            if stamp < self._answered_ns:
                self._drop("odom", f"stamp {stamp * 1e-9:.9f} s is older than the last "
                                   f"answered one")
                return
            self._check_period(stamp - self._answered_ns)
        if self._pending is not None and self._pending[0] == stamp:
            return    # the same odometry again while waiting for a reference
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
        for reference in reversed(self._references):
            if reference.covers(stamp):
                return reference.sample(stamp)
        return None

    # --- stepping ---------------------------------------------------------------------
    def _answer_pending(self):
        stamp, eta, nu = self._pending
        sample = self._reference_at(stamp)
        if sample is None:
            if not self._references:
                self.get_logger().info("waiting for the first reference",
                                       throttle_duration_sec=_THROTTLE)
                return
            self.missing_reference += 1
            self.get_logger().warning(
                f"no reference covers t = {stamp * 1e-9:.3f} s yet; waiting for one",
                throttle_duration_sec=_THROTTLE)
            return
        self._pending = None
        answer = self._step(stamp, eta, nu, sample)
        if answer is not None:
            self._answered_ns = stamp
            self._answer = answer

    def _on_tick(self):
        """Realtime control timer."""
        if self._latest is None:
            self.get_logger().info("waiting for odometry", throttle_duration_sec=_THROTTLE)
            return
        stamp, eta, nu = self._latest
        now = self.get_clock().now().nanoseconds
        age = (now - stamp) * 1e-9
        if age > self.settings.odom_timeout:
            self.get_logger().warning(
                f"latest odometry is {age:.3f} s old (odom_timeout "
                f"{self.settings.odom_timeout:g} s); not commanding",
                throttle_duration_sec=_THROTTLE)
            return
        sample = self._reference_at(stamp)
        if sample is None:
            self.missing_reference += 1
            self.get_logger().warning(
                f"no reference covers the odometry of t = {stamp * 1e-9:.3f} s; "
                f"not commanding", throttle_duration_sec=_THROTTLE)
            return
        self._step(now, eta, nu, sample)

    def _step(self, stamp, eta, nu, sample):
        """One step of the core law; publishes and returns ``[(publisher, message)]``."""
        settings = self.settings
        try:
            out = self._law.step(eta, nu, *sample)
        except VesselControlError as exc:
            self.get_logger().error(f"control step failed: {exc}",
                                    throttle_duration_sec=_THROTTLE)
            return None
        if not np.all(np.isfinite(out.tau)):
            self.get_logger().error(f"control step gave a non-finite command {out.tau}; "
                                    f"not sent", throttle_duration_sec=_THROTTLE)
            return None
        values = {"e": out.e, "e_dot": out.e_dot, "s": out.s, "eta_d": sample[0],
                  "z": out.z, "k_hat": out.k_hat}
        answer = []
        for name, publisher in self._internal_pubs.items():
            frame = "" if name == "k_hat" else settings.frame_id
            answer.append((publisher, vector_stamped(values[name], stamp, frame)))
        answer.append((self._cmd_pub, vector_to_wrench(out.tau, stamp, settings.body_frame_id)))
        for publisher, message in answer:
            publisher.publish(message)
        self.steps += 1
        return answer


def main(args=None):
    """Run the controller (``ros2 run vessel_control adaptive_controller``)."""
    return run(AdaptiveControllerNode, args)
