"""Figures of a sweep (matplotlib, Agg): heat maps, the stability boundary, O against L."""

import math
import os

import numpy as np

from vessel_control.core.laws.base import LAW_SYMBOLS
from vessel_control.study.summary import factor_bins

__all__ = ["boundary_figure", "distribution_figure", "heatmap_figure", "write_figures"]


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _grid(rows, fx, fy, value):
    """Bins of two factors and ``value(rows in a cell)`` on them."""
    lx, ix = factor_bins([r.get(f"f_{fx}") for r in rows], 6)
    ly, iy = factor_bins([r.get(f"f_{fy}") for r in rows], 6)
    grid = np.full((len(ly), len(lx)), math.nan)
    for j in range(len(ly)):
        for i in range(len(lx)):
            cell = [r for r, a, b in zip(rows, ix, iy) if a == i and b == j]
            if cell:
                grid[j, i] = value(cell)
    return lx, ly, grid


def _success(cell):
    return sum(bool(r["success"]) for r in cell) / len(cell)


def _median_log_index(cell):
    values = [r["I_end"] for r in cell if r["status"] == "ok" and r["I_end"] is not None
              and math.isfinite(r["I_end"]) and r["I_end"] > 0]
    return math.log10(float(np.median(values))) if values else math.nan


def heatmap_figure(rows, fx, fy):
    """Success rate and median log10 I over two factors, one column per law and base."""
    plt = _pyplot()
    groups = sorted({(r["law"], r["base"]) for r in rows})
    fig, axes = plt.subplots(2, len(groups), figsize=(4.2 * len(groups), 7.2), squeeze=False)
    for col, (law, base) in enumerate(groups):
        subset = [r for r in rows if r["law"] == law and r["base"] == base]
        for row_i, (value, title, cmap, limits) in enumerate((
                (_success, "success rate", "RdYlGn", (0.0, 1.0)),
                (_median_log_index, "median log10 I(end)", "viridis", (None, None)))):
            lx, ly, grid = _grid(subset, fx, fy, value)
            ax = axes[row_i, col]
            image = ax.imshow(grid, origin="lower", cmap=cmap, vmin=limits[0], vmax=limits[1],
                              aspect="auto")
            ax.set_xticks(range(len(lx)), lx, rotation=45, ha="right", fontsize=7)
            ax.set_yticks(range(len(ly)), ly, fontsize=7)
            ax.set_xlabel(fx)
            ax.set_ylabel(fy)
            ax.set_title(f"{LAW_SYMBOLS.get(law, law)} {base}: {title}", fontsize=9)
            for (j, i), v in np.ndenumerate(grid):
                if math.isfinite(v):
                    ax.text(i, j, f"{v:.2g}", ha="center", va="center", fontsize=6)
            fig.colorbar(image, ax=ax, fraction=0.046)
    fig.tight_layout()
    return fig


def boundary_figure(rows, fx, fy):
    """
    Each trial over two factors: tracked, ran but did not track, diverged or failed.

    For controller O the trials the discrete law's bound ``m_i < 2 J_i`` predicts unstable
    (``bound_ratio >= 2``) are ringed.
    """
    plt = _pyplot()
    groups = sorted({(r["law"], r["base"]) for r in rows})
    fig, axes = plt.subplots(1, len(groups), figsize=(4.5 * len(groups), 4.2), squeeze=False)
    styles = (("tracked", "tab:green", lambda r: r["success"]),
              ("ran, did not track", "tab:orange", lambda r: r["status"] == "ok"
               and not r["success"]),
              ("diverged", "tab:red", lambda r: r["status"] == "diverged"),
              ("failed", "black", lambda r: r["status"] == "failed"))
    for ax, (law, base) in zip(axes[0], groups):
        subset = [r for r in rows if r["law"] == law and r["base"] == base]
        rng = np.random.default_rng(0)           # jitter only, to show repeated levels
        jitter = {f: _jitter_scale([r.get(f"f_{f}") for r in subset]) for f in (fx, fy)}
        for label, colour, test in styles:
            pts = [r for r in subset if test(r)]
            if pts:
                x = np.array([r[f"f_{fx}"] for r in pts], float)
                y = np.array([r[f"f_{fy}"] for r in pts], float)
                x = x + rng.uniform(-1, 1, len(x)) * jitter[fx]
                y = y + rng.uniform(-1, 1, len(y)) * jitter[fy]
                ax.scatter(x, y, s=14, c=colour, label=label, alpha=0.8)
        if law == "adaptive":
            predicted = [r for r in subset if r.get("bound_ratio") is not None
                         and math.isfinite(r["bound_ratio"]) and r["bound_ratio"] >= 2.0]
            if predicted:
                ax.scatter([r[f"f_{fx}"] for r in predicted], [r[f"f_{fy}"] for r in predicted],
                           s=60, facecolors="none", edgecolors="k", linewidths=0.7,
                           label="predicted unstable (m_i >= 2 J_i)")
        ax.set_xlabel(fx)
        ax.set_ylabel(fy)
        ax.set_title(f"{LAW_SYMBOLS.get(law, law)} {base}", fontsize=9)
        ax.legend(fontsize=6, loc="best")
    fig.tight_layout()
    return fig


