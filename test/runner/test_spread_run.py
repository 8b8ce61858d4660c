"""
A fleet spread over processes: ``run --vessels N --processes P`` and ``--group I/P``.

Each group is a process of its own and the clock is in the first: every vessel still gives
the one-process fleet's run (to 1e-9), each group records its own bag, a stop reaches every
group, a failing group fails the run with its reason, and a group left without its clock
says so.
"""

import json
import signal
import subprocess
import sys

import numpy as np
import pytest

from conftest import subprocess_env
from vessel_control.commands.analyze import load_run
from vessel_control.commands.cli import main
from vessel_control.core.errors import ParameterError
from vessel_control.params.files import resolve_config
from vessel_control.runner import spin
from vessel_control.runner.engine import run_fleet
from vessel_control.runner.spread import run_spread
from vessel_control.runner.stop import RunInterrupted, RunStop

DURATION = 3.0
FIELDS = ("eta", "nu", "tau", "e", "s", "z", "k_hat", "eta_d")


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Run a fleet of three in one process, and over two processes with its bags."""
    bag = tmp_path_factory.mktemp("spread") / "bag"
    one = run_fleet("ellipse", 3, duration=DURATION)
    spread = run_spread("ellipse", 3, 2, duration=DURATION, bag=str(bag))
    return one, spread, bag


def test_each_vessel_over_processes_gives_the_one_process_fleets_run(runs):
    one, spread, _ = runs
    assert list(spread.vessels) == ["vessel1", "vessel2", "vessel3"]
    assert spread.problems == [] and spread.info["clock_timeouts"] == 0
    for name, run in spread.vessels.items():
        reference = one.vessels[name]
        assert run.info["steps"] == reference.info["steps"] == 300
        assert run.info["lockstep_timeouts"] == 0
        np.testing.assert_array_equal(run.result.t, reference.result.t)
        for field in FIELDS:
            np.testing.assert_allclose(getattr(run.result, field),
                                       getattr(reference.result, field), rtol=0, atol=1e-9,
                                       err_msg=f"{name}: {field}")
        for dof, value in run.metrics["I"].items():
            assert value == pytest.approx(reference.metrics["I"][dof], rel=1e-9)


def test_a_spread_runs_description_names_its_groups_and_domain(runs):
    _, spread, bag = runs
    info = spread.info
    assert info["processes"] == 2 and info["fleet_size"] == 3
    assert 10 <= info["domain_id"] <= 101
    assert [group["vessels"] for group in info["groups"]] == [["vessel1", "vessel2"],
                                                              ["vessel3"]]
    assert len({group["pid"] for group in info["groups"]}) == 2
    assert info["wall_time"] == max(group["wall_time"] for group in info["groups"])
    assert info["elapsed"] >= info["wall_time"]
    assert info["recording"]["complete"] and info["bag"] == str(bag)
    assert "interrupted" not in info


def test_each_group_records_its_vessels_into_a_bag_of_its_own(runs):
    _, spread, bag = runs
    for index, names in enumerate((["vessel1", "vessel2"], ["vessel3"]), start=1):
        group_bag = bag / f"group{index}"
        assert spread.info["groups"][index - 1]["bag"] == str(group_bag)
        for name in names:
            result, info, _ = load_run(group_bag, namespace=name)
            assert info["rows"] == spread.vessels[name].info["steps"] + 1
            np.testing.assert_array_equal(result.tau, spread.vessels[name].result.tau)
    with pytest.raises(Exception, match="vessel3"):
        load_run(bag / "group1", namespace="vessel3")


def test_a_stop_reaches_every_group_and_what_ran_is_kept():
    stop = RunStop()

    def progress(fraction):
        # Once the first group's clock has taken some steps, however slow the start was.
        if fraction > 1e-3:
            stop.request(signal.SIGINT)
    run = run_spread("ellipse", 2, 2, duration=3600.0, stop=stop, progress=progress)
    assert run.info["interrupted"] and run.info["signal"] == "SIGINT"
    assert 0 < run.info["duration"] < 3600.0
    for vessel in run.vessels.values():
        assert vessel.info["interrupted"] and vessel.info["steps"] > 0


def test_a_stop_before_the_first_step_keeps_nothing():
    stop = RunStop()
    stop.request(signal.SIGTERM)
    with pytest.raises(RunInterrupted, match="interrupted by SIGTERM before its first step"):
        run_spread("ellipse", 2, 2, duration=5.0, stop=stop)


def test_a_group_that_fails_fails_the_run_with_its_reason(tmp_path):
    # A controller rate unlike the plant's: only a group's run finds it (its nodes built).
    text = open(resolve_config("ellipse"), encoding="utf-8").read()
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("rate_hz: 100.0\n    gains:", "rate_hz: 50.0\n    gains:"),
                   encoding="utf-8")
    with pytest.raises(ParameterError, match=r"the controller's rate_hz \(50\) must equal the "
                                             r"plant's \(100\)"):
        run_spread(str(bad), 2, 2, duration=1.0)


def test_a_file_the_run_refuses_is_refused_before_any_process_starts(tmp_path):
    text = open(resolve_config("ellipse"), encoding="utf-8").read()
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("kappa: 0.1", "kappa: -0.1"), encoding="utf-8")
    with pytest.raises(ParameterError, match=r"gains\.kappa must be in \(0, inf\), got -0\.1"):
        run_spread(str(bad), 2, 2, duration=1.0, bag=str(tmp_path / "bag"))
    assert not (tmp_path / "bag").exists()


@pytest.mark.parametrize("options, match", [
    ({"processes": 3}, "3 groups for 2 vessels"),
    ({"processes": 0}, "the number of processes must be an integer >= 1"),
    ({"processes": 2, "live": 0}, "the live view serves the topics of one process"),
    ({"processes": 2, "mode": "sideways"}, "mode")])
def test_run_spread_refuses_before_starting_a_process(options, match):
    with pytest.raises(ParameterError, match=match):
        run_spread("ellipse", 2, duration=1.0, **options)


def test_a_group_that_does_not_end_after_the_stop_is_killed_and_named(monkeypatch):
    import queue
    from types import SimpleNamespace

    from vessel_control.runner import spread

    class Hung:
        pid, exitcode, killed = 4242, None, False

        def is_alive(self):
            return not self.killed

        def kill(self):
            self.killed = True
    monkeypatch.setattr(spread, "STOP_GRACE", 0.3)
    children = [Hung(), Hung()]
    messages = queue.Queue()
    messages.put(("result", 0, "group 1's run"))
    words = spread._gather(children, messages, SimpleNamespace(value=-1),
                           SimpleNamespace(is_set=lambda: True, signum=2), None)
    assert words[0] == ("result", "group 1's run")
    assert words[1][0] == "error" and children[1].killed and not children[0].killed
    assert "group 2 (4242) did not end its run within 0.3 s of the stop" in str(words[1][1])


def test_a_session_without_teardown_leaves_its_nodes_to_the_process():
    from rclpy.node import Node

    from vessel_control.runner.session import RunSession

    session = RunSession(str(resolve_config("ellipse")), True, "single", teardown=False)
    node = session.add(Node("left_alone", context=session.context))
    session.spin_all()
    session.close()
    assert session.context.ok() and node.get_name() == "left_alone"
    session.teardown = True
    session.close()
    assert not session.context.ok()


def test_a_group_without_its_clock_says_it_waits_for_it(monkeypatch):
    # This process hears no other (discovery off): group 2 never gets /clock.
    monkeypatch.setattr(spin, "SPREAD_STARTUP_TIMEOUT", 1.0)
    with pytest.raises(RuntimeError, match=r"stalled at step 0 of vessel2: no /clock advance "
                                           r"for 1 s from the fleet's lockstep clock"):
        run_fleet("ellipse", 2, duration=2.0, group=(1, 2), isolated=False)


def test_a_visible_spread_run_is_on_the_domain_of_its_environment(monkeypatch):
    env = subprocess_env()                          # a domain of this test's own
    for name in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE"):
        monkeypatch.setenv(name, env[name])
    run = run_spread("ellipse", 2, 2, duration=1.0, isolated=False)
    assert run.info["domain_id"] == int(env["ROS_DOMAIN_ID"]) and run.problems == []


def test_a_realtime_fleet_over_processes_covers_its_duration():
    run = run_spread("ellipse", 2, 2, duration=2.0, mode="realtime")
    assert run.problems == []
    for vessel in run.vessels.values():
        assert vessel.info["mode"] == "realtime" and vessel.result.t[-1] >= 1.9


@pytest.mark.parametrize("arguments, message", [
    (["--vessels", "2", "--processes", "3"], "3 groups (--processes or --group) for 2 vessels"),
    (["--vessels", "2", "--group", "3/3"], "3 groups (--processes or --group) for 2 vessels"),
    (["--vessels", "4", "--group", "1/2", "--processes", "2"], "give one or the other")])
def test_run_refuses_more_groups_than_vessels_or_both_options(arguments, message, tmp_path,
                                                              capsys):
    assert main(["run", "ellipse", *arguments, "--out", str(tmp_path / "x")]) == 1
    assert message in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_groups_run_by_separate_commands_make_one_fleet(tmp_path):
    """``--group I/P``, as on two machines of one domain (here two processes)."""
    env = subprocess_env()
    commands = [[sys.executable, "-m", "vessel_control.commands.cli", "run", "ellipse",
                 "--vessels", "3", "--group", f"{index}/2", "--duration", "2", "--no-figures",
                 "--no-bag", "--out", str(tmp_path / f"group{index}")] for index in (2, 1)]
    processes = [subprocess.Popen(command, env=env, stdout=subprocess.PIPE,
                                  stderr=subprocess.STDOUT, text=True) for command in commands]
    outputs = [process.communicate(timeout=120)[0] for process in processes]
    for process, output in zip(processes, outputs):
        assert process.returncode == 0, output
    written = {index: json.loads((tmp_path / f"group{index}" / "metrics.json").read_text(
        encoding="utf-8")) for index in (1, 2)}
    assert list(written[1]["vessels"]) == ["vessel1", "vessel2"]
    assert list(written[2]["vessels"]) == ["vessel3"]
    assert written[2]["group"] == {"index": 2, "of": 2, "vessels": ["vessel3"]}
    assert "group 1 of 2" in outputs[1]
    for index in (1, 2):
        for vessel in written[index]["vessels"].values():
            assert vessel["steps"] == 200 and vessel["health"]["problems"] == []


@pytest.mark.parametrize("arguments, message", [
    (["--processes", "0"], "argument --processes: the number of processes must be an integer"),
    (["--processes", "two"], "argument --processes: the number of processes must be an"),
    (["--group", "3/2"], "argument --group: a group is I/P, group I of P, with 1 <= I <= P"),
    (["--group", "1"], "argument --group: a group is I/P"),
])
def test_run_refuses_a_bad_processes_or_group_as_a_usage_error(arguments, message, tmp_path,
                                                               capsys):
    with pytest.raises(SystemExit) as stopped:
        main(["run", "ellipse", "--vessels", "2", *arguments, "--out", str(tmp_path / "x")])
    assert stopped.value.code == 2 and message in capsys.readouterr().err
    assert not (tmp_path / "x").exists()
