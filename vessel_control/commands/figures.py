"""
Figures of closed-loop runs (matplotlib, no display needed).

Every function takes one or more :class:`~vessel_control.core.simulation.SimulationResult`
(or any object with the same arrays) and returns a matplotlib Figure; ``save``
writes it as PNG. The figure numbers in the docstrings are the paper's.
"""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (backend first)
import numpy as np  # noqa: E402

from vessel_control.core.filters import filter_signal  # noqa: E402
from vessel_control.core.metrics import performance_index  # noqa: E402
from vessel_control.core.model import rotation  # noqa: E402

__all__ = ["ERROR_LABELS", "POSE_LABELS", "STYLES", "TAU_LABELS", "comparison_errors",
           "comparison_response", "control", "errors", "internals", "pose", "save", "xy_path"]

POSE_LABELS = ("x [m]", "y [m]", r"$\psi$ [rad]")
ERROR_LABELS = (r"$e_{T1}$ [m]", r"$e_{T2}$ [m]", r"$e_{T3}$ [rad]")
TAU_LABELS = ("X [N]", "Y [N]", "N [N m]")
STYLES = ("-", "--", ":", "-.")


def save(figure, path):
    """Write ``figure`` to ``path`` (PNG) and close it."""
    figure.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(figure)
    return path


def _columns(title, rows=3, sharex=True, height=2.1):
    figure, axes = plt.subplots(rows, 1, figsize=(8, height * rows), sharex=sharex)
    figure.suptitle(title)
    return figure, np.atleast_1d(axes)


def pose(results, title="Desired and actual pose (Figure 2)"):
    """Actual and desired x, y, psi over time; the reference from the first result."""
    figure, axes = _columns(title)
    reference = results[0]
    for i, ax in enumerate(axes):
        ax.plot(reference.t, reference.eta_d[:, i], "k", lw=2.2, alpha=0.35, label="desired")
        for k, result in enumerate(results):
            ax.plot(result.t, result.eta[:, i], STYLES[k % 4], lw=1.1, label=result.label)
        ax.set_ylabel(POSE_LABELS[i])
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="best")
    axes[-1].set_xlabel("t [s]")
    return figure


def errors(results, title="Tracking error (Figure 3)", band=0.05):
    """e_T per DOF, with the +-band the settling times refer to."""
    figure, axes = _columns(title)
    for i, ax in enumerate(axes):
        for k, result in enumerate(results):
            ax.plot(result.t, result.e[:, i], STYLES[k % 4], lw=1.1, label=result.label)
        ax.axhspan(-band, band, color="g", alpha=0.12, lw=0)
        ax.set_ylabel(ERROR_LABELS[i])
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    axes[-1].set_xlabel("t [s]")
    return figure


