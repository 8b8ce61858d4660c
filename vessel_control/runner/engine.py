"""
Run vessels over topics in one process: the engine behind ``vessel_control run``.

Each vessel's plant simulator, trajectory generator and controller run in one ROS
context, on one executor (rclpy's EventsExecutor by default, or the
SingleThreadedExecutor), with the parameters of a ROS 2 parameters file (the same that
``ros2 run ... --ros-args --params-file`` takes). A recorder node per vessel collects
odometry, commands and the controller's internals from their topics; the core's metrics
are computed from those records, and :func:`~vessel_control.runner.health.run_health`
says whether they can be trusted.

:func:`run_scenario` runs the single vessel: no namespace, its plant publishes ``/clock``.
:func:`run_fleet` runs ``vessel1`` ... ``vessel<N>``, each in its namespace, its frames
prefixed and its start pose and reference moved ``(i - 1) spacing`` metres along x
(:mod:`vessel_control.params.fleet`); in lockstep a ``lockstep_clock`` node advances
``/clock`` once every vessel's command answering its odometry has come, and since the
vessels do not interact each gives the single vessel's result. Both are one fleet, of one
or of N, through :func:`_run`.

In lockstep mode (the default) the run is deterministic and faster than real time. In
realtime mode the plants and controllers run on wall-clock timers and the run lasts the
given duration in wall time. By default the run's topics stay inside the process
(:class:`~vessel_control.runner.session.IsolatedDiscovery`).

A run given a ``stop`` (:class:`~vessel_control.runner.stop.RunStop`, set by SIGINT or
SIGTERM through :class:`~vessel_control.runner.stop.StopOnSignals`) ends early once it is
set: its metrics are those of the steps that ran, its description says ``"interrupted":
true`` and the signal, each controller sends its zero wrench (the lifecycle's shutdown)
and the bag is closed as at the end of a run.
"""

from contextlib import ExitStack
import json
import math
import time

from vessel_control.core.errors import ParameterError
from vessel_control.core.fleet import (DEFAULT_SPACING, fleet_group, fleet_offsets,
                                       frame_prefix, vessel_count, vessel_names)
from vessel_control.core.reference.grid import grid_ns
from vessel_control.nodes.executors import DEFAULT_EXECUTOR
from vessel_control.nodes.priority import (check_thread_priority, DEFAULT_THREAD_PRIORITY,
                                           fifo_priority)
from vessel_control.params.check import ALLOW_UNKNOWN
from vessel_control.params.fleet import vessel_overrides
from vessel_control.runner.files import checked_run_file, ParametersFile
from vessel_control.runner.live import LiveNodes
from vessel_control.runner.result import (bag_run_info, FLEET_INFO_KEY, FleetRun, RUN_INFO_KEY,
                                          vessel_run)
from vessel_control.runner.session import RunSession
from vessel_control.runner.spin import (drain, realtime_rows, recorded_rows, spin_lockstep,
                                        spin_realtime)
from vessel_control.runner.stop import RunInterrupted
from vessel_control.runner.thrusters import (drive_by_thrusters, record_thrusters,
                                             settle_allocators, thrusters_of_run)
from vessel_control.runner.vessel import bag_recorder, lockstep_clock, SHARED_TOPICS, Vessel

__all__ = ["check_thread_priority", "DEFAULT_EXECUTOR", "DEFAULT_THREAD_PRIORITY", "run_fleet",
           "run_scenario"]


