"""The lean paths of the plant's step and of the reference give the plain paths' numbers."""

import math

import numpy as np
import pytest

from vessel_control.core.disturbances import ConstantDisturbance, PaperDisturbance
from vessel_control.core.reference.grid import ReferenceGrid, SampledReference
from vessel_control.core.reference.trajectories import EllipseTrajectory
from vessel_control.core.vessel import integration
from vessel_control.core.vessel.current import Current
from vessel_control.core.vessel.model import VesselModel

M = np.array([[1.1274, 0.0, 0.0], [0.0, 1.8902, -0.0744], [0.0, -0.0744, 0.1274]])
D = np.array([[0.0358, 0.0, 0.0], [0.0, 0.1183, -0.0124], [0.0, -0.0124, 0.0308]])


def _generic(monkeypatch, *args):
    """``rk4_plant`` through the model's and the disturbance's own methods."""
    with monkeypatch.context() as patch:
        patch.setattr(integration, "_paper_rate", lambda *_: None)
        return integration.rk4_plant(*args)


@pytest.mark.parametrize("scale", [1.0, 0.3, -2.0])
def test_the_fused_rk4_stage_is_the_models_arithmetic(monkeypatch, scale):
    rng = np.random.default_rng(7)
    model, disturbance = VesselModel(M, D), PaperDisturbance(scale)
    assert integration._paper_rate(model, disturbance, (0.0, 0.0, 0.0)) is not None
    for _ in range(200):
        state = tuple(rng.uniform(-30.0, 30.0, 6).tolist())
        tau = tuple(rng.uniform(-5.0, 5.0, 3).tolist())
        t0 = float(rng.uniform(0.0, 500.0))
        substeps = int(rng.integers(1, 12))
        args = (model, disturbance, state, tau, t0, t0 + 0.01, substeps)
        assert integration.rk4_plant(*args) == _generic(monkeypatch, *args)


STEPPER_CASES = {
    "paper": (VesselModel(M, D), PaperDisturbance(0.7), None),
    "constant": (VesselModel(M, D), ConstantDisturbance([1.0, -0.5, 0.1]), None),
    "current": (VesselModel(M, D), PaperDisturbance(), Current(0.4, 2.0)),
}


@pytest.mark.parametrize("case", STEPPER_CASES)
def test_a_runs_plant_stepper_gives_the_floats_of_rk4_plant(case):
    # One stepper for a run of commands (its held command changes every call).
    model, disturbance, current = STEPPER_CASES[case]
    advance = integration.plant_stepper(model, disturbance, current)
    rng = np.random.default_rng(11)
    for _ in range(200):
        state = tuple(rng.uniform(-30.0, 30.0, 6).tolist())
        tau = tuple(rng.uniform(-5.0, 5.0, 3).tolist())
        t0 = float(rng.uniform(0.0, 500.0))
        substeps = int(rng.integers(1, 12))
        assert advance(state, tau, t0, t0 + 0.01, substeps) == integration.rk4_plant(
            model, disturbance, state, tau, t0, t0 + 0.01, substeps, current=current)


def test_the_fused_stage_is_only_taken_for_the_linear_model_under_the_papers_delta():
    model = VesselModel(M, D)
    assert integration._paper_rate(model, ConstantDisturbance([1.0, 0.0, 0.0]), (0, 0, 0)) \
        is None
    assert integration._paper_rate(model, PaperDisturbance() + PaperDisturbance(),
                                   (0, 0, 0)) is None


