"""``python -m benchmarks stress``: its cases, parameters files and report (no timing asserted)."""

import math
import os

import pytest

from benchmarks import stress
from benchmarks.__main__ import build_parser
from vessel_control.params.check import check_parameters_file
from vessel_control.params.files import load_parameters_file, resolve_config
from vessel_control.params.plant import plant_settings


def test_every_case_is_named_once_and_covers_what_is_deployed():
    keys = [case.key for case in stress.CASES]
    assert len(keys) == len(set(keys))
    realtime = [case for case in stress.CASES if case.mode == "realtime"]
    assert {case.processes for case in realtime} == {1, 3}
    for processes in (1, 3):
        kinds = {(case.hogs > 0, bool(case.link)) for case in realtime
                 if case.processes == processes}
        assert kinds == {(False, False), (True, False), (False, True)}, processes


@pytest.mark.parametrize("case", stress.CASES, ids=lambda case: case.key)
def test_each_case_writes_a_valid_parameters_file_with_its_link(tmp_path, case):
    path = stress.case_config(case, tmp_path)
    document = load_parameters_file(path)
    check_parameters_file(document, path)                 # the nodes would take it
    plant = document["plant_simulator"]
    link = plant_settings({k: v for k, v in plant.items() if k.startswith("link.")}).link
    loop_delay = document["adaptive_controller"].get("gains.loop_delay", 0.0)
    if case.link:
        assert link["odom"].delay == link["cmd"].delay == case.link["odom.delay"]
        assert link["odom"].loss == link["cmd"].loss == 0.1
        assert math.isclose(loop_delay, 2 * case.link["odom.delay"])
    else:
        assert not link["odom"].active and not link["cmd"].active and loop_delay == 0.0


def test_the_table_has_a_row_per_case_and_says_what_was_not_measured():
    row = {"title": "1 process, quiet", "settling_time": {"x": 5.33, "y": 2.32,
                                                          "psi": math.inf},
           "I_end": 2.4738, "chatter": {"X": 0.0029, "Y": 0.0048, "N": 0.003},
           "steps": 5999, "expected_steps": 6000,
           "max_error_after_12s": {"position": 0.013, "yaw": 0.012},
           "latency_ms": {"p50": 0.9, "p99": 1.9, "max": 4.0, "n": 5999},
           "load_before": [0.5, 0.4, 0.3], "load_after": [0.7, 0.5, 0.3]}
    text = stress.stress_table({"one_quiet": row, "three_quiet": {"not_measured": "boom"}},
                               "a machine", "python -m benchmarks stress")
    lines = [line for line in text.splitlines() if line.startswith("| ")]
    assert len(lines) == 3                                   # header and two rows
    assert "| 1 process, quiet | 5.33, 2.32, never | 2.474 |" in text
    assert "5999 of 6000" in text and "0.9 / 1.9 / 4" in text and "0.50, 0.70" in text
    assert "| three_quiet | not measured: boom |" in text
    assert "Measured with `python -m benchmarks stress` on a machine." in text


def test_a_lockstep_case_reports_no_latency():
    row = {"title": "lockstep", "settling_time": {"x": 1.0, "y": 1.0, "psi": 1.0},
           "I_end": 1.0, "chatter": {"X": 0.0, "Y": 0.0, "N": 0.0}, "steps": 10,
           "expected_steps": 10, "max_error_after_12s": {"position": 0.0, "yaw": 0.0},
           "latency_ms": {"p50": None, "p99": None, "max": None, "n": 0},
           "load_before": [0.0] * 3, "load_after": [0.0] * 3}
    assert "| – / – / – |" in stress.stress_table({"x": row}, "m", "c")


def test_the_command_refuses_a_run_too_short_for_the_chatter():
    args = build_parser().parse_args(["stress", "--duration", "5"])
    with pytest.raises(SystemExit, match="--duration must be at least 20 s"):
        args.func(args)


def test_the_command_refuses_an_unknown_case(capsys):
    with pytest.raises(SystemExit):
        build_parser().parse_args(["stress", "--cases", "three_storms"])
    assert "invalid choice: 'three_storms'" in capsys.readouterr().err


def test_cpu_hogs_run_while_the_block_runs_and_are_gone_after():
    with stress.cpu_hogs(2) as hogs:
        assert all(hog.poll() is None for hog in hogs)
    assert all(hog.poll() is not None for hog in hogs)
    assert all(not os.path.exists(f"/proc/{hog.pid}/status") or
               "zombie" not in open(f"/proc/{hog.pid}/status").read() for hog in hogs)


def test_the_packaged_lossy_link_file_is_inside_the_margin_it_states():
    path = resolve_config("config/ellipse_lossy_link.yaml")
    document = load_parameters_file(path)
    check_parameters_file(document, path)
    plant, controller = document["plant_simulator"], document["adaptive_controller"]
    loop = plant["link.odom.delay"] + plant["link.cmd.delay"]
    assert math.isclose(controller["gains.loop_delay"], loop) and loop <= 0.05  # 5 periods
    assert plant["link.odom.loss"] == plant["link.cmd.loss"] == 0.1
