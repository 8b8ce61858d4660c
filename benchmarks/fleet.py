"""
The real-time factor of a fleet in lockstep against its size, for ``python -m benchmarks bench``.

:func:`fleet_rtf` runs :func:`~vessel_control.runner.engine.run_fleet` on the ellipse
for fleets of 1, 2, 5 and 10 vessels (every vessel in its namespace, one ``/clock`` from
the lockstep clock node, one process and executor, no bag), the sizes interleaved over
the repeats so that a change of the machine's load reaches each alike, and the single
vessel of :func:`~vessel_control.runner.engine.run_scenario` (no namespace, the plant's
own clock) beside them. Each size's figure is the median of its repeats.

The same fleets spread over processes
(:func:`~vessel_control.runner.spread.run_spread`, ``run --vessels N --processes P``: a
group of vessels per process, the clock in the first, over DDS on this host) run in the
same repeats, interleaved with the rest; their rows compare each with the one-process
fleet of the same size, measured in the same run.
"""

import os
import statistics
import time

from benchmarks.dds import CONFIG, scratch_directory

__all__ = ["FLEET_SIZES", "SPREADS", "fleet_rtf"]

#: The fleet sizes measured.
FLEET_SIZES = (1, 2, 5, 10)
#: The spread fleets measured: (vessels, processes).
SPREADS = ((2, 2), (5, 2), (10, 2), (10, 5))


def _timed(function, *args, **kwargs):
    run = function(*args, **kwargs)
    return run.info["wall_time"], run


def fleet_rtf(sizes=FLEET_SIZES, duration=10.0, repeats=3, say=None, spreads=SPREADS):
    """
    Measure the lockstep real-time factor of fleets of ``sizes`` vessels.

    Parameters
    ----------
    sizes : sequence of int
        Fleet sizes, each >= 1.
    duration : float
        Simulated seconds of each run.
    repeats : int
        Runs per size, interleaved.
    say : callable, optional
        Takes progress lines.
    spreads : sequence of (int, int)
        ``(vessels, processes)`` of the fleets spread over processes; each ``vessels``
        also in ``sizes``.

    Returns
    -------
    dict
        ``duration_s``, ``rate_hz``, ``repeats``, ``load_before``, ``load_after``,
        ``single`` (the single vessel's ``wall_s`` and ``real_time_factor``) and ``rows``:
        per size ``vessels``, ``wall_s`` and ``real_time_factor`` (medians),
        ``vessel_steps_per_s`` (vessels x steps / wall) and ``relative_to_one`` (the
        real-time factor over the fleet of one's); ``spread_rows``: per spread
        ``vessels``, ``processes``, ``wall_s`` (the slowest group's loop), ``elapsed_s``
        (from the first process's start to the last result), ``real_time_factor``,
        ``vessel_steps_per_s`` and ``over_one_process`` (the real-time factor over the
        one-process fleet's of the same size), medians.

    """
    from vessel_control.runner.engine import run_fleet, run_scenario
    from vessel_control.runner.spread import run_spread

    load_before = list(os.getloadavg())
    walls = {size: [] for size in sizes}
    spread_walls = {spread: [] for spread in spreads}
    elapsed = {spread: [] for spread in spreads}
    single, steps, rate_hz = [], None, None
    with scratch_directory():
        for repeat in range(repeats):
            wall, run = _timed(run_scenario, CONFIG, duration=duration)
            single.append(wall)
            steps, rate_hz = run.info["steps"], run.info["rate_hz"]
            for size in sizes:
                started = time.perf_counter()
                wall, run = _timed(run_fleet, CONFIG, size, duration=duration)
                if any(vessel.info["steps"] != steps for vessel in run.vessels.values()):
                    raise RuntimeError(f"a fleet of {size} did not run {steps} steps each")
                walls[size].append(wall)
                if say:
                    say(f"      {size} vessels: {duration / wall:.1f}x real time "
                        f"(repeat {repeat + 1} of {repeats}, "
                        f"{time.perf_counter() - started:.1f} s with start-up)")
            for spread in spreads:
                size, processes = spread
                wall, run = _timed(run_spread, CONFIG, size, processes, duration=duration)
                if any(vessel.info["steps"] != steps for vessel in run.vessels.values()):
                    raise RuntimeError(f"a fleet of {size} over {processes} processes did not "
                                       f"run {steps} steps each")
                spread_walls[spread].append(wall)
                elapsed[spread].append(run.info["elapsed"])
                if say:
                    say(f"      {size} vessels over {processes} processes: "
                        f"{duration / wall:.1f}x real time (repeat {repeat + 1} of {repeats}, "
                        f"{run.info['elapsed']:.1f} s with the processes' start-up)")
    rows = []
    for size in sizes:
        wall = statistics.median(walls[size])
        rows.append({"vessels": size, "wall_s": wall, "real_time_factor": duration / wall,
                     "vessel_steps_per_s": size * steps / wall})
    one = next((row["real_time_factor"] for row in rows if row["vessels"] == 1), None)
    for row in rows:
        row["relative_to_one"] = None if one is None else row["real_time_factor"] / one
    by_size = {row["vessels"]: row["real_time_factor"] for row in rows}
    spread_rows = []
    for (size, processes), values in spread_walls.items():
        wall = statistics.median(values)
        spread_rows.append({"vessels": size, "processes": processes, "wall_s": wall,
                            "elapsed_s": statistics.median(elapsed[(size, processes)]),
                            "real_time_factor": duration / wall,
                            "vessel_steps_per_s": size * steps / wall,
                            "over_one_process": duration / wall / by_size[size]})
    single_wall = statistics.median(single)
    return {"duration_s": duration, "rate_hz": rate_hz, "steps": steps, "repeats": repeats,
            "load_before": load_before, "load_after": list(os.getloadavg()),
            "single": {"wall_s": single_wall, "real_time_factor": duration / single_wall},
            "rows": rows, "spread_rows": spread_rows}
