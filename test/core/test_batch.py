"""
The batched core against the scalar loop: every run's result the same, to 1e-9.

A mixed set of sweep trials (both laws, several rates, delays in whole periods, inertia
mismatch, odometry noise, losses, an actuator lag, each seeded by its scenario), the plant
and disturbance variants a base can bring (Fossen's terms, a current, bis units, the
Gauss-Markov force), the law's options, what the batch leaves to the scalar loop, and a
run's independence of the runs batched beside it.
"""

import math
import re

import numpy as np
import pytest

from vessel_control.core.batch import ALL_RECORDS, scalar_reason, simulate_batch
from vessel_control.core.disturbances import (CompositeDisturbance, ConstantDisturbance,
                                              GaussMarkovDisturbance, PaperDisturbance,
                                              ScaledDisturbance, SinusoidalDisturbance)
from vessel_control.core.laws.adaptive import AdaptiveController
from vessel_control.core.laws.gains import AdaptiveGains
from vessel_control.core.laws.linearizing import LinearizingController
from vessel_control.core.loop.sampled import simulate_sampled
from vessel_control.core.reference.trajectories import EllipseTrajectory
from vessel_control.core.vessel.model import PAPER_D, PAPER_M, VesselModel
from vessel_control.study.spec_file import parse_spec
from vessel_control.study.trial import build_trial

TOLERANCE = 1e-9
INFO = ("tau_computed", "e_measured", "e_dot_measured")


def _scalar(run):
    try:
        return simulate_sampled(**run)
    except Exception as exc:  # noqa: BLE001 - compared with what the batch returns
        return exc


def _assert_same(scalar, batch, label=""):
    """Assert that two results of one run agree: histories, info (1e-9), ending."""
    if isinstance(scalar, Exception):
        assert type(batch) is type(scalar) and str(batch) == str(scalar), label
        return
    assert not isinstance(batch, Exception), (label, batch)
    for key in ("t",) + ALL_RECORDS:
        a, b = getattr(scalar, key), getattr(batch, key)
        assert a.shape == b.shape, (label, key)
        np.testing.assert_allclose(b, a, rtol=0.0, atol=TOLERANCE, err_msg=f"{label} {key}")
    for key in INFO:
        assert (key in scalar.info) == (key in batch.info), (label, key)
        if key in scalar.info:
            np.testing.assert_allclose(batch.info[key], scalar.info[key], rtol=0.0,
                                       atol=TOLERANCE, err_msg=f"{label} {key}")
    assert scalar.info.get("message") == batch.info.get("message"), label
    assert scalar.info.get("diverged_at") == batch.info.get("diverged_at"), label


def _runs(document):
    trials = parse_spec(document).trials()
    return trials, [build_trial(t)[0] for t in trials]


def _compare(document):
    """Build the spec's trials twice: run one set one by one, the other as a batch."""
    trials, scalar_runs = _runs(document)
    _, batch_runs = _runs(document)
    scalar = [_scalar(r) for r in scalar_runs]
    batch = simulate_batch(batch_runs)
    for trial, a, b in zip(trials, scalar, batch):
        _assert_same(a, b, f"{trial['law']} {trial['factors']}")
    return trials, scalar, batch


def test_each_trial_of_a_mixed_spec_equals_its_scalar_run():
    trials, scalar, batch = _compare({
        "base": ["ellipse", "rest_to_rest"], "laws": ["O", "L"], "duration": 3.0, "seed": 7,
        "design": {"samples": 24, "method": "lhs"},
        "factors": {"rate_hz": [20.0, 50.0, 100.0], "delay": [0, 1, 2],
                    "M_scale": {"loguniform": [0.3, 3.0]}, "M_scale_psi": [0.5, 1.0, 2.0],
                    "noise_position": [0.0, 0.02], "noise_yaw_rate": [0.0, 0.01],
                    "loss": [0.0, 0.1], "actuator_lag": [0.0, 0.2], "offset_x": [0.0, 1.0]}})
    assert len(trials) == 96
    assert {b.info["path"] for b in batch} == {"batch"}
    endings = {"diverged" if "diverged_at" in b.info else "ok" for b in batch}
    assert endings == {"ok", "diverged"}
    # Seeded per trial: the noise differs between scenarios, not between O and L.
    noisy = [b for b, t in zip(batch, trials) if t["factors"]["noise_position"] > 0]
    assert noisy and all("e_measured" in b.info for b in noisy)


