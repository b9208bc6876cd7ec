"""The intervals that compare two ensembles: Newcombe's share difference, Welch's mean
difference."""

from __future__ import annotations

import numpy as np
import pytest

from simulate.runs.analysis import mean_difference_interval, share_difference_interval


@pytest.mark.parametrize(
    ("k1", "n1", "k2", "n2", "low", "high"),
    # Newcombe, Stat. Med. 17, 873 (1998), Table II, method 10 (printed to 4 decimals)
    [
        (56, 70, 48, 80, 0.0524, 0.3339),
        (9, 10, 3, 10, 0.1705, 0.8090),
        (5, 56, 0, 29, -0.0381, 0.1926),
    ],  # fmt: skip
)
def test_share_difference_matches_newcombes_table(k1, n1, k2, n2, low, high):
    d, lo, hi = share_difference_interval(k1, n1, k2, n2)
    assert d == pytest.approx(k1 / n1 - k2 / n2)
    assert (lo, hi) == pytest.approx((low, high), abs=6e-5)


def test_share_difference_is_antisymmetric_and_bounded():
    for k1, n1, k2, n2 in ((0, 10, 0, 20), (10, 10, 0, 10), (3, 40, 17, 25)):
        d, lo, hi = share_difference_interval(k1, n1, k2, n2)
        e, lo2, hi2 = share_difference_interval(k2, n2, k1, n1)
        assert (e, lo2, hi2) == pytest.approx((-d, -hi, -lo), abs=1e-12)
        assert -1 <= lo <= d <= hi <= 1
    # all-or-nothing shares: the interval does not collapse onto the difference
    d, lo, hi = share_difference_interval(0, 30, 0, 30)
    assert d == 0 and lo < -0.05 and hi > 0.05


def test_share_difference_covers_the_true_difference_95_percent_of_the_time():
    """Two samples of shares 0.3 and 0.45 (60 and 80 runs): the interval holds the
    true difference in 95 % of 4000 draws, within the Monte Carlo error (0.35 %)
    and Newcombe's reported coverage error (about 1 %)."""
    rng = np.random.default_rng(1)
    p1, p2, n1, n2 = 0.3, 0.45, 60, 80
    k1 = rng.binomial(n1, p1, 4000)
    k2 = rng.binomial(n2, p2, 4000)
    hits = [
        lo <= p1 - p2 <= hi
        for _, lo, hi in map(share_difference_interval, k1, [n1] * 4000, k2, [n2] * 4000)
    ]
    assert 0.93 <= np.mean(hits) <= 0.97


def test_mean_difference_is_welchs_interval():
    from scipy.stats import ttest_ind

    rng = np.random.default_rng(2)
    x, y = rng.normal(1.0, 0.3, 12), rng.normal(0.8, 0.6, 7)
    d, lo, hi = mean_difference_interval(x, y)
    ci = ttest_ind(x, y, equal_var=False).confidence_interval(0.95)
    assert d == pytest.approx(x.mean() - y.mean())
    assert (lo, hi) == pytest.approx((ci.low, ci.high), rel=1e-10)


def test_mean_difference_without_spread_says_nothing():
    d, lo, hi = mean_difference_interval([1.0], [0.5, 0.7])
    assert d == pytest.approx(0.4) and np.isnan(lo) and np.isnan(hi)
    d, lo, hi = mean_difference_interval([1.0, 1.0], [2.0, 2.0])
    assert d == -1.0 and np.isnan(lo) and np.isnan(hi)
