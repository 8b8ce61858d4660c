"""
``trajectory_generator``: the desired trajectory as a horizon of consistent samples.

Publishes ``reference`` (trajectory_msgs/MultiDOFJointTrajectory, one joint named
``child_frame_id``): at every tick (``publish_rate_hz`` on the node's clock, so on
``/clock`` with ``use_sim_time``) a horizon of points from the last point at or before
the tick to ``horizon`` seconds after it. Each point is one sample of the core
trajectory: transform (x, y, yaw), velocity and acceleration, all Earth-frame
(``frame_id``), all of the same instant. Points lie on the grid
``start + j / sample_rate_hz``. Publishes the whole reference once as ``reference/path``
(nav_msgs/Path) for RViz. Both topics are latched (transient local, depth 1).

With ``use_sim_time`` the ticks come from the ``/clock`` messages themselves, not from a
timer on the simulated clock: a horizon goes out when the clock reaches the next tick,
and again when the same time is sent once more (a lockstep plant, or a fleet's clock,
resends it while it waits for an answer, and the controller may be missing the horizon
that covers it). A timer on the simulated clock, spun by rclpy's EventsExecutor, once
stopped firing in a lockstep launch: the controller then waited for a reference that
never came, and the plant for the controller, for good.

The trajectory's own parameters may change while running: the new trajectory keeps the
time base. A backward jump of the clock (a simulation reset on ``/clock``) starts the
time base again from the new time, as the first tick did.
"""

import math
import time

from nav_msgs.msg import Path
from rclpy.clock import Clock, ClockType
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from trajectory_msgs.msg import MultiDOFJointTrajectory

from vessel_control.core.reference.grid import grid_ns, ReferenceGrid
from vessel_control.messages.build import poses_to_path
from vessel_control.messages.horizon_cdr import reference_to_trajectory_cdr
from vessel_control.messages.read import stamp_to_ns
from vessel_control.nodes.base import VesselNode
from vessel_control.nodes.executable import run
from vessel_control.nodes.plant_steps import RESEND_PERIOD, WAIT_REPORT_PERIOD
from vessel_control.nodes.qos import LATCHED, QUIET_PUBLISHER, QUIET_SUBSCRIPTION
from vessel_control.params.generator import (GENERATOR_NODE, GENERATOR_PARAMETERS,
                                             generator_settings)

__all__ = ["TrajectoryGenerator", "main"]


