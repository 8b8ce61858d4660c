"""What a sweep's table says: success rate, median and p95 per law and factor level."""

import json
import math

import numpy as np

from vessel_control.core.metrics import format_number, json_ready

__all__ = ["SUMMARY_METRICS", "factor_bins", "path_counts", "summarize", "summary_json",
           "summary_markdown"]

#: The metrics summarised (median and p95 over the trials that ran to the end).
SUMMARY_METRICS = ("I_end", "tail_rms_position", "tail_rms_psi", "settle_x", "settle_y",
                   "settle_psi", "effort", "max_tau_X", "max_tau_Y", "max_tau_N", "chatter_X")
MAX_LEVELS = 8


def _finite(values):
    return np.array([v for v in values if v is not None and math.isfinite(v)], dtype=float)


def factor_bins(values, count=5):
    """
    Levels of a factor column: its values when few, else ``count`` quantile bins.

    Returns ``(labels, index)``: a label per level and each row's level (or -1).
    """
    distinct = sorted({v for v in values if v is not None})
    if len(distinct) <= MAX_LEVELS:
        lookup = {v: i for i, v in enumerate(distinct)}
        return [_label(v) for v in distinct], [lookup.get(v, -1) for v in values]
    numbers = np.array(values, dtype=float)
    edges = np.unique(np.quantile(numbers, np.linspace(0.0, 1.0, count + 1)))
    index = np.clip(np.searchsorted(edges, numbers, side="right") - 1, 0, len(edges) - 2)
    labels = [f"{edges[i]:.3g}-{edges[i + 1]:.3g}" for i in range(len(edges) - 1)]
    return labels, index.tolist()


def _label(value):
    return f"{value:g}" if isinstance(value, (int, float)) else str(value)


def _stats(rows):
    ok = [r for r in rows if r["status"] == "ok"]
    out = {"trials": len(rows), "success_rate": (sum(bool(r["success"]) for r in rows)
                                                 / len(rows)) if rows else math.nan,
           "diverged": sum(r["status"] == "diverged" for r in rows),
           "failed": sum(r["status"] == "failed" for r in rows)}
    for name in SUMMARY_METRICS:
        values = _finite([r.get(name) for r in ok])
        out[name] = {"median": float(np.median(values)) if len(values) else math.nan,
                     "p95": float(np.percentile(values, 95)) if len(values) else math.nan}
    return out


def summarize(rows, factor_names):
    """Per law (and base): overall, and per level of each factor. A JSON-ready dict."""
    out = {}
    for law in sorted({r["law"] for r in rows}):
        for base in sorted({r["base"] for r in rows}):
            subset = [r for r in rows if r["law"] == law and r["base"] == base]
            if not subset:
                continue
            entry = {"all": _stats(subset), "factors": {}}
            for name in factor_names:
                column = [r.get(f"f_{name}") for r in subset]
                labels, index = factor_bins(column)
                entry["factors"][name] = {
                    label: _stats([r for r, i in zip(subset, index) if i == k])
                    for k, label in enumerate(labels)}
            out[f"{law}/{base}"] = entry
    return out


def path_counts(rows):
    """
    Return how many trials took each path: ``{"batch": n, "scalar: <why>": m, ...}``.

    Rows stored before the batched core have no path: they count as "scalar".
    """
    counts = {}
    for row in rows:
        path = row.get("path") or "scalar"
        counts[path] = counts.get(path, 0) + 1
    return dict(sorted(counts.items(), key=lambda item: (item[0] != "batch", item[0])))


def _paths_sentence(rows):
    counts = path_counts(rows)
    parts = [f"{n} on the batched core" if path == "batch" else
             f"{n} on the scalar loop" + ("" if path == "scalar" else
                                          f" ({path.split(': ', 1)[-1]})")
             for path, n in counts.items()]
    return "Paths: " + "; ".join(parts) + " (the `path` column of trials.parquet)."


def summary_json(summary):
    """Return the summary as JSON text (nan as null, inf as "inf")."""
    return json.dumps(json_ready(summary), indent=2)


def summary_markdown(spec, summary, run):
    """Markdown tables of the summary: one for the whole sweep, one per factor."""
    lines = [f"# Sweep `{spec.name}`", ""]
    if spec.description:
        lines += [spec.description.strip(), ""]
    lines += [f"{len(run['rows'])} trials ({run['ran']} run now, {run['skipped']} reused), "
              f"{spec.duration:g} s each; success = ran to the end with a position RMS "
              f"<= {spec.success['position_rms']:g} m and a yaw RMS <= "
              f"{spec.success['yaw_rms']:g} rad over the last "
              f"{100 * spec.success['tail']:g} % of the run.", "",
              _paths_sentence(run["rows"]), ""]
    head = ("| law / base | trials | success | diverged | failed | I_end median | I_end p95 "
            "| tail RMS pos median [m] | max abs X median [N] |")
    lines += ["## All trials", "", head, "|" + "---|" * 9]
    for name, entry in summary.items():
        s = entry["all"]
        lines.append(f"| {name} | {s['trials']} | {100 * s['success_rate']:.0f} % | "
                     f"{s['diverged']} | {s['failed']} | {format_number(s['I_end']['median'])} "
                     f"| {format_number(s['I_end']['p95'])} | "
                     f"{format_number(s['tail_rms_position']['median'])} | "
                     f"{format_number(s['max_tau_X']['median'])} |")
    factors = list(next(iter(summary.values()))["factors"]) if summary else []
    for factor in factors:
        keys = list(summary)
        lines += ["", f"## Success rate by `{factor}`", "",
                  "| " + factor + " | " + " | ".join(keys) + " |", "|" + "---|" * (len(keys) + 1)]
        levels = list(summary[keys[0]]["factors"][factor])
        for level in levels:
            cells = []
            for key in keys:
                s = summary[key]["factors"][factor].get(level)
                median = format_number(s["I_end"]["median"]) if s else "-"
                cells.append("-" if not s or not s["trials"] else
                             f"{100 * s['success_rate']:.0f} % (I {median})")
            lines.append(f"| {level} | " + " | ".join(cells) + " |")
    lines += ["", "Cells: success rate (median I at the end over the trials that ran to the "
              "end). Sampled factors are binned by quantiles."]
    return "\n".join(lines) + "\n"
