"""The figures show what the README claims: bands, settling instants, clipping, units."""

import math

import matplotlib
import numpy as np
import pytest

from vessel_control.commands import figures
from vessel_control.core.metrics import settling_times
from vessel_control.params.experiments import ellipse_experiment, rest_to_rest_experiment

matplotlib.use("Agg")


@pytest.fixture(scope="module")
def ellipse_runs():
    experiment = ellipse_experiment(12.0)
    return [experiment.run("adaptive", rate, integrator="rk4", substeps=2,
                           label=f"O {rate:g} Hz") for rate in (50.0, 100.0)]


def _texts(figure):
    return [text.get_text() for ax in figure.axes for text in ax.texts] + [
        text.get_text() for text in figure.texts]


def test_errors_have_a_readable_band_and_the_settling_instants(ellipse_runs):
    figure = figures.errors(ellipse_runs, band=0.05)
    zoom = [ax for ax in figure.axes if ax.get_ylim() == (-0.2, 0.2)]
    assert len(zoom) == 3                                   # +-4 bands: the band is a quarter
    expected = settling_times(ellipse_runs[0].t, ellipse_runs[0].e, 0.05)
    marked = {round(line.get_xdata()[0], 6) for ax in zoom for line in ax.lines
              if line.get_linestyle() == ":"}
    assert {round(float(s), 6) for s in expected if math.isfinite(s)} <= marked
    labels = [ax.get_ylabel() for ax in figure.axes]
    assert {r"$e_x$ [m]", r"$e_y$ [m]", r"$e_\psi$ [rad]"} <= set(labels)


def test_clipped_raw_commands_are_said_to_be(ellipse_runs):
    figure = figures.control(ellipse_runs)
    notes = [text for text in _texts(figure) if "are clipped" in text]
    peak_y = max(np.max(np.abs(r.tau[:, 1])) for r in ellipse_runs)
    assert any(f"{peak_y:.4g}" in note for note in notes), notes
    assert any(line.get_label().endswith(", raw") for line in figure.axes[0].lines)


def test_runs_that_overlap_are_told_apart_and_yaw_is_wrapped(ellipse_runs):
    figure = figures.pose(ellipse_runs)
    yaw = [line for line in figure.axes[4].lines if "Hz" in line.get_label()]
    values = np.concatenate([line.get_ydata() for line in yaw])
    assert np.nanmax(np.abs(values)) <= math.pi + 1e-12
    assert "difference from O 50 Hz" in figure.axes[1].get_title()


def test_the_path_marks_its_start_and_the_gains_read_on_a_log_axis(ellipse_runs):
    path = figures.xy_path(ellipse_runs[:1])
    assert "start" in [t.get_text() for t in path.axes[0].get_legend().get_texts()]
    assert "phase portrait" not in path._suptitle.get_text()
    gains = figures.internals(ellipse_runs[:1])
    assert gains.axes[0].get_yscale() == "log"
    assert "[m/s, rad/s]" in gains.axes[1].get_ylabel()
    assert "[m, rad]" in gains.axes[2].get_ylabel()


def test_a_run_that_stopped_early_says_so():
    run = rest_to_rest_experiment(2.0).run("adaptive", 50.0, integrator="rk4", substeps=2)
    run.info["requested_duration"] = 40.0
    for draw in (figures.pose, figures.errors, figures.control):
        assert any("stopped at 2.00 s of 40 s" in t for t in _texts(draw([run])))
    run.info["requested_duration"] = 2.0
    assert not any("stopped" in t for t in _texts(figures.errors([run])))


def test_the_comparison_errors_carry_the_band():
    runs = [rest_to_rest_experiment(3.0).run(law, 50.0, integrator="rk4", substeps=2)
            for law in ("adaptive", "linearizing")]
    figure = figures.comparison_errors(runs)
    assert all(any(patch.get_facecolor()[1] > 0 for patch in ax.patches)
               for ax in figure.axes[0::2])
