"""
A run with thrusters: the allocator's node, its topics, and the ``thrusters`` metrics.

With ``vessel_control run FILE --thrusters PRESET|PATH`` (or a ``thrust_allocator``
section in the file that names its ``thrusters``) each vessel (each of a fleet's, in its
namespace and prefixed body frame) gets a ``thrust_allocator``
between its controller and its plant, whose ``actuation`` becomes ``thrusters``. The
plant and the allocator keep their rows in the process; :func:`thruster_history` lines
them up with the run's rows as the offline loop
(:func:`~vessel_control.core.loop.sampled.simulate_sampled` with an actuator) records
them: row k holds the thrusters at the end of the period from sample k (at the last
sample, then), ``at_limit`` whether any piece of that period or its allocation was at a
limit, and ``tau_applied`` the mean wrench the thrusters delivered over it.
:func:`thruster_section` is ``metrics.json``'s ``thrusters`` section
(:mod:`vessel_control.core.thrusters.metrics`).
"""

import bisect

import numpy as np

from vessel_control.core.thrusters.metrics import (energy, peak_speeds, peak_thrusts,
                                                   saturation_fraction, wear)
from vessel_control.params.allocator import ALLOCATOR_NODE
from vessel_control.params.files import node_parameters

__all__ = ["THRUSTER_TOPICS", "allocator_overrides", "controller_rate", "drive_by_thrusters",
           "record_thrusters", "settle_allocators",
           "thruster_history", "thruster_section", "thrusters_of_run"]

#: The topics of the thrusters a bag records: (name, type, latched).
THRUSTER_TOPICS = (
    ("thruster_cmd", "sensor_msgs/msg/JointState", False),
    ("thruster_states", "sensor_msgs/msg/JointState", False),
    ("achieved_wrench", "geometry_msgs/msg/WrenchStamped", False),
)


def thrusters_of_run(document, thrusters):
    """
    Return the thruster layout a run drives its plants with (preset or path), or None.

    ``thrusters`` (``--thrusters``) wins over the file's ``thrust_allocator.thrusters``.
    """
    return thrusters or node_parameters(document, ALLOCATOR_NODE).get("thrusters") or None


def drive_by_thrusters(vessel, document, thrusters):
    """
    Give ``vessel`` an allocator on ``thrusters`` and its plant ``actuation: thrusters``.

    The allocator is in the controller's body frame (a fleet's prefixed one) and its
    ``allocation.period`` is the controller's period unless the file sets it.
    """
    body = vessel.overrides.get("adaptive_controller", {}).get("body_frame_id")
    added = allocator_overrides(document, thrusters, controller_rate(document))
    if body is not None:
        added[ALLOCATOR_NODE]["frame_id"] = body
    vessel.thrusters = thrusters
    vessel.overrides = {node: {**vessel.overrides.get(node, {}), **added.get(node, {})}
                        for node in {*vessel.overrides, *added}}


def controller_rate(document):
    """Return the controller's ``rate_hz`` (Hz) in a loaded parameters file."""
    from vessel_control.params.controller import CONTROLLER_NODE, CONTROLLER_PARAMETERS

    default = next(item.default for item in CONTROLLER_PARAMETERS if item.name == "rate_hz")
    return float(node_parameters(document, CONTROLLER_NODE).get("rate_hz", default))


def allocator_overrides(document, thrusters, rate_hz):
    """
    Return the allocator's and the plant's overrides: ``{node: {parameter: value}}``.

    The allocator is active at once on ``thrusters``; its ``allocation.period`` is the
    controller's period ``1 / rate_hz`` unless the file sets it. The controller takes the
    allocator's ``achieved_wrench`` into its anti-windup unless the file says otherwise.
    """
    from vessel_control.params.controller import CONTROLLER_NODE

    allocator = {"thrusters": str(thrusters), "start_state": "active"}
    if "allocation.period" not in node_parameters(document, ALLOCATOR_NODE):
        allocator["allocation.period"] = 1.0 / rate_hz
    overrides = {ALLOCATOR_NODE: allocator,
                 "plant_simulator": {"actuation": "thrusters", "thrusters": str(thrusters)}}
    if "anti_windup.achieved_wrench" not in node_parameters(document, CONTROLLER_NODE):
        overrides[CONTROLLER_NODE] = {"anti_windup.achieved_wrench": True}
    return overrides


