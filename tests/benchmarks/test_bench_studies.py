"""Studies: the per-grasp cost of the score stage and the paired bootstrap at the paper's size.

Medians: ``python -m pytest tests/benchmarks/test_bench_studies.py --benchmark-enable``.
"""

from __future__ import annotations

import numpy as np

from firmopt.examples import example
from firmopt.studies.analysis import v_beta
from firmopt.studies.config import StudyConfig
from firmopt.studies.scores import score_unit
from firmopt.studies.stats import paired_bootstrap_auc


def test_score_one_grasp_for_the_aggregate_study(benchmark, tmp_path):
    """Certificates under both priors at beta = 0.9 plus eps at v_beta of both priors on the 8-level
    beta grid (what the aggregate study computes per grasp), for a 5-contact grasp."""
    cfg = StudyConfig("aggregate", ("leap",), ("cube",), 1, tmp_path, progress=False)
    mus = sorted({v_beta(p, b) for p in cfg.priors for b in cfg.beta_grid})
    g = example("cube_five")
    jobs = [{"what": "certificate", "prior": p, "beta": 0.9, "mu": None} for p in cfg.priors]
    jobs += [{"what": "eps", "prior": None, "beta": None, "mu": m} for m in mus]
    unit = {"grasp": g.to_dict(), "jobs": jobs, "settings": cfg.score_settings()}
    recs = benchmark(score_unit, unit)
    assert len(recs) == len(jobs) == 2 + len(mus)
    benchmark.extra_info["scores_per_grasp"] = len(jobs)


def test_paired_bootstrap_at_the_papers_shake_size(benchmark):
    """302 grasps x 3 adverse frictions, 4 predictors, 3 differences, 2000 resamples."""
    rng = np.random.default_rng(0)
    n = 302 * 3
    y = rng.random(n) < 0.5
    clusters = np.repeat(np.arange(302), 3)
    preds = {k: np.repeat(rng.normal(size=302), 3) for k in ("eps_beta", "l_star", "eps_nom")}
    preds["oracle"] = rng.normal(size=n)
    pairs = [("eps_beta", "l_star"), ("eps_beta", "eps_nom"), ("oracle", "eps_beta")]
    out = benchmark(paired_bootstrap_auc, preds, y, clusters, pairs, 2000)
    assert len(out) == 3 and all(d.n_boot == 2000 for d in out)
