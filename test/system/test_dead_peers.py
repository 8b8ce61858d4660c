"""
A SIGKILLed plant or controller, reported gone by the other: processes in realtime.

The graph keeps a killed node for the DDS participant lease (20 s); the liveliness lease
of the odometry and command topics (0.5 s) makes the other node notice within it. The
bound asserted here is generous (the machine is shared); the measured figure is
``python -m benchmarks faults --faults --detection 5``'s (docs/failsafes.md).
"""

from benchmarks.faults import dead_peer_detection, LoopProcesses
from benchmarks.processes import NODES
from conftest import subprocess_env

TIMEOUT = 120.0
#: Seconds from the kill to the report, at most, on a busy machine (the lease is 0.5 s).
BOUND = 5.0


def test_a_killed_plant_or_controller_is_reported_gone_by_the_other_within_seconds():
    with LoopProcesses(int(subprocess_env()["ROS_DOMAIN_ID"])) as loop:
        started = min(loop.start(name) for name in NODES)
        loop.wait_for(lambda: loop.first_command(started), TIMEOUT, "the loop did not close")
        figures = dead_peer_detection(loop, kills=1, timeout=TIMEOUT)
        print(figures)
        for name in ("plant_simulator", "adaptive_controller"):
            seconds = figures[name]["seconds"][0]
            assert seconds is not None and 0.0 < seconds < BOUND, (name, figures,
                                                                   loop.logs())
        # The controller sends its zero wrench, the plant holds zero thrust; both say so.
        assert loop.status_containing("adaptive_controller", started,
                                      "zero wrench: odometry publisher gone"), loop.logs()
        assert "the odometry publisher on /odom is gone (no sign of it for its liveliness " \
               "lease of 0.5 s): a zero wrench" in loop.log("adaptive_controller")
        assert loop.status_containing("plant_simulator", started,
                                      "commander gone: zero thrust"), loop.logs()
        assert "the commander on /cmd_wrench is gone (no sign of it for its liveliness " \
               "lease of 0.5 s): thrust set to zero" in loop.log("plant_simulator")
