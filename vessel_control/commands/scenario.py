"""
Run the three nodes over topics in one process: the runner behind ``vessel_control run``.

The plant simulator, trajectory generator and controller run in one ROS context, on one
executor (rclpy's EventsExecutor by default, or the SingleThreadedExecutor), with the
parameters of a ROS 2 parameters file (the same that ``ros2 run ... --ros-args
--params-file`` takes). A recorder node collects odometry, commands and the controller's
internals from their topics; the metrics of the core
(:func:`vessel_control.core.metrics.result_metrics`) are computed from those records, and
:func:`run_health` says whether they can be trusted.

In lockstep mode (the default) the plant publishes ``/clock`` and steps only when the
command answering its latest odometry has arrived: the run is deterministic and faster
than real time. In realtime mode the plant and controller run on wall-clock timers and
the run lasts the given duration in wall time.

By default the run's topics stay inside the process (``ROS_AUTOMATIC_DISCOVERY_RANGE=OFF``
for its context), so a batch run never publishes a ``/clock`` onto a ROS graph in use.
"""

from dataclasses import dataclass, field
import json
import math
import os
import time

import numpy as np

from vessel_control.commands.health import run_health
from vessel_control.core.errors import ParameterError
from vessel_control.core.link import IMPAIRMENTS
from vessel_control.core.metrics import json_ready, result_metrics
from vessel_control.core.reference.grid import grid_ns
from vessel_control.params.check import ALLOW_UNKNOWN, check_parameters_file
from vessel_control.params.experiments import EXPERIMENT_PARAMETERS, EXPERIMENT_SECTION
from vessel_control.params.files import load_parameters_file, resolve_config
from vessel_control.params.schema import checked_values, MODES, named

__all__ = ["DEFAULT_DURATION", "DEFAULT_EXECUTOR", "MAX_LOCKSTEP_TIMEOUTS", "REALTIME_GRACE",
           "RUN_TOPICS", "STALL_TIMEOUT", "ScenarioRun", "checked_run_file", "run_scenario"]

DEFAULT_EXECUTOR = "events"

DEFAULT_DURATION = 40.0
#: A lockstep run that makes no progress for this long (wall s) has stalled.
STALL_TIMEOUT = 10.0
#: Lockstep: a run whose plant had to step this many times without an answer is abandoned.
MAX_LOCKSTEP_TIMEOUTS = 3
#: Realtime: extra wall time allowed, beyond the duration, for start-up and the last step.
REALTIME_GRACE = 10.0


@dataclass
class ScenarioRun:
    """The outcome of :func:`run_scenario`."""

    result: object          # vessel_control.core.loop.sampled.SimulationResult, rows from topics
    metrics: dict           # vessel_control.core.metrics.result_metrics of result
    info: dict = field(default_factory=dict)

    def as_dict(self):
        """Return the metrics and the run's description, JSON-ready."""
        return dict(self.info, metrics=self.metrics)


class _IsolatedDiscovery:
    """Sets ROS_AUTOMATIC_DISCOVERY_RANGE=OFF while a context initialises."""

    def __init__(self, enabled):
        self.enabled = enabled
        self._saved = None

    def __enter__(self):
        if self.enabled:
            self._saved = os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE")
            os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "OFF"

    def __exit__(self, *exc):
        if self.enabled:
            if self._saved is None:
                os.environ.pop("ROS_AUTOMATIC_DISCOVERY_RANGE", None)
            else:
                os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = self._saved


