"""Ensemble statistics (master.analysis.stats) on synthetic samples with a known mean."""

import numpy as np
import pytest
from scipy import stats as st

from master.analysis.stats import difference_ci, mean_ci


def test_the_95_percent_interval_covers_the_true_mean_95_percent_of_the_time():
    rng = np.random.default_rng(7)
    trials, n, mu, sigma = 4000, 5, 3.0, 2.0
    hits = 0
    for _ in range(trials):
        s = mean_ci(rng.normal(mu, sigma, n))
        hits += s["ci_low"] <= mu <= s["ci_high"]
    # binomial standard error of the coverage: sqrt(0.95 * 0.05 / 4000) = 0.0034
    assert abs(hits / trials - 0.95) < 3 * 0.0034


def test_mean_ci_on_a_known_sample():
    x = [1.0, 2.0, 3.0, 4.0]
    s = mean_ci(x)
    half = st.t.ppf(0.975, 3) * np.std(x, ddof=1) / 2.0  # 3.182 * 1.291 / 2
    assert s["n"] == 4 and s["mean"] == 2.5
    assert s["half_width"] == pytest.approx(half, rel=1e-12) and s["half_width"] == pytest.approx(
        2.0541, rel=1e-4
    )


def test_one_sample_has_no_interval_and_non_finite_values_are_left_out():
    assert mean_ci([2.0]) == {
        "n": 1,
        "mean": 2.0,
        "std": None,
        "ci_low": None,
        "ci_high": None,
        "half_width": None,
    }
    assert mean_ci([])["n"] == 0 and mean_ci([])["mean"] is None
    assert mean_ci([1.0, np.nan, None, 3.0])["mean"] == 2.0
    with pytest.raises(ValueError, match="level = 1.5 is not allowed"):
        mean_ci([1.0, 2.0], level=1.5)


def test_difference_ci_agrees_with_welchs_t_test():
    rng = np.random.default_rng(3)
    a, b = rng.normal(1.0, 1.0, 8), rng.normal(2.5, 0.5, 6)
    d = difference_ci(a, b)
    ref = st.ttest_ind(b, a, equal_var=False).confidence_interval(0.95)
    assert d["difference"] == pytest.approx(b.mean() - a.mean())
    assert (d["ci_low"], d["ci_high"]) == pytest.approx((ref.low, ref.high), rel=1e-10)
    assert d["resolved"]  # a 1.5 shift against unit noise with 8 and 6 samples
    same = difference_ci(a, a + rng.normal(0.0, 1e-3, 8))
    assert not same["resolved"]
