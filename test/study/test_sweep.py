"""
The sweep, from its spec to its table.

A bad spec refused with the key named, trials independent of the workers, a real
scheduler with a worker killed mid-sweep, reruns that skip what is done.
"""

import math
import os
import signal
import socket
import subprocess
import sys
import time

import numpy as np
import pytest

from vessel_control.commands.sweep import same_rows
from vessel_control.core.errors import ParameterError
from vessel_control.core.vessel.model import PAPER_M
from vessel_control.study.runner import read_rows, run_sweep
from vessel_control.study.spec import scaled_matrix
from vessel_control.study.spec_file import load_spec, parse_spec
from vessel_control.study.trial import bound_ratio, build_trial, run_trial

pytest.importorskip("dask.distributed", reason="needs the sweep extra")
pytest.importorskip("pyarrow", reason="needs the sweep extra")

SMALL = {"base": ["ellipse"], "laws": ["O", "L"], "duration": 3.0, "seed": 4,
         "design": "grid", "factors": {"M_scale": [0.3, 1.0, 2.0], "delay": [0, 2],
                                       "noise_position": [0.02]}}


@pytest.mark.parametrize("document, match", [
    ({"base": "ellipse", "factorz": {}}, "factorz"),
    ({"base": "ellipse", "factors": {"M_scal": [1.0]}}, r"M_scal \(did you mean M_scale\?\)"),
    ({"base": "ellipse", "factors": {"M_scale": [-0.5]}}, r"factors.M_scale\[0\].*>= 0"),
    ({"base": "ellipse", "factors": {"D_scale_y": {"uniform": [-1.0, 2.0]}}},
     r"factors.D_scale_y.uniform\[0\]"),
    ({"base": "ellipse", "factors": {"M_offdiag": [1.0, 8.0]}},
     "factors.M_offdiag: at M_offdiag = 8 the plant's M is no longer symmetric positive"),
    ({"base": "ellipse", "design": {"samples": 10},
      "factors": {"M_offdiag": {"uniform": [0.0, 8.0]}}}, "factors.M_offdiag"),
    ({"base": "ellipse", "factors": {"D_offdiag": [30.0]}}, "D is no longer positive definite"),
    ({"base": "ellipse", "factors": {"loss": [1.0]}}, r"factors.loss\[0\]: must be < 1"),
    ({"base": "ellipse", "factors": {"delay": [1.5]}}, "whole number"),
    ({"base": "ellipse", "factors": {"disturbance": ["storm"]}}, "disturbance"),
    ({"base": "ellipse", "factors": {"M_scale": {"uniform": [0.5, 2.0]}}}, "grid needs levels"),
    ({"base": "ellipse", "laws": ["Q"]}, "laws"),
    ({"base": "no_such_config"}, r"base\[0\]"),
    ({"laws": ["O"]}, "base: missing"),
    ({"base": "ellipse", "design": {"samples": 0}}, "design.samples"),
    ({"base": "ellipse", "design": {"samples": 4, "method": "random"}}, "design.method"),
    ({"base": "ellipse", "success": {"tail": 2.0}}, "success.tail"),
    ({"base": "ellipse", "figures": {"heatmaps": [["M_scale", "delay"]]}}, "figures.heatmaps"),
])
def test_a_bad_spec_is_refused_naming_the_key(document, match):
    with pytest.raises(ParameterError, match=match):
        parse_spec(document)


def test_packaged_specs_resolve_by_name():
    for name, count in (("mismatch", 1000), ("timing", 200), ("bound", 154)):
        spec = load_spec(name)
        assert os.path.basename(spec.path) == f"{name}.yaml"
        assert len(spec.trials()) == count


def test_sampled_design_is_seeded_and_covers_the_range():
    document = {"base": ["ellipse"], "laws": ["O"], "seed": 3, "design": {"samples": 64},
                "factors": {"M_scale_x": {"loguniform": [0.3, 3.0]}, "delay": [0, 1, 2]}}
    a, b = parse_spec(document).scenarios(), parse_spec(document).scenarios()
    assert a == b
    x = np.array([s["M_scale_x"] for s in a])
    assert 0.3 <= x.min() < 0.35 and 2.6 < x.max() <= 3.0
    # Latin hypercube: one point in each of the 64 strata of log(x).
    strata = np.floor((np.log(x) - math.log(0.3)) / (math.log(10.0) / 64)).astype(int)
    assert sorted(strata) == list(range(64))
    assert {s["delay"] for s in a} == {0, 1, 2}
    c = parse_spec(dict(document, seed=4)).scenarios()
    assert c != a