def test_plant_and_disturbance_variants_equal_their_scalar_runs():
    # Fossen's Coriolis and quadratic damping, the supply vessel in a current with its law
    # in bis units and its capacity, and every disturbance model a trial can put on.
    trials, _, batch = _compare({
        "base": ["ellipse", "supply_dp"], "laws": ["O", "L"], "duration": 4.0, "seed": 5,
        "design": "grid",
        "factors": {"disturbance": ["base", "none", "paper", "constant", "gauss_markov"],
                    "disturbance_scale": [0.5, 1.0], "coriolis": [0.0, 1.0],
                    "quadratic_damping": [2.0]}})
    assert len(trials) == 80
    # The supply vessel's law may have a lead on its command (then the scalar loop's).
    assert {b.info["path"] for b, t in zip(batch, trials) if "ellipse" in t["base"]} == {"batch"}
    assert all(b.info["path"] == "batch" or "actuator_lag" in b.info["path"] for b in batch)


def _ellipse_run(controller, **changes):
    run = {"controller": controller, "trajectory": EllipseTrajectory(),
           "model": VesselModel(0.8 * PAPER_M, 1.3 * PAPER_D), "eta0": (5.0, 7.5, 0.5),
           "disturbance": PaperDisturbance(), "duration": 4.0, "rate_hz": 50.0,
           "substeps": 4, "on_divergence": "stop", "max_error": 50.0}
    run.update(changes)
    return run


LAWS = {
    "explicit": lambda: AdaptiveController(AdaptiveGains(discretization="explicit")),
    "explicit rho 0.7": lambda: AdaptiveController(AdaptiveGains(discretization="explicit",
                                                                 rho=0.7)),
    "explicit saturated": lambda: AdaptiveController(AdaptiveGains(
        discretization="explicit", proportional="saturated")),
    "theta of the state": lambda: AdaptiveController(AdaptiveGains(theta="state")),
    "tanh": lambda: AdaptiveController(AdaptiveGains(sigma="tanh", integral_knee=0.5)),
    "dead zone, bounds": lambda: AdaptiveController(AdaptiveGains(
        dead_zone=0.05, z_max=(0.2, 0.3, 0.1), k_hat_max=0.5, k_p=(8.0, 10.0, 2.0))),
    "O clipped": lambda: AdaptiveController(AdaptiveGains(tau_max=(3.0, 3.0, 1.0))),
    "O braking": lambda: AdaptiveController(AdaptiveGains(braking=(0.5, 1.0, math.inf))),
    "O one period on": lambda: AdaptiveController(AdaptiveGains(predict_sample=True)),
    "O one period on, braking": lambda: AdaptiveController(AdaptiveGains(
        predict_sample=True, braking=(0.5, 1.0, math.inf))),
    "L clipped": lambda: LinearizingController(tau_max=(3.0, 3.0, 1.0)),
    "L per axis": lambda: LinearizingController(k_p=(5.0, 10.0, 3.0), lam=(1.0, 1.5, 2.0)),
}


@pytest.mark.parametrize("name", list(LAWS))
def test_the_laws_options_equal_their_scalar_runs(name):
    disturbance = CompositeDisturbance([ScaledDisturbance(PaperDisturbance(), 0.5),
                                        ConstantDisturbance((0.2, -0.1, 0.05), "body"),
                                        SinusoidalDisturbance([[0.1, 0.2, 0.0]],
                                                              [[0.3, 0.5, 0.0]])])
    runs = [_ellipse_run(LAWS[name](), disturbance=disturbance, delay=1, loss=0.05, seed=3),
            _ellipse_run(LAWS[name](), noise=(0.01, 0.01, 0.005, 0.0, 0.0, 0.0), seed=4)]
    scalar = [_scalar(dict(r, controller=LAWS[name]())) for r in runs]
    for a, b in zip(scalar, simulate_batch(runs)):
        _assert_same(a, b, name)
        assert b.info["path"] == "batch"


