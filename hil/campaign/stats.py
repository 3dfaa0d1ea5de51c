"""The campaign's statistics: Wilson intervals, percentiles, the paired test.

Wilson's score interval for a binomial proportion (x successes in n trials, z the normal
quantile, 1.959964 for 95 %):

    p = x / n
    centre = (p + z^2 / (2 n)) / (1 + z^2 / n)
    half   = z / (1 + z^2 / n) * sqrt(p (1 - p) / n + z^2 / (4 n^2))
    [centre - half, centre + half]

(x = 0 gives the upper bound z^2 / (n + z^2): 0.01264 for n = 300.)
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["Z95", "wilson", "percentiles", "paired_test"]

Z95 = 1.959963984540054      # the standard normal's 97.5 % quantile


def wilson(x: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson's 95 % score interval of x successes in n trials; (nan, nan) for n = 0."""
    if n <= 0:
        return (math.nan, math.nan)
    if not 0 <= x <= n:
        raise ValueError(f"need 0 <= x <= n, got x={x}, n={n}")
    p = x / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n))
    lo = 0.0 if x == 0 else max(0.0, centre - half)
    hi = 1.0 if x == n else min(1.0, centre + half)
    return (lo, hi)


def percentiles(values, qs=(5, 50, 95)) -> list[float]:
    """Linear-interpolated percentiles (numpy's default) of the finite values; nan if none."""
    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    if v.size == 0:
        return [math.nan] * len(qs)
    return [float(q) for q in np.percentile(v, qs)]


def paired_test(a, b) -> dict:
    """Paired comparison of a (e.g. timing) against b (immediate) over the same seeds, pairs
    with a missing value dropped: means, the mean relative reduction 1 - mean(a) / mean(b),
    the mean and median of the differences a - b, and Wilcoxon's signed-rank test (two-sided,
    scipy; p is nan and ``note`` says why when every difference is zero or there are no pairs)."""
    pairs = [(x, y) for x, y in zip(a, b) if x is not None and y is not None
             and math.isfinite(x) and math.isfinite(y)]
    out = {"n": len(pairs), "mean_a": math.nan, "mean_b": math.nan, "mean_diff": math.nan,
           "median_diff": math.nan, "rel_reduction": math.nan, "wilcoxon_stat": math.nan, "p": math.nan,
           "note": ""}
    if not pairs:
        out["note"] = "no pairs"
        return out
    x = np.array([p[0] for p in pairs])
    y = np.array([p[1] for p in pairs])
    d = x - y
    out.update(mean_a=float(x.mean()), mean_b=float(y.mean()), mean_diff=float(d.mean()),
               median_diff=float(np.median(d)))
    if y.mean() != 0:
        out["rel_reduction"] = float(1.0 - x.mean() / y.mean())
    if np.all(d == 0):
        out["note"] = "every difference is zero"
        return out
    from scipy.stats import wilcoxon
    res = wilcoxon(x, y)
    out["wilcoxon_stat"] = float(res.statistic)
    out["p"] = float(res.pvalue)
    return out