def run_scenario(config, duration=None, mode="lockstep", isolated=True,
                 progress=None, bag=None, storage="mcap", law=None, allow_unknown=False,
                 executor=DEFAULT_EXECUTOR):
    """
    Run the three nodes on the parameters file ``config`` for ``duration`` seconds.

    Parameters
    ----------
    config : str
        A parameters file, or the name of one of the package's (``ellipse``,
        ``config/rest_to_rest.yaml``; see :func:`vessel_control.params.files.resolve_config`).
    duration : float, optional
        Simulated time (s), > 0; by default the file's ``experiment.duration`` (40 s when
        the file has none). In lockstep the run has ``duration * rate_hz`` steps
        plus the initial sample, like :func:`vessel_control.core.loop.sampled.simulate_sampled`.
    mode : {"lockstep", "realtime"}
        Overrides the file's ``mode`` of the plant and the controller. The generator
        uses sim time (the plant's ``/clock``) in lockstep and the system clock in
        realtime; the plant and the controller always use the system clock (in lockstep
        the controller answers each odometry by its stamp and needs no clock).
    isolated : bool
        Keep the run's topics inside this process.
    progress : callable, optional
        Called now and then with the fraction done.
    bag : str, optional
        Record every topic of the run into a new rosbag2 bag at this path (a
        ``bag_recorder`` node in the same context); ``None`` records nothing.
    storage : {"mcap", "sqlite3"}
        The bag's storage.
    law : {"adaptive", "linearizing"}, optional
        Overrides the controller's ``law`` of the file.
    allow_unknown : bool
        Accept sections and parameters the nodes do not know (ignored, with a warning);
        by default the file is refused, naming them.
    executor : {"events", "single"}
        The executor every node of the run spins on: rclpy's EventsExecutor (the
        default; the SingleThreadedExecutor where rclpy lacks it) or its
        SingleThreadedExecutor (see :mod:`vessel_control.nodes.executors`).

    Returns
    -------
    ScenarioRun

    Raises
    ------
    FileNotFoundError, ParameterError
        For a missing file, or parameters a node refuses (naming the parameter).
    RuntimeError
        If the run stalls.

    """
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from vessel_control.nodes.adaptive_controller import AdaptiveControllerNode
    from vessel_control.nodes.bag_recorder import BagRecorder
    from vessel_control.nodes.parameters import STARTUP_ERRORS
    from vessel_control.nodes.executors import make_executor
    from vessel_control.nodes.plant_simulator import PlantSimulator
    from vessel_control.nodes.recorder import ScenarioRecorder
    from vessel_control.nodes.trajectory_generator import TrajectoryGenerator

    path, document, duration, horizons = checked_run_file(config, mode, duration,
                                                          allow_unknown, executor)
    lockstep = mode == "lockstep"

    context = Context()
    with _IsolatedDiscovery(isolated):
        rclpy.init(context=context, args=["--ros-args", "--params-file", path])
    nodes = []
    spinner = None
    try:
        try:
            # Services nobody outside an isolated run can reach only slow its executor.
            common = [Parameter("start_type_description_service", value=not isolated)]
            if allow_unknown:
                common.append(Parameter(ALLOW_UNKNOWN, value=True))
            kwargs = {"context": context, "start_parameter_services": not isolated}
            bag_recorder = None
            if bag is not None:
                # First, so that it hears every node declare its parameters.
                bag_recorder = BagRecorder(
                    context=context, start_parameter_services=False,
                    parameter_overrides=[
                        Parameter("output", value=str(bag)), Parameter("storage", value=storage),
                        Parameter("topics", value=[
                            "/parameter_events:rcl_interfaces/msg/ParameterEvent"]),
                        Parameter("use_sim_time", value=lockstep),
                        Parameter("start_type_description_service", value=False)])
                nodes.append(bag_recorder)
                for topic, msgtype, latched in RUN_TOPICS:
                    if topic != "/clock" or lockstep:
                        bag_recorder.add_topic(topic, msgtype, latched=latched)
            law_override = [] if law is None else [Parameter("law", value=law)]
            controller = AdaptiveControllerNode(
                parameter_overrides=common + law_override + [
                    Parameter("mode", value=mode), Parameter("use_sim_time", value=False),
                    Parameter("start_state", value="active")],
                **kwargs)
            nodes.append(controller)
            if bag_recorder is not None:
                bag_recorder.add_topic(controller.internals_topic, "sensor_msgs/msg/JointState")
            # With a bag, the recorder reads the bag recorder's bytes: one delivery less.
            recorder = ScenarioRecorder(
                controller.internal_names, controller.internals_topic,
                subscribe=bag_recorder is None, context=context, start_parameter_services=False,
                enable_rosout=False,
                parameter_overrides=[Parameter("start_type_description_service", value=False)])
            nodes.append(recorder)
            if bag_recorder is not None:
                for topic, callback in recorder.handlers().items():
                    bag_recorder.add_listener(topic, callback)
            generator = TrajectoryGenerator(
                parameter_overrides=common + [Parameter("use_sim_time", value=lockstep)],
                **kwargs)
            nodes.append(generator)
            plant = PlantSimulator(
                parameter_overrides=common + [Parameter("mode", value=mode),
                                              Parameter("use_sim_time", value=False)], **kwargs)
            nodes.append(plant)
        except STARTUP_ERRORS as exc:
            raise ParameterError(f"{path}: {exc}") from exc
        rate_hz = plant.settings.rate_hz
        if lockstep and controller.settings.rate_hz != rate_hz:
            raise ParameterError(
                f"{path}: in lockstep the controller's rate_hz ({controller.settings.rate_hz:g}) "
                f"must equal the plant's ({rate_hz:g})")
        spinner, executor_name = make_executor(executor, context)
        for node in nodes:
            spinner.add_node(node)

        started = time.perf_counter()
        impaired = plant.link_counts()
        if lockstep:
            steps = int(round(duration * rate_hz))
            stamps = [grid_ns(k, plant.settings.period_ns) for k in range(steps + 1)]
            origin = 0
            _spin_lockstep(spinner, plant, recorder, stamps[-1], steps, progress,
                           impaired=bool(impaired))
            if impaired:
                # The steps the controller took on the odometry that got through.
                stamps = [s for s in recorder.command_stamps()
                          if s <= stamps[-1] and recorder.has_step(s, with_state=True)]
        else:
            stamps, origin = _spin_realtime(spinner, recorder, duration, progress)
            steps = len(stamps) - 1
        wall = time.perf_counter() - started
        label = f"{os.path.basename(path)} {mode} {controller.settings.law}"
        result = recorder.result(stamps, origin, rate_hz=controller.settings.rate_hz,
                                 label=label, same_stamp=lockstep)
        result.wall_time = wall
        result.info["requested_duration"] = duration
        simulated = (stamps[-1] - origin) / 1e9
        info = {
            "config": path,
            "mode": mode,
            "law": controller.settings.law,
            "duration": simulated,
            "requested_duration": duration,
            "rate_hz": controller.settings.rate_hz,
            "steps": steps,
            "wall_time": wall,
            "real_time_factor": simulated / wall if wall > 0 else math.inf,
            "executor": executor_name,
            "lockstep_timeouts": plant.lockstep_timeouts,
            "dropped_messages": {node.get_name(): node.dropped_messages
                                 for node in (plant, controller)},
            "missing_reference": controller.supervisor.missing_reference,
        }
        expected_steps = int(round(duration * rate_hz))
        if impaired:
            # What each impaired direction was set to, and what it did.
            info["link"] = {direction: dict(
                {name: getattr(plant.settings.link[direction], name) for name in IMPAIRMENTS},
                **counts) for direction, counts in plant.link_counts().items()}
            info["link"]["seed"] = plant.settings.link_seed
            odometry = info["link"].get("odom")
            if odometry and odometry["sent"]:
                # Only odometry delivered in order can be stepped on: the link sets the count.
                expected_steps = int(round(expected_steps * (
                    plant.odometry_in_order + odometry["in_flight"]) / odometry["sent"]))
        if impaired:
            # The last rows are those whose odometry got through: I is read where they end.
            horizons = tuple(h for h in horizons if h <= result.t[-1] + 1e-9)
        metrics = result_metrics(result, horizons=horizons)
        info["health"] = run_health(
            result, plant_running=plant.running, plant_finite=bool(
                np.all(np.isfinite(plant.state))),
            dropped=sum(info["dropped_messages"].values()),
            zero_wrenches=controller.supervisor.zero_wrench_cycles,
            expected_steps=expected_steps, limits=controller.settings.input_limits)
        if bag_recorder is not None:
            # Stop the loop (no more steps, no more /clock), then let the recorder take
            # what is still in flight, so the bag ends where the run did.
            # The controller and the generator stop too, or a realtime controller would
            # find its odometry stale and send zero wrenches into the bag.
            for node in (plant, controller, generator):
                spinner.remove_node(node)
            _drain(spinner, bag_recorder)
            info["bag"] = str(bag_recorder.bag_path)
            info["bag_messages"] = dict(bag_recorder.received)
            # What analysis needs to rebuild the same rows from the bag alone.
            bag_recorder.set_run_info("vessel_control.run", json.dumps({
                "label": label, "origin_ns": origin, "first_ns": stamps[0],
                "last_ns": stamps[-1], "rows": len(stamps), "same_stamp": lockstep,
                "rate_hz": controller.settings.rate_hz, "horizons": list(horizons),
                "internal_names": list(controller.internal_names),
                "internals_topic": bag_recorder.resolve_topic_name(controller.internals_topic),
                "info": json_ready(info, infinity="null")}))
            bag_recorder.close()
            # A full disk stops the bag, never the run: what was lost is reported.
            info["recording"] = bag_recorder.writer.status()
        return ScenarioRun(result=result, metrics=metrics, info=info)
    finally:
        if spinner is not None:
            spinner.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=context)


