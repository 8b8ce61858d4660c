"""
One trial of a sweep: build the scenario from its factors, run it offline, measure it.

:func:`run_trial` is what a worker runs. It takes the plain dict of
:meth:`SweepSpec.trials <vessel_control.study.spec.SweepSpec.trials>` and returns a flat
row (factors, seed, status, time of divergence, metrics); a diverged or failing trial is
a row with its status and message, never an exception. Everything a trial draws comes
from its own seed, so a row does not depend on which worker ran it, or when.
"""

from dataclasses import replace
import math
import time

import numpy as np

from vessel_control.core.batch import scalar_reason, simulate_batch
from vessel_control.core.disturbances import (ConstantDisturbance, GaussMarkovDisturbance,
                                              NoDisturbance, PaperDisturbance,
                                              ScaledDisturbance)
from vessel_control.core.loop.sampled import simulate_sampled
from vessel_control.core.metrics import compute_metrics
from vessel_control.core.vessel.model import FossenModel, VesselModel
from vessel_control.params.experiments import load_experiment
from vessel_control.study.spec import FACTORS, scaled_matrix

__all__ = ["METRIC_COLUMNS", "STATUSES", "bound_ratio", "build_trial", "failed_row",
           "run_trial", "run_trials"]

#: ok: ran to the end (tracking or not, see ``success``); diverged: the position error
#: passed ``divergence_error`` or the state became non-finite; failed: an error.
STATUSES = ("ok", "diverged", "failed")
AXES = ("x", "y", "psi")
#: Metric columns of a row besides the I(t) readings.
METRIC_COLUMNS = (
    *(f"settle_{a}" for a in AXES), *(f"rms_{a}" for a in AXES),
    "tail_rms_position", "tail_rms_psi", "effort",
    *(f"chatter_{a}" for a in ("X", "Y", "N")), *(f"max_tau_{a}" for a in ("X", "Y", "N")),
)

_EXPERIMENTS = {}


def _experiment(path, duration):
    """Return the base experiment, read once per process."""
    key = (path, duration)
    if key not in _EXPERIMENTS:
        _EXPERIMENTS[key] = load_experiment(path, duration)
    return _EXPERIMENTS[key]


def _disturbance(kind, scale, base, seed):
    if kind == "base":
        return base if scale == 1.0 else ScaledDisturbance(base, scale)
    if kind == "none" or scale == 0.0:
        return NoDisturbance()
    if kind == "paper":
        return PaperDisturbance(scale)
    if kind == "constant":         # a steady current and wind on the Earth frame
        return ConstantDisturbance((scale * 1.0, scale * 0.5, scale * 0.2), "earth")
    # Slowly varying: Gauss-Markov with T = 20 s about a mean, seeded by the trial.
    return GaussMarkovDisturbance((0.5 * scale, 0.5 * scale, 0.2 * scale), 20.0, dt=0.1,
                                  seed=seed % (2 ** 32), frame="earth",
                                  mean=(0.5 * scale, 0.25 * scale, 0.0))


def bound_ratio(M, nominal_inertia):
    """
    Return the largest eigenvalue of ``J^-1 diag(m)`` over the yaw angle (dimensionless).

    Near the sliding surface the implicit law's switching term is ``-A^-1 s_k`` with
    ``A = diag(h / m_i)``, so ``s_{k+1} ~ (I - J^-1 diag(m)) s_k``: the loop is stable
    when this ratio is below 2, the README's ``m_i < 2 J_i`` in matrix form.
    ``J = R M R^T``; with ``m_x = m_y`` the ratio does not depend on the yaw.
    """
    m = np.diag(np.asarray(nominal_inertia, dtype=float))
    worst = 0.0
    for psi in np.linspace(0.0, math.pi, 13):
        c, s = math.cos(psi), math.sin(psi)
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        j = rot @ np.asarray(M) @ rot.T
        worst = max(worst, float(np.max(np.linalg.eigvals(np.linalg.solve(j, m)).real)))
    return worst


