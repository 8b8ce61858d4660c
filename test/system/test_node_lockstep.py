"""
All three nodes together.

Lockstep against the offline core, the paper's targets, the ``vessel_control run``
command, realtime mode and separate processes.
"""

import json
import os
import re
import subprocess
import sys

from nav_msgs.msg import Odometry
import numpy as np
import pytest

from conftest import localhost_harness, subprocess_env
from vessel_control.core.errors import ParameterError
from vessel_control.core.loop.sampled import simulate_sampled
from vessel_control.core.metrics import result_metrics
from vessel_control.core.vessel.model import wrap_angle
from vessel_control.messages.read import odometry_to_state, stamp_to_ns
from vessel_control.params.experiments import load_experiment
from vessel_control.params.files import package_root, resolve_config
from vessel_control.runner.engine import run_scenario

FIELDS = ("eta", "nu", "tau", "e", "e_dot", "s", "z", "k_hat", "eta_d", "eta_d_dot",
          "disturbance")


def offline(config, duration):
    return simulate_sampled(**load_experiment(config, duration).sampled_arguments())


@pytest.fixture(scope="module")
def ellipse_runs():
    """Run the ellipse for 40 s at 100 Hz: over topics in lockstep, and offline."""
    reports = []
    run = run_scenario("ellipse", duration=40.0, mode="lockstep", progress=reports.append)
    run.info["progress_reports"] = reports
    return run, offline("ellipse", 40.0)


def max_differences(result, reference, rows=None):
    rows = slice(None) if rows is None else rows
    return {name: float(np.max(np.abs(getattr(result, name)[rows] -
                                      getattr(reference, name)[rows]))) for name in FIELDS}


def test_lockstep_reproduces_the_offline_sampled_run(ellipse_runs):
    run, reference = ellipse_runs
    result = run.result
    assert result.t.shape == reference.t.shape == (4001,)
    np.testing.assert_allclose(result.t, reference.t, rtol=0, atol=1e-12)
    differences = max_differences(result, reference)
    assert max(differences.values()) <= 1e-9, differences
    assert run.info["lockstep_timeouts"] == 0
    assert run.info["steps"] == 4000
    assert all(count == 0 for count in run.info["dropped_messages"].values())


def test_both_executors_give_the_same_run_to_the_last_bit(ellipse_runs):
    """The events executor (the default) and the SingleThreadedExecutor: identical rows."""
    run, _ = ellipse_runs
    single = run_scenario("ellipse", duration=5.0, mode="lockstep", executor="single")
    assert run.info["executor"] == "events" and single.info["executor"] == "single"
    rows = len(single.result.t)
    assert rows == 501
    for name in ("t",) + FIELDS:
        np.testing.assert_array_equal(getattr(single.result, name),
                                      getattr(run.result, name)[:rows], name)


def test_progress_is_reported_during_the_run(ellipse_runs):
    """
    Report progress every 0.1 s of wall time, rising to 1.

    The events executor spins on until a steady timer ends each period.
    """
    reports = ellipse_runs[0].info["progress_reports"]
    assert len(reports) >= 2 and reports[-1] == 1.0
    assert all(a <= b for a, b in zip(reports, reports[1:]))


def test_an_unknown_executor_is_refused_by_name():
    with pytest.raises(ParameterError, match="executor must be one of events, single"):
        run_scenario("ellipse", duration=1.0, executor="multi")


def test_the_ellipse_over_topics_meets_the_targets(ellipse_runs):
    run, _ = ellipse_runs
    metrics = run.metrics
    settle = metrics["settling_time"]
    assert settle["x"] <= 6.0 and settle["y"] <= 3.0 and settle["psi"] <= 1.5, settle
    continuous = load_experiment("ellipse", 40.0).run()
    index_continuous = result_metrics(continuous, horizons=(40.0,))["I"]["40"]
    assert abs(metrics["I"]["40"] - index_continuous) <= 0.2 * index_continuous
    assert max(metrics["chatter"].values()) <= 0.01, metrics["chatter"]
    assert metrics["finite"]
    for name in FIELDS:
        assert np.all(np.isfinite(getattr(run.result, name))), name


def test_lockstep_runs_are_deterministic(ellipse_runs):
    run, _ = ellipse_runs
    short = run_scenario("ellipse", duration=2.0)
    assert short.result.t.shape == (201,)
    for name in FIELDS:
        assert np.array_equal(getattr(short.result, name), getattr(run.result, name)[:201]), name


def test_rest_to_rest_lockstep_reproduces_the_offline_run():
    run = run_scenario("config/rest_to_rest.yaml", duration=5.0)
    differences = max_differences(run.result, offline("rest_to_rest", 5.0))
    assert max(differences.values()) <= 1e-9, differences


def test_run_command_prints_and_writes_the_metrics(tmp_path):
    out = tmp_path / "ellipse"
    result = subprocess.run(
        [os.path.join(os.path.dirname(sys.executable), "vessel_control"), "run",
         "config/ellipse.yaml", "--duration", "3", "--out", str(out)],
        cwd=package_root(), env=subprocess_env("OFF"), capture_output=True, text=True,
        timeout=120)
    assert result.returncode == 0, result.stderr
    assert "settling (|e| < 0.05)" in result.stdout and "I(3 s)" in result.stdout
    saved = json.loads((out / "metrics.json").read_text())
    assert saved["mode"] == "lockstep" and saved["steps"] == 300
    expected = result_metrics(offline("ellipse", 3.0), horizons=(3.0,))
    assert saved["metrics"]["I"]["3"] == pytest.approx(expected["I"]["3"], rel=1e-9)
    assert saved["metrics"]["rms"] == pytest.approx(expected["rms"], rel=1e-9)
    assert saved["metrics"]["settling_time"]["x"] is None          # not settled in 3 s: inf
    assert saved["metrics"]["settling_time"]["psi"] == expected["settling_time"]["psi"]