def checked_run_file(config, mode, duration, allow_unknown, executor):
    """
    Check a run's parameters file and options before any node starts.

    Returns
    -------
    (str, dict, float, tuple)
        The file's path, its parameters (:func:`load_parameters_file`), the run's duration
        (the file's ``experiment.duration`` unless given) and the horizons at which I is
        read (the file's, within the duration, and the duration).

    Raises
    ------
    FileNotFoundError, ParameterError
        For a missing file, a malformed one, misspelt keys and numbers of the wrong type,
        a bad mode, duration or executor.

    """
    from vessel_control.nodes.executors import resolve_executor

    if mode not in MODES:
        raise ParameterError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
    path = resolve_config(config)
    document = load_parameters_file(path)
    check_parameters_file(document, path, allow_unknown=allow_unknown)
    with named(f"{path}: {EXPERIMENT_SECTION}: "):
        experiment = checked_values(EXPERIMENT_PARAMETERS, document.get(EXPERIMENT_SECTION, {}))
    if duration is None:
        duration = experiment["duration"]
    if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > 0):
        raise ParameterError(f"duration must be a finite number > 0, got {duration!r}")
    horizons = tuple(sorted({*(h for h in experiment["horizons"] if h < duration), duration}))
    resolve_executor(executor)
    return path, document, duration, horizons


