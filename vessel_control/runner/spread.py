"""
A fleet spread over processes: ``vessel_control run --vessels N --processes P``.

One process spins every vessel of :func:`~vessel_control.runner.engine.run_fleet` on one
executor, at about the same number of vessel steps a second whatever N, so the fleet's
real-time factor falls as 1/N. Spread, the vessels are dealt into P groups
(:func:`~vessel_control.core.fleet.fleet_group`) and each group is the engine's run of
those vessels only, in a process of its own, on one ROS domain; in lockstep the first
group's ``lockstep_clock`` advances ``/clock`` for all of them over DDS, as the fleet
launch does for its nodes. The vessels do not interact and the clock's rule is the same,
so each vessel still gives the single vessel's result.

:func:`run_spread` starts the groups as child processes of one machine, on a domain id
claimed for the run (:mod:`~vessel_control.runner.domains`), discovery on this host only;
a visible run uses the ``ROS_*`` environment as it is. Across machines, each machine runs
its own groups on their common domain: ``vessel_control run --vessels N --group I/P``
(:func:`~vessel_control.runner.engine.run_fleet` with ``group``).

The children ignore SIGINT and SIGTERM: the parent takes them (its ``stop``) and passes
the word on, so a Ctrl-C at a terminal, which signals every process of the group, stops
each group once, at its next look, with what ran kept. A child whose parent is gone
stops the same way.
"""

import math
import multiprocessing
import os
import pickle
import queue
import signal
import time

from vessel_control.core.errors import ParameterError
from vessel_control.core.fleet import DEFAULT_SPACING, fleet_group, vessel_count, vessel_names
from vessel_control.nodes.executors import DEFAULT_EXECUTOR
from vessel_control.runner.domains import claim_domain
from vessel_control.runner.files import checked_run_file
from vessel_control.runner.result import FleetRun
from vessel_control.runner.stop import RunInterrupted, RunStop

__all__ = ["STOP_GRACE", "run_spread"]

#: A child that ended without a word is given this long (s) for its last message to come.
_LAST_WORD = 2.0
#: Once the run is stopped, or a group failed, each other group has this long (s) to end
#: its run and say so; a group that does not is killed.
STOP_GRACE = 30.0


class _RelayedStop(RunStop):
    """A child's stop: set by the parent (through a shared value), or by its death."""

    def __init__(self, relayed, parent_pid):
        super().__init__()
        self._relayed, self._parent = relayed, parent_pid

    def is_set(self):
        if not self._set:
            signum = self._relayed.value
            if signum >= 0:
                self.request(signum or None)
            elif os.getppid() != self._parent:
                self.request(signal.SIGTERM)          # the parent is gone
        return self._set


def _group_main(config, count, group, options, env, messages, relayed, parent_pid):
    """Run one group of the fleet in a child; send back its FleetRun (or what failed)."""
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, signal.SIG_IGN)
    os.environ.update(env)
    from vessel_control.runner.engine import run_fleet

    index = group[0]

    def progress(fraction):
        messages.put(("progress", index, fraction))
    try:
        # The process ends right after: its ROS context is left to that (teardown=False).
        run = run_fleet(config, count, group=group, stop=_RelayedStop(relayed, parent_pid),
                        progress=progress if index == 0 else None, teardown=False, **options)
    except RunInterrupted as exc:
        messages.put(("interrupted", index, exc.signal_name))
    except BaseException as exc:            # noqa: B902 (any failure is the parent's to raise)
        try:
            pickle.dumps(exc)
        except Exception:                   # noqa: B902
            exc = RuntimeError(f"{type(exc).__name__}: {exc}")
        messages.put(("error", index, exc))
    else:
        messages.put(("result", index, run))
    # The word reaches the pipe, then the process ends without rclpy's teardown (and its
    # hang); the bag, if any, was closed by the run.
    if os.getppid() != parent_pid:
        messages.cancel_join_thread()       # nobody reads it any more
    messages.close()
    messages.join_thread()
    os._exit(0)


