"""
Tests of ``python -m benchmarks bench``: a --quick run, its report, where the report goes.

No timing is checked: timings on a shared machine are no pass/fail criterion. What is
checked is what the report says (every section, a measured machine, no ``nan``), that a
quick or incomplete run leaves the published ``docs/benchmarks.md`` alone, and the
arithmetic the figures rest on (the percentile helper, the realtime matching). The
commands run in this process through :func:`benchmarks.__main__.main`, and as
``python -m benchmarks`` from the top of the checkout, as a user runs them.
"""

import contextlib
import copy
import importlib.util
import io
import json
import os
import pathlib
import re
import subprocess
import sys
import tempfile

import numpy as np
import pytest

from benchmarks import cli as bench_cli
from benchmarks.__main__ import main
from benchmarks.realtime import latency_figures
from benchmarks.report import benchmark_table, missing_sections
from benchmarks.stats import percentile, summary
from benchmarks.step import load_numpy_step
from vessel_control.commands.cli import build_parser as installed_parser

HAVE_ROS = importlib.util.find_spec("rclpy") is not None
CHECKOUT = pathlib.Path(__file__).resolve().parents[2]
PUBLISHED = CHECKOUT / "docs" / "benchmarks.md"
BENCH = CHECKOUT / "benchmarks"
HEADINGS = ("## 1. The control step", "## 2. Offline closed loop")
DDS_HEADINGS = ("## 3. Lockstep closed loop over DDS", "### Where a lockstep step's time goes",
                "### The cost of one message in rclpy here", "## 4. Realtime mode",
                "## 5. Memory")
DDS_SECTIONS = ("lockstep", "breakdown", "messages", "realtime", "floor", "memory",
                "memory_traced")
NAN = re.compile(r"\bnan\b", re.IGNORECASE)


def _published_bytes():
    return PUBLISHED.read_bytes() if PUBLISHED.exists() else None


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    """Run ``bench --quick --out ... --json ...`` once; its status, report, figures, output."""
    folder = tmp_path_factory.mktemp("bench")
    out, raw = folder / "docs" / "benchmarks.md", folder / "bench.json"
    published = _published_bytes()
    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        status = main(["bench", "--quick", "--out", str(out), "--json", str(raw)])
    assert _published_bytes() == published
    return {"status": status, "text": out.read_text(encoding="utf-8"),
            "raw": raw.read_text(encoding="utf-8"), "stdout": stdout.getvalue(),
            "stderr": stderr.getvalue()}


@pytest.fixture
def figures(quick_run):
    """Return the quick run's figures, a fresh copy per test."""
    return json.loads(quick_run["raw"])


def _realtime_samples(count=100, period=10**7):
    """
    Return synthetic receipts of the realtime measuring node.

    Odometry k at k periods (received 0.5 ms later); its command stamped 3 ms after it
    (received 1 ms later), internals ``eta_d + e`` = its position; and one command
    without internals.
    """
    odoms, commands, errors, samples = [], [], {}, {}
    for k in range(count):
        stamp = k * period
        odoms.append((stamp, stamp + 500_000, 0.01 * k, 0.0))
        command = stamp + 3_000_000
        commands.append((command, command + 1_000_000))
        errors[command] = (0.001, 0.002)
        samples[command] = (0.01 * k - 0.001, -0.002)
    commands.append((50 * period + 7_000_000, 50 * period + 8_000_000))
    return odoms, commands, errors, samples


def _complete(figures):
    """Return the quick run's figures as a full run in which every section measured."""
    figures["quick"] = False
    if HAVE_ROS:
        figures["realtime"] = dict(latency_figures(*_realtime_samples()),
                                   load_before=[0.5, 0.5, 0.5], load_after=[0.5, 0.5, 0.5])
    return figures


def _run_without_out(monkeypatch, tmp_path, results, argv):
    """Run ``bench`` on ``results`` (no measuring) in a folder with its own published table."""
    (tmp_path / "docs").mkdir()
    (tmp_path / "tmp").mkdir()
    local = tmp_path / "docs" / "benchmarks.md"
    local.write_text("# the published table\n", encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path / "tmp"))
    monkeypatch.setattr(bench_cli, "measure", lambda quick, **_: copy.deepcopy(results))
    published = _published_bytes()
    status = main(["bench", *argv])
    assert _published_bytes() == published
    return status, local


