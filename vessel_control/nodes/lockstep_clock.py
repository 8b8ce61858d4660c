"""
``lockstep_clock``: one simulated clock for a fleet of vessels in lockstep.

Publishes ``/clock``; subscribes each vessel's command (``/<vessel>/cmd_wrench``, only
its stamp is read). Step ``k`` ends when every vessel's command of stamp ``k h`` has come
(:class:`~vessel_control.core.fleet.LockstepClock`); ``/clock`` then advances to
``(k + 1) h``, once for the whole fleet, and each plant (``lockstep.clock: shared``)
steps on it. While the clock waits (until every vessel has answered its first odometry,
and at any step that takes longer than ``RESEND_PERIOD``), its time is sent again
now and then, so that a plant which came up late, or missed the advance before its
subscription matched, hears it. A vessel whose command
does not come within ``lockstep.timeout`` is left behind: the clock advances without it
(counted, warned about), as a single plant steps with its command held.

Run: ``ros2 run vessel_control lockstep_clock --ros-args -p vessels:="[vessel1, vessel2]"``,
with the plants' ``lockstep.clock:=shared``; ``fleet.launch.py`` does both.
"""

import math

from geometry_msgs.msg import WrenchStamped
from rclpy.clock import Clock, ClockType
from rosgraph_msgs.msg import Clock as ClockMsg

from vessel_control.core.fleet import LockstepClock
from vessel_control.messages.cdr import clock_to_cdr, wrench_from_cdr
from vessel_control.messages.read import MessageError
from vessel_control.nodes.base import VesselNode, WARN_THROTTLE
from vessel_control.nodes.executable import run
from vessel_control.nodes.plant_simulator import RESEND_PERIOD
from vessel_control.nodes.qos import QUIET_PUBLISHER, QUIET_SUBSCRIPTION
from vessel_control.params.fleet import CLOCK_NODE, CLOCK_PARAMETERS, clock_settings

__all__ = ["LockstepClockNode", "main"]


class LockstepClockNode(VesselNode, name=CLOCK_NODE, parameters=CLOCK_PARAMETERS,
                        build=clock_settings):
    """Advances ``/clock`` one step once every vessel of the fleet has answered the last."""

    # A fleet's program builds it with all its values as overrides, in a context whose
    # parameters file is the vessels'; it has no section of its own there.
    CHECKS_PARAMETERS_FILES = False

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        settings = self.settings
        self.clock = LockstepClock(settings.vessels, settings.period_ns)
        #: Steps the clock advanced without every vessel's command (lockstep.timeout).
        self.lockstep_timeouts = 0
        self._started = False
        #: The clock advanced since the retry timer last fired (nothing to send again).
        self._advanced = False
        self._clock_pub = self.create_publisher(ClockMsg, "/clock", 10,
                                                event_callbacks=QUIET_PUBLISHER)
        for vessel in settings.vessels:
            self.create_subscription(
                WrenchStamped, f"/{vessel}/{settings.command_topic}",
                lambda data, vessel=vessel: self._on_command(vessel, data), 10, raw=True,
                event_callbacks=QUIET_SUBSCRIPTION)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._timeout_timer = None
        if math.isfinite(settings.lockstep_timeout):
            self._timeout_timer = self.create_timer(settings.lockstep_timeout,
                                                    self._on_timeout, clock=steady)
        self._retry_timer = self.create_timer(RESEND_PERIOD, self._on_retry,
                                              clock=steady)
        self._diagnostics.update("ok", f"waiting for {len(settings.vessels)} vessels")
        self._publish()

    @property
    def step_index(self):
        """Return the clock's step: it reads ``step_index / rate_hz``."""
        return self.clock.step_index

    def _diagnostic_values(self):
        return {"step_index": self.clock.step_index, "time": f"{self.clock.stamp_ns * 1e-9:.3f}",
                "vessels": len(self.clock.members), "lockstep_timeouts": self.lockstep_timeouts,
                "dropped_messages": self.dropped_messages}

    def _publish(self):
        # Not _publish(): sending the same time again must not put off the lockstep timeout.
        self._clock_pub.publish(clock_to_cdr(self.clock.stamp_ns))
        if self._timeout_timer is not None:
            self._timeout_timer.reset()

    def _advance(self):
        if not self._started:
            self._started = True
            self._diagnostics.update("ok", "stepping")
        self._advanced = True
        self.clock.advance()
        self._publish()

    def _on_command(self, vessel, data):
        try:
            stamp = wrench_from_cdr(data)[0]
        except MessageError as exc:
            self.drop(f"/{vessel}/{self.settings.command_topic}", str(exc))
            return
        if self.clock.answer(vessel, stamp):
            self._advance()

    def _on_timeout(self):
        """No command from some vessels within lockstep.timeout: advance without them."""
        if not self._started:
            return
        pending = self.clock.pending
        if not pending:
            return
        self.lockstep_timeouts += 1
        self.get_logger().warning(
            f"no command from {', '.join(pending)} for t = {self.clock.stamp_ns * 1e-9:.3f} s "
            f"within {self.settings.lockstep_timeout:g} s; the clock advances without them "
            f"({self.lockstep_timeouts} so far)", throttle_duration_sec=WARN_THROTTLE)
        self._diagnostics.update("warn", f"lockstep timeout: {', '.join(pending)}")
        self._advance()

    def _on_retry(self):
        """Send the current /clock again if it has not moved since the last call."""
        if self._advanced:
            self._advanced = False
            return
        if not self._started:
            self.info_throttled(
                f"waiting for the first command of {', '.join(self.clock.pending)}")
        # Not _publish(): sending the same time again must not put off the lockstep timeout.
        self._clock_pub.publish(clock_to_cdr(self.clock.stamp_ns))


def main(args=None):
    """Run the fleet's lockstep clock (``ros2 run vessel_control lockstep_clock``)."""
    return run(LockstepClockNode, args)
