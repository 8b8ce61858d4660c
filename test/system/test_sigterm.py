"""
Every executable stops soon after SIGTERM, in whichever state it waits.

Each starts alone (nothing answers it), is left until it says what it waits for, and gets
SIGTERM; it must exit with status 0 within STOP_BOUND seconds.
"""

import os
import signal
import subprocess
import sys
import threading
import time

import pytest

from conftest import subprocess_env
from vessel_control.params.files import resolve_config

#: Seconds from SIGTERM to exit: the task's bound. Measured on a loaded 2-core machine
#: (load average 4 to 6): 0.3 s to 0.8 s, the executor's 0.5 s poll and the teardown.
STOP_BOUND = 2.0
#: Start-up takes seconds on a loaded machine (imports, the DDS participant).
START_TIMEOUT = 60.0

CASES = {
    "plant_simulator": ([], "waiting for the first command on /cmd_wrench"),
    "trajectory_generator": ([], "waiting for the first /clock message"),
    "adaptive_controller-unconfigured": (["-p", "start_state:=unconfigured"],
                                         "unconfigured: waiting for `ros2 lifecycle set"),
    "adaptive_controller-inactive": (["-p", "start_state:=inactive"],
                                     "inactive: waiting for `ros2 lifecycle set"),
    "adaptive_controller-active": (["-p", "start_state:=active"], "active: commanding from"),
    "lockstep_clock": (["-p", "vessels:=[vessel1]"], "waiting for the first command on"),
    "bag_recorder": (["-p", "topics:=[/odom]"], "recording to"),
}


def _start(case, tmp_path):
    name = case.split("-")[0]
    args, _ = CASES[case]
    command = [os.path.join(os.path.dirname(sys.executable), name), "--ros-args"]
    if name in ("plant_simulator", "trajectory_generator", "adaptive_controller"):
        command += ["--params-file", resolve_config("ellipse")]
    if name == "bag_recorder":
        args = args + ["-p", f"output:={tmp_path / 'bag'}"]
    process = subprocess.Popen(command + args, env=subprocess_env("OFF"),
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    lines = []
    # Read the log as it comes: a pipe nobody reads would block the process when full.
    threading.Thread(target=lambda: lines.extend(process.stderr), daemon=True).start()
    return process, lines


def _stop(process):
    """SIGTERM; return the seconds until the process exited (inf if not within 15 s)."""
    start = time.monotonic()
    process.send_signal(signal.SIGTERM)
    try:
        process.wait(timeout=15.0)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()
        return float("inf")
    return time.monotonic() - start


@pytest.mark.parametrize("case", list(CASES))
def test_an_executable_waiting_alone_stops_within_the_bound_of_sigterm(case, tmp_path):
    process, lines = _start(case, tmp_path)
    marker = CASES[case][1]
    deadline = time.monotonic() + START_TIMEOUT
    try:
        while not any(marker in line for line in lines) and time.monotonic() < deadline:
            assert process.poll() is None, "".join(lines)
            time.sleep(0.05)
        assert any(marker in line for line in lines), "".join(lines)
        time.sleep(0.3)                  # into its waiting loop
    finally:
        took = _stop(process)
    print(f"{case}: exited {took:.2f} s after SIGTERM")
    assert took <= STOP_BOUND, (took, "".join(lines[-20:]))
    assert process.returncode == 0, "".join(lines[-20:])
