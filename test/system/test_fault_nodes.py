"""
A node that dies: the three nodes as processes in realtime, one SIGKILLed and started again.

The same functions as ``python -m benchmarks faults``, which measures the times;
here only the behaviour is asserted, with generous timeouts (the machine is shared): the
plant's watchdog zeroes the thrust, the controller falls to zero wrenches, a restarted
controller's first command continues from the zero thrust the vessel is getting (a bumpless
start), a restarted plant makes the controller reset, and the vessel tracks again every
time.
"""

import numpy as np
import pytest

from benchmarks.faults import controller_killed, generator_killed, LoopProcesses, plant_killed
from conftest import subprocess_env

TIMEOUT = 120.0


def _not_tracking(loop):
    """Say what the probe heard when the vessel did not track again (for the failure)."""
    last = [error for _, error in loop.errors[-500:]]
    heard = (f"{len(loop.errors)} errors heard in all; of the last {len(last)}: the last "
             f"{last[-1]:.3g} m, the least {min(last):.3g} m" if last else "no errors heard")
    return (f"no tracking after the restart ({heard}); the logs' ends: "
            + " | ".join(f"{name}: {loop.log(name)[-800:]}"
                         for name in ("plant_simulator", "trajectory_generator",
                                      "adaptive_controller")))


@pytest.fixture
def loop():
    processes = LoopProcesses(int(subprocess_env()["ROS_DOMAIN_ID"]))
    try:
        yield processes
    finally:
        processes.close()


def test_a_killed_controller_gives_zero_thrust_and_a_restarted_one_tracks_again(loop):
    loop.start_all(TIMEOUT)
    figures = controller_killed(loop, TIMEOUT, gate=True)
    print(figures)
    assert figures["zero_thrust"], "the plant never zeroed the thrust"
    # The command timeout or the commander's liveliness lost, whichever came first.
    plant_log = loop.log("plant_simulator")
    assert "no command for 0.5 s (command_timeout): thrust set to zero" in plant_log or \
        "the commander on /cmd_wrench is gone" in plant_log, plant_log[-2000:]
    assert figures["odometry_unanswered"] > 0
    # The restarted controller joins a moving vessel whose thrust the plant has zeroed
    # (the killed controller's last command is older than restart.command_age): its
    # first command continues from zero, where a fresh law's would not.
    assert figures["first_command_heard"], figures
    assert figures["joined_running_vessel"], loop.log("adaptive_controller")[-2000:]
    np.testing.assert_allclose(figures["first_command_after_restart"], 0.0, atol=1e-9)
    assert np.linalg.norm(figures["fresh_law_on_the_same_input"]) > 1.0
    assert figures["restart_to_tracking_s"] is not None, _not_tracking(loop)


def test_a_killed_plant_gives_zero_wrenches_and_a_restarted_one_resets_the_controller(loop):
    loop.start_all(TIMEOUT)
    figures = plant_killed(loop, TIMEOUT)
    print(figures)
    assert figures["kill_to_zero_wrench_s"] is not None
    assert figures["controller_reset"], loop.log("adaptive_controller")[-2000:]
    assert "the vessel or its simulator restarted; controller state reset" in \
        loop.log("adaptive_controller")
    assert figures["restart_to_tracking_s"] is not None, _not_tracking(loop)


def test_a_killed_generator_gives_zero_wrenches_and_a_restarted_one_is_tracked_again(loop):
    loop.start_all(TIMEOUT)
    figures = generator_killed(loop, TIMEOUT)
    print(figures)
    assert figures["kill_to_zero_wrench_s"] is not None and figures["zero_wrenches"] > 0
    assert "reference older than state_timeout" in loop.log("adaptive_controller")
    assert figures["restart_to_tracking_s"] is not None, _not_tracking(loop)
