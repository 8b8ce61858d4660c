"""
``lockstep_clock``: one simulated clock for a fleet of vessels in lockstep.

Publishes ``/clock``; subscribes each vessel's command (``/<vessel>/cmd_wrench``, only
its stamp is read). Step ``k`` ends when every vessel's command of stamp ``k h`` has come
(:class:`~vessel_control.core.fleet.LockstepClock`); ``/clock`` then advances to
``(k + 1) h``, once for the whole fleet, and each plant (``lockstep.clock: shared``)
steps on it. While the clock waits (until every vessel has answered its first odometry,
and at any step that takes longer than ``RESEND_PERIOD``), its time is sent again
now and then, so that a plant which came up late, or missed the advance before its
subscription matched, hears it. By default (``lockstep.on_timeout: wait``) the clock
waits for every vessel, saying every few seconds for whom; with ``hold`` a vessel whose
command does not come within ``lockstep.timeout`` is left behind: the clock advances
without it (counted, warned about), as a single plant then steps with its command held.

Run: ``ros2 run vessel_control lockstep_clock --ros-args -p vessels:="[vessel1, vessel2]"``,
with the plants' ``lockstep.clock:=shared``; ``fleet.launch.py`` does both.
"""

import time

from geometry_msgs.msg import WrenchStamped
from rclpy.clock import Clock, ClockType
from rosgraph_msgs.msg import Clock as ClockMsg

from vessel_control.core.fleet import LockstepClock
from vessel_control.messages.cdr import clock_to_cdr, wrench_from_cdr
from vessel_control.messages.read import MessageError
from vessel_control.nodes.base import VesselNode, WARN_THROTTLE
from vessel_control.nodes.executable import run
from vessel_control.nodes.plant_steps import RESEND_PERIOD, WAIT_REPORT_PERIOD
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
        # Since when (steady, s) the clock waits at its time; when the next line saying so
        # is due (s of waiting).
        self._waiting_since, self._next_report = time.monotonic(), 0.0
        self._clock_pub = self.create_publisher(ClockMsg, "/clock", 10,
                                                event_callbacks=QUIET_PUBLISHER)
        for vessel in settings.vessels:
            self.create_subscription(
                WrenchStamped, f"/{vessel}/{settings.command_topic}",
                lambda data, vessel=vessel: self._on_command(vessel, data), 10, raw=True,
                event_callbacks=QUIET_SUBSCRIPTION)
        # One steady timer resends, reports a wait and, with on_timeout: hold, holds; it
        # reads the settings at each call, so both lockstep.* may change at runtime.
        self.create_timer(RESEND_PERIOD, self._on_retry,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._diagnostics.update("ok", f"waiting for {len(settings.vessels)} vessels")
        self._publish()
        self._next_report = 0.0             # say at once for whom it waits at start-up

    @property
    def step_index(self):
        """Return the clock's step: it reads ``step_index / rate_hz``."""
        return self.clock.step_index

    def _diagnostic_values(self):
        return {"step_index": self.clock.step_index, "time": f"{self.clock.stamp_ns * 1e-9:.3f}",
                "vessels": len(self.clock.members), "lockstep_timeouts": self.lockstep_timeouts,
                "dropped_messages": self.dropped_messages}

    def _publish(self):
        """Publish a new time: the wait for its answers starts now."""
        self._clock_pub.publish(clock_to_cdr(self.clock.stamp_ns))
        self._waiting_since = time.monotonic()
        self._next_report = WAIT_REPORT_PERIOD

    def _advance(self):
        if not self._started or self._next_report > WAIT_REPORT_PERIOD:
            self._diagnostics.update("ok", "stepping")     # and no longer waiting, if it said so
        self._started = True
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

    def waiting_for(self):
        """Return for whom the clock waits, as a sentence (``"the commands of vessel2 ..."``)."""
        topics = ", ".join(f"/{vessel}/{self.settings.command_topic}"
                           for vessel in self.clock.pending)
        return (f"the commands answering t = {self.clock.stamp_ns * 1e-9:.3f} s on {topics}"
                if self._started else f"the first command on {topics}")

    def _hold(self):
        """``lockstep.on_timeout: hold``: advance without the vessels that did not answer."""
        pending = self.clock.pending
        self.lockstep_timeouts += 1
        self.get_logger().warning(
            f"no command from {', '.join(pending)} for t = {self.clock.stamp_ns * 1e-9:.3f} s "
            f"within {self.settings.lockstep_timeout:g} s (lockstep.on_timeout: hold); the "
            f"clock advances without them ({self.lockstep_timeouts} so far)",
            throttle_duration_sec=WARN_THROTTLE)
        self._diagnostics.update("warn", f"lockstep timeout: {', '.join(pending)}")
        self._advance()

    def _on_retry(self):
        """
        Send /clock again if it has not moved since the last call; say for whom it waits.

        With ``lockstep.on_timeout: hold``, advance without the vessels that have not answered
        within ``lockstep.timeout`` (once every vessel has answered the first step).
        """
        if self._advanced:
            self._advanced = False
            return
        settings = self.settings
        waited = time.monotonic() - self._waiting_since
        if self._started and self.clock.pending and settings.on_timeout == "hold" and \
                waited >= settings.lockstep_timeout:
            self._hold()
            return
        # Not _publish(): sending the same time again does not start a new wait.
        self._clock_pub.publish(clock_to_cdr(self.clock.stamp_ns))
        if waited >= self._next_report:
            self._next_report = (waited // WAIT_REPORT_PERIOD + 1) * WAIT_REPORT_PERIOD
            if not self._started:
                self.get_logger().info(f"waiting for {self.waiting_for()}; are those "
                                       f"vessels' plants and controllers running?")
            else:
                text = (f"waiting for {self.waiting_for()} (no answer for {waited:.1f} s; "
                        f"lockstep.on_timeout: {settings.on_timeout})")
                self.get_logger().warning(text)
                self._diagnostics.update("warn", text)


def main(args=None):
    """Run the fleet's lockstep clock (``ros2 run vessel_control lockstep_clock``)."""
    return run(LockstepClockNode, args)
