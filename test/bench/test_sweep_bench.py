"""
Tests of ``python -m benchmarks sweep``: what its report says, never a timing.

The offline loops run for a fraction of a second, both ways, and the report's lines are
checked against figures made up here; the whole sweep's measurement is not run (it starts
clusters: ``--quick`` is the smoke run by hand).
"""

import pytest

from benchmarks.sweep import format_figures, offline_loops


def test_the_offline_loops_report_both_ways():
    figures = offline_loops(runs=3, duration=0.5, repeats=1)
    assert figures["runs"] == 3 and figures["duration_s"] == 0.5
    for key in ("scalar_real_time_factor", "batch_real_time_factor", "batch_per_run_ms"):
        assert figures[key] > 0.0


def test_the_report_names_each_path_and_the_ratio():
    figures = {
        "machine": {"cpus": 2, "load_average_1min": 1.5},
        "sweep": {"batch": {"trials": 1000, "wall_s": 25.0, "workers": 2, "chunks": 2,
                            "trials_per_s": 40.0},
                  "batch_same_trials": {"trials": 200, "wall_s": 10.0, "trials_per_s": 20.0},
                  "scalar": {"trials": 200, "wall_s": 100.0, "trials_per_s": 2.0},
                  "rows_equal": True, "speedup": 10.0, "paths": ["batch"]},
        "offline": {"duration_s": 60.0, "runs": 500, "scalar_real_time_factor": 250.0,
                    "batch_real_time_factor": 9000.0, "batch_per_run_ms": 6.7}}
    text = "\n".join(format_figures(figures))
    assert "1000 trials on 2 workers in 2 tasks: 25.0 s" in text
    assert "batched / scalar 10.0x on the same trials; rows equal: yes; paths batch" in text
    assert "scalar 250x real time; 500 runs batched 9000x" in text
    assert "load average 1.5" in text


@pytest.mark.parametrize("flag", ["--full-scalar", "--quick"])
def test_the_command_takes_its_options(flag):
    from benchmarks.__main__ import build_parser

    args = build_parser().parse_args(["sweep", flag, "--json", "out.json"])
    assert args.json == "out.json" and args.workers == 2