def run_spread(config, vessels, processes, duration=None, mode="lockstep",
               spacing=DEFAULT_SPACING, isolated=True, progress=None, bag=None, storage="mcap",
               law=None, allow_unknown=False, executor=DEFAULT_EXECUTOR, stop=None,
               thrusters=None, live=None, thread_priority=0):
    """
    Run a fleet of ``vessels`` over ``processes`` processes of this machine.

    Parameters
    ----------
    processes : int
        How many groups (each a process), 1 to ``vessels``.
    bag : str, optional
        A folder: each group records its vessels into the bag ``<bag>/group<i>``.
    live : None
        Refused: the live view serves one process's topics.
    config, vessels, duration, mode, spacing, isolated, progress, storage, law, \
allow_unknown, executor, stop, thrusters, thread_priority
        As for :func:`~vessel_control.runner.engine.run_fleet`; ``progress`` follows
        the first group.

    Returns
    -------
    FleetRun
        Every vessel, in fleet order; its description adds ``processes``, ``domain_id``
        (the claimed one, or a visible run's ``ROS_DOMAIN_ID``),
        ``elapsed`` (wall s from the first process's start to the last result) and
        ``groups`` (each group's vessels, process id, wall time and bag). ``wall_time``
        is the slowest group's, from its loop's start, as a one-process run's is.

    Raises
    ------
    ParameterError
        For a bad count, ``live``, or what a group's nodes refuse.
    RunInterrupted
        If ``stop`` was set before a group had a step to keep.
    RuntimeError
        If a group stalls, fails or its process dies.

    """
    count = vessel_count(vessels)
    groups = vessel_count(processes, "the number of processes")
    fleet_group(count, groups - 1, groups)          # refuses more groups than vessels
    if live is not None:
        raise ParameterError("the live view serves the topics of one process: run a fleet "
                             "spread over processes without it")
    # Refused here, before any process starts, as a one-process run refuses it.
    config = checked_run_file(config, mode, duration, allow_unknown, executor)[0]
    options = {"duration": duration, "mode": mode, "spacing": spacing, "isolated": False,
               "storage": storage, "law": law, "allow_unknown": allow_unknown,
               "executor": executor, "thrusters": thrusters,
               "thread_priority": thread_priority}
    if bag is not None:
        os.makedirs(bag)
    claim = claim_domain() if isolated else None
    env = ({} if claim is None else
           {"ROS_DOMAIN_ID": str(claim.domain), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"})
    context = multiprocessing.get_context("spawn")
    messages, relayed = context.Queue(), context.Value("i", -1)
    children = []
    try:
        started = time.perf_counter()
        for index in range(groups):
            group_options = dict(options, bag=None if bag is None else
                                 os.path.join(bag, f"group{index + 1}"))
            child = context.Process(
                target=_group_main, name=f"vessel_control group {index + 1}/{groups}",
                args=(config, count, (index, groups), group_options, env, messages, relayed,
                      os.getpid()))
            child.start()
            children.append(child)
        words = _gather(children, messages, relayed, stop, progress)
        elapsed = time.perf_counter() - started
    finally:
        if relayed.value < 0:
            relayed.value = 0                       # a failure here: the children stop too
        for child in children:
            child.join(timeout=10.0)
            if child.is_alive():
                child.kill()
                child.join()
        if claim is not None:
            claim.release()
    runs = _results(words)
    return _merged(runs, children, count, spacing, duration,
                   _environment_domain() if claim is None else claim.domain, elapsed, bag)


def _environment_domain():
    """Return the domain id a visible run uses: ``ROS_DOMAIN_ID``, 0 unset, None if not one."""
    text = os.environ.get("ROS_DOMAIN_ID", "").strip() or "0"
    return int(text) if text.isdigit() else None


def _gather(children, messages, relayed, stop, progress):
    """Wait for every child's last word; pass the stop on. Returns ``{index: (kind, value)}``."""
    words, silent_since, stopped_at = {}, {}, None
    while len(words) < len(children):
        if stop is not None and stop.is_set() and relayed.value < 0:
            relayed.value = stop.signum or 0
        if relayed.value >= 0 and stopped_at is None:
            stopped_at = time.monotonic()
        try:
            kind, index, value = messages.get(timeout=0.1)
        except queue.Empty:
            now = time.monotonic()
            if stopped_at is not None and now - stopped_at > STOP_GRACE:
                for index, child in enumerate(children):
                    if index not in words:
                        child.kill()
                        words[index] = ("error", RuntimeError(
                            f"the process of group {index + 1} ({child.pid}) did not end its "
                            f"run within {STOP_GRACE:g} s of the stop; it was killed"))
                break
            for index, child in enumerate(children):
                if index in words or child.is_alive():
                    continue
                if now - silent_since.setdefault(index, now) > _LAST_WORD:
                    words[index] = ("error", RuntimeError(
                        f"the process of group {index + 1} ({child.pid}) ended with status "
                        f"{child.exitcode} and no result"))
                    relayed.value = max(relayed.value, 0)
            continue
        if kind == "progress":
            if progress is not None:
                progress(value)
            continue
        words[index] = (kind, value)
        if kind != "result" and relayed.value < 0:
            relayed.value = 0                       # one group failed: the others stop
    return words


def _results(words):
    """Return each group's FleetRun in order, or raise the first failure."""
    for index in sorted(words):
        kind, value = words[index]
        if kind == "error":
            raise value
    for index in sorted(words):
        kind, value = words[index]
        if kind == "interrupted":
            raise RunInterrupted(value)
    return [words[index][1] for index in sorted(words)]


def _merged(runs, children, count, spacing, duration, domain, elapsed, bag):
    """One FleetRun of the groups' runs, its description the fleet's."""
    names = vessel_names(count)
    by_name = {name: run for group in runs for name, run in group.vessels.items()}
    first = runs[0].info
    wall = max(group.info["wall_time"] for group in runs)
    simulated = max(group.info["duration"] for group in runs)
    info = {
        "config": first["config"], "mode": first["mode"], "fleet_size": count,
        "spacing": spacing, "duration": simulated, "requested_duration": duration,
        "rate_hz": first["rate_hz"], "wall_time": wall,
        "real_time_factor": simulated / wall if wall > 0 else math.inf,
        "executor": first["executor"], "clock_timeouts": first["clock_timeouts"],
        "processes": len(runs), "domain_id": domain, "elapsed": elapsed,
        "groups": [],
    }
    for group, child in zip(runs, children):
        described = {"vessels": list(group.vessels), "pid": child.pid,
                     "wall_time": group.info["wall_time"],
                     "real_time_factor": group.info["real_time_factor"]}
        for key in ("bag", "bag_messages", "recording", "thread_priority"):
            if key in group.info:
                described[key] = group.info[key]
        info["groups"].append(described)
    interrupted = [group.info for group in runs if group.info.get("interrupted")]
    if interrupted:
        info.update({"interrupted": True, "signal": interrupted[0]["signal"]})
    priorities = [group.info["thread_priority"] for group in runs
                  if "thread_priority" in group.info]
    if priorities:
        refused = [p["refused"] for p in priorities if p["refused"]]
        info["thread_priority"] = {"requested": priorities[0]["requested"],
                                   "granted": all(p["granted"] for p in priorities),
                                   "refused": refused[0] if refused else None}
    if bag is not None:
        recordings = [group.info["recording"] for group in runs]
        info["bag"] = bag
        info["recording"] = {
            "complete": all(r["complete"] for r in recordings),
            "written": sum(r["written"] for r in recordings),
            "lost": sum(r["lost"] for r in recordings),
            "needs_recovery": any(r["needs_recovery"] for r in recordings),
            "report": "; ".join(f"group{i + 1}: {r['report']}"
                                for i, r in enumerate(recordings))}
    return FleetRun(vessels={name: by_name[name] for name in names}, info=info)