class TrajectoryGenerator(VesselNode, name=GENERATOR_NODE, parameters=GENERATOR_PARAMETERS,
                          build=generator_settings, diagnostics=False):
    """Publishes the reference of a core trajectory, sampled on a fixed grid."""

    IN_THE_LOOP = True

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        settings = self.settings
        self._reference_pub = self.create_publisher(MultiDOFJointTrajectory, "reference",
                                                    LATCHED, event_callbacks=QUIET_PUBLISHER)
        self._path_pub = self.create_publisher(Path, "reference/path", LATCHED,
                                               event_callbacks=QUIET_PUBLISHER)
        #: The sampling grid; None until the first tick fixes the start.
        self.grid = None
        #: Restarts of the time base after a backward jump of the clock.
        self.clock_resets = 0
        # Simulated time: the newest /clock (ns), the next tick's time, and when (steady s)
        # the last horizon went out.
        self._clock_ns = self._next_tick_ns = None
        self._published_at = -math.inf
        self.on_backward_jump(self._on_time_jump)
        if self.get_parameter("use_sim_time").value:
            # The first tick is the first /clock message, which may be time 0.
            self.create_subscription(
                ClockMsg, "/clock", self._on_clock,
                QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT),
                event_callbacks=QUIET_SUBSCRIPTION)
            # Nothing is published before the first /clock: say so, now and every 5 s.
            self._report_clock_wait()
            self.create_timer(WAIT_REPORT_PERIOD, self._report_clock_wait,
                              clock=Clock(clock_type=ClockType.STEADY_TIME))
        else:
            self.create_timer(1.0 / settings.publish_rate_hz, self._on_tick)
            self._begin(self.get_clock().now().nanoseconds)

    def _on_new_settings(self, settings, changed):
        if self.grid is None:
            return
        self.grid = ReferenceGrid(settings.trajectory, self.grid.start_ns,
                                  settings.sample_rate_hz)
        self.get_logger().info(f"trajectory changed ({', '.join(sorted(changed))}); "
                               f"same time base")
        self._publish_path()

    def _on_time_jump(self, jump):
        """Handle a backward jump of the clock: the time base starts again from the new time."""
        if self.grid is None:
            return
        self.clock_resets += 1
        self.get_logger().warning(f"the clock jumped back by "
                                  f"{-jump.delta.nanoseconds * 1e-9:.3f} s: restarting the "
                                  f"trajectory's time base")
        self._begin(self.get_clock().now().nanoseconds)

    def _begin(self, now_ns):
        settings = self.settings
        start_ns = int(round(settings.start_time * 1e9))
        if settings.start_mode == "first_tick":
            start_ns += now_ns
        elif settings.start_mode != "absolute":
            raise ValueError(f"start_mode must be first_tick or absolute, "
                             f"got {settings.start_mode!r}")
        self.grid = ReferenceGrid(settings.trajectory, start_ns, settings.sample_rate_hz)
        self.get_logger().info(f"trajectory time 0 is t = {start_ns * 1e-9:.3f} s")
        self._clock_ns = now_ns
        self._publish_path()
        self._publish_horizon(now_ns)

    def _report_clock_wait(self):
        if self.grid is None:
            self.get_logger().info(
                "waiting for the first /clock message (use_sim_time: true); is "
                "plant_simulator running in lockstep (or set use_sim_time:=false)?")

    def _on_clock(self, msg):
        """Tick on simulated time: when /clock reaches the next tick, or repeats its time."""
        if self.grid is None:
            self._begin(stamp_to_ns(msg.clock))
            return
        # The node's clock, not the message's time: this subscription's queue may still
        # hold a stopped simulation's last times after the node's clock has jumped back to
        # a restarted one's (and its jump callback restarted the time base).
        now_ns = self.get_clock().now().nanoseconds
        if now_ns < self._clock_ns:
            return          # a backward jump: the clock's jump callback restarts the base
        elif now_ns >= self._next_tick_ns:
            self._publish_horizon(now_ns)
        elif now_ns == self._clock_ns and \
                time.monotonic() - self._published_at >= RESEND_PERIOD:
            # The same time again: someone waits on this step. At most once a resend
            # period, for a simulator that sends a paused time at its full rate.
            self._publish_horizon(now_ns)
        self._clock_ns = max(self._clock_ns, now_ns)

    def _on_tick(self):
        """Tick on system time (the publish timer)."""
        self._publish_horizon(self.get_clock().now().nanoseconds)

    def _publish_horizon(self, now_ns):
        settings = self.settings
        # From the last point at or before the tick: the controller keeps the previous
        # horizon too, which covers the stamps just before it.
        last = now_ns + int(round(settings.horizon * 1e9))
        first = max(0, now_ns)
        window = self.grid.window(first, last)
        # As serialized bytes (messages.cdr): the message reference_to_trajectory_msg
        # builds, without building and converting 31 nested Python points.
        self._reference_pub.publish(reference_to_trajectory_cdr(
            window, settings.frame_id, settings.child_frame_id))
        # The next tick on simulated time: one publish period on, on the grid of ticks.
        period = 1e9 / settings.publish_rate_hz
        self._next_tick_ns = grid_ns(math.floor((now_ns - self.grid.start_ns) / period) + 1,
                                     period, self.grid.start_ns)
        self._published_at = time.monotonic()

    def _publish_path(self):
        settings = self.settings
        rate = settings.path_sample_rate_hz
        count = int(math.floor(settings.path_duration * rate + 1e-9)) + 1
        period = 1e9 / rate
        stamps = [grid_ns(i, period, self.grid.start_ns) for i in range(count)]
        poses = [settings.trajectory.sample(i / rate)[0] for i in range(count)]
        self._path_pub.publish(poses_to_path(stamps, poses, settings.frame_id))


def main(args=None):
    """Run the trajectory generator (``ros2 run vessel_control trajectory_generator``)."""
    return run(TrajectoryGenerator, args)
