"""
The stop deadline: an executable asked to stop by a signal is gone, in any state.

Each case is a process of its own (the deadline ends its process): a node executable
whose callback or teardown never returns, and the bare deadline with a main thread that
ignores the signal or sits in a system call. Each expects the status a shell reports for
the signal, the line that says why, and the stack of the thread that hung. No case asserts
how long it took (the machine may be busy); each is bounded by ``TIMEOUT``, which only an
executable without the deadline reaches.
"""

import signal
import subprocess
import sys
import textwrap

import pytest

from conftest import subprocess_env
from vessel_control.nodes.stop_deadline import STOP_DEADLINE, StopDeadline

TIMEOUT = 60.0
READY = "ready to be stopped"
TEARDOWN = "in its teardown"

#: A node executable built on the package's ``run()``, hanging where the case says.
NODE_SCRIPT = textwrap.dedent("""
    import sys, time
    from rclpy.node import Node
    from vessel_control.nodes.executable import run

    WHERE = sys.argv[1]

    class StuckNode(Node):
        NODE_NAME = "stuck_node"
        STOP_DEADLINE = 0.5

        def __init__(self):
            super().__init__(self.NODE_NAME)
            self.create_timer(0.05, self.hang_in_a_callback)

        def hang_in_a_callback(self):
            print("{ready}", flush=True)   # spinning: the signal cannot come too early
            if WHERE == "finished":
                self.finished = True         # as a managed node's shutdown transition
            while WHERE == "callback":
                time.sleep(0.01)

        def before_exit(self):
            print("{teardown}", flush=True)
            while WHERE in ("teardown", "finished"):
                time.sleep(0.01)

    sys.exit(run(StuckNode, sys.argv[:1]))
""").format(ready=READY, teardown=TEARDOWN)

#: The deadline alone: the main thread keeps on after the signal, in Python or in a read.
BARE_SCRIPT = textwrap.dedent("""
    import os, signal, sys, time
    from vessel_control.nodes.stop_deadline import StopDeadline

    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda signum, frame: None)
    StopDeadline("bare", (signal.SIGINT, signal.SIGTERM), 0.5).start()
    print("{ready}", flush=True)

    def keep_on_in_python():
        while True:
            time.sleep(0.01)

    def keep_on_in_a_read():
        read_end, _ = os.pipe()
        os.read(read_end, 1)

    globals()[sys.argv[1]]()
""").format(ready=READY)


def _stop(script, case, signums, tmp_path):
    """
    Start ``script``, send ``signums`` once it is ready; return ``(status, stderr)``.

    A signal after the first waits until the process says it is in its teardown: two
    sent at once reach its threads in either order.
    """
    path = tmp_path / "stuck.py"
    path.write_text(script)
    process = subprocess.Popen([sys.executable, str(path), case], env=subprocess_env("OFF"),
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        for signum, marker in zip(signums, [READY] + [TEARDOWN] * (len(signums) - 1)):
            for line in process.stdout:
                if marker in line:
                    break
            process.send_signal(signum)
        _, stderr = process.communicate(timeout=TIMEOUT)
    except subprocess.TimeoutExpired:
        process.kill()
        _, stderr = process.communicate()
        pytest.fail(f"still running {TIMEOUT:g} s after {signums}; stderr:\n{stderr}")
    return process.returncode, stderr


@pytest.mark.parametrize("where,signum", [("callback", signal.SIGTERM),
                                          ("callback", signal.SIGINT),
                                          ("teardown", signal.SIGTERM),
                                          ("teardown", signal.SIGINT)])
def test_a_node_that_hangs_is_ended_with_the_signals_status_and_its_stack(where, signum,
                                                                          tmp_path):
    status, stderr = _stop(NODE_SCRIPT, where, [signum], tmp_path)
    name = signal.Signals(signum).name
    assert status == 128 + signum, stderr
    assert f"stuck_node: did not stop within 0.5 s of {name}; ending it now " \
           f"(status {128 + signum})" in stderr
    hung_in = "hang_in_a_callback" if where == "callback" else "before_exit"
    assert hung_in in stderr.split("Where each thread was:")[1], stderr


def test_the_second_signal_neither_restarts_nor_renames_the_deadline(tmp_path):
    status, stderr = _stop(NODE_SCRIPT, "teardown", [signal.SIGINT, signal.SIGTERM],
                           tmp_path)
    assert status == 128 + signal.SIGINT, stderr
    assert "did not stop within 0.5 s of SIGINT" in stderr
    assert stderr.count("did not stop") == 1


def test_a_teardown_that_hangs_after_a_shutdown_transition_is_ended_too(tmp_path):
    status, stderr = _stop(NODE_SCRIPT, "finished", [], tmp_path)
    assert status == 1, stderr
    assert "stuck_node: did not stop within 0.5 s of its shutdown; ending it now (status 1)" \
        in stderr
    assert "before_exit" in stderr.split("Where each thread was:")[1], stderr


def test_a_node_that_does_not_hang_stops_cleanly_before_its_deadline(tmp_path):
    status, stderr = _stop(NODE_SCRIPT, "nowhere", [signal.SIGTERM], tmp_path)
    assert status == 0, stderr
    assert "did not stop" not in stderr


@pytest.mark.parametrize("case", ["keep_on_in_python", "keep_on_in_a_read"])
def test_the_deadline_alone_ends_a_main_thread_that_keeps_on(case, tmp_path):
    status, stderr = _stop(BARE_SCRIPT, case, [signal.SIGTERM], tmp_path)
    assert status == 128 + signal.SIGTERM, stderr
    assert "bare: did not stop within 0.5 s of SIGTERM" in stderr
    assert case in stderr, stderr


def test_every_node_has_two_seconds_and_the_recorder_its_drain_besides():
    from vessel_control.nodes.bag_recorder import BagRecorder, DRAIN_TIMEOUT

    assert STOP_DEADLINE == 2.0
    assert BagRecorder.STOP_DEADLINE == DRAIN_TIMEOUT + STOP_DEADLINE


@pytest.mark.parametrize("seconds", [0, -1.0, float("nan")])
def test_a_deadline_that_is_not_positive_is_refused(seconds):
    with pytest.raises(ValueError, match="the stop deadline must be > 0 s"):
        StopDeadline("node", (signal.SIGTERM,), seconds)