def test_bench_quick_writes_the_table(quick_run, figures):
    assert quick_run["status"] == 0
    text = quick_run["text"]
    assert text.startswith("# Benchmarks")
    for heading in HEADINGS + (DDS_HEADINGS if HAVE_ROS else ()):
        assert f"\n{heading}" in text, heading
    assert figures["quick"] is True
    assert "A quick run" in text
    if HAVE_ROS:
        for section in DDS_SECTIONS:
            assert section in figures and "not_measured" not in figures[section], section
        # The lockstep rate beside its messages alone on the same executor, the same run.
        for kind, loop in figures["lockstep"]["executors"].items():
            assert loop["floor_steps_per_s"] > 0, kind
            # One run of each in a quick run: the share is that pair's ratio.
            assert loop["share_of_floor"] == pytest.approx(
                loop["steps_per_s"] / loop["floor_steps_per_s"], rel=1e-12), kind
            assert f"| bound: the loop's messages alone, between the runs above (median) " \
                   f"| {kind} |" in text
        assert "share of the messages alone" in text
        # The transport's floor beside the realtime loop's latency.
        floor = figures["floor"]
        assert floor["order"][0] == "single executor, defaults"
        for name in floor["order"]:
            assert floor[name]["latency_ms"]["n"] > 0, name
            assert f"| {name} |" in text.split("## 4. Realtime mode")[1], name
        assert "**The transport's floor.**" in text
    assert text in quick_run["stdout"]
    # Progress on stderr, not mixed into the table on stdout.
    assert "[1/" in quick_run["stderr"] and "[1/" not in quick_run["stdout"]


def test_report_says_not_measured_instead_of_nan(quick_run):
    assert not NAN.search(quick_run["text"])
    json.loads(quick_run["raw"], parse_constant=lambda name: pytest.fail(f"{name} in the JSON"))
    # A 10 s quick run has no I(40 s): the cell says so.
    assert "not measured: a 10 s run has no I(40 s)" in quick_run["text"]


def test_machine_line_is_measured(quick_run, figures):
    line = next(line for line in quick_run["text"].splitlines() if line.startswith("Measured"))
    assert f"{os.cpu_count()} logical CPUs" in line
    assert figures["machine_info"]["logical_cpus"] == os.cpu_count()
    assert f"(load average {figures['load_average'][0]:.1f}, " in line
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as handle:
            model = next((row.split(":", 1)[1].strip() for row in handle
                          if row.startswith("model name")), None)
    except OSError:
        model = None
    if model:
        assert line.startswith(f"Measured {figures['date']} on {model}, ")


def test_no_machine_written_into_the_sources():
    pattern = re.compile(r"\b\d+[ -]cores?\b|\bAMD\b|\bEPYC\b|\bIntel\b|\bXeon\b", re.IGNORECASE)
    for path in sorted(BENCH.glob("*")):
        if path.suffix in (".py", ".md"):
            found = pattern.findall(path.read_text(encoding="utf-8"))
            assert not found, f"{path.name}: {found}"


def test_quick_run_without_out_leaves_the_published_table(monkeypatch, tmp_path, figures,
                                                          capsys):
    status, local = _run_without_out(monkeypatch, tmp_path, figures, ["--quick"])
    assert status == 0
    assert local.read_text(encoding="utf-8") == "# the published table\n"
    written = tmp_path / "tmp" / "vessel_control-bench-quick.md"
    captured = capsys.readouterr()
    assert written.read_text(encoding="utf-8") in captured.out
    assert str(written) in captured.err


def test_quick_run_with_out_the_published_table_leaves_it(monkeypatch, tmp_path, figures):
    status, local = _run_without_out(monkeypatch, tmp_path, figures,
                                     ["--quick", "--out", os.path.join("docs", "benchmarks.md")])
    assert status == 0
    assert local.read_text(encoding="utf-8") == "# the published table\n"
    assert (tmp_path / "tmp" / "vessel_control-bench-quick.md").exists()


@pytest.mark.skipif(not HAVE_ROS, reason="without rclpy a full run is incomplete")
def test_full_run_writes_the_published_table(monkeypatch, tmp_path, figures):
    results = _complete(figures)
    assert missing_sections(results) == []
    status, local = _run_without_out(monkeypatch, tmp_path, results, [])
    assert status == 0
    assert local.read_text(encoding="utf-8") == benchmark_table(results)


