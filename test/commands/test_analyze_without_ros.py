"""
A recorded run analysed in a Python that cannot import rclpy or any ROS message package.

The bag is recorded here, with ROS; the analysis runs in a subprocess whose import system
refuses rclpy, rosidl, builtin_interfaces and every ``*_msgs`` / ``*_interfaces`` package, as
on a laptop where only the pip dependencies of the core are installed.
"""

import json
import subprocess
import sys

import pytest

from vessel_control.runner.engine import run_scenario

BLOCKER = r"""
import importlib.abc, sys

BLOCKED_PREFIXES = ("rclpy", "rosidl", "rcl_interfaces", "builtin_interfaces", "rpyutils",
                    "launch", "ament_index_python")


class NoRos(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        top = name.split(".")[0]
        if top.startswith(BLOCKED_PREFIXES) or top.endswith(("_msgs", "_interfaces")):
            raise ImportError(f"{name} is blocked: this test runs without ROS")
        return None


sys.meta_path.insert(0, NoRos())
from vessel_control.commands import cli

status = cli.main(sys.argv[1:])
loaded = sorted(m for m in sys.modules
                if m.split(".")[0].startswith(BLOCKED_PREFIXES) or m.endswith("_msgs"))
print("LOADED", loaded)
sys.exit(status)
"""


@pytest.fixture(scope="module")
def recorded_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("run")
    run = run_scenario("rest_to_rest", duration=3.0, bag=folder / "bag")
    return folder, run


def _analyze_without_ros(*args):
    return subprocess.run([sys.executable, "-c", BLOCKER, "analyze", *map(str, args)],
                          capture_output=True, text=True, timeout=300)


def test_the_blocker_blocks():
    """The subprocess really cannot import rclpy or a message package."""
    probe = BLOCKER.split("from vessel_control.commands import cli")[0] + (
        "\nfor name in ('rclpy', 'nav_msgs.msg', 'builtin_interfaces.msg'):\n"
        "    try:\n        __import__(name)\n    except ImportError:\n"
        "        print('blocked', name)\n")
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                          timeout=120)
    assert done.stdout.split("\n")[:3] == ["blocked rclpy", "blocked nav_msgs.msg",
                                           "blocked builtin_interfaces.msg"], done.stderr


def test_analyze_reads_a_run_without_ros(recorded_run, tmp_path):
    folder, run = recorded_run
    done = _analyze_without_ros(folder, "--out", tmp_path / "analysis")
    assert done.returncode == 0, done.stderr
    assert "LOADED []" in done.stdout, done.stdout
    metrics = json.loads((tmp_path / "analysis" / "metrics.json").read_text())
    # The same numbers as the live run, read from the bag alone.
    live = run.metrics["I"]["end"]
    from_bag = (metrics.get("I") or metrics[next(iter(metrics))]["I"])["end"]
    assert from_bag == pytest.approx(live, rel=0, abs=0), (from_bag, live)
    assert sorted(p.name for p in (tmp_path / "analysis").glob("*.png"))
