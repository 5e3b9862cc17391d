"""Interval estimates: known values and coverage by simulation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from picker_core.stats import (
    bootstrap_mean,
    bootstrap_paired_mean,
    bootstrap_ratio,
    independent_difference,
    paired_difference,
    wilson,
)


def test_wilson_known_values() -> None:
    # Closed-form values of the Wilson interval at z = 1.96.
    assert wilson(0, 10).as_list() == pytest.approx([0.0, 0.2775], abs=1e-4)
    assert wilson(10, 10).as_list() == pytest.approx([0.7225, 1.0], abs=1e-4)
    assert wilson(5, 10).as_list() == pytest.approx([0.2366, 0.7634], abs=1e-4)
    assert math.isnan(wilson(0, 0).value)
    with pytest.raises(ValueError, match="k <= n"):
        wilson(3, 2)


@pytest.mark.parametrize("p", [0.5, 0.9, 0.97])
def test_wilson_covers_the_true_rate(p: float) -> None:
    rng = np.random.default_rng(1)
    n, trials = 50, 2000
    ks = rng.binomial(n, p, size=trials)
    covered = np.mean([wilson(int(k), n).low <= p <= wilson(int(k), n).high for k in ks])
    assert 0.92 <= covered <= 0.995


def test_paired_difference_covers_the_true_difference() -> None:
    rng = np.random.default_rng(2)
    n, trials = 60, 1500
    # Correlated outcomes: B succeeds on most fruit A picks, A is 0.05 better.
    p_both, p_a_only, p_b_only = 0.82, 0.08, 0.03
    true_d = p_a_only - p_b_only
    covered = 0
    for _ in range(trials):
        cells = rng.multinomial(n, [p_both, p_a_only, p_b_only, 1 - p_both - p_a_only - p_b_only])
        pairs = ([(True, True)] * cells[0] + [(True, False)] * cells[1] + [(False, True)] * cells[2]
                 + [(False, False)] * cells[3])
        iv = paired_difference(pairs)
        covered += iv.low <= true_d <= iv.high
    assert 0.92 <= covered / trials <= 0.99


def test_paired_difference_of_identical_outcomes_is_zero_and_bounded() -> None:
    pairs = [(True, True)] * 40 + [(False, False)] * 3
    iv = paired_difference(pairs)
    assert iv.value == 0.0 and iv.low < 0.0 < iv.high and -1.0 <= iv.low and iv.high <= 1.0
    one_sided = paired_difference([(True, False)] * 10)
    assert one_sided.value == 1.0 and one_sided.high == 1.0 and one_sided.low > 0.5


def test_bootstrap_mean_is_seeded_and_covers() -> None:
    x = [7.1, 7.9, 8.3, 7.6, 7.7]
    assert bootstrap_mean(x, seed=3) == bootstrap_mean(x, seed=3)
    rng = np.random.default_rng(4)
    covered = 0
    trials = 300
    for t in range(trials):
        iv = bootstrap_mean(rng.normal(8.0, 0.5, size=20).tolist(), resamples=1000, seed=t)
        covered += iv.low <= 8.0 <= iv.high
    assert 0.88 <= covered / trials <= 0.99
    one = bootstrap_mean([5.0])
    assert one.low == one.high == 5.0


def test_bootstrap_paired_mean_sign_and_length_check() -> None:
    a = [8.0, 7.5, 8.2, 7.9]
    b = [7.0, 6.8, 7.1, 7.2]
    iv = bootstrap_paired_mean(a, b)
    assert iv.value == pytest.approx(0.875) and iv.low > 0
    with pytest.raises(ValueError, match="against"):
        bootstrap_paired_mean(a, b[:2])


def test_independent_difference_known_value_and_coverage() -> None:
    # Newcombe 1998 (Stat. Med. 17:873) Table II example (a): 56/70 - 48/80, method 10: 0.0524 to 0.3339.
    iv = independent_difference(56, 70, 48, 80)
    assert iv.value == pytest.approx(0.2) and iv.as_list() == pytest.approx([0.0524, 0.3339], abs=1e-3)
    rng = np.random.default_rng(5)
    p1, p2, n1, n2, trials = 0.95, 0.85, 60, 55, 1500
    covered = 0
    for _ in range(trials):
        d = independent_difference(int(rng.binomial(n1, p1)), n1, int(rng.binomial(n2, p2)), n2)
        covered += d.low <= p1 - p2 <= d.high
    assert 0.92 <= covered / trials <= 0.99
    assert math.isnan(independent_difference(1, 2, 0, 0).value)


def test_bootstrap_ratio_is_the_pooled_rate_and_widens_with_cluster_spread() -> None:
    same = bootstrap_ratio([18, 18, 18, 18, 18], [20, 20, 20, 20, 20], seed=1)
    assert same.value == pytest.approx(0.9) and same.low == same.high == pytest.approx(0.9)
    spread = bootstrap_ratio([20, 20, 10, 20, 20], [20, 20, 20, 20, 20], seed=1)
    assert spread.value == pytest.approx(0.9) and spread.low < 0.85 and spread.high == pytest.approx(1.0)
    assert bootstrap_ratio([3], [4]).as_list() == [0.75, 0.75]
    with pytest.raises(ValueError, match="k_i <= n_i"):
        bootstrap_ratio([5], [4])
