"""Statistics of the studies: correlations, ROC AUC, bootstrap intervals, quartile bins.

Pure functions on numpy arrays. Degenerate inputs (fewer than two points, a constant variable,
a single outcome class) give ``nan`` rather than an exception: a study reports "n/a" for such a
cell instead of inventing a number.

``roc_auc``
    the area under the ROC curve as the Mann-Whitney statistic: the probability that a randomly
    drawn positive scores above a randomly drawn negative, ties counted one half.
``paired_bootstrap_auc``
    the paper's grasp-level paired bootstrap (``sssec:realizedrobust``): resample *grasps* (all of
    a grasp's trials together) with replacement and recompute every predictor's AUC on the same
    resample, so the AUC differences are paired.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Mapping, Sequence

import numpy as np
from scipy import stats as _st

__all__ = [
    "pearson",
    "spearman",
    "rankdata",
    "roc_auc",
    "bootstrap_ci",
    "bootstrap_groups",
    "paired_bootstrap_auc",
    "AUCDifference",
    "quartile_bins",
]


def _pair(x, y) -> tuple[np.ndarray, np.ndarray]:
    x = np.asarray(x, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    if x.shape != y.shape:
        raise ValueError(f"x and y must have the same length, got {x.size} and {y.size}")
    keep = np.isfinite(x) & np.isfinite(y)
    return x[keep], y[keep]


def pearson(x, y) -> float:
    """Pearson correlation of the finite pairs (``nan`` if fewer than 2 or a variable is constant)."""
    x, y = _pair(x, y)
    if x.size < 2 or np.ptp(x) == 0.0 or np.ptp(y) == 0.0:  # (a constant's mean may differ from it by an ulp)
        return float("nan")
    dx, dy = x - x.mean(), y - y.mean()
    den = float(np.sqrt(np.dot(dx, dx) * np.dot(dy, dy)))
    if den <= 0.0:
        return float("nan")
    return float(np.clip(np.dot(dx, dy) / den, -1.0, 1.0))


def rankdata(x) -> np.ndarray:
    """Ranks 1..n with ties given their average rank."""
    return _st.rankdata(np.asarray(x, dtype=float), method="average")


def spearman(x, y) -> float:
    """Spearman rank correlation of the finite pairs: Pearson on average ranks."""
    x, y = _pair(x, y)
    if x.size < 2:
        return float("nan")
    return pearson(rankdata(x), rankdata(y))


def roc_auc(scores, labels) -> float:
    """ROC AUC of ``scores`` for binary ``labels`` (Mann-Whitney U / (n_pos n_neg)).

    ``nan`` scores are dropped (``+-inf`` rank as the extremes); ``nan`` when only one class remains.
    """
    s = np.asarray(scores, dtype=float).ravel()
    y = np.asarray(labels).ravel()
    if s.shape != y.shape:
        raise ValueError(f"scores and labels must have the same length, got {s.size} and {y.size}")
    keep = ~np.isnan(s)
    s, y = s[keep], y[keep].astype(bool)
    n_pos, n_neg = int(y.sum()), int((~y).sum())
    if n_pos == 0 or n_neg == 0:
        return float("nan")
    r = rankdata(s)
    u = float(r[y].sum()) - n_pos * (n_pos + 1) / 2.0
    return u / (n_pos * n_neg)


def _rng(seed) -> np.random.Generator:
    return seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)


def bootstrap_ci(values, statistic: Callable[[np.ndarray], float] = np.mean, n_boot: int = 2000,
                 level: float = 0.95, seed=0) -> tuple[float, float]:
    """Percentile bootstrap interval of ``statistic(values)`` (``(nan, nan)`` for no values).

    Resamples with replacement ``n_boot`` times; statistics that come out ``nan`` on a resample
    are ignored.
    """
    v = np.asarray(values, dtype=float).ravel()
    if v.size == 0:
        _check_boot(n_boot, level)
        return float("nan"), float("nan")
    _, lo, hi = bootstrap_groups([v], statistic, n_boot, level, seed)
    return lo, hi


def _check_boot(n_boot, level) -> None:
    if int(n_boot) < 1:
        raise ValueError(f"n_boot must be >= 1, got {n_boot!r}")
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must be in (0, 1), got {level!r}")


def _units(group) -> np.ndarray:
    """A group as an array whose first axis indexes its units (records become a 1-D object array)."""
    if isinstance(group, np.ndarray):
        return group
    units = list(group)
    if units and all(np.isscalar(u) for u in units):
        return np.asarray(units, dtype=float)
    out = np.empty(len(units), dtype=object)
    for k, u in enumerate(units):
        out[k] = u
    return out


def bootstrap_groups(groups: Sequence, statistic: Callable[..., float], n_boot: int = 2000, level: float = 0.95,
                     seed=0) -> tuple[float, float, float]:
    """``statistic(*groups)`` and its percentile bootstrap interval, each group resampled on its own.

    Each group is a sequence of units (numbers, rows of an array, records) resampled with replacement
    to its own size, independently of the others (two arms, two sets of grasps); units that belong
    together (a grasp's trials, the two margins of one grasp) are one unit of one group, so paired
    statistics stay paired. Statistics that come out ``nan`` on a resample are ignored.

    Returns
    -------
    (estimate, lo, hi) : tuple of float
        ``statistic`` on the groups as given and the ``(1 - level) / 2`` and ``(1 + level) / 2``
        quantiles of the resampled statistics (``nan`` when a group is empty or no resample is defined).
    """
    _check_boot(n_boot, level)
    arrays = [_units(g) for g in groups]
    if any(len(a) == 0 for a in arrays):
        return float("nan"), float("nan"), float("nan")
    est = float(statistic(*arrays))
    rng = _rng(seed)
    idx = [rng.integers(0, len(a), size=(int(n_boot), len(a))) for a in arrays]
    boots = np.array([statistic(*(a[i[b]] for a, i in zip(arrays, idx))) for b in range(int(n_boot))], dtype=float)
    boots = boots[np.isfinite(boots)]
    if boots.size == 0:
        return est, float("nan"), float("nan")
    a = (1.0 - level) / 2.0
    return est, float(np.quantile(boots, a)), float(np.quantile(boots, 1.0 - a))


@dataclass(frozen=True)
class AUCDifference:
    """``AUC(a) - AUC(b)`` on the full sample and over paired bootstrap resamples.

    Attributes
    ----------
    a, b : str
        Predictor names.
    diff : float
        Difference on the full sample.
    lo, hi : float
        Percentile interval of the resampled differences at ``level``.
    frac_a_above : float
        Fraction of resamples in which ``a`` ranks strictly above ``b``.
    n_boot : int
        Resamples with both AUCs defined.
    """

    a: str
    b: str
    diff: float
    lo: float
    hi: float
    frac_a_above: float
    n_boot: int
    level: float

    @property
    def excludes_zero(self) -> bool:
        return bool(self.lo > 0.0 or self.hi < 0.0)


def _weighted_auc(scores: np.ndarray, labels: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """ROC AUC of one predictor under each row of integer ``weights`` (B x n): the AUC of the sample
    in which trial ``i`` occurs ``weights[b, i]`` times (ties count one half), for all rows at once."""
    order = np.argsort(scores, kind="stable")
    s, y, w = scores[order], labels[order], weights[:, order]
    starts = np.flatnonzero(np.r_[True, s[1:] != s[:-1]])  # groups of tied scores
    neg = np.add.reduceat(w * ~y, starts, axis=1)
    pos = np.add.reduceat(w * y, starts, axis=1)
    below = np.cumsum(neg, axis=1) - neg  # negative weight strictly below each group
    u = np.sum(pos * (below + 0.5 * neg), axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return u / (pos.sum(axis=1) * neg.sum(axis=1))


def paired_bootstrap_auc(
    predictors: Mapping[str, Sequence[float]],
    labels: Sequence[bool],
    clusters: Sequence,
    pairs: Sequence[tuple[str, str]],
    n_boot: int = 2000,
    level: float = 0.95,
    seed=0,
) -> list[AUCDifference]:
    """Cluster (grasp-level) paired bootstrap of AUC differences.

    Each resample draws as many grasps as there are, with replacement
    (``rng.integers(0, n_grasps, size=(n_boot, n_grasps))``, grasps in sorted order), and keeps
    every trial of every drawn grasp; all predictors are scored on the same resample.

    Trials where a compared predictor is ``nan`` are left out of every AUC (so the differences
    stay paired).

    Parameters
    ----------
    predictors : mapping name -> scores
        One score per trial for each predictor (same trials, same order).
    labels : sequence of bool
        Trial outcomes.
    clusters : sequence
        The grasp of each trial.
    pairs : sequence of (a, b)
        The differences ``AUC(a) - AUC(b)`` to report.
    """
    y = np.asarray(labels).astype(bool).ravel()
    cl = np.asarray(clusters).ravel()
    scores = {k: np.asarray(v, dtype=float).ravel() for k, v in predictors.items()}
    for k, v in scores.items():
        if v.shape != y.shape:
            raise ValueError(f"predictor {k!r} has {v.size} scores for {y.size} labels")
    if cl.shape != y.shape:
        raise ValueError(f"clusters must give one grasp per trial ({y.size}), got {cl.size}")
    for a, b in pairs:
        for name in (a, b):
            if name not in scores:
                raise ValueError(f"pair names unknown predictor {name!r}; known: {sorted(scores)}")
    if int(n_boot) < 1:
        raise ValueError(f"n_boot must be >= 1, got {n_boot!r}")
    names = sorted({n for p in pairs for n in p})
    keep = ~np.any([np.isnan(scores[n]) for n in names], axis=0)
    y, cl = y[keep], cl[keep]
    scores = {n: scores[n][keep] for n in names}
    B = int(n_boot)
    uniq, inverse = np.unique(cl, return_inverse=True)
    K = uniq.size
    picks = _rng(seed).integers(0, K, size=(B, K))
    counts = np.bincount((picks + K * np.arange(B)[:, None]).ravel(), minlength=B * K).reshape(B, K)
    weights = counts[:, inverse]
    aucs = {n: _weighted_auc(scores[n], y, weights) for n in names}
    out = []
    lo_q = (1.0 - level) / 2.0
    for a, b in pairs:
        d = aucs[a] - aucs[b]
        d = d[np.isfinite(d)]
        full = roc_auc(scores[a], y) - roc_auc(scores[b], y)
        if d.size == 0:
            out.append(AUCDifference(a, b, full, float("nan"), float("nan"), float("nan"), 0, level))
            continue
        out.append(AUCDifference(a, b, float(full), float(np.quantile(d, lo_q)), float(np.quantile(d, 1.0 - lo_q)),
                                 float(np.mean(d > 0.0)), int(d.size), level))
    return out


def quartile_bins(x, y, n_bins: int = 4) -> list[dict]:
    """Mean of ``y`` in the ``n_bins`` quantile bins of ``x`` (finite pairs only).

    Bins are formed by sorting ``x`` (ties broken by order) and splitting into ``n_bins`` groups
    of sizes differing by at most one, so every bin is populated when there are at least
    ``n_bins`` points. Returns one dict per bin: ``bin`` (1-based), ``n``, ``x_lo``, ``x_hi``,
    ``mean_y``.
    """
    x, y = _pair(x, y)
    if int(n_bins) != n_bins or n_bins < 1:
        raise ValueError(f"n_bins must be an integer >= 1, got {n_bins!r}")
    order = np.argsort(x, kind="stable")
    rows = []
    for k, idx in enumerate(np.array_split(order, int(n_bins))):
        if idx.size == 0:
            rows.append({"bin": k + 1, "n": 0, "x_lo": float("nan"), "x_hi": float("nan"), "mean_y": float("nan")})
            continue
        rows.append({"bin": k + 1, "n": int(idx.size), "x_lo": float(x[idx].min()), "x_hi": float(x[idx].max()),
                     "mean_y": float(y[idx].mean())})
    return rows