#: The run's own topics recorded besides the controller's internals: (name, type, latched).
RUN_TOPICS = (
    ("/parameter_events", "rcl_interfaces/msg/ParameterEvent", False),
    ("/clock", "rosgraph_msgs/msg/Clock", False),
    ("odom", "nav_msgs/msg/Odometry", False),
    ("odom/truth", "nav_msgs/msg/Odometry", False),
    ("cmd_wrench", "geometry_msgs/msg/WrenchStamped", False),
    ("reference", "trajectory_msgs/msg/MultiDOFJointTrajectory", True),
    ("reference/path", "nav_msgs/msg/Path", True),
    ("disturbance", "geometry_msgs/msg/WrenchStamped", False),
    ("disturbance/applied", "geometry_msgs/msg/WrenchStamped", False),
    ("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", False),
)


def _drain(executor, bag_recorder, quiet=0.3, limit=10.0):
    """Spin until the bag recorder has heard nothing new for ``quiet`` wall seconds."""
    last, since, deadline = -1, time.monotonic(), time.monotonic() + limit
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.01)
        total = sum(bag_recorder.received.values())
        if total != last:
            last, since = total, time.monotonic()
        elif time.monotonic() - since >= quiet:
            return


#: Wall seconds the lockstep loop spins between looks at its progress.
_PROGRESS_PERIOD = 0.1


