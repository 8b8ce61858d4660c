"""
The real-time factor of a fleet in lockstep against its size, for ``python -m benchmarks bench``.

:func:`fleet_rtf` runs :func:`~vessel_control.runner.engine.run_fleet` on the ellipse
for fleets of 1, 2, 5 and 10 vessels (every vessel in its namespace, one ``/clock`` from
the lockstep clock node, one process and executor, no bag), the sizes interleaved over
the repeats so that a change of the machine's load reaches each alike, and the single
vessel of :func:`~vessel_control.runner.engine.run_scenario` (no namespace, the plant's
own clock) beside them. Each size's figure is the median of its repeats.
"""

import os
import statistics
import time

from benchmarks.dds import CONFIG, scratch_directory

__all__ = ["FLEET_SIZES", "fleet_rtf"]

#: The fleet sizes measured.
FLEET_SIZES = (1, 2, 5, 10)


def _timed(function, *args, **kwargs):
    run = function(*args, **kwargs)
    return run.info["wall_time"], run


def fleet_rtf(sizes=FLEET_SIZES, duration=10.0, repeats=3, say=None):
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

    Returns
    -------
    dict
        ``duration_s``, ``rate_hz``, ``repeats``, ``load_before``, ``load_after``,
        ``single`` (the single vessel's ``wall_s`` and ``real_time_factor``) and ``rows``:
        per size ``vessels``, ``wall_s`` and ``real_time_factor`` (medians),
        ``vessel_steps_per_s`` (vessels x steps / wall) and ``relative_to_one`` (the
        real-time factor over the fleet of one's).

    """
    from vessel_control.runner.engine import run_fleet, run_scenario

    load_before = list(os.getloadavg())
    walls = {size: [] for size in sizes}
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
    rows = []
    for size in sizes:
        wall = statistics.median(walls[size])
        rows.append({"vessels": size, "wall_s": wall, "real_time_factor": duration / wall,
                     "vessel_steps_per_s": size * steps / wall})
    one = next((row["real_time_factor"] for row in rows if row["vessels"] == 1), None)
    for row in rows:
        row["relative_to_one"] = None if one is None else row["real_time_factor"] / one
    single_wall = statistics.median(single)
    return {"duration_s": duration, "rate_hz": rate_hz, "steps": steps, "repeats": repeats,
            "load_before": load_before, "load_after": list(os.getloadavg()),
            "single": {"wall_s": single_wall, "real_time_factor": duration / single_wall},
            "rows": rows}
