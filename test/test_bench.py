"""Smoke test of ``vessel_control bench``: it runs in --quick mode and writes its table.

No figure is checked: timings on a shared machine are no pass/fail criterion.
"""

import importlib.util
import json

from vessel_control.commands.cli import main

HAVE_ROS = importlib.util.find_spec("rclpy") is not None


def test_bench_quick_writes_the_table(tmp_path, capsys):
    out, raw = tmp_path / "docs" / "benchmarks.md", tmp_path / "bench.json"
    assert main(["bench", "--quick", "--out", str(out), "--json", str(raw)]) == 0
    text = out.read_text(encoding="utf-8")
    assert text.startswith("# Benchmarks")
    assert "## 1. The control step" in text and "## 2. Offline closed loop" in text
    figures = json.loads(raw.read_text(encoding="utf-8"))
    assert figures["quick"] is True
    if HAVE_ROS:
        for heading in ("## 3. Lockstep closed loop over DDS", "## 4. Realtime mode",
                        "## 5. Memory"):
            assert heading in text
        for section in ("lockstep", "breakdown", "messages", "realtime", "memory"):
            assert section in figures
    assert text in capsys.readouterr().out