def _spin_lockstep(executor, plant, recorder, last_stamp, steps, progress, impaired=False):
    from rclpy.clock import Clock, ClockType
    from rclpy.task import Future

    period = [Future()]

    def end_period():
        if not period[0].done():
            period[0].set_result(None)
    # The executor runs every callback until the period's future is done: by a steady
    # timer, or at once when the last step is recorded. (The events executor's
    # spin_until_future_complete does not return at its timeout while callbacks keep
    # coming; the timer ends each period on both executors.) Between periods, progress
    # and the stall check.
    # Over an impaired link the last step's odometry may never reach the controller: the
    # run ends with the plant's last state, and the answers in flight come in.
    done = recorder.step_recorded(last_stamp, on_done=end_period, state_only=impaired)
    timer = recorder.create_timer(_PROGRESS_PERIOD, end_period,
                                  clock=Clock(clock_type=ClockType.STEADY_TIME))
    try:
        _spin_periods(executor, plant, done, period, steps, progress)
        if impaired:
            # The plant stops stepping (its counts are the run's); the controller's
            # answers in flight come in.
            executor.remove_node(plant)
            settle = time.monotonic() + 0.2
            while time.monotonic() < settle:
                executor.spin_once(timeout_sec=0.01)
    finally:
        recorder.destroy_timer(timer)


def _spin_periods(executor, plant, done, period, steps, progress):
    from rclpy.task import Future

    last_step, last_change = -1, time.perf_counter()
    while not done.done():
        executor.spin_until_future_complete(period[0], timeout_sec=2 * _PROGRESS_PERIOD)
        period[0] = Future()
        if plant.step_index != last_step:
            last_step, last_change = plant.step_index, time.perf_counter()
            if progress is not None:
                progress(min(last_step / steps, 1.0))
        elif not plant.running:
            raise RuntimeError(
                f"unhealthy run: the plant stopped on a non-finite state after "
                f"t = {plant.time:.3f} s (step {plant.step_index}); no metrics")
        elif plant.lockstep_timeouts >= MAX_LOCKSTEP_TIMEOUTS:
            raise RuntimeError(
                f"unhealthy run: the controller stopped answering the odometry (the plant "
                f"stepped {plant.lockstep_timeouts} times on its lockstep timeout, at "
                f"t = {plant.time:.3f} s); see its warnings above; no metrics")
        elif time.perf_counter() - last_change > STALL_TIMEOUT:
            raise RuntimeError(
                f"the lockstep run stalled at t = {plant.time:.3f} s (step {plant.step_index}): "
                f"no step for {STALL_TIMEOUT:g} s")


def _spin_realtime(executor, recorder, duration, progress):
    deadline = time.monotonic() + duration + REALTIME_GRACE
    span_ns = int(round(duration * 1e9))
    reported = -1
    while True:
        executor.spin_once(timeout_sec=0.05)
        stamps = recorder.command_stamps()
        if stamps:
            done = (stamps[-1] - stamps[0]) / span_ns
            if progress is not None and int(done * 20) != reported:
                reported = int(done * 20)
                progress(min(done, 1.0))
            if done >= 1.0:
                break
        if time.monotonic() > deadline:
            raise RuntimeError(f"the realtime run did not cover {duration:g} s of commands "
                               f"within {duration + REALTIME_GRACE:g} s")
    # Let the internals of the last commands arrive.
    settle = time.monotonic() + 0.2
    while time.monotonic() < settle:
        executor.spin_once(timeout_sec=0.01)
    stamps = recorder.command_stamps()
    origin = stamps[0]
    end = next(s for s in stamps if s - origin >= span_ns)   # the first step at or past it
    rows = [s for s in stamps if s <= end and recorder.has_step(s)]
    return rows, origin