def build_trial(trial):
    """Return the keyword arguments of :func:`simulate_sampled` for a trial, and its horizons."""
    f = {name: factor.default for name, factor in FACTORS.items()}
    experiment = _experiment(trial["base"], trial["duration"])
    plant, controller = experiment.plant, experiment.controller
    base = plant.model
    if isinstance(base, FossenModel):
        # A base on model.kind fossen: the factors left at their defaults keep its terms.
        f.update(coriolis=base.coriolis, quadratic_damping=base.quadratic)
    f.update(trial["factors"])
    M = scaled_matrix(base.M, [f["M_scale"] * f[f"M_scale_{a}"] for a in AXES], f["M_offdiag"])
    D = scaled_matrix(base.D, [f["D_scale"] * f[f"D_scale_{a}"] for a in AXES], f["D_offdiag"])
    if f["coriolis"] == 0.0 and f["quadratic_damping"] == 0.0:
        model = VesselModel(M, D)
    else:
        model = FossenModel(M, D, coriolis=f["coriolis"], quadratic=f["quadratic_damping"])
    gains = controller.gains
    changes = {name: f[name] for name in ("k_p", "k_i", "kappa") if f[name] is not None}
    if f["lam_scale"] != 1.0:
        changes["lam"] = tuple(f["lam_scale"] * v for v in gains.lam)
    if f["nominal_inertia_scale"] != 1.0:
        changes["nominal_inertia"] = tuple(f["nominal_inertia_scale"] * v
                                           for v in gains.nominal_inertia)
    settings = replace(controller, law=trial["law"], gains=gains.with_(**changes)
                       if changes else gains)
    rate = plant.rate_hz if f["rate_hz"] is None else f["rate_hz"]
    noise = (f["noise_position"], f["noise_position"], f["noise_yaw"], f["noise_velocity"],
             f["noise_velocity"], f["noise_yaw_rate"])
    eta0 = np.asarray(plant.eta0, dtype=float) + (f["offset_x"], f["offset_y"],
                                                  f["offset_psi"])
    disturbance = _disturbance(f["disturbance"], f["disturbance_scale"], plant.disturbance,
                               trial["seed"])
    kwargs = {"controller": settings.make_law(), "trajectory": experiment.generator.trajectory,
              "model": model, "disturbance": disturbance, "eta0": eta0, "nu0": plant.nu0,
              "duration": trial["duration"], "rate_hz": rate, "integrator": plant.integrator,
              "substeps": plant.substeps, "delay": f["delay"], "loss": f["loss"],
              "command_filter": f["actuator_lag"] or None, "current": plant.current,
              "noise": noise if any(noise) else None, "seed": trial["seed"],
              "on_divergence": "stop", "max_error": trial["divergence_error"]}
    horizons = tuple(trial["horizons"]) or experiment.horizons
    # The bound compares the law's nominal_inertia with the true inertia in the law's
    # units: bis for a law under Froude scaling.
    law_M = M if settings.scaling is None else settings.scaling.model_to_bis(
        VesselModel(M, D)).M
    return kwargs, horizons, bound_ratio(law_M, settings.gains.nominal_inertia)


def _nan_metrics():
    return {name: math.nan for name in METRIC_COLUMNS}


def failed_row(trial, message):
    """Return the row of a trial that could not be run at all."""
    row = _first_columns(trial)
    row.update(status="failed", message=message, wall_time=math.nan)
    return row


def _first_columns(trial):
    row = {"trial": trial["trial"], "key": trial["key"], "scenario": trial["scenario"],
           "base": trial["base"].rsplit("/", 1)[-1].rsplit(".", 1)[0], "law": trial["law"],
           "seed": trial["seed"]}
    row.update({f"f_{name}": value for name, value in trial["factors"].items()})
    row.update(status="failed", message="", t_diverged=math.nan, bound_ratio=math.nan,
               success=False, I_end=math.nan, **_nan_metrics())
    return row


def run_trial(trial):
    """Run one trial on the scalar loop; return its row (a flat dict of plain Python values)."""
    return run_trials([trial], batch=False)[0]