def thruster_history(plant, allocator, stamps, origin, lockstep):
    """
    Return the thrusters of the run's rows, as ``SimulationResult.info`` holds them.

    Parameters
    ----------
    plant : PlantSimulator
        Kept its ``thruster_rows`` (``{stamp ns: ThrusterRow}``).
    allocator : ThrustAllocatorNode
        Kept its ``rows`` (``[(stamp ns, at_limit)]``).
    stamps : list of int
        The run's rows (ns).
    origin : int
        t = 0 (ns).
    lockstep : bool
        Row k from the plant's sample k + 1 and the allocation of stamp k (the offline
        loop's order); in realtime the plant's samples themselves, at a limit as the
        shafts were or as the allocation in force was: the latest one stamped before the
        sample (commands and samples do not share stamps there; a first-order shaft
        approaches its limit without reaching it, so the shafts alone would count none).

    Returns
    -------
    dict
        ``thruster_t`` (N,) s, ``thruster_speeds`` (RPM), ``thruster_thrusts`` (N),
        ``thruster_angles`` (rad), ``thruster_at_limit`` (bool), each (N, n), and
        ``tau_applied`` (N, 3).

    """
    rows, layout = plant.thruster_rows, plant.settings.layout
    allocated = {}
    for stamp, at_limit in allocator.rows:
        allocated[stamp] = at_limit
    if lockstep:
        picked, times = [], []
        for k, stamp in enumerate(stamps):
            after = stamps[k + 1] if k + 1 < len(stamps) else stamp
            row = rows.get(after, rows.get(stamp))
            if row is None:
                continue
            limit = row.at_limit | allocated.get(stamp, False)
            row = row._replace(at_limit=limit)
            if k + 1 == len(stamps):
                # No period follows the last sample: the wrench and the limits then.
                row = row._replace(wrench=layout.configuration(row.angles) @ row.thrusts,
                                   at_limit=row.instant_limit | allocated.get(stamp, False))
            picked.append(row)
            times.append((stamp - origin) * 1e-9)
    else:
        keys = sorted(s for s in rows if s >= origin)
        commands = sorted(allocated)
        picked = []
        for sample in keys:
            row = rows[sample]
            before = bisect.bisect_left(commands, sample)
            if before:
                row = row._replace(at_limit=row.at_limit | allocated[commands[before - 1]])
            picked.append(row)
        times = [(s - origin) * 1e-9 for s in keys]
    n = len(plant.settings.layout)

    def table(field, dtype=float, width=n):
        return np.array([getattr(row, field) for row in picked], dtype=dtype).reshape(-1, width)
    return {"thruster_t": np.array(times), "thruster_speeds": table("speeds"),
            "thruster_thrusts": table("thrusts"), "thruster_angles": table("angles"),
            "thruster_at_limit": table("at_limit", bool), "tau_applied": table("wrench",
                                                                               width=3)}


def thruster_section(history, layout, allocator_settings):
    """
    Return ``metrics.json``'s ``thrusters`` section of a :func:`thruster_history`.

    ``layout``, ``allocation``, ``names``, ``saturation_fraction`` (the share of rows
    with any thruster at a limit, in [0, 1]), ``peak_speed_rpm`` and ``peak_thrust_n``
    (per thruster), ``energy`` (N^1.5 s, the proxy of core.thrusters.metrics) and
    ``wear`` (RPM, per thruster), and the limits the figure draws.
    """
    names = list(layout.names)
    section = {"layout": layout.name, "allocation": allocator_settings.method,
               "names": names, "failed": list(allocator_settings.failed),
               "n_max_rpm": dict(zip(names, layout.n_max.tolist())),
               "thrust_max_n": dict(zip(names, layout.thrust_max.tolist())),
               "thrust_min_n": dict(zip(names, layout.thrust_min.tolist()))}
    speeds, thrusts = history["thruster_speeds"], history["thruster_thrusts"]
    if len(speeds) == 0:
        return dict(section, saturation_fraction=None, peak_speed_rpm=None,
                    peak_thrust_n=None, energy=None, wear=None)
    section.update({
        "saturation_fraction": saturation_fraction(history["thruster_at_limit"]),
        "peak_speed_rpm": dict(zip(names, peak_speeds(speeds).tolist())),
        "peak_thrust_n": dict(zip(names, peak_thrusts(thrusts).tolist())),
        "energy": energy(history["thruster_t"], thrusts),
        "wear": dict(zip(names, wear(speeds).tolist()))})
    return section


def settle_allocators(executor, vessels, last_stamp, limit=2.0):
    """
    Spin until each vessel's allocator has allocated the command of ``last_stamp`` (ns).

    A lockstep run ends when the last step's command is recorded, which can be before the
    allocator has taken it; its saturated thrusters belong to the last row. At most
    ``limit`` wall seconds.
    """
    import time

    allocators = [vessel.allocator for vessel in vessels if vessel.allocator is not None]
    deadline = time.monotonic() + limit
    while time.monotonic() < deadline and any(
            not allocator.rows or allocator.rows[-1][0] < last_stamp
            for allocator in allocators):
        executor.spin_once(timeout_sec=0.01)


def record_thrusters(vessel, lockstep):
    """
    Put the thrusters of a vessel's run in its result and description.

    ``vessel.run.result.info`` gets the :func:`thruster_history` arrays and
    ``vessel.run.info["thrusters"]`` the :func:`thruster_section`.
    """
    plant, allocator = vessel.plant, vessel.allocator
    history = thruster_history(plant, allocator, vessel.stamps, vessel.origin, lockstep)
    vessel.run.result.info.update(history)
    vessel.run.info["thrusters"] = thruster_section(history, plant.settings.layout,
                                                    allocator.settings)
    name = allocator.get_name() if vessel.namespace is None else \
        allocator.get_fully_qualified_name()
    vessel.run.info["dropped_messages"][name] = allocator.dropped_messages