def run_scenario(config, duration=None, mode="lockstep", isolated=True, progress=None,
                 bag=None, storage="mcap", law=None, allow_unknown=False,
                 executor=DEFAULT_EXECUTOR, stop=None, thrusters=None, live=None,
                 thread_priority=0):
    """
    Run the single vessel's nodes on the parameters file ``config`` for ``duration`` s.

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
    stop : RunStop, optional
        Ends the run early once set (looked at every 0.1 s of wall time in lockstep).
    thrusters : str, optional
        A thruster layout (preset or path; by default the file's
        ``thrust_allocator.thrusters``, if any): a ``thrust_allocator`` node goes between
        the controller and the plant, whose ``actuation`` becomes ``thrusters``; the bag
        records ``thruster_cmd``, ``thruster_states`` and ``achieved_wrench``, and the
        run's description has a ``thrusters`` section
        (:func:`~vessel_control.runner.thrusters.thruster_section`).
    live : int, optional
        Watch the run live: a ``vessel_markers`` node and a ``live_bridge`` serving the
        run's topics over the Foxglove WebSocket protocol on this port (0: any free one)
        run beside the loop, on a thread and executor of their own
        (:class:`~vessel_control.runner.live.LiveNodes`); the description's ``live``
        says on which port.
    thread_priority : int, optional
        Realtime only: hold this process's threads at ``SCHED_FIFO`` priority (1-99) while
        the loop runs, as the node executables' ``thread_priority`` (0, the default: the
        normal scheduler); the description's ``thread_priority`` says whether the system
        granted it (:func:`~vessel_control.nodes.priority.fifo_priority`).

    Returns
    -------
    ScenarioRun

    Raises
    ------
    FileNotFoundError, ParameterError
        For a missing file, or parameters a node refuses (naming the parameter).
    RunInterrupted
        If ``stop`` was set before the run had a step to keep.
    RuntimeError
        If the run stalls.

    """
    return _run(config, None, duration=duration, mode=mode, spacing=DEFAULT_SPACING,
                isolated=isolated, progress=progress, bag=bag, storage=storage, law=law,
                allow_unknown=allow_unknown, executor=executor, stop=stop, thrusters=thrusters,
                live=live, thread_priority=thread_priority)


def run_fleet(config, vessels, duration=None, mode="lockstep", spacing=DEFAULT_SPACING,
              isolated=True, progress=None, bag=None, storage="mcap", law=None,
              allow_unknown=False, executor=DEFAULT_EXECUTOR, stop=None, thrusters=None,
              live=None, thread_priority=0, group=None, teardown=True):
    """
    Run ``vessels`` vessels on the parameters file ``config`` for ``duration`` seconds.

    Parameters
    ----------
    config, duration, mode, isolated, progress, storage, law, allow_unknown, executor, stop
        As for :func:`run_scenario`.
    thread_priority : int, optional
        As for :func:`run_scenario`: realtime only.
    thrusters : str, optional
        As for :func:`run_scenario`: each vessel gets its own ``thrust_allocator``.
    live : int, optional
        As for :func:`run_scenario`: a marker node per vessel, one bridge.
    vessels : int
        How many, >= 1: namespaces ``vessel1`` ... ``vessel<N>``.
    spacing : float
        Distance (m) between neighbours' start poses and references, along x.
    bag : str, optional
        One rosbag2 bag of every vessel's topics (and ``/clock``).
    group : (int, int), optional
        ``(index, groups)``: run only group ``index`` (0-based) of the fleet dealt into
        ``groups`` (:func:`~vessel_control.core.fleet.fleet_group`); the other groups run
        elsewhere on the same ROS domain (``isolated`` False), and in lockstep the first
        group's clock waits for every vessel. :mod:`~vessel_control.runner.spread` runs
        the groups as processes of one machine.
    teardown : bool
        False leaves the run's ROS context to the end of the process, which must exit
        right after (:class:`~vessel_control.runner.session.RunSession`).

    Returns
    -------
    FleetRun
        Of this group's vessels, when ``group`` is given.

    Raises
    ------
    FileNotFoundError, ParameterError
        For a missing file, a bad count or spacing, or parameters a node refuses.
    RunInterrupted
        If ``stop`` was set before the run had a step to keep.
    RuntimeError
        If the run stalls.

    """
    return _run(config, vessels, duration=duration, mode=mode, spacing=spacing,
                isolated=isolated, progress=progress, bag=bag, storage=storage, law=law,
                allow_unknown=allow_unknown, executor=executor, stop=stop, thrusters=thrusters,
                live=live, thread_priority=thread_priority, group=group, teardown=teardown)