ROUTED = {
    "accurate": ({"integrator": "accurate", "duration": 1.0}, "DOP853"),
    "latency": ({"latency": 0.03, "jitter": 0.01}, "in seconds"),
    "sample jitter": ({"sample_jitter": 0.002}, "jittered sampling"),
    "hold": ({"hold": 2}, "missed ticks"),
    "loop delay": ({"controller": AdaptiveController(AdaptiveGains(loop_delay=0.04))},
                   "loop_delay"),
    "observer": ({"controller": AdaptiveController(AdaptiveGains(observer_time=0.05))},
                 "observer_time"),
    "implicit rho": ({"controller": AdaptiveController(AdaptiveGains(rho=0.7))}, "rho"),
}


@pytest.mark.parametrize("name", list(ROUTED))
def test_what_the_batch_does_not_compute_takes_the_scalar_loop_and_says_why(name):
    changes, reason = dict(ROUTED[name][0]), ROUTED[name][1]
    run = _ellipse_run(changes.pop("controller", AdaptiveController()), seed=2, **changes)
    assert reason in scalar_reason(run)
    again = dict(run, controller=_copy_law(run["controller"]))
    (result,) = simulate_batch([run])
    assert result.info["path"].startswith("scalar: ") and reason in result.info["path"]
    _assert_same(simulate_sampled(**again), result, name)


def _copy_law(law):
    return AdaptiveController(law.gains)


def test_a_run_that_fails_returns_what_the_scalar_loop_raises():
    far = _ellipse_run(AdaptiveController(), eta0=(80.0, 0.0, 0.0))       # past 50 m at t=0
    strict = _ellipse_run(AdaptiveController(), delay=3, on_divergence="raise")
    bad = _ellipse_run(AdaptiveController(), loss=1.0)
    out = simulate_batch([far, strict, bad, _ellipse_run(AdaptiveController())])
    for run, result in zip((far, strict, bad), out):
        with pytest.raises(type(result), match=re.escape(str(result))):
            simulate_sampled(**dict(run, controller=AdaptiveController()))
    assert "exceeded 50 m at t = 0.000 s" in str(out[0])
    assert "path" in out[3].info and "diverged_at" not in out[3].info


def test_a_runs_result_does_not_depend_on_the_runs_beside_it():
    def runs():
        mixed = [_ellipse_run(AdaptiveController(), seed=s, delay=s % 3, loss=0.1 * (s % 2),
                              noise=(0.01 * (s % 2),) * 2 + (0.0,) * 4,
                              model=VesselModel((0.4 + 0.3 * s) * PAPER_M, PAPER_D))
                 for s in range(6)]
        return mixed + [_ellipse_run(LinearizingController(), seed=9)]
    alone = simulate_batch([runs()[2]])[0]
    together = simulate_batch(runs())[2]
    reordered = simulate_batch(list(reversed(runs())))[4]
    for other in (together, reordered):
        for key in ALL_RECORDS:
            assert np.array_equal(getattr(alone, key), getattr(other, key)), key
    assert math.isfinite(alone.wall_time)


def test_the_sweep_keeps_only_what_its_metrics_read():
    run = _ellipse_run(AdaptiveController(), loss=0.2, seed=1)
    (result,) = simulate_batch([run], record=("e", "e_dot", "tau"))
    assert result.eta is None and result.e.shape == (201, 3) and "tau_computed" not in result.info
    reference = simulate_sampled(**dict(run, controller=AdaptiveController()))
    assert "tau_computed" in reference.info and "diverged_at" not in reference.info
    np.testing.assert_array_equal(result.tau, reference.tau)
    moving = GaussMarkovDisturbance((0.1, 0.1, 0.05), 5.0, dt=0.1, seed=8)
    assert scalar_reason(dict(run, disturbance=moving)) is None