@pytest.mark.skipif(not HAVE_ROS, reason="needs the DDS sections' figures")
def test_incomplete_run_says_not_measured_and_leaves_the_published_table(monkeypatch, tmp_path,
                                                                         figures):
    results = _complete(figures)
    results["realtime"] = dict(latency_figures([], [], {}, {}), load_before=[0.0] * 3,
                               load_after=[0.0] * 3)
    results["memory_traced"] = {"not_measured": "RuntimeError: the memory run failed"}
    text = benchmark_table(results)
    assert not NAN.search(text)
    realtime = text.split("## 4. Realtime mode")[1].split("## 5.")[0]
    assert "not measured: no odometry was answered by a command computed from it" in realtime
    assert "|" not in realtime                       # no table of empty figures
    assert "not measured: RuntimeError: the memory run failed" in text
    assert [key for key, _ in missing_sections(results)] == ["realtime", "memory_traced"]
    status, local = _run_without_out(monkeypatch, tmp_path, results, [])
    assert status == 1                               # a section raised
    assert local.read_text(encoding="utf-8") == "# the published table\n"
    assert (tmp_path / "tmp" / "vessel_control-bench-incomplete.md").read_text(
        encoding="utf-8") == text


def test_a_section_run_alone_runs_and_reports_only_it(monkeypatch):
    from benchmarks import step

    def offline(**options):
        return {"not_measured": "called"}
    monkeypatch.setattr(step, "offline_loop", offline)
    monkeypatch.setattr(step, "time_control_step",
                        lambda **_: pytest.fail("a section not asked for ran"))
    monkeypatch.setattr(bench_cli, "_ros_available", lambda: False)
    lines = []
    results = bench_cli.measure(quick=True, say=lines.append, sections=["offline"])
    assert results["sections"] == ["offline"] and "control_step" not in results
    assert [line.split(" (")[0] for line in lines if line.startswith("[")] == \
        ["[2/2] offline closed loop"]
    text = benchmark_table(results)
    assert "## 2. Offline closed loop" in text and "## 1." not in text and "## 3." not in text
    assert [key for key, _ in missing_sections(results)] == ["offline"]


@pytest.mark.skipif(not HAVE_ROS, reason="needs the fleet section's figures")
def test_the_fleet_section_alone_leaves_the_published_table(monkeypatch, tmp_path, figures):
    results = {key: value for key, value in _complete(figures).items()
               if key in ("machine", "machine_info", "date", "quick", "load_average", "fleet",
                          "bench_wall_s")}
    results["sections"] = ["fleet"]
    fleet = results["fleet"]
    assert [row["vessels"] for row in fleet["rows"]] == [1, 2]        # --quick: two sizes
    assert fleet["rows"][0]["relative_to_one"] == 1.0
    for row in fleet["rows"]:
        assert row["vessel_steps_per_s"] == pytest.approx(
            row["vessels"] * fleet["steps"] / row["wall_s"])
    text = benchmark_table(results)
    assert "## 6. A fleet in lockstep" in text and "## 5." not in text
    assert "| 2 | " in text and not NAN.search(text)
    assert missing_sections(results) == []
    status, local = _run_without_out(monkeypatch, tmp_path, results, ["--section", "fleet"])
    assert status == 0
    assert local.read_text(encoding="utf-8") == "# the published table\n"
    assert (tmp_path / "tmp" / "vessel_control-bench-sections.md").read_text(
        encoding="utf-8") == text


def test_bench_refuses_an_unknown_section(capsys):
    with pytest.raises(SystemExit) as stopped:
        main(["bench", "--section", "fleets"])
    assert stopped.value.code == 2
    assert "argument --section: invalid choice: 'fleets'" in capsys.readouterr().err


def test_a_failing_section_is_reported_and_the_others_run(monkeypatch):
    from benchmarks import step

    calls = []

    def fail(**_options):
        raise RuntimeError("no control step today\nsecond line")

    def offline(**options):
        calls.append(options)
        raise ValueError("stub")
    monkeypatch.setattr(step, "time_control_step", fail)
    monkeypatch.setattr(step, "offline_loop", offline)
    monkeypatch.setattr(bench_cli, "_ros_available", lambda: False)
    lines = []
    results = bench_cli.measure(quick=True, say=lines.append)
    assert results["control_step"] == {"not_measured": "RuntimeError: no control step today"}
    assert calls == [{"duration": 10.0, "repeats": 1}]
    assert results["offline"] == {"not_measured": "ValueError: stub"}
    assert any("Traceback" in line for line in lines)
    text = benchmark_table(results)
    section = text.split("## 1.")[1].split("## 2.")[0]
    assert "not measured: RuntimeError: no control step today." in section
    for heading in ("## 3.", "## 4.", "## 5.", "## 6."):
        assert heading in text