def test_trials_share_their_scenario_seed_across_laws_and_keys_are_content():
    spec = parse_spec(SMALL)
    trials = spec.trials()
    assert len(trials) == 12 and len({t["key"] for t in trials}) == 12
    for o, lin in zip(trials[0::2], trials[1::2]):
        assert o["seed"] == lin["seed"] and o["law"] != lin["law"]
    assert len({t["seed"] for t in trials}) == 6


def test_scaling_is_a_congruence_and_the_bound_matches_the_readme():
    scaled = scaled_matrix(PAPER_M, (2.0, 3.0, 0.5), 1.0)
    s = np.sqrt([2.0, 3.0, 0.5])
    np.testing.assert_allclose(scaled, np.diag(s) @ PAPER_M @ np.diag(s), rtol=1e-15)
    # Diagonal M, m = (1, 1, 0.1): the ratio is max m_i / M_ii, the bound m_i < 2 J_i.
    diagonal = np.diag([1.1274, 1.8902, 0.1274])
    assert bound_ratio(diagonal, (1.0, 1.0, 0.1)) == pytest.approx(1.0 / 1.1274)
    assert bound_ratio(0.4 * diagonal, (1.0, 1.0, 0.1)) == pytest.approx(1.0 / (0.4 * 1.1274))


def test_trial_builds_the_scenario_it_names():
    spec = parse_spec({"base": "ellipse", "laws": ["L"], "factors": {
        "M_scale_y": [2.0], "coriolis": [1.0], "rate_hz": [50.0], "offset_x": [1.5],
        "nominal_inertia_scale": [0.5], "loss": [0.1]}})
    kwargs, horizons, _ = build_trial(spec.trials()[0])
    assert type(kwargs["model"]).__name__ == "FossenModel"
    assert kwargs["model"].M[1, 1] == pytest.approx(2.0 * PAPER_M[1, 1])
    assert kwargs["rate_hz"] == 50.0 and kwargs["loss"] == 0.1
    assert kwargs["eta0"][0] == pytest.approx(6.5)
    # L keeps the nominal model it was given.
    np.testing.assert_array_equal(kwargs["controller"].model.M, PAPER_M)
    assert horizons == (40.0,)


def test_a_trial_keeps_its_bases_current_and_puts_the_actuator_lag_on_the_command():
    from vessel_control.core.loop.sampled import simulate_sampled
    from vessel_control.params.experiments import load_experiment

    trial = parse_spec({"base": "supply_dp", "laws": ["O"], "duration": 20.0, "factors": {
        "actuator_lag": [1.0], "delay": [2]}}).trials()[0]
    kwargs, _, ratio = build_trial(trial)
    assert kwargs["current"].speed == 0.5 and kwargs["command_filter"] == 1.0
    # The bound ratio in the law's (bis) units: the rule's m_i = h J omega is far below J.
    assert 0.0 < ratio < 0.2
    run = simulate_sampled(**kwargs)
    reference = simulate_sampled(**dict(load_experiment("supply_dp", 20.0).sampled_arguments(),
                                        command_filter=1.0, delay=2, on_divergence="stop",
                                        max_error=trial["divergence_error"], seed=trial["seed"]))
    np.testing.assert_allclose(run.eta, reference.eta, rtol=0, atol=1e-12)
    assert build_trial(parse_spec({"base": "ellipse", "laws": ["O"]}).trials()[0])[0][
        "command_filter"] is None


def test_a_base_on_the_fossen_model_keeps_it_unless_a_factor_says_otherwise(tmp_path):
    import yaml

    from vessel_control.params.files import resolve_config

    with open(resolve_config("ellipse"), encoding="utf-8") as stream:
        document = yaml.safe_load(stream)
    document["plant_simulator"]["ros__parameters"]["model"].update(
        kind="fossen", coriolis=0.5, quadratic_damping=2.0)
    base = tmp_path / "fossen.yaml"
    base.write_text(yaml.safe_dump(document))
    as_base = build_trial(parse_spec({"base": str(base), "laws": ["O"]}).trials()[0])[0]
    assert type(as_base["model"]).__name__ == "FossenModel"
    assert (as_base["model"].coriolis, as_base["model"].quadratic) == (0.5, 2.0)
    varied = build_trial(parse_spec({"base": str(base), "laws": ["O"], "factors": {
        "coriolis": [0.0], "quadratic_damping": [0.0]}}).trials()[0])[0]
    assert type(varied["model"]).__name__ == "VesselModel"
    one = build_trial(parse_spec({"base": str(base), "laws": ["O"], "factors": {
        "coriolis": [1.0]}}).trials()[0])[0]["model"]
    assert (one.coriolis, one.quadratic) == (1.0, 2.0)


