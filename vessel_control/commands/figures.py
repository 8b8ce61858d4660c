"""
Figures of closed-loop runs (matplotlib, no display needed).

Every function takes one or more :class:`~vessel_control.core.loop.sampled.SimulationResult`
(or any object with the same arrays) and returns a matplotlib Figure; ``save``
writes it as PNG. The figure numbers in the docstrings are the paper's.
"""

import matplotlib

matplotlib.use("Agg")
from matplotlib import ticker  # noqa: E402  (backend first)
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from vessel_control.core.filters import filter_signal  # noqa: E402
from vessel_control.core.metrics import performance_index, settling_times  # noqa: E402
from vessel_control.core.vessel.model import rotation, wrap_angle  # noqa: E402

__all__ = ["ERROR_LABELS", "POSE_LABELS", "STYLES", "TAU_LABELS", "ZOOM_BANDS",
           "comparison_errors", "comparison_response", "control", "errors", "internals", "pose",
           "save", "xy_path"]

POSE_LABELS = ("x [m]", "y [m]", r"$\psi$ [rad]")
ERROR_LABELS = (r"$e_x$ [m]", r"$e_y$ [m]", r"$e_\psi$ [rad]")
TAU_LABELS = ("X [N]", "Y [N]", "N [N m]")
STYLES = ("-", "--", ":", "-.")
#: How far (in bands) the zoomed error panels reach either side of zero.
ZOOM_BANDS = 4.0


def save(figure, path):
    """Write ``figure`` to ``path`` (PNG) and close it."""
    figure.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(figure)
    return path


def _columns(title, rows=3, sharex=True, height=2.1, columns=1, width=8):
    figure, axes = plt.subplots(rows, columns, figsize=(width, height * rows), sharex=sharex,
                                squeeze=False)
    figure.suptitle(title)
    return figure, axes[:, 0] if columns == 1 else axes


def _stopped_early(figure, results):
    """Say on the figure which runs ended before the time they were asked to run."""
    notes = []
    for result in results:
        wanted = (getattr(result, "info", None) or {}).get("requested_duration")
        if wanted is not None and len(result.t) and result.t[-1] < wanted - 1e-6:
            notes.append(f"{result.label or 'run'} stopped at {result.t[-1]:.2f} s "
                         f"of {wanted:g} s")
    if notes:
        figure.text(0.5, 0.005, "; ".join(notes), ha="center", va="bottom", color="firebrick",
                    fontsize=9, weight="bold")
    return figure


def _wrapped_yaw(values):
    """Yaw wrapped to (-pi, pi], broken (NaN) where it wraps so that no line crosses."""
    wrapped = np.asarray(wrap_angle(np.asarray(values, dtype=float)), dtype=float)
    out = wrapped.copy()
    jumps = np.nonzero(np.abs(np.diff(wrapped)) > np.pi)[0]
    return np.insert(out, jumps + 1, np.nan), jumps


def _yaw_times(t, jumps):
    return np.insert(np.asarray(t, dtype=float), jumps + 1, np.nan)


def pose(results, title="Desired and actual pose (Figure 2)", zoom=(0.0, 6.0)):
    """
    Plot actual and desired x, y, psi over time (left), and what tells the runs apart.

    psi is wrapped to (-pi, pi], so a run whose yaw is offset by a whole turn draws on
    top of the reference. With several runs the right column shows each run's difference
    from the first (they overlap on the left); with one, its first ``zoom`` seconds.
    """
    figure, axes = _columns(title, columns=2, width=12, sharex="col")
    reference = results[0]
    for i in range(3):
        ax = axes[i, 0]
        desired, times = reference.eta_d[:, i], reference.t
        if i == 2:
            desired, jumps = _wrapped_yaw(desired)
            times = _yaw_times(times, jumps)
        ax.plot(times, desired, "k", lw=2.2, alpha=0.35, label="desired")
        for k, result in enumerate(results):
            actual, times = result.eta[:, i], result.t
            if i == 2:
                actual, jumps = _wrapped_yaw(actual)
                times = _yaw_times(times, jumps)
            line, = ax.plot(times, actual, STYLES[k % 4], lw=1.1, label=result.label)
            if len(results) > 1 and k > 0:
                first = np.interp(result.t, reference.t, reference.eta[:, i])
                difference = result.eta[:, i] - first
                if i == 2:
                    difference = wrap_angle(difference)
                axes[i, 1].plot(result.t, difference, STYLES[k % 4], lw=1.1,
                                color=line.get_color(), label=result.label)
        ax.set_ylabel(POSE_LABELS[i])
        for column in axes[i]:
            column.grid(alpha=0.3)
    if len(results) > 1:
        axes[0, 1].set_title(f"difference from {reference.label or 'the first run'}",
                             fontsize=9)
        for i, name in enumerate((r"$\Delta x$ [m]", r"$\Delta y$ [m]", r"$\Delta\psi$ [rad]")):
            axes[i, 1].set_ylabel(name)
        axes[0, 1].legend(fontsize=7)
    else:
        window = (reference.t >= zoom[0]) & (reference.t <= zoom[1])
        for i in range(3):
            pair = np.concatenate([reference.eta[window, i], reference.eta_d[window, i]])
            axes[i, 1].plot(reference.t[window], reference.eta_d[window, i], "k", lw=2.2,
                            alpha=0.35)
            axes[i, 1].plot(reference.t[window], reference.eta[window, i], STYLES[0], lw=1.1)
            if len(pair):
                pad = 0.05 * (np.ptp(pair) or 1.0)
                axes[i, 1].set_ylim(pair.min() - pad, pair.max() + pad)
        axes[0, 1].set_title(f"first {zoom[1] - zoom[0]:g} s", fontsize=9)
    axes[0, 0].legend(fontsize=7, loc="best")
    axes[-1, 0].set_xlabel("t [s]")
    axes[-1, 1].set_xlabel("t [s]")
    return _stopped_early(figure, results)


