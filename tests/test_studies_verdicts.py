"""The verdict rule, the grouped bootstrap against closed forms, and verdicts on constructed study tables."""

from __future__ import annotations

import numpy as np
import pytest
from firmopt.studies.claims import claims_for
from firmopt.studies.stats import bootstrap_groups
from firmopt.studies.verdicts import evaluate, load_tables, verdict
from scipy import stats as st

from firmopt.records import write_table


@pytest.mark.parametrize("direction, lo, hi, expected", [
    (1, 0.55, 0.70, "reproduced in direction"),   # whole interval above, paper above
    (1, 0.20, 0.45, "contradicted"),              # whole interval below, paper above
    (1, 0.40, 0.60, "inconclusive"),              # straddles the reference
    (-1, 0.20, 0.45, "reproduced in direction"),
    (-1, 0.55, 0.70, "contradicted"),
    (-1, 0.50, 0.70, "inconclusive"),             # touching the reference is not strictly on a side
    (1, float("nan"), 0.9, "inconclusive"),
])
def test_verdict_rule(direction, lo, hi, expected):
    assert verdict(direction, 0.5, lo, hi) == expected


def test_verdict_rejects_a_missing_direction():
    with pytest.raises(ValueError, match="direction"):
        verdict(0, 0.0, -1.0, 1.0)


def test_bootstrap_of_a_bernoulli_mean_is_the_binomial_closed_form():
    # resampling n draws of a sample with k ones gives Binomial(n, k/n) / n exactly
    n, k = 200, 62
    v = np.r_[np.ones(k), np.zeros(n - k)]
    est, lo, hi = bootstrap_groups([v], np.mean, n_boot=20000, seed=3)
    assert est == pytest.approx(k / n)
    assert lo == pytest.approx(st.binom.ppf(0.025, n, k / n) / n, abs=1.5 / n)
    assert hi == pytest.approx(st.binom.ppf(0.975, n, k / n) / n, abs=1.5 / n)


def test_bootstrap_of_a_difference_of_independent_fractions_has_the_binomial_variance():
    a = np.r_[np.ones(120), np.zeros(180)]  # 0.4 of 300
    b = np.r_[np.ones(50), np.zeros(150)]   # 0.25 of 200
    est, lo, hi = bootstrap_groups([a, b], lambda x, y: x.mean() - y.mean(), n_boot=8000, seed=4)
    half = 1.959964 * np.sqrt(0.4 * 0.6 / 300 + 0.25 * 0.75 / 200)
    assert est == pytest.approx(0.15)
    assert (hi - lo) / 2 == pytest.approx(half, rel=0.08)
    assert (lo + hi) / 2 == pytest.approx(0.15, abs=0.01)


def test_bootstrap_keeps_records_whole_and_reports_empty_groups():
    rows = [{"x": 1.0, "y": 2.0}, {"x": 2.0, "y": 4.0}, {"x": 3.0, "y": 6.0}]
    # y = 2 x on every record: any resample of whole records keeps the ratio
    est, lo, hi = bootstrap_groups([rows], lambda g: np.mean([r["y"] / r["x"] for r in g]), n_boot=50)
    assert est == lo == hi == 2.0
    assert all(np.isnan(bootstrap_groups([[]], np.mean)))


def _aggregate_tables(tmp_path, n: int, sensitive: float):
    rng = np.random.default_rng(0)
    rows = []
    for i in range(n):
        e = float(rng.uniform(0.005, 0.02))
        rows.append({"hand": ("leap", "allegro")[i % 2], "object": "cube", "grasp": f"g{i}", "eps_nom": e,
                     "l_star": e * 2, "force_closed": True, "eps_beta[nominal]": 0.9 * e, "eps_beta[adverse]": -e,
                     "friction_sensitive": i < round(sensitive * n), "eps[adverse]@0.5": e, "eps[adverse]@0.9": -e})
    write_table(tmp_path / "aggregate" / "tables" / "grasps", rows)
    return load_tables(tmp_path)


@pytest.mark.parametrize("n, sensitive, expected", [
    (400, 0.9, "reproduced in direction"),  # paper: 53% > 50% (a majority)
    (400, 0.1, "contradicted"),
    (40, 0.5, "inconclusive"),
])
def test_friction_sensitive_claim_on_constructed_outcomes(tmp_path, n, sensitive, expected):
    tables = _aggregate_tables(tmp_path, n, sensitive)
    claim = next(c for c in claims_for(("leap", "allegro"), n_boot=1000) if c.id == "aggregate.fs.combined")
    (row,) = evaluate([claim], tables)
    assert row["paper"] == 0.53 and row["direction"] == "> 0.5"
    assert row["ours"] == pytest.approx(round(sensitive * n) / n)
    assert row["verdict"] == expected


def test_claims_of_a_study_that_did_not_run_are_not_measured(tmp_path):
    tables = _aggregate_tables(tmp_path, 20, 0.5)
    rows = evaluate(claims_for(("leap", "allegro"), n_boot=50), tables)
    by_id = {r["claim"]: r for r in rows}
    assert by_id["lift.d_success.0.2"]["verdict"] == "not measured"
    assert by_id["aggregate.fs.sphere.combined"]["verdict"] == "not measured"  # no sphere grasp
    # eps_beta[adverse] = -eps_nom on every grasp: r = -1, opposite to the paper's +0.32
    assert by_id["aggregate.r[eps_beta[adverse] vs eps_nom].combined"]["verdict"] == "contradicted"
    assert by_id["aggregate.r[eps_beta[nominal] vs eps_nom].combined"]["verdict"] == "reproduced in direction"


def test_every_claim_names_a_study_and_a_direction():
    from firmopt.studies import verdicts

    claims = claims_for(("leap", "allegro", "realhand_l6"), n_boot=10)
    assert len({c.id for c in claims}) == len(claims)
    for c in claims:
        assert c.id.split(".")[0] in verdicts._CLAIM_STUDY
        assert c.direction in (1, -1), c.id