def test_the_base_scenario_row_equals_the_plain_simulation():
    from vessel_control.core.metrics import result_metrics
    from vessel_control.core.loop.sampled import simulate_sampled
    from vessel_control.params.experiments import load_experiment

    row = run_trial(parse_spec({"base": "rest_to_rest", "laws": ["O"], "duration": 5.0}
                               ).trials()[0])
    experiment = load_experiment("rest_to_rest", 5.0)
    metrics = result_metrics(simulate_sampled(**experiment.sampled_arguments("adaptive")),
                             horizons=experiment.horizons)
    assert row["status"] == "ok"
    assert row["I_end"] == metrics["I"]["end"] and row["I_15"] is not None
    assert row["rms_x"] == metrics["rms"]["x"]


def test_failures_and_divergence_are_rows():
    spec = parse_spec({"base": "ellipse", "laws": ["O"], "duration": 5.0,
                       "factors": {"delay": [3]}})
    row = run_trial(spec.trials()[0])
    assert row["status"] == "diverged" and 0.0 < row["t_diverged"] < 5.0
    assert math.isnan(row["I_end"]) and "exceeded 50 m" in row["message"]
    broken = dict(spec.trials()[0], base="/nonexistent.yaml")
    row = run_trial(broken)
    assert row["status"] == "failed" and "FileNotFoundError" in row["message"]


def _without_path(rows):
    return [{k: v for k, v in row.items() if k != "path"} for row in rows]


def test_rows_are_the_same_whatever_the_workers_and_chunks(tmp_path):
    spec = parse_spec(SMALL)
    one = run_sweep(spec, str(tmp_path / "one"), workers=1, progress=False, chunk=1)
    two = run_sweep(spec, str(tmp_path / "two"), workers=2, progress=False)
    five = run_sweep(spec, str(tmp_path / "five"), workers=2, progress=False, chunk=5)
    scalar = run_sweep(spec, str(tmp_path / "scalar"), workers=2, progress=False, batch=False)
    assert one["workers"] == 1 and two["workers"] == 2
    assert (one["chunks"], two["chunks"], five["chunks"]) == (12, 2, 3)
    assert {r["status"] for r in one["rows"]} == {"ok", "diverged"}
    assert same_rows(one["rows"], two["rows"]) and same_rows(one["rows"], five["rows"])
    # The scalar loop, trial by trial, gives the same numbers; only the path differs.
    assert {r["path"] for r in one["rows"]} == {"batch"}
    assert {r["path"] for r in scalar["rows"]} == {"scalar"}
    assert same_rows(_without_path(one["rows"]), _without_path(scalar["rows"]))
    stored = read_rows(str(tmp_path / "two"))
    assert same_rows([stored[r["key"]] for r in one["rows"]], one["rows"])


def test_the_summary_says_which_path_each_trial_took():
    from vessel_control.study.summary import path_counts, summarize, summary_markdown

    rows = [{"path": "batch"}, {"path": "batch"}, {"path": "scalar: thrusters"}, {}]
    assert path_counts(rows) == {"batch": 2, "scalar": 1, "scalar: thrusters": 1}
    spec = parse_spec(dict(SMALL, duration=2.0, factors={"M_scale": [1.0]}))
    trial_rows = [run_trial(t) for t in spec.trials()]
    text = summary_markdown(spec, summarize(trial_rows, ["M_scale"]),
                            {"rows": trial_rows, "ran": 2, "skipped": 0})
    assert "Paths: 2 on the scalar loop" in text


def test_the_progress_bar_counts_trials_and_gives_the_time_left():
    import io

    from vessel_control.study.progress import Progress

    stream = io.StringIO()
    bar = Progress(10, 2, stream=stream, every=0.0)
    bar.chunk("a", 4)
    bar.chunk("b", 4)
    assert "ETA --" in bar.line() and "2/10 trials" in bar.line()
    bar.event((0.0, {"chunk": "a", "done": 0.5}))
    assert bar.fraction() == pytest.approx(2 / 8)
    bar.started -= 10.0                              # 10 s for a quarter: 30 s left
    assert "ETA 30 s" in bar.line(bar.started + 10.0)
    bar.rows([{"status": "ok"}] * 3 + [{"status": "diverged"}], "a")
    bar.event((0.0, {"chunk": "b", "done": 0.25}))
    line = bar.line()
    assert "6/10 trials" in line and "diverged 1, ok 3" in line and " 62 %" in line
    assert "[###############---------]" in line
    bar.draw(final=True)
    assert stream.getvalue().startswith("[sweep] [")