def _run(config, count, duration, mode, spacing, isolated, progress, bag, storage, law,
         allow_unknown, executor, stop, thrusters=None, live=None, thread_priority=0,
         group=None, teardown=True):
    """
    Run the single vessel (``count`` None) or a fleet of ``count``: one code path.

    ``group`` ``(index, groups)`` runs only that group's vessels of the fleet
    (:func:`~vessel_control.core.fleet.fleet_group`), the others being elsewhere on the
    ROS graph; in lockstep the first group holds the clock of all ``count``.
    """
    fleet = count is not None
    if fleet:
        count = vessel_count(count)
        offsets = fleet_offsets(count, spacing)
        members = range(count) if group is None else fleet_group(count, *group)
    path, document, duration, horizons, tail_after = checked_run_file(
        config, mode, duration, allow_unknown, executor)
    lockstep = mode == "lockstep"
    if fleet:
        names = vessel_names(count)
        vessels = [Vessel(names[i], offsets[i],
                          vessel_overrides(document, frame_prefix(names[i]), offsets[i],
                                           shared_clock=lockstep)) for i in members]
        clock_of = names if lockstep and (group is None or group[0] == 0) else None
    else:
        vessels, clock_of = [Vessel()], None
    layout = thrusters_of_run(document, thrusters)
    if layout is not None:
        for vessel in vessels:
            drive_by_thrusters(vessel, document, layout)
    with ParametersFile(path, any_namespace=fleet) as parameters_file, \
            RunSession(parameters_file, isolated, executor, teardown) as session, \
            ExitStack() as extras:
        recorder, clock = _build(session, vessels, path, mode, bag, storage, law,
                                 allow_unknown, fleet, clock_of)
        rate_hz = vessels[0].plant.settings.rate_hz
        for vessel in vessels:
            if lockstep and vessel.controller.settings.rate_hz != rate_hz:
                raise ParameterError(
                    f"{path}: in lockstep the controller's rate_hz "
                    f"({vessel.controller.settings.rate_hz:g}) must equal the plant's "
                    f"({rate_hz:g})")
        session.spin_all()
        watched = None
        if live is not None:
            # Closed before the session: its thread stops before the context does.
            watched = extras.enter_context(LiveNodes(session, vessels, live))
            watched.start()
        # Link impairments are the single vessel's.
        impaired = not fleet and bool(vessels[0].plant.link_counts())

        started = time.perf_counter()
        if lockstep:
            steps = int(round(duration * rate_hz))
            grid = [grid_ns(k, vessels[0].plant.settings.period_ns) for k in range(steps + 1)]
            finished = spin_lockstep(session.executor, vessels, clock, grid[-1], steps,
                                     progress, impaired=impaired, stop=stop)
            if finished:
                settle_allocators(session.executor, vessels, grid[-1])
            for vessel in vessels:
                vessel.stamps, vessel.origin = grid, 0
                if not finished:
                    vessel.stamps = recorded_rows(vessel.recorder, grid)
                elif impaired:
                    # The steps the controller took on the odometry that got through.
                    vessel.stamps = [s for s in vessel.recorder.command_stamps() if s <= grid[-1]
                                     and vessel.recorder.has_step(s, with_state=True)]
        else:
            with fifo_priority(thread_priority) as refused:
                finished = spin_realtime(session.executor, vessels, duration, progress,
                                         stop=stop)
            priority = {"requested": thread_priority,
                        "granted": thread_priority > 0 and refused is None, "refused": refused}
            for vessel in vessels:
                vessel.stamps, vessel.origin = realtime_rows(
                    vessel.recorder, duration if finished else None)
        wall = time.perf_counter() - started
        interrupted = not finished
        signal_name = None if finished else stop.signal_name
        # A row is the initial sample: a run needs a step after it to be kept.
        kept = finished or all(len(vessel.stamps) >= 2 for vessel in vessels)
        if kept:
            for vessel in vessels:
                vessel_run(vessel, path, mode, duration, horizons, wall,
                           session.executor_name, rate_hz, impaired=impaired,
                           interrupted=interrupted, signal_name=signal_name,
                           tail_after=tail_after)
                if vessel.allocator is not None:
                    record_thrusters(vessel, lockstep)
        if interrupted:
            _make_safe(session, vessels, clock)
            if not kept:
                raise RunInterrupted(signal_name)
        if fleet:
            simulated = max(vessel.run.info["duration"] for vessel in vessels)
            info = {
                "config": path, "mode": mode, "fleet_size": count, "spacing": spacing,
                "duration": simulated, "requested_duration": duration, "rate_hz": rate_hz,
                "wall_time": wall,
                "real_time_factor": simulated / wall if wall > 0 else math.inf,
                "executor": session.executor_name,
                "clock_timeouts": clock.lockstep_timeouts if clock is not None else 0,
            }
            if group is not None:
                info["group"] = {"index": group[0] + 1, "of": group[1],
                                 "vessels": [vessel.name for vessel in vessels]}
            if interrupted:
                info.update({"interrupted": True, "signal": signal_name})
            outcome = FleetRun(vessels={vessel.name: vessel.run for vessel in vessels},
                               info=info)
        else:
            outcome = vessels[0].run
            info = outcome.info
        if not lockstep:
            info["thread_priority"] = priority
        if watched is not None:
            info["live"] = watched.describe()
        if recorder is not None:
            _close_bag(session, recorder, vessels, clock, info, lockstep, fleet)
        return outcome


