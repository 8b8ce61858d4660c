"""Benchmarks of the core alone: the control step and the offline closed loop (sections 1, 2)."""

import functools
import gc
import importlib.util
import math
from pathlib import Path
import statistics
import time

import numpy as np

from benchmarks.stats import percentile
from vessel_control.core.laws.adaptive import AdaptiveController
from vessel_control.core.laws.gains import AdaptiveGains
from vessel_control.params.experiments import ellipse_experiment

__all__ = ["NUMPY_STEP", "load_numpy_step", "offline_loop", "recorded_inputs",
           "time_control_step"]

#: The plain numpy formulation of the step: the tests' reference for the package's step,
#: kept with them, and timed here beside it.
NUMPY_STEP = Path(__file__).resolve().parents[1] / "test" / "core" / "numpy_step.py"


def _call_figures(samples_ns):
    """Return the median and p99 (µs) and the count of per-call times in ns."""
    return {"median_us": statistics.median(samples_ns) / 1e3,
            "p99_us": percentile(samples_ns, 99) / 1e3, "samples": len(samples_ns)}


def load_numpy_step(path=NUMPY_STEP):
    """
    Return ``step_numpy`` of the checkout's ``test/core/numpy_step.py``, loaded by its path.

    Loaded from the file, not imported by name, so that it needs no ``test/core`` on
    ``sys.path`` and never stands for the module the tests import.

    Raises
    ------
    FileNotFoundError
        The file is not there (the benchmarks run from a checkout with its tests).

    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(
            f"the numpy step to time beside the package's is missing: {path} (the "
            "benchmarks run from a checkout of vessel_control with its test/ folder)")
    spec = importlib.util.spec_from_file_location("benchmarks._numpy_step", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.step_numpy


def recorded_inputs(rate_hz=100.0, duration=40.0):
    """
    Return the controller inputs (eta, nu, eta_d, eta_d_dot) along a closed-loop ellipse run.

    Parameters
    ----------
    rate_hz : float
        The control rate of the run.
    duration : float
        Its simulated length, s.

    Returns
    -------
    list of tuple
        One ``(eta, nu, eta_d, eta_d_dot)`` of numpy arrays per control period.

    """
    run = ellipse_experiment(duration).run("adaptive", rate_hz, integrator="rk4", substeps=1)
    return [(run.eta[k], run.nu[k], run.eta_d[k], run.eta_d_dot[k]) for k in range(len(run.t))]


def time_control_step(repeats=5, rate_hz=100.0):
    """
    Time one discrete-time step of law O per call, in three formulations.

    The inputs replay a closed-loop ellipse run in order (transient included), so the
    implicit solve does the work it does in a real run. Each call is timed alone with
    ``perf_counter_ns``; the timer's own cost, measured on an empty call, is subtracted.

    Parameters
    ----------
    repeats : int
        How many times the whole run is replayed.
    rate_hz : float
        The control rate.

    Returns
    -------
    dict
        ``timer_cost_ns`` and, per formulation in ``variants``, ``median_us``, ``p99_us``
        and ``samples``.

    Raises
    ------
    FileNotFoundError
        No ``test/core/numpy_step.py`` in the checkout (:func:`load_numpy_step`).

    """
    step_numpy = load_numpy_step()
    inputs = recorded_inputs(rate_hz)
    as_lists = [tuple(x.tolist() for x in row) for row in inputs]
    controller = AdaptiveController(AdaptiveGains(), dt=1.0 / rate_hz)
    clock = time.perf_counter_ns
    overhead = []
    for _ in range(20000):
        start = clock()
        overhead.append(clock() - start)
    timer_cost = statistics.median(overhead)
    variants = {
        "step_values (floats in, tuples out)": (controller.step_values, as_lists),
        "step (ControlOutput of numpy arrays)": (controller.step, inputs),
        "step_numpy (plain numpy formulation)": (functools.partial(step_numpy, controller),
                                                 inputs),
    }
    results = {}
    gc_was_enabled = gc.isenabled()
    gc.disable()
    try:
        for name, (function, rows) in variants.items():
            samples = []
            for _ in range(repeats):
                controller.reset()
                for eta, nu, eta_d, eta_d_dot in rows:
                    start = clock()
                    function(eta, nu, eta_d, eta_d_dot)
                    samples.append(clock() - start - timer_cost)
            results[name] = _call_figures(samples)
    finally:
        if gc_was_enabled:
            gc.enable()
    return {"timer_cost_ns": timer_cost, "variants": results}


def offline_loop(rate_hz=100.0, duration=60.0, substeps=1, repeats=3):
    """
    Measure simulated seconds per wall second of the ellipse, core only, and its accuracy.

    The plant is integrated with RK4 (``substeps`` per period); the same run with
    DOP853 at rtol 1e-10 is the reference for the accuracy columns.

    Parameters
    ----------
    rate_hz : float
        The control rate.
    duration : float
        Simulated length of the run, s.
    substeps : int
        RK4 steps per control period.
    repeats : int
        How many RK4 runs; the fastest counts.

    Returns
    -------
    dict
        Wall times and real-time factors of both runs, the largest pose difference
        between them and the relative difference of their I(40 s) (None for a run
        shorter than 40 s).

    """
    from vessel_control.core.metrics import result_metrics
    experiment = ellipse_experiment(duration)
    walls = []
    for _ in range(repeats):
        started = time.perf_counter()
        fast = experiment.run("adaptive", rate_hz, integrator="rk4", substeps=substeps)
        walls.append(time.perf_counter() - started)
    started = time.perf_counter()
    reference = experiment.run("adaptive", rate_hz, integrator="accurate")
    reference_wall = time.perf_counter() - started
    fast_metrics = result_metrics(fast, horizons=(40.0,))
    reference_metrics = result_metrics(reference, horizons=(40.0,))
    i40 = abs(fast_metrics["I"]["40"] / reference_metrics["I"]["40"] - 1)
    return {
        "rate_hz": rate_hz, "duration_s": duration, "substeps": substeps,
        "wall_s": min(walls), "real_time_factor": duration / min(walls),
        "reference_wall_s": reference_wall,
        "reference_real_time_factor": duration / reference_wall,
        "max_pose_error_vs_reference": float(np.max(np.abs(fast.eta - reference.eta))),
        # I(40 s) of a run shorter than 40 s is nan: not measured.
        "I40_relative_difference": None if math.isnan(i40) else i40,
    }