BAD_EDITS = [
    ("k_p: 10.0", "k_p: -10.0", "gains.k_p"),
    ("k_p: 10.0", "kp: 10.0", r"unknown parameter gains.kp \(did you mean gains.k_p\?\)"),
    ("k_p: 10.0", "k_p: 10", r"gains.k_p is a double: write 10.0, not 10"),
    ("substeps: 10", "substep: 10", r"did you mean substeps\?"),
]


@pytest.mark.parametrize("old, new, message", BAD_EDITS, ids=[e[1] for e in BAD_EDITS])
def test_run_command_refuses_a_bad_file_and_leaves_nothing_behind(tmp_path, old, new, message):
    bad = tmp_path / "bad.yaml"
    with open(resolve_config("ellipse"), encoding="utf-8") as stream:
        text = stream.read()
    assert old in text
    bad.write_text(text.replace(old, new))
    command = [os.path.join(os.path.dirname(sys.executable), "vessel_control"), "run",
               str(bad), "--duration", "1", "--no-figures"]
    for out in ([], ["--out", str(tmp_path / "named")]):
        result = subprocess.run(command + out, cwd=tmp_path, env=subprocess_env("OFF"),
                                capture_output=True, text=True, timeout=60)
        assert result.returncode == 1
        assert re.search(message, result.stderr), result.stderr
        assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.yaml"]   # no run folder


def test_the_same_run_command_twice_writes_a_numbered_folder(tmp_path):
    command = [os.path.join(os.path.dirname(sys.executable), "vessel_control"), "run",
               "ellipse", "--duration", "0.5", "--no-figures", "--no-bag", "--out", "runs/e"]
    for _ in range(2):
        result = subprocess.run(command, cwd=tmp_path, env=subprocess_env("OFF"),
                                capture_output=True, text=True, timeout=60)
        assert result.returncode == 0, result.stderr
    assert "runs/e already holds results; writing runs/e.2 instead" in result.stderr
    assert sorted(p.name for p in (tmp_path / "runs").iterdir()) == ["e", "e.2"]
    result = subprocess.run(command + ["--overwrite"], cwd=tmp_path, env=subprocess_env("OFF"),
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 0 and "run folder: runs/e " in result.stdout, result.stdout
    assert sorted(p.name for p in (tmp_path / "runs").iterdir()) == ["e", "e.2"]


def test_realtime_run_tracks_on_the_wall_clock():
    run = run_scenario("ellipse", duration=3.0, mode="realtime")
    result = run.result
    # No bound on the real-time factor or the step count: they measure the machine's load.
    assert result.t[-1] >= 3.0 and len(result.t) >= 30
    assert run.metrics["finite"]
    # The same loop as offline, only with jitter: the yaw settles as fast. Unless the
    # machine stalled the run: beside other work a 0.5 s gap in odometry (50 periods
    # of the command held) once made the yaw settle in 2.99 s; that measures the load.
    gap = float(np.max(np.diff(result.t)))
    if gap <= 0.05:
        reference = result_metrics(offline("ellipse", 3.0), horizons=(3.0,))
        assert run.metrics["settling_time"]["psi"] <= reference["settling_time"]["psi"] + 0.3
        assert np.max(np.abs(result.e[result.t > 2.5, 2])) < 0.05
    else:
        print(f"a {gap:.3f} s gap between odometries: the settling is not compared")


def test_separate_processes_with_remapped_topics_follow_the_offline_run():
    """The console scripts as `ros2 run` starts them: one process each, one domain."""
    config = resolve_config("ellipse")
    env = subprocess_env("LOCALHOST")
    remap = ["-r", "odom:=/vessel/odometry"]
    extra = {"plant_simulator": remap, "trajectory_generator": [],
             "adaptive_controller": remap + ["-p", "start_state:=active"]}
    processes = [subprocess.Popen(
        [os.path.join(os.path.dirname(sys.executable), name), "--ros-args", "--params-file",
         config, *extra[name]],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        for name in ("plant_simulator", "trajectory_generator", "adaptive_controller")]
    ros = localhost_harness(env)
    try:
        # The run does not wait for this listener: it compares whatever part it hears.
        odometry = ros.collect(Odometry, "/vessel/odometry", 1000)
        assert ros.spin_until(lambda: len(odometry) >= 200, timeout=30.0), [
            p.poll() for p in processes]
    finally:
        ros.close()
        for process in processes:
            process.terminate()
        outputs = [process.communicate(timeout=10)[1] for process in processes]
    assert all(process.returncode == 0 for process in processes), outputs
    steps = [stamp_to_ns(msg.header.stamp) // 10_000_000 for msg in odometry]
    reference = offline("ellipse", max(steps) / 100.0)
    for k, msg in zip(steps, odometry):
        _, eta, nu = odometry_to_state(msg)
        np.testing.assert_allclose(eta[0:2], reference.eta[k, 0:2], rtol=0, atol=1e-9)
        assert abs(wrap_angle(eta[2] - reference.eta[k, 2])) <= 1e-9
        np.testing.assert_allclose(nu, reference.nu[k], rtol=0, atol=1e-9)
    assert len(set(steps)) >= 150