def _band_and_settling(ax, result, i, band, color):
    """Mark the settling instant of one run's error ``i``: after it, |e| stays in the band."""
    settle = settling_times(result.t, result.e, band)[i]
    if np.isfinite(settle):
        ax.axvline(settle, color=color, lw=0.8, ls=":")
        ax.annotate(f"{settle:.2f} s", (settle, band), xytext=(3, 2),
                    textcoords="offset points", fontsize=7, color=color)


def errors(results, title="Tracking error (Figure 3)", band=0.05):
    """
    Plot e_T per DOF, whole (left) and zoomed to the band (right).

    The right column shows +-``ZOOM_BANDS`` x ``band`` around zero with the band shaded
    and each run's settling instant (after it the error stays within the band) marked.
    """
    figure, axes = _columns(title, columns=2, width=12, sharex="col")
    settle = [s for r in results for s in settling_times(r.t, r.e, band) if np.isfinite(s)]
    end = max(float(r.t[-1]) for r in results)
    axes[0, 1].set_xlim(0.0, min(end, max(10.0, 2.5 * max(settle, default=0.0))))
    for i in range(3):
        for k, result in enumerate(results):
            line, = axes[i, 0].plot(result.t, result.e[:, i], STYLES[k % 4], lw=1.1,
                                    label=result.label)
            axes[i, 1].plot(result.t, result.e[:, i], STYLES[k % 4], lw=1.1,
                            color=line.get_color())
            _band_and_settling(axes[i, 1], result, i, band, line.get_color())
        for ax in axes[i]:
            ax.axhspan(-band, band, color="g", alpha=0.15, lw=0)
            ax.grid(alpha=0.3)
        axes[i, 1].set_ylim(-ZOOM_BANDS * band, ZOOM_BANDS * band)
        axes[i, 0].set_ylabel(ERROR_LABELS[i])
    axes[0, 0].legend(fontsize=7)
    axes[0, 1].set_title(f"zoom: the band |e| < {band:g} (shaded) and settling instants",
                         fontsize=9)
    axes[-1, 0].set_xlabel("t [s]")
    axes[-1, 1].set_xlabel("t [s]")
    return _stopped_early(figure, results)


