"""
``plant_simulator``: the vessel model (1)-(2) integrated and published as odometry.

Publishes ``odom`` (nav_msgs/Odometry: pose in ``frame_id``, body twist in
``child_frame_id``) and ``disturbance/applied`` (the body-frame d_E it applied at that
sample); in lockstep mode also ``/clock``. Subscribes ``cmd_wrench`` (body-frame
WrenchStamped: force.x, force.y, torque.z) and ``disturbance`` (an external
WrenchStamped, Earth- or body-frame by its header.frame_id, added to the configured
model and held until the next one). With ``actuation: thrusters`` it takes ``thruster_cmd``
(per-thruster speeds and angles, JointState) instead of ``cmd_wrench``, steps the
thrusters' shafts and publishes ``thruster_states`` with each odometry
(:mod:`~vessel_control.nodes.plant_thrusters`). With ``lockstep.clock: shared`` (a
fleet) it publishes no ``/clock`` but follows the one of a ``lockstep_clock`` node: it
steps when the command answering its odometry has come and ``/clock`` has reached its next step
(:class:`~vessel_control.core.fleet.SharedClockStep`).

The link between vessel and controller can be impaired (``link.odom.*``, ``link.cmd.*``:
delay, jitter, loss, duplication, reordering; seeded; :mod:`vessel_control.core.link`). The
odometry then goes through it, and the plant also publishes the true state, every step, on
``odom/truth`` (for analysis: a run's metrics are those of the vessel, not of what reached
the controller); a command acts when the link delivers it. In lockstep the delays are whole
steps; the start-up handshake (the first odometry, sent until a command answers it) is not
impaired, and a step whose odometry the link did not deliver is taken without waiting.

The vessel is the paper's linear model (1) or, with ``model.kind: fossen``, Fossen's 3-DOF
form with Coriolis and quadratic damping (``model.coriolis``, ``model.quadratic_damping``;
:class:`~vessel_control.core.vessel.model.FossenModel`).

The plant is the core's :class:`~vessel_control.core.vessel.plant.HeldCommandPlant`: in lockstep
it is integrated over ``[k h, k h + h]`` with ``h = 1 / rate_hz``, exactly as
:func:`~vessel_control.core.loop.sampled.simulate_sampled` does; in realtime over the wall
time actually elapsed, a command acting from the instant it arrives, and the thrust zeroed
after ``command_timeout`` without a command.

Commands and disturbances that are not finite or in another frame are dropped (the last
good one is held), counted and warned about. If the state becomes non-finite the plant
stops: no more steps and no more odometry, an error in the log and an ERROR status on
``/diagnostics``.
"""

from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
import numpy as np
from rclpy.clock import Clock, ClockType
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState

from vessel_control.core.disturbances import ConstantDisturbance
from vessel_control.core.fleet import SharedClockStep
from vessel_control.core.link import ImpairedLink
from vessel_control.core.reference.grid import grid_ns
from vessel_control.core.vessel.model import FossenModel
from vessel_control.core.vessel.plant import HeldCommandPlant
from vessel_control.messages.cdr import (clock_to_cdr, planar_wrench_to_cdr,
                                         state_to_odometry_cdr, wrench_from_cdr)
from vessel_control.messages.read import MessageError, wrench_fields_to_vector, wrench_to_vector
from vessel_control.nodes.base import VesselNode
from vessel_control.nodes.executable import run
from vessel_control.nodes.plant_steps import PlantSteps, RESEND_PERIOD
from vessel_control.nodes.plant_tf import odom_transform
from vessel_control.nodes.plant_thrusters import COMMAND_TOPICS, make_plant, PlantThrusters
from vessel_control.nodes.publisher_watch import LivelinessWatch, PublisherWatch
from vessel_control.nodes.qos import (offering_liveliness, QUIET_PUBLISHER,
                                      QUIET_SUBSCRIPTION)
from vessel_control.params.plant import PLANT_NODE, PLANT_PARAMETERS, plant_settings

__all__ = ["PlantSimulator", "main"]


