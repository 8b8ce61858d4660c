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

import time

from vessel_control.core.reference.grid import grid_ns
from vessel_control.messages.cdr import clock_from_cdr, clock_to_cdr
from vessel_control.nodes.base import WARN_THROTTLE

__all__ = ["MAX_UNANSWERED_STEPS", "PlantSteps", "RESEND_PERIOD", "WAIT_REPORT_PERIOD"]

#: Lockstep: how often (wall-clock s) what a step waits on is sent again while it waits,
#: so that a node whose subscription matched late, or which missed it, does not wait for
#: it forever: the odometry of the step and its /clock until a controller answers (at
#: start-up, and a controller activated while the plant waited; a generator that lost
#: the best-effort /clock of the step), on a fleet's clock the first odometry until the
#: clock moves, and a fleet clock's time.
RESEND_PERIOD = 0.1
#: Lockstep: how often (wall-clock s, steady) a waiting plant or fleet clock says what it
#: waits for.
WAIT_REPORT_PERIOD = 5.0
#: Lockstep over an impaired link: steps taken in a row without odometry to wait for
#: before the plant waits for its lockstep timeout instead (a link that loses nearly all).
MAX_UNANSWERED_STEPS = 1000


class PlantSteps:
    """
    Lockstep stepping and link delivery of the plant simulator (a part of its node class).

    Uses the node's ``settings``, ``_plant`` (a
    :class:`~vessel_control.core.vessel.plant.HeldCommandPlant`), ``_odom_link`` and
    ``_cmd_link`` (None when a direction is not impaired), ``_odom_pub``, ``_clock_pub``,
    ``_shared``, ``_command_topic`` and its lockstep bookkeeping (``_stamp_ns``,
    ``_newest_delivered``, ``_last_odometry``, ``_answered``, ``_waiting_since``,
    ``_next_report``, ``_wait_reported``), and calls its ``_publish_sample``, ``_stopped``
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

    def _started_waiting(self):
        """Lockstep: a new step waits for its answer from now (steady clock)."""
        self._waiting_since = time.monotonic()
        # Before the first command, say at once what is missing; later, only a wait that
        # lasts (a step or two late is the machine's load, not a fault).
        self._next_report = WAIT_REPORT_PERIOD if self._answered else 0.0
        if self._wait_reported:
            self._wait_reported = False
            self._diagnostics.update("ok", "stepping")

    def waiting_for(self):
        """
        Return what the lockstep plant waits for, as a sentence, or None when it steps.

        ``"the command answering odometry t = 12.340 s on /cmd_wrench"``.
        """
        if self.settings.mode != "lockstep" or not self.running:
            return None
        if self._shared is not None and self._shared.answered:
            return "the fleet's /clock to reach the next step"
        if self._stamp_ns is None:
            return f"the command on {self._command_topic} (no odometry delivered this step)"
        return (f"the command answering odometry t = {self._stamp_ns * 1e-9:.3f} s on "
                f"{self._command_topic}")

    def _on_lockstep_watch(self):
        """
        Lockstep, on a steady timer: resend what the step waits on, say so, or hold.

        While no command answers the latest odometry, its odometry (and /clock, on the
        plant's own clock) go out again every RESEND_PERIOD, and every WAIT_REPORT_PERIOD
        a line says what the plant waits for. With ``lockstep.on_timeout: hold`` it steps
        with the last command held after ``lockstep.timeout``, once a first command came.
        """
        if not self.running:
            return
        waited = time.monotonic() - self._waiting_since
        if waited < RESEND_PERIOD:
            return
        settings = self.settings
        if self._shared is not None and self._shared.answered:
            # Answered: waiting for the fleet's clock, not for a command. The clock may have
            # come up after the first answer and missed it; the controller answers the same
            # odometry again (the same command, no second step), so the clock hears it then.
            if self.step_index == 0:
                self._odom_pub.publish(self._last_odometry)
            self._report_wait(waited, "answered; waiting for the fleet's /clock to move")
            return
        self._resend()
        if not self._answered:
            self._report_wait(waited, f"waiting for the first command on "
                                      f"{self._command_topic} from a controller; is "
                                      f"adaptive_controller running and active?")
            return
        if settings.lockstep_on_timeout == "hold" and waited >= settings.lockstep_timeout:
            self._hold(waited)
            return
        self._report_wait(waited, f"waiting for {self.waiting_for()} (no answer for "
                                  f"{waited:.1f} s; lockstep.on_timeout: "
                                  f"{settings.lockstep_on_timeout})", warn=True)

    def _resend(self):
        """Send the odometry the step waits on again, and its /clock on the plant's own."""
        if not self._answered and self._odom_link is None:
            # Before the first command, the samples afresh: an external disturbance that
            # came meanwhile is in the step's disturbance/applied.
            self._publish_sample(new_step=False)
            return
        if self._clock_pub is not None:
            self._clock_pub.publish(clock_to_cdr(grid_ns(self.step_index,
                                                         self.settings.period_ns)))
        if self._stamp_ns is not None and self._last_odometry is not None:
            self._odom_pub.publish(self._last_odometry)

    def _report_wait(self, waited, text, warn=False):
        """Log ``text`` at the first look and then every WAIT_REPORT_PERIOD of waiting."""
        if waited < self._next_report:
            return
        self._next_report = (waited // WAIT_REPORT_PERIOD + 1) * WAIT_REPORT_PERIOD
        if warn:
            # Two calls: rclpy keys a log call's severity to the line it is on.
            self.get_logger().warning(text)
            self._wait_reported = True
            self._diagnostics.update("warn", text)
        else:
            self.get_logger().info(text)

    def _hold(self, waited):
        """``lockstep.on_timeout: hold``: step with the last command held (counted)."""
        self.lockstep_timeouts += 1
        self.get_logger().warning(
            f"no command answered {self.waiting_for().removeprefix('the command answering ')} "
            f"within {self.settings.lockstep_timeout:g} s (lockstep.on_timeout: hold); "
            f"stepping with the last command held ({self.lockstep_timeouts} so far)",
            throttle_duration_sec=WARN_THROTTLE)
        self._diagnostics.update("warn", f"lockstep timeout: stepped with the last command "
                                         f"held ({self.lockstep_timeouts} so far)")
        self._answer_step()