def test_the_fused_rk4_agrees_with_an_independent_rk4_on_numpy():
    """An RK4 of (1)-(2) written out on numpy arrays: the same state to rounding."""
    model, disturbance = VesselModel(M, D), PaperDisturbance()
    tau = np.array([0.3, -0.2, 0.05])

    def f(t, x):
        psi = x[2]
        rot = np.array([[math.cos(psi), -math.sin(psi), 0.0],
                        [math.sin(psi), math.cos(psi), 0.0], [0.0, 0.0, 1.0]])
        delta = np.array([1.0 + 0.2 * math.sin(0.1 * t) + 0.5 * math.cos(psi),
                          0.25 * math.cos(0.2 * t) + 0.5 * math.sin(psi),
                          math.sin(0.1 * t) * math.cos(0.2 * t) + 2.0 * math.sin(psi)])
        nu_dot = np.linalg.solve(M, tau + rot.T @ delta - D @ x[3:6])
        return np.concatenate([rot @ x[3:6], nu_dot])
    x = np.array([5.0, 7.5, 0.5, 0.2, -0.1, 0.05])
    t, h = 3.0, 0.001
    want = x.copy()
    for k in range(10):
        a = f(t + k * h, want)
        b = f(t + k * h + h / 2, want + h / 2 * a)
        c = f(t + k * h + h / 2, want + h / 2 * b)
        d = f(t + k * h + h, want + h * c)
        want = want + h / 6 * (a + 2 * b + 2 * c + d)
    got = integration.rk4_plant(model, disturbance, tuple(x.tolist()), tuple(tau.tolist()),
                                t, t + 0.01, 10)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


def test_a_grids_windows_are_those_of_a_fresh_grid():
    """The points kept from one window to the next: the same windows as computed afresh."""
    kept = ReferenceGrid(EllipseTrajectory(), 3, 100.0)
    for first in range(0, 2 * 10**9, 10**8):
        window = kept.window(first, first + 3 * 10**8)
        fresh = ReferenceGrid(EllipseTrajectory(), 3, 100.0).window(first, first + 3 * 10**8)
        for name in ("times_ns", "eta", "eta_dot", "eta_ddot"):
            np.testing.assert_array_equal(getattr(window, name), getattr(fresh, name))


def test_a_reference_from_checked_arrays_samples_as_one_built_by_the_constructor():
    window = ReferenceGrid(EllipseTrajectory(initial_yaw=3.1), 0, 100.0).window(
        10**9, 13 * 10**8)
    built = SampledReference(window.times_ns, window.eta, window.eta_dot, window.eta_ddot)
    checked = SampledReference.from_checked(window.times_ns.copy(), window.eta.copy(),
                                            window.eta_dot.copy(), window.eta_ddot.copy())
    stamps = list(window.times_ns) + [10**9 + 3, 10**9 + 5 * 10**6, 13 * 10**8 - 1]
    for stamp in stamps:
        assert built.covers(stamp) and checked.covers(stamp)
        for got, want in zip(checked.sample(stamp), built.sample(stamp)):
            np.testing.assert_array_equal(got, want)
        # The lookup as numpy's searchsorted has it.
        k = int(np.searchsorted(window.times_ns, stamp, side="right")) - 1
        if window.times_ns[k] == stamp:
            np.testing.assert_array_equal(checked.sample(stamp)[0], window.eta[k])
    assert not checked.covers(10**9 - 1) and not checked.covers(13 * 10**8 + 1)
    assert (checked.first_ns, checked.last_ns) == (10**9, 13 * 10**8)


def test_the_loops_table_is_numpys_array_of_its_rows():
    from vessel_control.core.loop.sampled import _table

    rng = np.random.default_rng(3)
    rows = [tuple(tuple(rng.normal(size=3).tolist()) for _ in range(11)) for _ in range(50)]
    rows[7] = rows[7][:9] + (np.array([1.0, 2.0, 3.0]),) + rows[7][10:]   # a thrusters' row
    np.testing.assert_array_equal(_table(rows), np.array(rows))
    assert _table(rows).shape == (50, 11, 3)
    ragged = rows[:3] + [rows[3][:10] + ((1.0, 2.0),)]
    with pytest.raises(ValueError):
        _table(ragged)


def test_the_collector_is_paused_during_the_offline_loop_and_resumed_however_it_ends():
    import gc

    from vessel_control.core.loop.collector import collector_paused

    seen = []

    @collector_paused
    def loop(fail):
        seen.append(gc.isenabled())
        if fail:
            raise FloatingPointError("diverged")
        return "rows"
    assert gc.isenabled()
    assert loop(False) == "rows" and seen == [False] and gc.isenabled()
    with pytest.raises(FloatingPointError):
        loop(True)
    assert seen == [False, False] and gc.isenabled()
    gc.disable()
    try:
        loop(False)
        assert not gc.isenabled()                  # the caller's pause is its own
    finally:
        gc.enable()