def control(results, title="Control action (Figure 4)", filter_time_constant=1.0, frame="body"):
    """
    Plot the command per axis through G(s) = 1/(Ts + 1), as the paper does, over the raw one.

    The axis is scaled to the filtered signal; where raw peaks leave it, the panel says how
    large they were. ``frame="earth"`` plots ``tau_n = R tau`` instead of the body command.
    """
    figure, axes = _columns(title)
    peaks = np.zeros(3)
    for k, result in enumerate(results):
        tau = np.asarray(result.tau)
        if frame == "earth":
            tau = np.array([rotation(p) @ u for p, u in zip(result.eta[:, 2], tau)])
        filtered = filter_signal(result.t, tau, filter_time_constant)
        if len(tau):
            peaks = np.maximum(peaks, np.max(np.abs(tau), axis=0))
        for i, ax in enumerate(axes):
            line, = ax.plot(result.t, filtered[:, i], STYLES[k % 4], lw=1.4, zorder=3,
                            label=f"{result.label}, G(s)-filtered")
            ax.plot(result.t, tau[:, i], STYLES[k % 4], color=line.get_color(), lw=0.6,
                    alpha=0.55, zorder=2, label=f"{result.label}, raw")
    unit = ("N", "N", "N m")
    for i, ax in enumerate(axes):
        # Raw commands spike in the first instants; scale to the filtered signal.
        filtered_lines = [line for line in ax.lines if line.get_label().endswith("filtered")]
        values = np.concatenate([line.get_ydata() for line in filtered_lines]) \
            if filtered_lines else np.zeros(1)
        span = 1.6 * float(np.max(np.abs(values))) + 0.5
        ax.set_ylim(-span, span)
        if peaks[i] > span:
            ax.text(0.995, 0.96, f"raw peaks up to {peaks[i]:.4g} {unit[i]} are clipped",
                    transform=ax.transAxes, ha="right", va="top", fontsize=7,
                    bbox={"facecolor": "white", "alpha": 0.8, "lw": 0})
        ax.set_ylabel(TAU_LABELS[i] if frame == "body" else TAU_LABELS[i] + " (Earth)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, ncol=2)
    axes[-1].set_xlabel("t [s]")
    return _stopped_early(figure, results)


def xy_path(results, title="Path in the plane (Figure 5)"):
    """Plot the path in the plane against the reference, each run's start marked."""
    figure, ax = plt.subplots(figsize=(6.5, 6.5))
    figure.suptitle(title)
    reference = results[0]
    ax.plot(reference.eta_d[:, 0], reference.eta_d[:, 1], "k", lw=2.2, alpha=0.35,
            label="desired")
    for k, result in enumerate(results):
        line, = ax.plot(result.eta[:, 0], result.eta[:, 1], STYLES[k % 4], lw=1.1,
                        label=result.label)
        ax.plot(result.eta[0, 0], result.eta[0, 1], "o", ms=5, color=line.get_color(),
                label=f"start ({result.label})" if len(results) > 1 else "start")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return _stopped_early(figure, results)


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
    _finish_panels(figure, axes, legends=((0, 0), (3, 0)), time_labels=((3, 0), (2, 1)))
    return _stopped_early(figure, results)


def comparison_errors(results, title="Errors and control actions of O and L (Figure 7)",
                      filter_time_constant=1.0, band=0.05):
    """Plot tracking errors with the +-``band`` (left) and G(s)-filtered commands (right)."""
    figure, axes = plt.subplots(3, 2, figsize=(11, 7), sharex=True)
    figure.suptitle(title)
    for k, result in enumerate(results):
        filtered = filter_signal(result.t, result.tau, filter_time_constant)
        for i in range(3):
            axes[i, 0].plot(result.t, result.e[:, i], STYLES[k % 4], lw=1.1, label=result.label)
            axes[i, 1].plot(result.t, filtered[:, i], STYLES[k % 4], lw=1.1,
                            label=f"{result.label}, G(s)-filtered")
    for i in range(3):
        axes[i, 0].axhspan(-band, band, color="g", alpha=0.15, lw=0)
        axes[i, 0].set_ylabel(ERROR_LABELS[i])
        axes[i, 1].set_ylabel(TAU_LABELS[i])
    _finish_panels(figure, axes, legends=((0, 0), (0, 1)), time_labels=((2, 0), (2, 1)))
    return _stopped_early(figure, results)


def internals(results, title="Adaptive gains, sliding surface and integrator"):
    """
    Plot K_i, ||s|| and z over time for runs of controller O.

    K_i > 0 on a log axis (K_i(0) = 0.1 reads as 0.1, not as zero); ``s = e_dot + Lambda e``
    mixes m/s (x, y) and rad/s (psi) and ``z`` its integral m and rad, as the law does.
    The legends stand beside the panels.
    """
    figure, axes = _columns(title, rows=3, height=2.4, width=9.5)
    for k, result in enumerate(results):
        style = STYLES[k % 4]
        prefix = f"{result.label} " if len(results) > 1 else ""
        for i in range(3):
            axes[0].plot(result.t, result.k_hat[:, i], style, lw=1.0,
                         label=rf"{prefix}$\hat K_{i}$")
        axes[1].plot(result.t, np.linalg.norm(result.s, axis=1), style, lw=1.0,
                     label=result.label or "||s||")
        for i, name in enumerate(("x", "y", r"\psi")):
            axes[2].plot(result.t, result.z[:, i], style, lw=1.0, label=rf"{prefix}$z_{name}$")
    axes[0].set_ylabel(r"$\hat K_i$")
    axes[0].set_yscale("log")
    plain = ticker.FuncFormatter(lambda value, _: f"{value:g}")
    axes[0].yaxis.set_major_formatter(plain)
    axes[0].yaxis.set_minor_formatter(plain)
    axes[1].set_ylabel(r"$\|s\|$ [m/s, rad/s]")
    axes[1].set_yscale("log")
    axes[2].set_ylabel("z [m, rad]")
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    axes[-1].set_xlabel("t [s]")
    return _stopped_early(figure, results)
