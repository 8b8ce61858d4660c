"""
Errors a user can act on, from the executables and from ``vessel_control run``.

Each bad parameters file or argument gives exit status 1 and, on stderr, one line per
problem naming the node, the parameter or file, the value and the fix; never a traceback.
"""

import os
import subprocess
import sys

import pytest

from conftest import subprocess_env
from vessel_control.params.files import resolve_config

BIN = os.path.dirname(sys.executable)

FILES = {
    "broken.yaml": "adaptive_controller:\n  ros__parameters:\n    gains: {k_p: 1.0\n"
                   "    rate_hz: 3.0\n",
    "four.yaml": "adaptive_controller:\n  ros__parameters:\n    gains:\n      k_p: -10.0\n"
                 "      k_i: -1.0\n    rate_hz: -1.0\n    law: pid\n",
    "typo.yaml": "adaptive_contoller:\n  ros__parameters:\n    rate_hz: 20.0\n",
}

FOUR = ["gains.k_p must be in (0, inf), got -10", "gains.k_i must be in [0, inf), got -1",
        "rate_hz must be in (0, inf), got -1",
        "law must be one of adaptive, linearizing, got 'pid'"]

# (arguments after the executable, the lines stderr must hold; {d} is the files' folder)
EXECUTABLES = [
    (["--params-file", "{d}/broken.yaml"],
     ["adaptive_controller: invalid parameters: --params-file {d}/broken.yaml: not valid "
      "YAML at line 4, column 12: expected ',' or '}}', but got ':'; fix the file's syntax"]),
    (["--params-file", "{d}/four.yaml"],
     [f"adaptive_controller: invalid parameters: {line}" for line in FOUR]),
    (["-p", "gains.k_p:=-10.0"],
     ["adaptive_controller: invalid parameters: gains.k_p must be in (0, inf), got -10"]),
    (["--params-file", "{d}/missing.yaml"],
     ["adaptive_controller: invalid parameters: --params-file {d}/missing.yaml: no such "
      "file; give the path of an existing parameters file"]),
    (["--params-file", "{d}/typo.yaml"],
     ["adaptive_controller: invalid parameters: --params-file {d}/typo.yaml has no section "
      "for /adaptive_controller (sections: adaptive_contoller); is adaptive_contoller a "
      "misspelling of adaptive_controller?; name the node in the file or use /**"]),
    (["--params-file", "{ellipse}", "-r", "__node:=test_controller"],
     ["adaptive_controller: invalid parameters: --params-file {ellipse} has no section for "
      "/test_controller (sections: plant_simulator, trajectory_generator, "
      "adaptive_controller, experiment)"]),
]


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    path = tmp_path_factory.mktemp("params")
    for name, text in FILES.items():
        (path / name).write_text(text)
    return str(path)


def _lines(lines, folder):
    return [line.format(d=folder, ellipse=resolve_config("ellipse")) for line in lines]


@pytest.mark.parametrize("arguments, expected", EXECUTABLES,
                         ids=[" ".join(a)[:40] for a, _ in EXECUTABLES])
def test_the_controller_executable_refuses_with_one_line_per_problem(folder, arguments,
                                                                     expected):
    # Configured at start-up, as the launch files start it, so that a refusal ends it.
    args = [a.format(d=folder, ellipse=resolve_config("ellipse")) for a in arguments]
    result = subprocess.run([os.path.join(BIN, "adaptive_controller"), "--ros-args", *args,
                             "-p", "start_state:=active"], env=subprocess_env("OFF"),
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 1, result.stderr
    assert "Traceback" not in result.stderr, result.stderr
    ours = [line for line in result.stderr.splitlines()
            if line.startswith("adaptive_controller: ")]
    assert len(ours) == len(expected), result.stderr
    for line, start in zip(ours, _lines(expected, folder)):
        assert line.startswith(start), (line, start)


def test_a_plant_given_a_file_with_no_section_for_it_exits_1(folder):
    result = subprocess.run([os.path.join(BIN, "plant_simulator"), "--ros-args",
                             "--params-file", os.path.join(folder, "typo.yaml")],
                            env=subprocess_env("OFF"), capture_output=True, text=True,
                            timeout=60)
    assert result.returncode == 1, result.stderr
    assert "Traceback" not in result.stderr
    assert (f"plant_simulator: invalid parameters: --params-file {folder}/typo.yaml has no "
            f"section for /plant_simulator (sections: adaptive_contoller); name the node in "
            f"the file or use /**") in result.stderr.splitlines()


RUNS = [
    ("broken.yaml", ["vessel_control run: error: {d}/broken.yaml: not valid YAML at line 4, "
                     "column 12"]),
    ("four.yaml", ["vessel_control run: error: {d}/four.yaml: 4 problems:",
                   *(f"  adaptive_controller: {line}" for line in FOUR)]),
    ("typo.yaml", ["vessel_control run: error: {d}/typo.yaml: adaptive_contoller: no node of "
                   "this package is called that (did you mean adaptive_controller?); the "
                   "sections it reads are adaptive_controller, experiment, live_bridge, "
                   "plant_simulator, thrust_allocator, trajectory_generator, vessel_markers "
                   "and /**"]),
]


@pytest.mark.parametrize("name, expected", RUNS, ids=[name for name, _ in RUNS])
def test_run_refuses_with_one_line_per_problem(folder, tmp_path, name, expected):
    result = subprocess.run([os.path.join(BIN, "vessel_control"), "run",
                             os.path.join(folder, name), "--out", str(tmp_path / "out")],
                            env=subprocess_env("OFF"), capture_output=True, text=True,
                            timeout=60)
    assert result.returncode == 1, result.stderr
    assert "Traceback" not in result.stderr, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == len(expected), result.stderr
    for line, start in zip(lines, _lines(expected, folder)):
        assert line.startswith(start), (line, start)
