"""
``vessel_control run`` stopped by SIGINT (Ctrl-C) or SIGTERM while it steps.

The run ends where it is: the controller sends its zero wrench, the bag is closed so it
opens, ``metrics.json`` describes what ran with ``"interrupted": true`` and the signal, and
the process exits with the shell's status of that signal (130, 143). The folder is one
``vessel_control analyze`` reads.
"""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from conftest import subprocess_env
from vessel_control.bags.rosbag import read_bag
from vessel_control.messages.read import wrench_to_vector
from vessel_control.params.files import package_root

COMMAND = os.path.join(os.path.dirname(sys.executable), "vessel_control")
#: A chunk of the bag on disk (rosbags writes MCAP in chunks of 1 MiB): the run is stepping.
STEPPING_BYTES = 2 ** 20


def _bag_bytes(folder):
    bag = folder / "bag"
    return sum(p.stat().st_size for p in bag.glob("*.mcap")) if bag.is_dir() else 0


def _wait_until_stepping(process, folder, log, timeout=120.0):
    deadline = time.monotonic() + timeout
    while _bag_bytes(folder) < STEPPING_BYTES:
        assert process.poll() is None, f"the run ended early: {log.read_text()}"
        assert time.monotonic() < deadline, f"the run did not step: {log.read_text()}"
        time.sleep(0.05)


@pytest.mark.parametrize("signum, status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)],
                         ids=["SIGINT", "SIGTERM"])
def test_a_signal_stops_the_run_and_leaves_a_folder_analyze_reads(tmp_path, signum, status):
    out = tmp_path / "run"
    log = tmp_path / "stderr.txt"
    with open(log, "w", encoding="utf-8") as stderr:
        process = subprocess.Popen(
            [COMMAND, "run", "config/ellipse.yaml", "--duration", "300", "--out", str(out)],
            cwd=package_root(), env=subprocess_env("OFF"), stdout=subprocess.PIPE,
            stderr=stderr, text=True, start_new_session=True)
        try:
            _wait_until_stepping(process, out, log)
            os.killpg(process.pid, signum)              # as Ctrl-C does: the whole group
            printed, _ = process.communicate(timeout=60)
        finally:
            if process.poll() is None:
                os.killpg(process.pid, signal.SIGKILL)
                process.wait()
    assert process.returncode == status, log.read_text()
    name = signal.Signals(signum).name
    assert f"interrupted by {name}" in log.read_text()
    saved = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
    assert saved["interrupted"] is True and saved["signal"] == name
    # Stopped where it was, far from the 300 s asked for; what ran is described.
    assert 0 < saved["duration"] < 300.0 and saved["requested_duration"] == 300.0
    assert saved["steps"] == round(saved["duration"] * 100)
    assert saved["health"]["problems"] == [], saved["health"]
    assert set(saved["metrics"]) >= {"I", "rms", "settling_time"}
    assert "settling (|e| < 0.05)" in printed
    # The controller's last command is its zero wrench, after the last step's answer.
    commands = read_bag(out / "bag", topics=["/cmd_wrench"])["/cmd_wrench"]
    np.testing.assert_array_equal(wrench_to_vector(commands[-1][1])[0], np.zeros(3))
    assert np.any(wrench_to_vector(commands[-2][1])[0] != 0.0)
    analysis = tmp_path / "analysis"
    done = subprocess.run([COMMAND, "analyze", str(out), "--out", str(analysis)],
                          cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    analysed = json.loads((analysis / "metrics.json").read_text(encoding="utf-8"))
    from_bag = analysed.get("I") or analysed[next(iter(analysed))]["I"]
    assert from_bag == pytest.approx(saved["metrics"]["I"], rel=1e-12)
