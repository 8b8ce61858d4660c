"""
``vessel_markers``: the vessel, its reference and its command drawn for RViz and Foxglove.

Publishes ``markers`` (visualization_msgs/MarkerArray in the odometry's frame, so no
transform is needed: the hull to scale, the desired pose and the reference ahead, the
path travelled, the commanded wrench and, with ``thrusters``, one arrow per thruster;
:mod:`vessel_control.core.view`) and ``~/errors`` (sensor_msgs/JointState: ``e_x``,
``e_y``, ``e_psi`` and the band ``band_upper``, ``band_lower``, for a plot) at
``rate_hz`` of wall-clock time, from the latest ``odom``, ``reference``, ``cmd_wrench``
and ``thruster_cmd``. Those are read through a :class:`~vessel_control.nodes.tap.TopicTap`:
the node costs the loop nothing per message, only its own frames, and none of those
while nobody subscribes to what it publishes.
"""

import time

from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import MultiDOFJointTrajectory
from visualization_msgs.msg import MarkerArray

from vessel_control.core.errors import VesselControlError
from vessel_control.core.view import tracking_error
from vessel_control.messages.build import ns_to_stamp
from vessel_control.messages.cdr import odometry_from_cdr, wrench_from_cdr
from vessel_control.messages.horizon_cdr import horizon_from_cdr
from vessel_control.messages.markers import shapes_to_markers
from vessel_control.messages.read import (horizon_to_reference, MessageError,
                                          odometry_fields_to_state, wrench_fields_to_vector)
from vessel_control.messages.thrusters import thrusters_from_joint_state
from vessel_control.nodes.base import VesselNode
from vessel_control.nodes.executable import run
from vessel_control.nodes.qos import QUIET_PUBLISHER
from vessel_control.nodes.tap import tap_qos, TopicTap
from vessel_control.params.live import MARKER_PARAMETERS, marker_settings, MARKERS_NODE

__all__ = ["ERROR_NAMES", "VesselMarkers", "main"]

#: The joints of ``~/errors``: the tracking errors (m, m, rad) and the band's edges.
ERROR_NAMES = ("e_x", "e_y", "e_psi", "band_upper", "band_lower")


class VesselMarkers(VesselNode, name=MARKERS_NODE, parameters=MARKER_PARAMETERS,
                    build=marker_settings, diagnostics=False):
    """Draws the vessel from the loop's topics, at a wall-clock rate of its own."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        settings = self.settings
        self.view = settings.view()
        self._markers_pub = self.create_publisher(MarkerArray, "markers", 1,
                                                  event_callbacks=QUIET_PUBLISHER)
        self._errors_pub = self.create_publisher(JointState, "~/errors", 10,
                                                 event_callbacks=QUIET_PUBLISHER)
        self._tap = TopicTap(self, f"{MARKERS_NODE}_tap")
        self._tap.subscribe("odom", Odometry, tap_qos(1))
        self._tap.subscribe("reference", MultiDOFJointTrajectory, tap_qos(1, latched=True))
        self._tap.subscribe("cmd_wrench", WrenchStamped, tap_qos(1))
        if settings.layout is not None:
            self._tap.subscribe("thruster_cmd", JointState, tap_qos(1), raw=False)
        #: The latest of each input: pose (stamp ns, frame, eta), the last two references
        #: (the newest may start after the pose), wrench, thrusters.
        self.pose, self.references, self.tau, self.thrusters = None, [], None, None
        #: Frames published; wall-clock time (s) spent in the node's ticks.
        self.frames, self.busy_s = 0, 0.0
        self.create_timer(1.0 / settings.rate_hz, self._on_tick,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _take_inputs(self):
        """Read what the tap holds now; a malformed message is dropped and counted."""
        tap = self._tap
        for topic, read in (("odom", self._read_odometry), ("reference", self._read_reference),
                            ("cmd_wrench", self._read_wrench),
                            ("thruster_cmd", self._read_thrusters)):
            if topic == "thruster_cmd" and self.settings.layout is None:
                continue
            message = tap.latest(topic)
            if message is None:
                continue
            try:
                read(message)
            except (MessageError, VesselControlError) as exc:
                self.drop(topic, exc)

    def _read_odometry(self, data):
        stamp, frame_id, _, position, orientation, linear, angular = odometry_from_cdr(data)
        _, eta, _ = odometry_fields_to_state(stamp, position[0:2], orientation,
                                             (linear[0], linear[1], angular[2]))
        self.pose = (stamp, frame_id, eta)
        self.view.record(eta, stamp)

    def _read_reference(self, data):
        stamp, _, joints, offsets, values = horizon_from_cdr(data)
        self.references = (self.references + [horizon_to_reference(stamp, joints, offsets,
                                                                   values)])[-2:]

    def _read_wrench(self, data):
        _, _, force, torque = wrench_from_cdr(data)
        self.tau = wrench_fields_to_vector(force, torque, "cmd_wrench")[0]

    def _read_thrusters(self, msg):
        message = thrusters_from_joint_state(msg, self.settings.layout.names, "thruster_cmd",
                                             thrusts=True)
        self.thrusters = (message.angles, message.thrusts)

    def _on_tick(self):
        started = time.perf_counter()
        try:
            self._draw()
        finally:
            self.busy_s += time.perf_counter() - started

    def _draw(self):
        self._take_inputs()
        if self.pose is None:
            return
        wanted = (self._markers_pub.get_subscription_count(),
                  self._errors_pub.get_subscription_count())
        if not any(wanted):
            return
        stamp, frame_id, eta = self.pose
        reference = next((r for r in reversed(self.references) if r.covers(stamp)), None)
        shapes = self.view.frame(eta, stamp, reference, self.tau, self.thrusters)
        if wanted[0]:
            self._markers_pub.publish(shapes_to_markers(shapes, stamp, frame_id))
        if wanted[1] and reference is not None:
            e = tracking_error(eta, reference, stamp)
            band = self.settings.band
            msg = JointState(name=list(ERROR_NAMES), position=[*map(float, e), band, -band])
            msg.header.stamp = ns_to_stamp(stamp)
            msg.header.frame_id = frame_id
            self._errors_pub.publish(msg)
        self.frames += 1

    def destroy_node(self):
        tap = getattr(self, "_tap", None)      # none if the parameters were refused
        if tap is not None:
            tap.close()
        return super().destroy_node()


def main(args=None):
    """Run the marker node (``ros2 run vessel_control vessel_markers``)."""
    return run(VesselMarkers, args)
