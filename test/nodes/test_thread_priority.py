"""
``thread_priority``: the loop's executables on SCHED_FIFO in realtime, never in lockstep.

Each executable runs as its own process (the priority is the process's), its threads read
from ``/proc``. Where this machine refuses SCHED_FIFO to this user, a raised case expects the
warning that says so instead; where it grants it, the refusal is made by starting the node
without the capability (``setpriv``).
"""

import os
import re
import shutil
import subprocess
import sys

import pytest

from conftest import subprocess_env
from vessel_control.nodes.priority import (check_thread_priority, fifo_priority,
                                           raise_threads_to_fifo, thread_policies)

TIMEOUT = 60.0
RAISED = "threads at SCHED_FIFO priority"
REFUSED = "the system refused SCHED_FIFO priority"


def _fifo_allowed():
    """Return whether this user may put a process under SCHED_FIFO (tried in a child)."""
    probe = ("import os; os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))")
    return subprocess.run([sys.executable, "-c", probe], capture_output=True).returncode == 0


FIFO_ALLOWED = _fifo_allowed()


def _executable(name):
    return os.path.join(os.path.dirname(sys.executable), name)


def _run_until(arguments, marker, wrapper=()):
    """
    Start an executable, read its log until ``marker``; return its threads' policies.

    Returns ``(policies, priorities, log)``: policy and SCHED_FIFO priority per thread
    while it spins, and what it printed up to the marker.
    """
    process = subprocess.Popen(
        [*wrapper, _executable(arguments[0]), "--ros-args", *arguments[1:]],
        env=subprocess_env("OFF"), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    log = []
    try:
        for line in process.stderr:
            log.append(line)
            if marker in line:
                break
        policies = thread_policies(process.pid)
        priorities = {tid: os.sched_getparam(tid).sched_priority for tid in policies}
    finally:
        process.terminate()
        try:
            process.communicate(timeout=TIMEOUT)
        except subprocess.TimeoutExpired:
            process.kill()
            process.communicate()
    return policies, priorities, "".join(log)


#: Logged at debug level where the executable leaves its threads alone.
NORMAL = "threads on the normal scheduler"
# (arguments, raised?)
CASES = {
    "plant_realtime": (("plant_simulator", "-p", "mode:=realtime"), True),
    "plant_lockstep": (("plant_simulator", "-p", "mode:=lockstep"), False),
    "plant_realtime_off": (("plant_simulator", "-p", "mode:=realtime", "-p",
                            "thread_priority:=0"), False),
    "controller_realtime": (("adaptive_controller", "-p", "mode:=realtime", "-p",
                             "start_state:=active"), True),
    "controller_lockstep": (("adaptive_controller", "-p", "mode:=lockstep", "-p",
                             "use_sim_time:=true", "-p", "start_state:=active"), False),
    "generator_wall_clock": (("trajectory_generator", "-p", "thread_priority:=30"), True),
    "generator_sim_time": (("trajectory_generator", "-p", "use_sim_time:=true"), False),
    "clock_not_in_the_loop": (("lockstep_clock",), False),
}


@pytest.mark.parametrize("key", CASES)
def test_the_loops_executables_are_raised_in_realtime_only(key):
    arguments, raised = CASES[key]
    marker = (RAISED if FIFO_ALLOWED else REFUSED) if raised else NORMAL
    # The node's own logger at debug level: the line that it stays on the normal scheduler.
    policies, priorities, log = _run_until(
        (*arguments, "--log-level", f"{arguments[0]}:=debug"), marker)
    assert marker in log, log
    assert len(policies) > 1, policies          # the middleware's threads are there too
    if raised and FIFO_ALLOWED:
        expected = 30 if "thread_priority:=30" in arguments else 50
        assert set(policies.values()) == {os.SCHED_FIFO}, policies
        assert set(priorities.values()) == {expected}, priorities
    else:
        assert set(policies.values()) == {os.SCHED_OTHER}, policies
        assert RAISED not in log


@pytest.mark.skipif(shutil.which("setpriv") is None or not FIFO_ALLOWED,
                    reason="needs setpriv (util-linux) and a user that may use SCHED_FIFO, "
                           "to take that right from the node")
def test_a_refused_priority_is_a_warning_and_the_node_runs_on():
    # The node without CAP_SYS_NICE: the system refuses it SCHED_FIFO.
    policies, _, log = _run_until(("plant_simulator", "-p", "mode:=realtime"), REFUSED,
                                  wrapper=("setpriv", "--inh-caps=-sys_nice",
                                           "--bounding-set=-sys_nice"))
    assert REFUSED in log, log
    assert "runs on the normal scheduler without this warning" in log
    assert set(policies.values()) == {os.SCHED_OTHER}, policies


@pytest.mark.parametrize("value, problem", [
    ("100", "thread_priority must be 0 (off) or an integer from 1 to 99, got 100"),
    ("-1", "thread_priority must be 0 (off) or an integer from 1 to 99, got -1"),
    ("1.5", "thread_priority"),
])
def test_an_out_of_range_priority_is_refused_naming_the_parameter(value, problem):
    result = subprocess.run(
        [_executable("plant_simulator"), "--ros-args", "-p", f"thread_priority:={value}"],
        env=subprocess_env("OFF"), capture_output=True, text=True, timeout=TIMEOUT)
    assert result.returncode == 1, result.stderr
    assert problem in result.stderr
    assert "Traceback" not in result.stderr


@pytest.mark.parametrize("priority, problem", [
    (0, "thread priority 0 means the normal scheduler"),
    (100, "must be 0 .off. or an integer from 1 to 99, got 100"),
])
def test_the_core_function_takes_1_to_99_only(priority, problem):
    with pytest.raises(ValueError, match=problem):
        raise_threads_to_fifo(priority)


@pytest.mark.parametrize("value", [0, 1, 50, 99])
def test_the_one_check_takes_0_to_99(value):
    assert check_thread_priority(value) == value


@pytest.mark.parametrize("value", [-1, 100, 1.5, 50.0, True, "50", None])
def test_the_one_check_refuses_what_is_no_priority(value):
    with pytest.raises(ValueError, match=f"must be 0 .off. or an integer from 1 to 99, "
                                         f"got {re.escape(repr(value))}"):
        check_thread_priority(value)


@pytest.mark.skipif(not FIFO_ALLOWED, reason="this user may not use SCHED_FIFO")
def test_a_held_priority_covers_threads_started_inside_and_is_given_back_after():
    script = """
import os, threading
from vessel_control.nodes.priority import fifo_priority, thread_policies
before = threading.Event()
before_thread = threading.Thread(target=before.wait)
before_thread.start()
with fifo_priority(20) as refused:
    inside = threading.Event(); inside_thread = threading.Thread(target=inside.wait)
    inside_thread.start()
    held = set(thread_policies().values())
    param = os.sched_getparam(inside_thread.native_id).sched_priority
after = set(thread_policies().values())
before.set(); inside.set()
print(refused, sorted(held), param, sorted(after))
"""
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         timeout=TIMEOUT, check=True).stdout.split()
    assert out == ["None", f"[{os.SCHED_FIFO}]", "20", f"[{os.SCHED_OTHER}]"], out


def test_no_priority_leaves_the_threads_as_they_are():
    with fifo_priority(0) as refused:
        assert refused is None
        assert set(thread_policies().values()) == {os.SCHED_OTHER}


def test_a_realtime_run_holds_the_priority_while_it_runs_and_says_so():
    from vessel_control.runner.engine import run_scenario
    run = run_scenario("ellipse", duration=1.0, mode="realtime", thread_priority=20)
    assert run.info["thread_priority"] == {
        "requested": 20, "granted": FIFO_ALLOWED,
        "refused": None if FIFO_ALLOWED else run.info["thread_priority"]["refused"]}
    # Given back: what follows in this process is on the normal scheduler again.
    assert set(thread_policies().values()) == {os.SCHED_OTHER}
    assert len(run.result.t) > 50


@pytest.mark.parametrize("value", ["100", "-1", "high"])
def test_the_run_command_refuses_a_priority_out_of_range(value, capsys):
    from vessel_control.commands.cli import main
    with pytest.raises(SystemExit) as stopped:
        main(["run", "ellipse", "--mode", "realtime", "--thread-priority", value])
    assert stopped.value.code == 2
    assert f"--thread-priority: must be 0 (off) or an integer from 1 to 99, got '{value}'" \
        in capsys.readouterr().err