def _build(session, vessels, path, mode, bag, storage, law, allow_unknown, fleet, clock_of):
    """
    Create the run's nodes: ``(bag recorder or None, lockstep clock or None)``.

    ``clock_of``: the names of the vessels a lockstep clock waits for, or None for no clock.
    """
    from rclpy.parameter import Parameter

    from vessel_control.nodes.parameters import STARTUP_ERRORS

    lockstep = mode == "lockstep"
    common = session.common_parameters()
    if allow_unknown:
        common.append(Parameter(ALLOW_UNKNOWN, value=True))
    try:
        recorder = None
        if bag is not None:
            recorder = bag_recorder(session, bag, storage, lockstep)
            if fleet:
                for topic, msgtype, latched in SHARED_TOPICS:
                    if topic != "/clock" or lockstep:
                        recorder.add_topic(topic, msgtype, latched=latched)
        for vessel in vessels:
            vessel.build(session, common, mode, law=law, bag=recorder)
        clock = None if clock_of is None else lockstep_clock(session, common, vessels,
                                                             clock_of)
    except STARTUP_ERRORS as exc:
        raise ParameterError(f"{path}: {exc}") from exc
    return recorder, clock


def _make_safe(session, vessels, clock):
    """
    End a run stopped early as a shut-down system ends: each controller's zero wrench.

    The plants (and the fleet's clock) stop first, so no step answers it; the controllers
    take the lifecycle's ``shutdown`` (one zero wrench, acknowledged within a bound).
    """
    session.remove([vessel.plant for vessel in vessels] + ([clock] if clock else []))
    for vessel in vessels:
        vessel.controller.before_exit()


def _close_bag(session, recorder, vessels, clock, info, lockstep, fleet):
    """
    Stop the loop, let the bag recorder take what is in flight, describe the run, close.

    The plants stop (no more steps, no more ``/clock``), and the controllers and
    generators too, or a realtime controller would find its odometry stale and send zero
    wrenches into the bag: the bag ends where the run did.
    """
    session.remove([node for vessel in vessels for node in vessel.loop_nodes])
    if clock is not None:
        session.remove([clock])
    drain(session.executor, recorder)
    info["bag"] = str(recorder.bag_path)
    info["bag_messages"] = dict(recorder.received)

    def described(vessel):
        return bag_run_info(vessel, lockstep,
                            recorder.resolve_topic_name(vessel.internals_topic))
    if fleet:
        recorder.set_run_info(FLEET_INFO_KEY, json.dumps(
            {vessel.name: described(vessel) for vessel in vessels}))
    else:
        recorder.set_run_info(RUN_INFO_KEY, json.dumps(described(vessels[0])))
    recorder.close()
    # A full disk stops the bag, never the run: what was lost is reported.
    info["recording"] = recorder.writer.status()