def run_trials(trials, batch=True, progress=None):
    """
    Run trials, on the batched core where it computes them; return their rows, in order.

    Parameters
    ----------
    trials : sequence of dict
        As :meth:`SweepSpec.trials <vessel_control.study.spec.SweepSpec.trials>` gives them.
    batch : bool
        Advance the trials the batch computes together (:mod:`vessel_control.core.batch`);
        False runs each on the scalar loop. A row's ``path`` says which it took ("batch",
        or "scalar: " and why); its numbers are the same either way.
    progress : callable, optional
        Called as ``progress(done)``, the share of the trials' steps taken, in [0, 1].

    """
    started = time.perf_counter()
    rows, runs, plans = [], [], []
    for trial in trials:
        row = _first_columns(trial)
        rows.append(row)
        try:
            kwargs, horizons, ratio = build_trial(trial)
        except Exception as exc:  # noqa: BLE001 - a failing trial is a result, not a crash
            row.update(status="failed", message=f"{type(exc).__name__}: {exc}",
                       path="not built", wall_time=math.nan)
            continue
        row["bound_ratio"] = ratio
        for h in horizons:
            row[f"I_{h:g}"] = math.nan
        runs.append(kwargs)
        plans.append((row, trial, horizons))
    if batch:
        for (row, _, _), kwargs in zip(plans, runs):
            reason = scalar_reason(kwargs)
            row["path"] = "batch" if reason is None else f"scalar: {reason}"
        results = simulate_batch(runs, record=("e", "e_dot", "tau"), progress=progress)
    else:
        results = []
        for i, kwargs in enumerate(runs):
            results.append(_scalar(kwargs))
            if progress is not None:
                progress((i + 1) / len(runs))
    for (row, trial, horizons), result in zip(plans, results):
        _fill(row, trial, horizons, result)
    elapsed = time.perf_counter() - started
    for row in rows:
        if "wall_time" not in row:
            row["wall_time"] = elapsed / len(rows)
    return rows


def _scalar(kwargs):
    started = time.perf_counter()
    try:
        result = simulate_sampled(**kwargs)
    except Exception as exc:  # noqa: BLE001 - returned, as the batch returns it
        return exc
    result.info["path"] = "scalar"
    result.wall_time = time.perf_counter() - started
    return result


def _fill(row, trial, horizons, result):
    """Put a run's status and metrics (or its failure) into its row."""
    if isinstance(result, Exception):
        row.setdefault("path", "scalar")
        row.update(status="failed", message=f"{type(result).__name__}: {result}")
        return
    row["path"] = result.info["path"]
    row["wall_time"] = result.wall_time
    try:
        if "diverged_at" in result.info:
            row.update(status="diverged", message=result.info["message"],
                       t_diverged=float(result.info["diverged_at"]))
        else:
            row.update(status="ok", **_metrics(result, horizons, trial["success"]))
    except Exception as exc:  # noqa: BLE001 - a failing trial is a result, not a crash
        row.update(status="failed", message=f"{type(exc).__name__}: {exc}")


def _metrics(result, horizons, success):
    m = compute_metrics(result.t, result.e, result.e_dot, result.tau, horizons)
    out = {f"I_{h}": v for h, v in m["I"].items() if h != "end"}
    out["I_end"] = m["I"]["end"]
    out.update({f"settle_{a}": m["settling_time"][a] for a in AXES})
    out.update({f"rms_{a}": m["rms"][a] for a in AXES})
    out["effort"] = m["effort"]
    out.update({f"chatter_{a}": m["chatter"][a] for a in ("X", "Y", "N")})
    out.update({f"max_tau_{a}": m["max_abs_tau"][a] for a in ("X", "Y", "N")})
    tail = result.t >= result.t[-1] * (1.0 - success["tail"])
    e = result.e[tail]
    out["tail_rms_position"] = float(np.sqrt(np.mean(e[:, 0] ** 2 + e[:, 1] ** 2)))
    out["tail_rms_psi"] = float(np.sqrt(np.mean(e[:, 2] ** 2)))
    out["success"] = bool(m["finite"] and out["tail_rms_position"] <= success["position_rms"]
                          and out["tail_rms_psi"] <= success["yaw_rms"])
    return out
