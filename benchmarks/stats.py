"""The one percentile helper of the benchmarks, and the summaries built on it."""

import math

__all__ = ["percentile", "summary"]


def percentile(values, q):
    """
    Return the nearest-rank percentile ``q`` of ``values``.

    Parameters
    ----------
    values : iterable of float
        The samples, in any order.
    q : float
        The percentile, 0 to 100.

    Returns
    -------
    float or None
        The smallest sample with at least ``q`` % of the samples at or below it (numpy's
        ``percentile(..., method="inverted_cdf")``), or None where there are no samples.

    """
    ordered = sorted(values)
    if not ordered:
        return None
    return ordered[min(len(ordered) - 1, max(0, int(math.ceil(q / 100 * len(ordered))) - 1))]


def summary(values):
    """
    Return the p50, p99, maximum and count of ``values`` (None for the figures of none).

    Parameters
    ----------
    values : sequence of float
        The samples.

    Returns
    -------
    dict
        ``{"p50", "p99", "max", "n"}``.

    """
    return {"p50": percentile(values, 50), "p99": percentile(values, 99),
            "max": max(values) if values else None, "n": len(values)}