def test_a_rerun_skips_the_trials_already_done(tmp_path):
    spec = parse_spec(SMALL)
    first = run_sweep(spec, str(tmp_path), workers=1, progress=False)
    again = run_sweep(spec, str(tmp_path), workers=1, progress=False)
    assert first["ran"] == 12 and again["ran"] == 0 and again["skipped"] == 12
    assert same_rows(first["rows"], again["rows"])
    bigger = parse_spec(dict(SMALL, factors=dict(SMALL["factors"], delay=[0, 1, 2])))
    extended = run_sweep(bigger, str(tmp_path), workers=1, progress=False)
    assert extended["ran"] == 6 and extended["skipped"] == 12


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_for_workers(address, count, timeout=60.0):
    from dask.distributed import Client
    with Client(address, timeout="30s") as client:
        client.wait_for_workers(count, timeout=timeout)


@pytest.fixture
def scheduler_and_workers(tmp_path):
    """Start a `dask scheduler` and two `dask worker` processes on free localhost ports."""
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    logs = open(tmp_path / "dask.log", "w")
    procs = [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler",
                               "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], stdout=logs, stderr=logs, env=env)]
    time.sleep(1.0)
    for name in ("w1", "w2"):
        procs.append(subprocess.Popen(
            [sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1",
             "--nworkers", "1", "--no-nanny", "--no-dashboard", "--host", "127.0.0.1",
             "--name", name], stdout=logs, stderr=logs, env=env))
    try:
        _wait_for_workers(address, 2)
        yield address, procs
    finally:
        for proc in reversed(procs):
            if proc.poll() is None:
                proc.terminate()
        for proc in procs:
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()
        logs.close()


def test_a_real_scheduler_with_a_worker_killed_mid_sweep(tmp_path, scheduler_and_workers):
    address, procs = scheduler_and_workers
    spec = parse_spec(dict(SMALL, duration=6.0, factors={
        "M_scale": [0.8, 1.0, 1.2, 1.5], "delay": [0, 1], "loss": [0.0, 0.1]}))
    assert len(spec.trials()) == 32
    killed = []

    def kill_one(row):
        if not killed:
            procs[1].send_signal(signal.SIGKILL)     # worker w1, mid-sweep
            procs[1].wait(timeout=20)
            killed.append(row["key"])

    run = run_sweep(spec, str(tmp_path / "remote"), scheduler=address, progress=False,
                    on_row=kill_one, chunk=4)
    assert killed and run["workers"] == 2 and run["ran"] == 32
    keys = [r["key"] for r in run["rows"]]
    assert len(keys) == len(set(keys)) == 32                  # none lost, none twice
    assert all(r["status"] in ("ok", "diverged") for r in run["rows"])
    import pyarrow.parquet as pq
    table = pq.read_table(str(tmp_path / "remote" / "trials.parquet")).to_pylist()
    assert sorted(r["key"] for r in table) == sorted(keys)
    local = run_sweep(spec, str(tmp_path / "local"), workers=1, progress=False)
    assert same_rows(run["rows"], local["rows"])


def test_the_command_runs_on_a_scheduler_started_as_its_own_process(
        tmp_path, capsys, scheduler_and_workers):
    import yaml

    from vessel_control.commands import cli

    address, _ = scheduler_and_workers
    spec_file = tmp_path / "small.yaml"
    spec_file.write_text(yaml.safe_dump(dict(SMALL, name="small")))
    out = tmp_path / "remote"
    assert cli.main(["sweep", str(spec_file), "--out", str(out), "--scheduler", address,
                     "--chunk", "5", "--quiet"]) == 0
    printed = capsys.readouterr().out
    assert "12 trials (12 run on 2 workers in 3 tasks" in printed
    assert "Paths: 12 on the batched core" in (out / "summary.md").read_text()
    remote = read_rows(str(out))
    local = run_sweep(parse_spec(SMALL), str(tmp_path / "local"), workers=1, progress=False)
    assert same_rows([remote[r["key"]] for r in local["rows"]], local["rows"])
