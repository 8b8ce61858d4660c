"""
The memory of a long lockstep run, measured in a fresh process (section 5).

:func:`memory_run` starts ``python -m benchmarks.memory_probe CONFIG DURATION
plain|traced`` in a scratch directory and reads the JSON line it prints last. The probe
imports rclpy and the package, notes its resident memory, runs
:func:`vessel_control.runner.engine.run_scenario` and reports peak and growth: VmRSS
and VmHWM from ``/proc/self/status``, ``ru_maxrss``, and with ``traced`` the Python heap
from :mod:`tracemalloc`.
"""

import json
import resource
import subprocess
import sys
import tempfile
import time

__all__ = ["CONFIG", "main", "memory_run", "probe"]

CONFIG = "ellipse"
_MODULE = "benchmarks.memory_probe"


def _status():
    """Return VmRSS and VmHWM of this process, bytes."""
    values = {}
    with open("/proc/self/status", encoding="utf-8") as handle:
        for line in handle:
            name, _, rest = line.partition(":")
            if name in ("VmRSS", "VmHWM"):
                values[name] = int(rest.split()[0]) * 1024
    return values


def probe(config, duration, traced=False):
    """
    Run ``run_scenario(config, duration)`` in this process and measure its memory.

    Parameters
    ----------
    config : str
        The scenario.
    duration : float
        Simulated seconds.
    traced : bool
        Count the Python heap with tracemalloc as well (after a short first run, so that
        first-run allocations stay out of the count).

    Returns
    -------
    dict
        ``rss_before_run``, ``rss_end``, ``peak_rss`` (VmHWM), ``ru_maxrss``,
        ``python_heap_peak`` (None unless traced), ``samples`` (fraction done, VmRSS,
        heap growth at each progress report), ``steps``, ``wall_s``, ``real_time_factor``.

    """
    import rclpy  # noqa: F401  (imported before the first measurement, as in any run)

    from vessel_control.runner.engine import run_scenario
    if traced:
        import tracemalloc
        run_scenario(config, duration=0.5)
        tracemalloc.start(1)
        heap_start = tracemalloc.get_traced_memory()[0]
    before = _status()["VmRSS"]
    samples = []

    def progress(fraction):
        samples.append((fraction, _status()["VmRSS"],
                        tracemalloc.get_traced_memory()[0] - heap_start if traced else 0))
        sys.stderr.write("      memory run: %3.0f %%\n" % (100 * fraction))
        sys.stderr.flush()
    started = time.perf_counter()
    run = run_scenario(config, duration=duration, progress=progress)
    wall = time.perf_counter() - started
    end = _status()
    heap_peak = tracemalloc.get_traced_memory()[1] - heap_start if traced else None
    return {"python_heap_peak": heap_peak, "rss_before_run": before, "rss_end": end["VmRSS"],
            "peak_rss": end["VmHWM"],
            "ru_maxrss": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
            "samples": samples, "steps": run.info["steps"], "wall_s": wall,
            "real_time_factor": run.info["real_time_factor"]}


def memory_run(duration=1800.0, traced=False):
    """
    Measure the peak resident memory of one lockstep run, in a fresh process.

    Parameters
    ----------
    duration : float
        Simulated seconds of ``run_scenario('ellipse')``.
    traced : bool
        Also count, with tracemalloc, what of it is the Python heap (slower).

    Returns
    -------
    dict
        What :func:`probe` measured, with ``duration_s``, ``growth_per_step`` (RSS,
        bytes) and ``heap_growth_per_step`` (None where not traced or where the run made
        fewer than two progress reports).

    """
    with tempfile.TemporaryDirectory(prefix="vessel_control-bench-") as scratch:
        done = subprocess.run([sys.executable, "-m", _MODULE, CONFIG, repr(duration),
                               "traced" if traced else "plain"],
                              cwd=scratch, stdout=subprocess.PIPE, text=True, check=False)
    if done.returncode != 0:
        raise RuntimeError(f"the memory run failed with status {done.returncode}")
    figures = json.loads(done.stdout.strip().splitlines()[-1])
    figures["duration_s"] = duration
    samples = figures["samples"]
    figures["growth_per_step"] = figures["heap_growth_per_step"] = None
    if len(samples) >= 2 and samples[-1][0] > samples[0][0]:
        (f0, r0, h0), (f1, r1, h1) = samples[0], samples[-1]
        steps = (f1 - f0) * figures["steps"]
        figures["growth_per_step"] = (r1 - r0) / steps
        figures["heap_growth_per_step"] = (h1 - h0) / steps if traced else None
    return figures


def main(argv=None):
    """Run the probe: ``CONFIG DURATION plain|traced``; print its figures as one JSON line."""
    config, duration, mode = sys.argv[1:] if argv is None else argv
    print(json.dumps(probe(config, float(duration), traced=mode == "traced")))
    return 0


if __name__ == "__main__":
    sys.exit(main())
