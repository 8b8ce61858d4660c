"""
A fleet of vessels in one process: the runner behind ``vessel_control run --vessels N``.

Each vessel ``vessel<i>`` has its own plant simulator, trajectory generator and controller
in its namespace, on the parameters file of a single run, with its frames prefixed
(``vessel<i>/odom``, ``vessel<i>/base_link``) and its start pose and reference moved
``(i - 1) spacing`` metres along x (:mod:`vessel_control.params.fleet`). All nodes share one
context and one executor, as :func:`~vessel_control.commands.scenario.run_scenario`'s do.

In lockstep the fleet steps on one simulated clock: a ``lockstep_clock`` node publishes
``/clock`` and advances it once every vessel's command answering its odometry has come;
each plant (``lockstep.clock: shared``) steps on it
(:mod:`vessel_control.core.fleet`). The run is deterministic, and since the vessels do
not interact each gives the single vessel's result. In realtime every plant and
controller runs on its own wall-clock timers, as a single vessel does.

One recorder per vessel gives its rows and metrics; one bag (if asked) holds every
vessel's topics.
"""

from dataclasses import dataclass, field
import json
import math
import os
import tempfile
import time

import numpy as np
import yaml

from vessel_control.commands.health import run_health
from vessel_control.commands.scenario import (_drain, _IsolatedDiscovery, _PROGRESS_PERIOD,
                                              checked_run_file, DEFAULT_EXECUTOR,
                                              MAX_LOCKSTEP_TIMEOUTS,
                                              REALTIME_GRACE, RUN_TOPICS, ScenarioRun,
                                              STALL_TIMEOUT)
from vessel_control.core.errors import ParameterError
from vessel_control.core.fleet import (DEFAULT_SPACING, fleet_offsets, frame_prefix,
                                       vessel_count, vessel_names)
from vessel_control.core.metrics import json_ready, result_metrics
from vessel_control.core.reference.grid import grid_ns
from vessel_control.params.check import ALLOW_UNKNOWN
from vessel_control.params.fleet import any_namespace_document, vessel_overrides

__all__ = ["FLEET_INFO_KEY", "FleetRun", "run_fleet"]

#: The bag's custom data key of a fleet run: ``{namespace: run description}``.
FLEET_INFO_KEY = "vessel_control.fleet"


@dataclass
class FleetRun:
    """The outcome of :func:`run_fleet`: one :class:`ScenarioRun` per vessel."""

    vessels: dict                   # {namespace: ScenarioRun}, in fleet order
    info: dict = field(default_factory=dict)

    def as_dict(self):
        """Return the fleet's description and each vessel's metrics and description."""
        return dict(self.info, vessels={name: run.as_dict() for name, run in
                                        self.vessels.items()})

    @property
    def problems(self):
        """Return every vessel's health problems, each with its vessel's name."""
        return [f"{name}: {problem}" for name, run in self.vessels.items()
                for problem in run.info["health"]["problems"]]


class _Vessel:
    """The nodes of one vessel of the run."""

    def __init__(self, name, offset):
        self.name, self.offset = name, offset
        self.plant = self.generator = self.controller = self.recorder = None