def _jitter_scale(values):
    distinct = sorted({v for v in values if v is not None})
    if len(distinct) < 2 or len(distinct) > 8:
        return 0.0
    return 0.08 * min(np.diff(distinct))


def distribution_figure(rows):
    """O against L: the distribution of I(end) and the paired comparison, per base."""
    plt = _pyplot()
    bases = sorted({r["base"] for r in rows})
    fig, axes = plt.subplots(2, len(bases), figsize=(4.8 * len(bases), 8.0), squeeze=False)
    for col, base in enumerate(bases):
        ax = axes[0, col]
        for law in sorted({r["law"] for r in rows}):
            values = np.sort([r["I_end"] for r in rows if r["base"] == base and r["law"] == law
                              and r["status"] == "ok" and r["I_end"] and r["I_end"] > 0])
            total = sum(1 for r in rows if r["base"] == base and r["law"] == law)
            if len(values):
                ax.step(values, np.arange(1, len(values) + 1) / total, where="post",
                        label=f"{LAW_SYMBOLS.get(law, law)} ({len(values)}/{total} ran)")
        ax.set_xscale("log")
        ax.set_xlabel("I(end)")
        ax.set_ylabel("fraction of trials")
        ax.set_title(f"{base}: distribution of I (diverged trials never reach 1)", fontsize=9)
        ax.legend(fontsize=7)
        ax = axes[1, col]
        by_scenario = {}
        for r in rows:
            if r["base"] == base:
                by_scenario.setdefault(r["scenario"], {})[r["law"]] = r
        pairs = [(p["adaptive"], p["linearizing"]) for p in by_scenario.values()
                 if "adaptive" in p and "linearizing" in p]
        cap = 1e6

        def value(r):
            return r["I_end"] if r["status"] == "ok" and r["I_end"] else cap
        if pairs:
            o = np.array([value(a) for a, _ in pairs])
            lin = np.array([value(b) for _, b in pairs])
            ax.scatter(lin, o, s=10, alpha=0.7)
            low = max(1e-4, min(o.min(), lin.min()))
            ax.plot([low, cap], [low, cap], "k--", lw=0.8)
            ax.set_xscale("log")
            ax.set_yscale("log")
            wins = int(np.sum(o < lin))
            ax.set_title(f"{base}: same scenario, I_O < I_L in {wins}/{len(pairs)}",
                         fontsize=9)
        ax.set_xlabel(f"I(end) of L (diverged at {cap:g})")
        ax.set_ylabel(f"I(end) of O (diverged at {cap:g})")
    fig.tight_layout()
    return fig


def write_figures(spec, rows, out):
    """Draw the spec's figures into ``out``; return their paths."""
    plt = _pyplot()
    varied = [name for name in spec.factors
              if len({r.get(f"f_{name}") for r in rows}) > 1]
    heatmaps = spec.figures["heatmaps"] or ([varied[:2]] if len(varied) >= 2 else [])
    boundary = spec.figures["boundary"] or (varied[:2] if len(varied) >= 2 else None)
    paths = []
    for fx, fy in heatmaps:
        paths.append(_save(plt, heatmap_figure(rows, fx, fy),
                           os.path.join(out, f"heatmap_{fx}_{fy}.png")))
    if boundary:
        paths.append(_save(plt, boundary_figure(rows, *boundary),
                           os.path.join(out, f"boundary_{boundary[0]}_{boundary[1]}.png")))
    if len({r["law"] for r in rows}) > 1:
        paths.append(_save(plt, distribution_figure(rows), os.path.join(out, "o_vs_l.png")))
    return paths


def _save(plt, fig, path):
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
