"""Statistics of the studies against scipy, brute-force counts and closed forms."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from firmopt.studies.stats import bootstrap_ci, paired_bootstrap_auc, pearson, quartile_bins, roc_auc, spearman

finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)
samples = st.lists(st.tuples(finite, finite), min_size=3, max_size=40)


def brute_auc(scores, labels) -> float:
    """P(score of a positive > score of a negative), ties 1/2, by counting every pair."""
    pos = [s for s, y in zip(scores, labels) if y]
    neg = [s for s, y in zip(scores, labels) if not y]
    wins = sum(1.0 if p > q else 0.5 if p == q else 0.0 for p, q in itertools.product(pos, neg))
    return wins / (len(pos) * len(neg))


@settings(max_examples=60, deadline=None)
@given(samples)
def test_pearson_and_spearman_match_scipy(pairs):
    x, y = map(np.array, zip(*pairs))
    if np.ptp(x) == 0 or np.ptp(y) == 0:
        assert np.isnan(pearson(x, y)) and np.isnan(spearman(x, y))
        return
    r, rho = pearson(x, y), spearman(x, y)
    if np.std(x) > 1e-6 * (1 + np.abs(x).max()) and np.std(y) > 1e-6 * (1 + np.abs(y).max()):
        assert r == pytest.approx(stats.pearsonr(x, y)[0], abs=1e-9)
    assert rho == pytest.approx(stats.spearmanr(x, y)[0], abs=1e-9)


def test_correlation_closed_forms():
    x = np.arange(10.0)
    assert pearson(x, 3 * x + 1) == pytest.approx(1.0)
    assert pearson(x, -x) == pytest.approx(-1.0)
    assert spearman(x, np.exp(x)) == pytest.approx(1.0)  # monotone, not linear
    assert pearson(x, np.exp(x)) < 1.0
    # y = x^2 on a symmetric grid: covariance exactly 0
    s = np.arange(-5.0, 6.0)
    assert pearson(s, s**2) == pytest.approx(0.0, abs=1e-12)
    # non-finite pairs are dropped, not propagated
    assert pearson([1, 2, 3, np.nan], [2, 4, 6, 100]) == pytest.approx(1.0)
    assert np.isnan(pearson([1.0], [2.0]))
    with pytest.raises(ValueError, match="same length"):
        pearson([1, 2], [1, 2, 3])


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.integers(-5, 5), st.booleans()), min_size=2, max_size=40))
def test_auc_matches_pair_count_and_mann_whitney(data):
    scores = [float(s) for s, _ in data]
    labels = [y for _, y in data]
    if all(labels) or not any(labels):
        assert np.isnan(roc_auc(scores, labels))
        return
    auc = roc_auc(scores, labels)
    assert auc == pytest.approx(brute_auc(scores, labels), abs=1e-12)
    pos = [s for s, y in data if y]
    neg = [s for s, y in data if not y]
    u = stats.mannwhitneyu(pos, neg, alternative="two-sided").statistic
    assert auc == pytest.approx(u / (len(pos) * len(neg)), abs=1e-12)


def test_auc_closed_forms():
    assert roc_auc([1, 2, 3, 4], [0, 0, 1, 1]) == 1.0
    assert roc_auc([1, 2, 3, 4], [1, 1, 0, 0]) == 0.0
    assert roc_auc([5, 5, 5, 5], [0, 1, 0, 1]) == 0.5
    # one positive ranked between two negatives
    assert roc_auc([1, 2, 3], [0, 1, 0]) == 0.5
    # two normal classes one unit apart: AUC = Phi(1 / sqrt(2))
    rng = np.random.default_rng(0)
    a, b = rng.normal(1.0, 1.0, 4000), rng.normal(0.0, 1.0, 4000)
    auc = roc_auc(np.concatenate([a, b]), np.r_[np.ones(4000), np.zeros(4000)])
    assert auc == pytest.approx(stats.norm.cdf(1 / np.sqrt(2)), abs=0.015)


def test_bootstrap_ci_of_a_mean_matches_the_normal_interval():
    rng = np.random.default_rng(1)
    v = rng.normal(2.0, 1.5, 400)
    lo, hi = bootstrap_ci(v, np.mean, n_boot=4000, seed=2)
    half = 1.96 * v.std(ddof=1) / np.sqrt(v.size)
    assert lo == pytest.approx(v.mean() - half, abs=0.15 * half)
    assert hi == pytest.approx(v.mean() + half, abs=0.15 * half)
    assert bootstrap_ci(np.full(5, 3.0)) == (3.0, 3.0)
    assert all(np.isnan(bootstrap_ci([])))
    with pytest.raises(ValueError, match="level"):
        bootstrap_ci(v, level=1.5)


def test_paired_bootstrap_identical_predictors_differ_by_exactly_zero():
    rng = np.random.default_rng(3)
    s = rng.normal(size=60)
    y = rng.random(60) < 0.5
    (d,) = paired_bootstrap_auc({"a": s, "b": s.copy()}, y, np.arange(60), [("a", "b")], n_boot=200, seed=0)
    assert (d.diff, d.lo, d.hi, d.frac_a_above) == (0.0, 0.0, 0.0, 0.0)
    assert not d.excludes_zero


def test_paired_bootstrap_separates_an_informative_predictor_from_noise():
    rng = np.random.default_rng(4)
    y = rng.random(300) < 0.5
    good = y + rng.normal(0, 0.5, 300)
    noise = rng.normal(size=300)
    (d,) = paired_bootstrap_auc({"good": good, "noise": noise}, y, np.arange(300), [("good", "noise")], n_boot=500, seed=1)
    assert d.diff == pytest.approx(roc_auc(good, y) - roc_auc(noise, y))
    assert d.lo > 0 and d.excludes_zero and d.frac_a_above == 1.0


def test_paired_bootstrap_resamples_whole_clusters():
    """Duplicating every trial inside its own grasp changes no AUC of any cluster resample (AUC is
    invariant to duplicating all samples), so a grasp-level bootstrap gives identical results; a
    trial-level bootstrap would not."""
    rng = np.random.default_rng(5)
    n = 40
    y = rng.random(n) < 0.5
    a, b = y + rng.normal(0, 1.0, n), rng.normal(size=n)
    one = paired_bootstrap_auc({"a": a, "b": b}, y, np.arange(n), [("a", "b")], n_boot=300, seed=7)[0]
    two = paired_bootstrap_auc({"a": np.repeat(a, 2), "b": np.repeat(b, 2)}, np.repeat(y, 2), np.repeat(np.arange(n), 2),
                               [("a", "b")], n_boot=300, seed=7)[0]
    assert (one.lo, one.hi, one.frac_a_above) == pytest.approx((two.lo, two.hi, two.frac_a_above), abs=1e-12)
    with pytest.raises(ValueError, match="unknown predictor"):
        paired_bootstrap_auc({"a": a}, y, np.arange(n), [("a", "c")])


def test_paired_bootstrap_equals_explicit_resampling():
    """The weighted (vectorized) resampled AUCs equal the AUCs of explicitly concatenated resamples
    drawn with the documented draws; ties across and within grasps included."""
    rng = np.random.default_rng(6)
    k, per = 9, 3
    cl = np.repeat([f"g{i}" for i in range(k)], per)
    y = rng.random(k * per) < 0.5
    a = rng.integers(0, 4, k * per).astype(float)  # many ties
    b = np.repeat(rng.normal(size=k), per)  # constant within a grasp, as eps_beta is
    n_boot = 50
    (d,) = paired_bootstrap_auc({"a": a, "b": b}, y, cl, [("a", "b")], n_boot=n_boot, seed=11)
    picks = np.random.default_rng(11).integers(0, k, size=(n_boot, k))
    members = [np.flatnonzero(cl == g) for g in np.unique(cl)]
    diffs = []
    for row in picks:
        idx = np.concatenate([members[j] for j in row])
        diffs.append(roc_auc(a[idx], y[idx]) - roc_auc(b[idx], y[idx]))
    diffs = np.array(diffs)
    diffs = diffs[np.isfinite(diffs)]
    assert d.n_boot == diffs.size
    assert d.lo == pytest.approx(np.quantile(diffs, 0.025), abs=1e-12)
    assert d.hi == pytest.approx(np.quantile(diffs, 0.975), abs=1e-12)
    assert d.frac_a_above == pytest.approx(np.mean(diffs > 0))
    # nan scores drop the trial from both sides of the comparison
    a2 = a.copy()
    a2[0] = np.nan
    (e,) = paired_bootstrap_auc({"a": a2, "b": b}, y, cl, [("a", "b")], n_boot=20, seed=0)
    assert e.diff == pytest.approx(roc_auc(a[1:], y[1:]) - roc_auc(b[1:], y[1:]))


def test_quartile_bins():
    rows = quartile_bins(np.arange(8.0)[::-1], np.arange(8.0)[::-1])
    assert [r["mean_y"] for r in rows] == [0.5, 2.5, 4.5, 6.5]
    assert [r["n"] for r in rows] == [2, 2, 2, 2]
    rows = quartile_bins([1.0, 2.0, 3.0], [0.0, 1.0, 1.0])
    assert [r["n"] for r in rows] == [1, 1, 1, 0] and np.isnan(rows[-1]["mean_y"])