class PlantSimulator(PlantSteps, PlantThrusters, VesselNode, name=PLANT_NODE,
                     parameters=PLANT_PARAMETERS, build=plant_settings):
    """Simulated vessel: integrates the model, publishes odometry, takes wrenches."""

    IN_THE_LOOP = True

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        settings = self.settings
        self._plant = make_plant(settings, HeldCommandPlant,
                                 np.concatenate([settings.eta0, settings.nu0]))
        # Lockstep: the stamp of the odometry whose answer the plant waits for (None: the
        # link delivered none this step, so it does not wait); the newest delivered; the
        # bytes of the latest one (sent again at start-up).
        self._stamp_ns = None
        self._newest_delivered = -1
        self._last_odometry = None
        self._answered = False
        # Lockstep: since when (steady, s) the step waits for its answer, and after how long
        # of it the next line saying so is due; whether /diagnostics says it waits.
        self._waiting_since, self._next_report, self._wait_reported = 0.0, 0.0, False
        lockstep = settings.mode == "lockstep"
        self._links = {
            direction: ImpairedLink(impairment, seed=[settings.link_seed, index],
                                    step_ns=settings.period_ns if lockstep else None)
            for index, (direction, impairment) in enumerate(settings.link.items())
            if impairment.active}
        self._odom_link, self._cmd_link = self._links.get("odom"), self._links.get("cmd")
        self._warned_ignored = self._stop_reported = False
        # Counters: steps taken (odometry k has stamp k / rate_hz in lockstep); lockstep
        # steps taken with the command held because none answered in time; lockstep
        # commands whose stamp did not match the latest odometry; realtime zeroings of the
        # thrust because no command came within command_timeout.
        self.step_index = self.lockstep_timeouts = self.stale_commands = 0
        self.command_timeouts = 0
        #: Odometry the link delivered newer than any before: the steps a controller that
        #: ignores out-of-order odometry can take.
        self.odometry_in_order = 0

        quiet = {"event_callbacks": QUIET_PUBLISHER}
        # Offering a liveliness lease: a controller learns of this node's death within it.
        self._odom_pub = self.create_publisher(Odometry, "odom", offering_liveliness(10),
                                               **quiet)
        self._applied_pub = self.create_publisher(WrenchStamped, "disturbance/applied", 10,
                                                  **quiet)
        self._truth_pub = None if self._odom_link is None else self.create_publisher(
            Odometry, "odom/truth", 10, **quiet)
        # odom -> base_link on /tf (the true pose), where tf2_msgs is installed.
        self._tf = odom_transform(self, settings.frame_id, settings.child_frame_id)
        if isinstance(settings.model, FossenModel):
            self.get_logger().info(
                f"model: fossen (coriolis x {settings.model.coriolis:g}, quadratic damping x "
                f"{settings.model.quadratic:g})")
        if self._links:
            self.get_logger().info("impaired link: " + "; ".join(
                f"{direction}: {settings.link[direction].describe()}"
                for direction in self._links) + f" (seed {settings.link_seed})")
        self._setup_thrusters()
        command_topic = COMMAND_TOPICS[settings.actuation]
        sub = self.create_subscription(WrenchStamped, "cmd_wrench", self._on_command, 10,
                                       raw=True, event_callbacks=QUIET_SUBSCRIPTION) \
            if self._thruster_pub is None else self.create_subscription(
                JointState, "thruster_cmd", self._on_thruster_command, 10,
                event_callbacks=QUIET_SUBSCRIPTION)
        command_type = WrenchStamped if self._thruster_pub is None else JointState
        self._command_topic = sub.topic_name
        self.create_subscription(WrenchStamped, "disturbance", self._on_external, 10,
                                 event_callbacks=QUIET_SUBSCRIPTION)
        self._diagnostics.update("ok", "stepping" if settings.mode == "realtime" else
                                 f"waiting for the first command on {self._command_topic}")
        # Two commanders for one vessel: seen on the graph; refused by multiple_publishers.
        self._commanders = PublisherWatch(self, [command_topic], "zero thrust",
                                          on_change=self._on_commanders)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._shared = None
        if settings.mode == "realtime":
            self._clock_pub = None
            self.create_timer(settings.dt, self._on_tick, clock=steady)
            self._commander_gone = False
            LivelinessWatch(self, command_topic, command_type, "commander",
                            "thrust set to zero until the next command", self._on_commander)
            if self._links:
                self.create_timer(settings.link_resolution, self._on_link_timer, clock=steady)
        elif settings.mode == "lockstep":
            if settings.lockstep_clock == "shared":
                self._clock_pub, self._shared = None, SharedClockStep()
                self.create_subscription(ClockMsg, "/clock", self._on_shared_clock, 10,
                                         raw=True, event_callbacks=QUIET_SUBSCRIPTION)
            else:
                self._clock_pub = self.create_publisher(ClockMsg, "/clock", 10, **quiet)
            # One steady timer resends, reports a wait and, with on_timeout: hold, holds;
            # it reads the settings at each call, so both lockstep.* may change at runtime.
            self.create_timer(RESEND_PERIOD, self._on_lockstep_watch, clock=steady)
            self._publish_sample()
        else:
            raise ValueError(f"mode must be realtime or lockstep, got {settings.mode!r}")

    # --- state ------------------------------------------------------------------------
    @property
    def state(self):
        """Return the current plant state ``[x, y, psi, u, v, r]`` (a copy)."""
        return self._plant.state.copy()

    @property
    def running(self):
        """
        Return whether the plant runs: False once its state became non-finite.

        No odometry is published after that.
        """
        return self._plant.running

    @property
    def time(self):
        """Return the model time of the state (s): k h in lockstep, wall time in realtime."""
        plant = self._plant
        if plant.started:
            return plant.time_of(plant.state_ns)
        return self.step_index * self.settings.dt

    def _diagnostic_values(self):
        return {"mode": self.settings.mode, "step_index": self.step_index,
                "time": f"{self.time:.3f}", "running": self.running,
                "dropped_messages": self.dropped_messages,
                "stale_commands": self.stale_commands,
                "lockstep_timeouts": self.lockstep_timeouts,
                "command_timeouts": self.command_timeouts,
                **{f"link_{direction}_{name}": value for direction, counts
                   in self.link_counts().items() for name, value in counts.items()}}

    def link_counts(self):
        """Return each impaired direction's counters: ``{"odom": {"sent": ..}, "cmd": ..}``."""
        return {direction: link.counts() for direction, link in self._links.items()}

    def _on_new_settings(self, settings, changed):
        if any(name.startswith("disturbance.") for name in changed):
            self._plant.disturbance = settings.disturbance
            self.get_logger().info(
                f"disturbance changed: {', '.join(self._params.values['disturbance.models'])}")

    # --- stepping ---------------------------------------------------------------------
    def _publish_sample(self, new_step=True):
        """Publish the current step's samples; ``new_step``: its wait for an answer starts."""
        settings = self.settings
        if settings.mode == "lockstep":
            stamp = grid_ns(self.step_index, settings.period_ns)
            if self._clock_pub is not None:
                self._clock_pub.publish(clock_to_cdr(stamp))
        else:
            stamp = self._plant.state_ns       # the state's own instant
        eta, nu = self._plant.state[0:3], self._plant.state[3:6]
        # Published as serialized bytes (messages.cdr): the same messages, without rclpy
        # converting a Python message on each publish.
        odometry = state_to_odometry_cdr(eta, nu, stamp, settings.frame_id,
                                         settings.child_frame_id)
        if self._tf is not None:
            self._tf.send(eta, stamp)
        applied = self._plant.applied().body_force_values(self.time, eta, nu)
        self._applied_pub.publish(planar_wrench_to_cdr(applied, stamp, settings.child_frame_id))
        if self._odom_link is None or (settings.mode == "lockstep" and not self._answered):
            self._stamp_ns = stamp
            self._last_odometry = odometry
            self._publish_thrusters(stamp)
            self._odom_pub.publish(odometry)
        else:
            self._publish_thrusters(stamp)
            self._truth_pub.publish(odometry)
            self._stamp_ns = None
            self._odom_link.send((stamp, odometry), stamp)
            self._deliver_odometry(stamp)
        if settings.mode == "lockstep" and new_step:
            self._started_waiting()

    def _stopped(self, t0):
        """Report, once, that the state became non-finite after ``t0`` (s): no more odometry."""
        if self._stop_reported:
            return
        self._stop_reported = True
        self.get_logger().error(
            f"plant state became non-finite after t = {t0:.3f} s; stopped stepping and "
            f"publishing odometry")
        self._diagnostics.update("error", f"state became non-finite after t = {t0:.3f} s; "
                                          f"stopped")

    def _on_tick(self):
        """Realtime: bring the state to now, watch the command's age, publish odometry."""
        now, plant = self.get_clock().now().nanoseconds, self._plant
        if not plant.started:
            plant.start(now)
            self._publish_sample()
            return
        t0 = self.time
        if not plant.catch_up(now):
            self._stopped(t0)
            return
        timeout = self.settings.command_timeout
        if plant.command_expired(now, timeout):
            # The vessel's own watchdog: no command for command_timeout, no thrust.
            self.command_timeouts += 1
            self.get_logger().warning(
                f"no command for {timeout:g} s (command_timeout): thrust set to zero until "
                f"the next one")
            self._diagnostics.update("warn", "command timeout: zero thrust")
        self.step_index += 1
        self._publish_sample()

    # --- inputs -----------------------------------------------------------------------
    def _on_command(self, data):
        settings = self.settings
        try:
            # Read from the serialized bytes (a raw subscription): the fields the model uses.
            stamp, frame_id, force, torque = wrench_from_cdr(data)
            tau, ignored = wrench_fields_to_vector(force, torque, "wrench")
        except MessageError as exc:
            self.drop("cmd_wrench", f"{exc}; the last good command is held")
            return
        if frame_id != settings.child_frame_id:
            self.drop("cmd_wrench", f"header.frame_id must be the body frame "
                                    f"{settings.child_frame_id!r}, got {frame_id!r}")
            return
        if ignored and not self._warned_ignored:
            self._warned_ignored = True
            self.get_logger().warning(
                "cmd_wrench: force.z, torque.x and torque.y are ignored by the planar model "
                "(warned once)")
        self._take_command(tau, stamp)

    def _take_command(self, tau, stamp):
        """
        Act on a checked command: a wrench, or the thrusters' (``actuation: thrusters``).

        Realtime: from now (through the link, if impaired); lockstep: if it answers the
        odometry the step waits on, then the step.
        """
        settings = self.settings
        if self._commanders.blocked:
            tau = np.zeros(3)        # several commanders, multiple_publishers: refuse
        if settings.mode == "realtime":
            now = self.get_clock().now().nanoseconds
            if self._cmd_link is None:
                self._apply_realtime(tau, now)
            else:
                self._cmd_link.send(tau, now)
                self._deliver_commands(now)
            return
        if stamp != self._stamp_ns:
            self.stale_commands += 1
            return
        if not self._answered and not self._subscribers_ready():
            return           # at rest until the recorder listens; the odometry is resent
        if self._cmd_link is None:
            self._plant.command = tau
        else:
            self._cmd_link.send(tau, grid_ns(self.step_index, settings.period_ns))
        if not self._answered:
            self._answered = True
            self._diagnostics.update("ok", "stepping")
        self._answer_step()

    def _subscribers_ready(self):
        """Lockstep: whether odom has the subscribers the first step waits for."""
        wanted = self.settings.lockstep_wait_for_subscribers
        have = self._odom_pub.get_subscription_count()
        if have >= wanted:
            return True
        self.info_throttled(f"at rest until {self._odom_pub.topic_name} has {wanted} "
                            f"subscribers (lockstep.wait_for_subscribers), {have} so far")
        return False

    def _apply_realtime(self, tau, now):
        """
        Realtime: the command acts from ``now``, the instant it arrives.

        The state is first brought to ``now`` with the command it replaces. Return False
        if the plant stopped.
        """
        plant = self._plant
        expired = plant.command_ns is not None and \
            (now - plant.command_ns) * 1e-9 > self.settings.command_timeout
        t0 = self.time
        if not plant.apply(tau, now):
            self._stopped(t0)
            return False
        if (self.command_timeouts or self._commander_gone) and expired:
            self._commander_gone = False
            self._diagnostics.update("ok", "stepping")
        return True

    def _on_commanders(self, blocked):
        """Zero the thrust at once when several commanders are refused."""
        if blocked and self.settings.mode == "realtime" and self._plant.started:
            t0 = self.time
            if not self._plant.apply(np.zeros(3), self.get_clock().now().nanoseconds):
                self._stopped(t0)
        elif blocked:
            self._plant.command = np.zeros(3)

    def _on_external(self, msg):
        settings = self.settings
        try:
            value, ignored = wrench_to_vector(msg, "wrench")
        except MessageError as exc:
            self.drop("disturbance", str(exc))
            return
        frames = {settings.frame_id: "earth", settings.child_frame_id: "body"}
        if msg.header.frame_id not in frames:
            self.drop("disturbance", f"header.frame_id must be {settings.frame_id!r} (Earth) "
                                     f"or {settings.child_frame_id!r} (body), got "
                                     f"{msg.header.frame_id!r}")
            return
        if ignored:
            self.warn_throttled(
                "disturbance: force.z, torque.x and torque.y are ignored by the planar model")
        self._plant.external = ConstantDisturbance(value, frames[msg.header.frame_id])

    def _on_commander(self, change, text):
        """Realtime: answer the commander gone (liveliness lost) with zero thrust at once."""
        if change != "lost" or not self._plant.started:
            return
        t0, plant = self.time, self._plant
        if not plant.catch_up(self.get_clock().now().nanoseconds):
            self._stopped(t0)
            return
        plant.command = np.zeros(3)          # as the command timeout: command_ns kept
        self._commander_gone = True
        self._diagnostics.update("warn", "commander gone: zero thrust")


def main(args=None):
    """Run the plant simulator (``ros2 run vessel_control plant_simulator``)."""
    return run(PlantSimulator, args)