def control(results, title="Control action (Figure 4)", filter_time_constant=1.0, frame="body"):
    """
    Plot the command per axis, raw (thin) and through G(s) = 1/(Ts + 1) as the paper does.

    ``frame="earth"`` plots ``tau_n = R tau`` instead of the body-frame command.
    """
    figure, axes = _columns(title)
    for k, result in enumerate(results):
        tau = np.asarray(result.tau)
        if frame == "earth":
            tau = np.array([rotation(p) @ u for p, u in zip(result.eta[:, 2], tau)])
        filtered = filter_signal(result.t, tau, filter_time_constant)
        for i, ax in enumerate(axes):
            line, = ax.plot(result.t, filtered[:, i], STYLES[k % 4], lw=1.3,
                            label=f"{result.label}, G(s)-filtered")
            ax.plot(result.t, tau[:, i], color=line.get_color(), lw=0.5, alpha=0.35)
    for i, ax in enumerate(axes):
        # Raw commands spike in the first instants; scale to the filtered signal.
        low, high = ax.get_ylim()
        values = np.concatenate([line.get_ydata() for line in ax.lines[0::2]])
        span = np.max(np.abs(values)) if len(values) else 1.0
        ax.set_ylim(max(low, -1.6 * span - 0.5), min(high, 1.6 * span + 0.5))
        ax.set_ylabel(TAU_LABELS[i] if frame == "body" else TAU_LABELS[i] + " (Earth)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    axes[-1].set_xlabel("t [s]  (thin: raw command)")
    return figure


def xy_path(results, title="xy phase portrait (Figure 5)"):
    """Plot the path in the plane against the reference."""
    figure, ax = plt.subplots(figsize=(6.5, 6.5))
    figure.suptitle(title)
    reference = results[0]
    ax.plot(reference.eta_d[:, 0], reference.eta_d[:, 1], "k", lw=2.2, alpha=0.35,
            label="desired")
    for k, result in enumerate(results):
        ax.plot(result.eta[:, 0], result.eta[:, 1], STYLES[k % 4], lw=1.1, label=result.label)
        ax.plot(result.eta[0, 0], result.eta[0, 1], "o", ms=4)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return figure


def _finish_panels(figure, axes, legends, time_labels):
    """
    Finish a grid of panels: a light grid on each, then legends and time-axis labels.

    Parameters
    ----------
    figure : matplotlib.figure.Figure
        Returned as it is.
    axes : ndarray of matplotlib.axes.Axes, shape (rows, columns)
        The panels.
    legends, time_labels : sequence of (row, column)
        The panels that get a legend, and those that get the ``t [s]`` label.

    """
    for ax in axes.flat:
        ax.grid(alpha=0.3)
    for row, column in legends:
        axes[row, column].legend(fontsize=7)
    for row, column in time_labels:
        axes[row, column].set_xlabel("t [s]")
    return figure


def comparison_response(results, title="O and L on the rest-to-rest manoeuvre (Figure 6)"):
    """Pose and Earth-frame velocity of each run against the reference, and I(t)."""
    figure, axes = plt.subplots(4, 2, figsize=(11, 9), sharex=True)
    figure.suptitle(title)
    reference = results[0]
    for i in range(3):
        axes[i, 0].plot(reference.t, reference.eta_d[:, i], "k", lw=2.2, alpha=0.35,
                        label="desired")
        axes[i, 1].plot(reference.t, reference.eta_d_dot[:, i], "k", lw=2.2, alpha=0.35,
                        label="desired")
        axes[i, 0].set_ylabel(POSE_LABELS[i])
        axes[i, 1].set_ylabel(["dx/dt [m/s]", "dy/dt [m/s]", r"$d\psi/dt$ [rad/s]"][i])
    for k, result in enumerate(results):
        eta_dot = result.e_dot + result.eta_d_dot
        for i in range(3):
            axes[i, 0].plot(result.t, result.eta[:, i], STYLES[k % 4], lw=1.1,
                            label=result.label)
            axes[i, 1].plot(result.t, eta_dot[:, i], STYLES[k % 4], lw=1.1, label=result.label)
        index = performance_index(result.t, result.e, result.e_dot)
        axes[3, 0].plot(result.t[1:], index[1:], STYLES[k % 4], label=result.label)
    axes[3, 0].set_ylabel("I(t)")
    axes[3, 0].set_yscale("log")
    axes[3, 1].axis("off")
    axes[2, 1].tick_params(labelbottom=True)
    return _finish_panels(figure, axes, legends=((0, 0), (3, 0)), time_labels=((3, 0), (2, 1)))


def comparison_errors(results, title="Errors and control actions of O and L (Figure 7)",
                      filter_time_constant=1.0):
    """Tracking errors (left) and G(s)-filtered commands (right) of each run."""
    figure, axes = plt.subplots(3, 2, figsize=(11, 7), sharex=True)
    figure.suptitle(title)
    for k, result in enumerate(results):
        filtered = filter_signal(result.t, result.tau, filter_time_constant)
        for i in range(3):
            axes[i, 0].plot(result.t, result.e[:, i], STYLES[k % 4], lw=1.1, label=result.label)
            axes[i, 1].plot(result.t, filtered[:, i], STYLES[k % 4], lw=1.1,
                            label=f"{result.label}, G(s)-filtered")
    for i in range(3):
        axes[i, 0].set_ylabel(ERROR_LABELS[i])
        axes[i, 1].set_ylabel(TAU_LABELS[i])
    return _finish_panels(figure, axes, legends=((0, 0), (0, 1)), time_labels=((2, 0), (2, 1)))


def internals(results, title="Adaptive gains, sliding surface and integrator"):
    """K_i, ||s|| and z over time for runs of controller O."""
    figure, axes = _columns(title, rows=3, height=2.4)
    for k, result in enumerate(results):
        style = STYLES[k % 4]
        for i in range(3):
            axes[0].plot(result.t, result.k_hat[:, i], style, lw=1.0,
                         label=f"{result.label} K{i}")
        axes[1].plot(result.t, np.linalg.norm(result.s, axis=1), style, lw=1.0,
                     label=result.label)
        for i in range(3):
            axes[2].plot(result.t, result.z[:, i], style, lw=1.0, label=f"{result.label} z{i + 1}")
    axes[0].set_ylabel(r"$\hat K_i$")
    axes[0].set_yscale("symlog", linthresh=1.0)
    axes[1].set_ylabel(r"$\|s\|$")
    axes[1].set_yscale("log")
    axes[2].set_ylabel("z")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6, ncol=3)
    axes[-1].set_xlabel("t [s]")
    return figure
