"""A node's fail-safe status on ``/diagnostics``, published on change and once a second."""

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType

from vessel_control.nodes.qos import QUIET_PUBLISHER

__all__ = ["DIAGNOSTICS_PERIOD", "DIAGNOSTIC_LEVELS", "DiagnosticsReporter"]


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
