"""Interval estimates for pooled harvest figures: binomial rates, paired differences, means.

A harvest batch is a handful of seeded runs, so every rate is reported with its 95 % interval:
- `wilson(k, n)`: Wilson score interval of a proportion (good coverage at small n and near 0 or 1, where
  the normal interval collapses to a point);
- `paired_difference(pairs)`: the difference of two success rates on the same fruit (the same seeds give
  the same world, so each ripe fruit is a paired binary outcome), Newcombe's method 10 (hybrid score
  interval with the phi correlation correction; Newcombe 1998, Stat. Med. 17:2635);
- `independent_difference(k1, n1, k2, n2)`: the difference of two rates on different fruit (e.g. worlds
  whose fruit differ), Newcombe's hybrid score interval for independent proportions (Newcombe 1998, Stat.
  Med. 17:873, method 10);
- `bootstrap_mean(values)`, `bootstrap_paired_mean(a, b)`: percentile bootstrap of a mean, or of the mean
  of paired differences (cycle times per seed), with a seeded generator so the same data give the same
  interval;
- `bootstrap_ratio(ks, ns)`: a pooled rate sum(k) / sum(n) with a percentile bootstrap over the clusters
  (seeds): the interval that also holds when fruit of one run share its fate (a poor calibration draw, a
  hard plant), which the Wilson interval of the pooled fruit assumes away.
Pure (numpy only); every function is checked by a coverage simulation in tests/unit/test_stats.py.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

Z95 = 1.959963984540054


@dataclass(frozen=True)
class Interval:
    """A point estimate with its (low, high) interval; `n` is the number of samples behind it."""

    value: float
    low: float
    high: float
    n: int

    def as_list(self) -> list[float]:
        return [self.low, self.high]


def wilson(k: int, n: int, z: float = Z95) -> Interval:
    """Wilson score interval of k successes in n trials; n = 0 gives NaN (no information)."""
    if n < 0 or k < 0 or k > n:
        raise ValueError(f"wilson: need 0 <= k <= n, got k={k}, n={n}")
    if n == 0:
        return Interval(math.nan, math.nan, math.nan, 0)
    p = k / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n))
    # k = 0 and k = n: the bound on the observed side is exactly the observed rate.
    low = 0.0 if k == 0 else max(0.0, centre - half)
    high = 1.0 if k == n else min(1.0, centre + half)
    return Interval(p, low, high, n)


def paired_difference(pairs: Sequence[tuple[bool, bool]], z: float = Z95) -> Interval:
    """Rate(A) - rate(B) over paired binary outcomes (a_i, b_i), Newcombe's method 10 interval."""
    n = len(pairs)
    if n == 0:
        return Interval(math.nan, math.nan, math.nan, 0)
    both = sum(1 for a, b in pairs if a and b)
    only_a = sum(1 for a, b in pairs if a and not b)
    only_b = sum(1 for a, b in pairs if b and not a)
    neither = n - both - only_a - only_b
    p1 = (both + only_a) / n
    p2 = (both + only_b) / n
    w1 = wilson(both + only_a, n, z)
    w2 = wilson(both + only_b, n, z)
    margins = (both + only_a) * (only_b + neither) * (both + only_b) * (only_a + neither)
    phi = 0.0 if margins == 0 else (both * neither - only_a * only_b) / math.sqrt(margins)
    d = p1 - p2
    dl = math.sqrt(max(0.0, (p1 - w1.low) ** 2 - 2 * phi * (p1 - w1.low) * (w2.high - p2) + (w2.high - p2) ** 2))
    du = math.sqrt(max(0.0, (w1.high - p1) ** 2 - 2 * phi * (w1.high - p1) * (p2 - w2.low) + (p2 - w2.low) ** 2))
    return Interval(d, max(-1.0, d - dl), min(1.0, d + du), n)


def independent_difference(k1: int, n1: int, k2: int, n2: int, z: float = Z95) -> Interval:
    """k1/n1 - k2/n2 of independent samples, Newcombe's hybrid score interval (method 10)."""
    if n1 == 0 or n2 == 0:
        return Interval(math.nan, math.nan, math.nan, 0)
    w1, w2 = wilson(k1, n1, z), wilson(k2, n2, z)
    p1, p2 = k1 / n1, k2 / n2
    d = p1 - p2
    lo = d - math.sqrt((p1 - w1.low) ** 2 + (w2.high - p2) ** 2)
    hi = d + math.sqrt((w1.high - p1) ** 2 + (p2 - w2.low) ** 2)
    return Interval(d, max(-1.0, lo), min(1.0, hi), n1 + n2)


def _percentile_interval(samples: np.ndarray, value: float, n: int, level: float) -> Interval:
    a = (1.0 - level) / 2.0
    lo, hi = np.quantile(samples, [a, 1.0 - a])
    return Interval(value, float(lo), float(hi), n)


def bootstrap_mean(values: Sequence[float], *, level: float = 0.95, resamples: int = 4000,
                   seed: int = 0) -> Interval:
    """Mean of `values` with a percentile bootstrap interval (one value: a zero-width interval)."""
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    n = x.size
    if n == 0:
        return Interval(math.nan, math.nan, math.nan, 0)
    mean = float(x.mean())
    if n == 1:
        return Interval(mean, mean, mean, 1)
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, n, size=(resamples, n))
    return _percentile_interval(x[idx].mean(axis=1), mean, n, level)


def bootstrap_paired_mean(a: Sequence[float], b: Sequence[float], *, level: float = 0.95,
                          resamples: int = 4000, seed: int = 0) -> Interval:
    """Mean of a_i - b_i over pairs where both are finite, with a percentile bootstrap interval."""
    if len(a) != len(b):
        raise ValueError(f"bootstrap_paired_mean: {len(a)} values against {len(b)}")
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    return bootstrap_mean(d.tolist(), level=level, resamples=resamples, seed=seed)


def bootstrap_ratio(ks: Sequence[int], ns: Sequence[int], *, level: float = 0.95, resamples: int = 4000,
                    seed: int = 0) -> Interval:
    """sum(ks) / sum(ns) over clusters (k_i of n_i each) with a percentile bootstrap over the clusters;
    one cluster gives a zero-width interval, no fruit NaN. `n` of the result is the number of clusters."""
    if len(ks) != len(ns):
        raise ValueError(f"bootstrap_ratio: {len(ks)} counts against {len(ns)} totals")
    k = np.asarray(ks, dtype=float)
    n = np.asarray(ns, dtype=float)
    if np.any(k < 0) or np.any(k > n):
        raise ValueError("bootstrap_ratio: need 0 <= k_i <= n_i")
    total = float(n.sum())
    if total == 0:
        return Interval(math.nan, math.nan, math.nan, len(ks))
    value = float(k.sum()) / total
    if len(ks) == 1:
        return Interval(value, value, value, 1)
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, len(ks), size=(resamples, len(ks)))
    den = n[idx].sum(axis=1)
    ok = den > 0
    ratios = k[idx].sum(axis=1)[ok] / den[ok]
    return _percentile_interval(ratios, value, len(ks), level)