def test_realtime_matching_on_synthetic_receipts():
    figures = latency_figures(*_realtime_samples())
    assert figures["odometries"] == 100 and figures["commands"] == 101
    assert figures["odometries_answered"] == 100 and figures["odometries_not_used"] == 0
    assert figures["commands_without_internals"] == 1 and figures["unmatched_commands"] == 0
    for name, value in (("latency_ms", 4.0), ("odom_to_control_step_ms", 3.0),
                        ("control_step_to_receipt_ms", 1.0), ("odom_transport_ms", 0.5),
                        ("plant_period_jitter_ms", 0.0)):
        got = figures[name]
        assert got["p50"] == pytest.approx(value) and got["max"] == pytest.approx(value), name
    jitter = figures["control_period_jitter_ms"]
    assert (jitter["p50"], jitter["p99"], jitter["max"], jitter["n"]) == (0.0, 4.0, 6.0, 100)
    empty = latency_figures([], [], {}, {})
    assert empty["latency_ms"] == {"p50": None, "p99": None, "max": None, "n": 0}


@pytest.mark.parametrize("size", [1, 2, 3, 4, 10, 99, 100, 101, 1000, 4001])
def test_percentile_is_numpy_inverted_cdf(size):
    rng = np.random.default_rng(size)
    values = rng.integers(0, 50, size).tolist() if size % 2 else rng.normal(size=size).tolist()
    for q in (0, 0.1, 1, 25, 50, 75, 99, 99.9, 100):
        assert percentile(values, q) == np.percentile(values, q, method="inverted_cdf"), q
    assert percentile(values, 50) in values          # a sample, never an interpolation


def test_percentile_of_no_samples():
    assert percentile([], 50) is None
    assert summary([]) == {"p50": None, "p99": None, "max": None, "n": 0}
    assert summary([3.0, 1.0, 2.0]) == {"p50": 2.0, "p99": 3.0, "max": 3.0, "n": 3}


def _from_the_checkout(*argv):
    """Run ``python -m benchmarks ARGV`` at the top of the checkout, no sys.path added."""
    env = {key: value for key, value in os.environ.items() if key != "PYTHONPATH"}
    return subprocess.run([sys.executable, "-m", "benchmarks", *argv], cwd=CHECKOUT, env=env,
                          capture_output=True, text=True, timeout=240)


@pytest.mark.parametrize("command, options", [("bench", ("--quick", "--section", "--out")),
                                              ("stress", ("--duration", "--cases")),
                                              ("faults", ("--json", "--domain"))])
def test_each_command_runs_from_the_checkout_and_says_its_options(command, options):
    listed = _from_the_checkout("--help")
    assert listed.returncode == 0, listed.stderr
    assert "usage: python -m benchmarks" in listed.stdout and command in listed.stdout
    done = _from_the_checkout(command, "--help")
    assert done.returncode == 0, done.stderr
    assert f"usage: python -m benchmarks {command}" in done.stdout
    assert "``" not in listed.stdout + done.stdout          # plain text, no markup
    for option in options:
        assert option in done.stdout, option


def test_stress_help_states_its_minimum_duration():
    done = _from_the_checkout("stress", "--help")
    assert "at least 20" in " ".join(done.stdout.split()), done.stdout


def test_a_section_run_from_the_checkout_times_the_numpy_step_of_the_tests(tmp_path):
    raw = tmp_path / "bench.json"
    done = _from_the_checkout("bench", "--quick", "--section", "control_step", "--out", "",
                              "--json", str(raw))
    assert done.returncode == 0, done.stderr
    assert "[1/" in done.stderr and "## 1. The control step" in done.stdout
    variants = json.loads(raw.read_text(encoding="utf-8"))["control_step"]["variants"]
    assert variants["step_numpy (plain numpy formulation)"]["samples"] > 0


def test_the_numpy_step_is_loaded_by_path_and_a_missing_one_is_named(tmp_path):
    step_numpy = load_numpy_step()
    assert step_numpy.__module__ == "benchmarks._numpy_step"
    missing = tmp_path / "test" / "core" / "numpy_step.py"
    with pytest.raises(FileNotFoundError, match=re.escape(str(missing))):
        load_numpy_step(missing)


@pytest.mark.parametrize("command", ["bench", "stress"])
def test_the_installed_command_has_no_benchmarks(command, capsys):
    with pytest.raises(SystemExit):
        installed_parser().parse_args([command])
    assert f"invalid choice: '{command}'" in capsys.readouterr().err
