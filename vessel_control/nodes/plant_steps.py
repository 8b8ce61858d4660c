"""
How ``plant_simulator`` steps in lockstep and what its impaired link delivers.

:class:`PlantSteps` is the part of the node class
(:class:`~vessel_control.nodes.plant_simulator.PlantSimulator`) that moves the plant from
one step to the next in lockstep (on its own ``/clock`` or on a fleet's,
:class:`~vessel_control.core.fleet.SharedClockStep`), waits for or gives up on the command
answering each odometry, sends the first odometry again until it is answered, and
delivers, in lockstep and in realtime, what the two directions of the link
(:class:`~vessel_control.core.link.ImpairedLink`) carry. The node's constructor sets up
the state it works on (the plant, the links, the publishers and the counters).
"""

from vessel_control.core.reference.grid import grid_ns
from vessel_control.messages.cdr import clock_from_cdr
from vessel_control.nodes.base import WARN_THROTTLE

__all__ = ["MAX_UNANSWERED_STEPS", "PlantSteps", "RESEND_PERIOD"]

#: Lockstep: how often (wall-clock s) what a step waits on is sent again while it waits,
#: so that a node whose subscription matched late does not miss it: the plant's first
#: odometry until a controller answers it (on a fleet's clock, until the clock moves), and
#: a fleet clock's time.
RESEND_PERIOD = 0.1
#: Lockstep over an impaired link: steps taken in a row without odometry to wait for
#: before the plant waits for its lockstep timeout instead (a link that loses nearly all).
MAX_UNANSWERED_STEPS = 1000


class PlantSteps:
    """
    Lockstep stepping and link delivery of the plant simulator (a part of its node class).

    Uses the node's ``settings``, ``_plant`` (a
    :class:`~vessel_control.core.vessel.plant.HeldCommandPlant`), ``_odom_link`` and
    ``_cmd_link`` (None when a direction is not impaired), ``_odom_pub``, ``_shared``,
    ``_retry_timer`` and its lockstep bookkeeping (``_stamp_ns``, ``_newest_delivered``,
    ``_last_odometry``, ``_answered``), and calls its ``_publish_sample``, ``_stopped``
    and ``_apply_realtime``.
    """

    # --- the link ---------------------------------------------------------------------
    def _deliver_odometry(self, now_ns):
        """Publish the odometry the link delivers by ``now_ns``; lockstep waits on the newest."""
        for stamp, odometry in self._odom_link.deliver(now_ns):
            self._odom_pub.publish(odometry)
            if stamp > self._newest_delivered:
                self._newest_delivered = self._stamp_ns = stamp
                self._last_odometry = odometry
                self.odometry_in_order += 1

    def _deliver_commands(self, now_ns):
        """Apply the commands the link delivers by ``now_ns``, in their order of arrival."""
        for tau in self._cmd_link.deliver(now_ns):
            if self.settings.mode == "lockstep":
                self._plant.command = tau
            elif not self._apply_realtime(tau, now_ns):
                return

    def _on_link_timer(self):
        """Realtime over an impaired link: deliver what is due, both ways."""
        if not self._plant.started:
            return
        now = self.get_clock().now().nanoseconds
        if self._odom_link is not None:
            self._deliver_odometry(now)
        if self._cmd_link is not None:
            self._deliver_commands(now)

    # --- lockstep ---------------------------------------------------------------------
    def _advance(self):
        """
        Lockstep: one period with the command held, then the next odometry.

        Over an impaired link, the commands due at this step act first, and the steps whose
        odometry the link did not deliver follow at once (nothing to wait for).
        """
        for _ in range(MAX_UNANSWERED_STEPS):
            if not self.running:
                return
            if self._cmd_link is not None:
                self._deliver_commands(grid_ns(self.step_index, self.settings.period_ns))
            t0 = self.time
            if not self._plant.integrate(t0, t0 + self.settings.dt):
                self._stopped(t0)
                return
            self.step_index += 1
            if self._shared is not None:
                self._shared.stepped()
            self._publish_sample()
            if self._stamp_ns is not None:
                return

    def _answer_step(self):
        """Lockstep: the current step is answered; step now, or when the shared clock is due."""
        if self._shared is None:
            self._advance()
        elif self._shared.answer(self._next_stamp_ns()):
            self._advance()

    def _next_stamp_ns(self):
        return grid_ns(self.step_index + 1, self.settings.period_ns)

    def _on_shared_clock(self, data):
        """Lockstep on a fleet's clock: step once /clock reaches the next step, if answered."""
        if self._shared.tick(clock_from_cdr(data), self._next_stamp_ns()):
            self._advance()

    def _on_timeout(self):
        """Lockstep: no command answered the latest odometry within lockstep.timeout."""
        if not self._answered or not self.running:
            return
        if self._shared is not None and self._shared.answered:
            return                  # answered: waiting for the fleet's clock, not for a command
        self.lockstep_timeouts += 1
        waited = "none delivered" if self._stamp_ns is None else \
            f"t = {self._stamp_ns * 1e-9:.3f} s"
        self.get_logger().warning(
            f"no command answered the odometry of {waited} within "
            f"{self.settings.lockstep_timeout:g} s; stepping with the last command held "
            f"({self.lockstep_timeouts} so far)", throttle_duration_sec=WARN_THROTTLE)
        self._answer_step()

    def _on_retry(self):
        """
        Lockstep start-up: send the first odometry again until a command answers it.

        On a fleet's clock, also until the clock has moved: the clock may have come up
        after the answer and missed it, and the controller answers the same odometry again
        (the same command, no second step), so the clock hears it then.
        """
        if self._answered:
            if self._shared is None or self.step_index > 0:
                self._retry_timer.cancel()
                return
            self.info_throttled("answered the first odometry; waiting for the fleet's /clock "
                                "to move")
            self._odom_pub.publish(self._last_odometry)
            return
        self.info_throttled("waiting for the first command on cmd_wrench")
        if self._odom_link is None:
            self._publish_sample()
        elif self._last_odometry is not None:
            self._odom_pub.publish(self._last_odometry)