def run_fleet(config, vessels, duration=None, mode="lockstep", spacing=DEFAULT_SPACING,
              isolated=True, progress=None, bag=None, storage="mcap", law=None,
              allow_unknown=False, executor=DEFAULT_EXECUTOR):
    """
    Run ``vessels`` vessels on the parameters file ``config`` for ``duration`` seconds.

    Parameters
    ----------
    config, duration, mode, isolated, progress, storage, law, allow_unknown, executor
        As for :func:`~vessel_control.commands.scenario.run_scenario`.
    vessels : int
        How many, >= 1: namespaces ``vessel1`` ... ``vessel<N>``.
    spacing : float
        Distance (m) between neighbours' start poses and references, along x.
    bag : str, optional
        One rosbag2 bag of every vessel's topics (and ``/clock``).

    Returns
    -------
    FleetRun

    Raises
    ------
    FileNotFoundError, ParameterError
        For a missing file, a bad count or spacing, or parameters a node refuses.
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
    from vessel_control.nodes.lockstep_clock import LockstepClockNode
    from vessel_control.nodes.plant_simulator import PlantSimulator
    from vessel_control.nodes.recorder import ScenarioRecorder
    from vessel_control.nodes.trajectory_generator import TrajectoryGenerator

    count = vessel_count(vessels)
    fleet = [_Vessel(name, offset) for name, offset in
             zip(vessel_names(count), fleet_offsets(count, spacing))]
    path, document, duration, horizons = checked_run_file(config, mode, duration,
                                                          allow_unknown, executor)
    lockstep = mode == "lockstep"

    # The file's sections by node name reach the nodes in every vessel's namespace.
    with open(path, encoding="utf-8") as stream:
        raw = yaml.safe_load(stream)
    handle, namespaced = tempfile.mkstemp(prefix="vessel_control_fleet_", suffix=".yaml")
    with os.fdopen(handle, "w", encoding="utf-8") as stream:
        yaml.safe_dump(any_namespace_document(raw), stream)

    context = Context()
    with _IsolatedDiscovery(isolated):
        rclpy.init(context=context, args=["--ros-args", "--params-file", namespaced])
    nodes = []
    spinner = None
    try:
        try:
            common = [Parameter("start_type_description_service", value=not isolated)]
            if allow_unknown:
                common.append(Parameter(ALLOW_UNKNOWN, value=True))
            kwargs = {"context": context, "start_parameter_services": not isolated}
            quiet = [Parameter("start_type_description_service", value=False)]
            bag_recorder = None
            if bag is not None:
                bag_recorder = BagRecorder(
                    context=context, start_parameter_services=False,
                    parameter_overrides=quiet + [
                        Parameter("output", value=str(bag)), Parameter("storage", value=storage),
                        Parameter("topics", value=[
                            "/parameter_events:rcl_interfaces/msg/ParameterEvent"]),
                        Parameter("use_sim_time", value=lockstep)])
                nodes.append(bag_recorder)
                if lockstep:
                    bag_recorder.add_topic("/clock", "rosgraph_msgs/msg/Clock")
                bag_recorder.add_topic("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray")
            law_override = [] if law is None else [Parameter("law", value=law)]
            for vessel in fleet:
                overrides = vessel_overrides(document, frame_prefix(vessel.name), vessel.offset,
                                             shared_clock=lockstep)

                def parameters(node, extra, overrides=overrides):
                    return common + extra + [Parameter(name, value=value) for name, value in
                                             overrides[node].items()]
                space = dict(kwargs, namespace=vessel.name)
                if bag_recorder is not None:
                    # Before the plant, whose first odometry goes out as it is built.
                    for topic, msgtype, latched in RUN_TOPICS:
                        if not topic.startswith("/"):
                            bag_recorder.add_topic(f"/{vessel.name}/{topic}", msgtype,
                                                   latched=latched)
                vessel.controller = AdaptiveControllerNode(parameter_overrides=parameters(
                    "adaptive_controller", law_override + [
                        Parameter("mode", value=mode), Parameter("use_sim_time", value=False),
                        # The managed controller configures and activates itself.
                        Parameter("start_state", value="active")]),
                    **space)
                controller = vessel.controller
                if bag_recorder is not None:
                    bag_recorder.add_topic(controller.internals_topic,
                                           "sensor_msgs/msg/JointState")
                vessel.recorder = ScenarioRecorder(
                    controller.internal_names, controller.internals_topic,
                    subscribe=bag_recorder is None, context=context,
                    start_parameter_services=False, enable_rosout=False,
                    namespace=vessel.name, parameter_overrides=quiet)
                if bag_recorder is not None:
                    for topic, callback in vessel.recorder.handlers().items():
                        bag_recorder.add_listener(topic, callback)
                vessel.generator = TrajectoryGenerator(parameter_overrides=parameters(
                    "trajectory_generator", [Parameter("use_sim_time", value=lockstep)]),
                    **space)
                vessel.plant = PlantSimulator(parameter_overrides=parameters(
                    "plant_simulator", [Parameter("mode", value=mode),
                                        Parameter("use_sim_time", value=False)]), **space)
                nodes += [controller, vessel.recorder, vessel.generator, vessel.plant]
            clock = None
            rate_hz = fleet[0].plant.settings.rate_hz
            if lockstep:
                for vessel in fleet:
                    if vessel.controller.settings.rate_hz != rate_hz:
                        raise ParameterError(
                            f"{path}: in lockstep the controller's rate_hz "
                            f"({vessel.controller.settings.rate_hz:g}) must equal the "
                            f"plant's ({rate_hz:g})")
                clock = LockstepClockNode(parameter_overrides=common + [
                    Parameter("vessels", value=[vessel.name for vessel in fleet]),
                    Parameter("rate_hz", value=rate_hz),
                    Parameter("lockstep.timeout", value=fleet[0].plant.settings.lockstep_timeout),
                    Parameter("use_sim_time", value=False)], **kwargs)
                nodes.append(clock)
        except STARTUP_ERRORS as exc:
            raise ParameterError(f"{path}: {exc}") from exc
        spinner, executor_name = make_executor(executor, context)
        for node in nodes:
            spinner.add_node(node)

        started = time.perf_counter()
        if lockstep:
            steps = int(round(duration * rate_hz))
            period_ns = fleet[0].plant.settings.period_ns
            stamps = {vessel.name: [grid_ns(k, period_ns) for k in range(steps + 1)]
                      for vessel in fleet}
            origins = {vessel.name: 0 for vessel in fleet}
            _spin_lockstep(spinner, clock, fleet, stamps[fleet[0].name][-1], steps, progress)
        else:
            stamps, origins = _spin_realtime(spinner, fleet, duration, progress)
        wall = time.perf_counter() - started
        runs = {}
        for vessel in fleet:
            runs[vessel.name] = _vessel_run(vessel, path, mode, stamps[vessel.name],
                                            origins[vessel.name], duration, horizons, wall,
                                            executor_name, lockstep, rate_hz)
        simulated = max(run.info["duration"] for run in runs.values())
        info = {
            "config": path, "mode": mode, "fleet_size": count, "spacing": spacing,
            "duration": simulated, "requested_duration": duration, "rate_hz": rate_hz,
            "wall_time": wall, "real_time_factor": simulated / wall if wall > 0 else math.inf,
            "executor": executor_name,
            "clock_timeouts": clock.lockstep_timeouts if clock is not None else 0,
        }
        if bag_recorder is not None:
            for vessel in fleet:
                for node in (vessel.plant, vessel.controller, vessel.generator):
                    spinner.remove_node(node)
            if clock is not None:
                spinner.remove_node(clock)
            _drain(spinner, bag_recorder)
            info["bag"] = str(bag_recorder.bag_path)
            info["bag_messages"] = dict(bag_recorder.received)
            bag_recorder.set_run_info(FLEET_INFO_KEY, json.dumps({
                vessel.name: _bag_info(vessel, runs[vessel.name], stamps[vessel.name],
                                       origins[vessel.name], lockstep, horizons,
                                       bag_recorder.resolve_topic_name(
                                           vessel.controller.internals_topic))
                for vessel in fleet}))
            bag_recorder.close()
            # A full disk stops the bag, never the run: what was lost is reported.
            info["recording"] = bag_recorder.writer.status()
        return FleetRun(vessels=runs, info=info)
    finally:
        if spinner is not None:
            spinner.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
        os.unlink(namespaced)


def _vessel_run(vessel, path, mode, stamps, origin, duration, horizons, wall, executor_name,
                lockstep, rate_hz):
    """Return the ScenarioRun of one vessel, described as run_scenario describes one."""
    plant, controller = vessel.plant, vessel.controller
    label = f"{os.path.basename(path)} {mode} {controller.settings.law} {vessel.name}"
    result = vessel.recorder.result(stamps, origin, rate_hz=controller.settings.rate_hz,
                                    label=label, same_stamp=lockstep)
    result.wall_time = wall
    result.info["requested_duration"] = duration
    simulated = (stamps[-1] - origin) / 1e9
    info = {
        "config": path, "vessel": vessel.name, "offset": list(vessel.offset),
        "frame_id": plant.settings.frame_id, "child_frame_id": plant.settings.child_frame_id,
        "mode": mode, "law": controller.settings.law, "duration": simulated,
        "requested_duration": duration, "rate_hz": controller.settings.rate_hz,
        "steps": len(stamps) - 1, "wall_time": wall,
        "real_time_factor": simulated / wall if wall > 0 else math.inf,
        "executor": executor_name, "lockstep_timeouts": plant.lockstep_timeouts,
        "dropped_messages": {node.get_fully_qualified_name(): node.dropped_messages
                             for node in (plant, controller)},
        "missing_reference": controller.supervisor.missing_reference,
    }
    metrics = result_metrics(result, horizons=horizons)
    info["health"] = run_health(
        result, plant_running=plant.running, plant_finite=bool(np.all(np.isfinite(plant.state))),
        dropped=sum(info["dropped_messages"].values()),
        zero_wrenches=controller.supervisor.zero_wrench_cycles,
        expected_steps=int(round(duration * rate_hz)), limits=controller.settings.input_limits)
    return ScenarioRun(result=result, metrics=metrics, info=info)


def _bag_info(vessel, run, stamps, origin, lockstep, horizons, internals_topic):
    """Return what analysis needs to rebuild one vessel's rows from the fleet's bag."""
    controller = vessel.controller
    return {"label": run.result.label,
            "origin_ns": origin, "first_ns": stamps[0], "last_ns": stamps[-1],
            "rows": len(stamps), "same_stamp": lockstep,
            "rate_hz": controller.settings.rate_hz, "horizons": list(horizons),
            "internal_names": list(controller.internal_names),
            "internals_topic": internals_topic,
            "info": json_ready(run.info, infinity="null")}


def _spin_lockstep(executor, clock, fleet, last_stamp, steps, progress):
    from rclpy.clock import Clock, ClockType
    from rclpy.task import Future

    period = [Future()]
    done = Future()
    recorded = []

    def end_period():
        if not period[0].done():
            period[0].set_result(None)

    def one_recorded():
        # Each vessel's recorder has its last step: the run is done with the last of them.
        recorded.append(None)
        if len(recorded) == len(fleet) and not done.done():
            done.set_result(None)
            end_period()
    for vessel in fleet:
        vessel.recorder.step_recorded(last_stamp, on_done=one_recorded)
    recorder = fleet[0].recorder
    timer = recorder.create_timer(_PROGRESS_PERIOD, end_period,
                                  clock=Clock(clock_type=ClockType.STEADY_TIME))
    try:
        last_step, last_change = -1, time.perf_counter()
        while not done.done():
            executor.spin_until_future_complete(period[0], timeout_sec=2 * _PROGRESS_PERIOD)
            period[0] = Future()
            if clock.step_index != last_step:
                last_step, last_change = clock.step_index, time.perf_counter()
                if progress is not None:
                    progress(min(last_step / steps, 1.0))
                continue
            for vessel in fleet:
                plant = vessel.plant
                if not plant.running:
                    raise RuntimeError(
                        f"unhealthy run: the plant of {vessel.name} stopped on a non-finite "
                        f"state after t = {plant.time:.3f} s (step {plant.step_index}); "
                        f"no metrics")
                if plant.lockstep_timeouts >= MAX_LOCKSTEP_TIMEOUTS:
                    raise RuntimeError(
                        f"unhealthy run: the controller of {vessel.name} stopped answering "
                        f"the odometry (its plant stepped {plant.lockstep_timeouts} times on "
                        f"its lockstep timeout, at t = {plant.time:.3f} s); see its warnings "
                        f"above; no metrics")
            if time.perf_counter() - last_change > STALL_TIMEOUT:
                raise RuntimeError(
                    f"the lockstep fleet stalled at step {clock.step_index} (waiting for "
                    f"{', '.join(clock.clock.pending) or 'no vessel'}): no step for "
                    f"{STALL_TIMEOUT:g} s")
    finally:
        recorder.destroy_timer(timer)


def _spin_realtime(executor, fleet, duration, progress):
    deadline = time.monotonic() + duration + REALTIME_GRACE
    span_ns = int(round(duration * 1e9))
    reported = -1

    def covered(vessel):
        stamps = vessel.recorder.command_stamps()
        return (stamps[-1] - stamps[0]) / span_ns if stamps else 0.0
    while True:
        executor.spin_once(timeout_sec=0.05)
        done = min(covered(vessel) for vessel in fleet)
        if progress is not None and int(done * 20) != reported:
            reported = int(done * 20)
            progress(min(done, 1.0))
        if done >= 1.0:
            break
        if time.monotonic() > deadline:
            raise RuntimeError(f"the realtime fleet did not cover {duration:g} s of commands "
                               f"within {duration + REALTIME_GRACE:g} s")
    settle = time.monotonic() + 0.2
    while time.monotonic() < settle:
        executor.spin_once(timeout_sec=0.01)
    rows, origins = {}, {}
    for vessel in fleet:
        stamps = vessel.recorder.command_stamps()
        origin = stamps[0]
        end = next(s for s in stamps if s - origin >= span_ns)
        rows[vessel.name] = [s for s in stamps if s <= end and vessel.recorder.has_step(s)]
        origins[vessel.name] = origin
    return rows, origins
