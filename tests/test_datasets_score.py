"""Pool scoring: agreement with certify, fractions, monotonicity across priors, resumption."""

from __future__ import annotations

import json

import numpy as np
import pytest

from firmopt.certificate import certify
from firmopt.datasets import load_dexgraspnet
from firmopt.datasets.score import DEFAULT_PRIORS, GraspScore, PoolScore, score_pool
from firmopt.friction import ADVERSE, NOMINAL, Uniform
from firmopt.grasp import Grasp, load_grasps, save_grasps
from firmopt.records import read_jsonl
from firmopt.wrench import ContactSet

@pytest.fixture(scope="module")
def small_pool(dexgraspnet_sample):
    """Imported grasps of the sample the tests write (conftest.dexgraspnet_sample)."""
    return load_dexgraspnet(dexgraspnet_sample.root, max_per_object=12)


def _cube_grasp(mu_needed_id="cube"):
    """Six contacts at the face centres of a unit cube: force-closed for any mu > 0."""
    p = np.vstack([np.eye(3), -np.eye(3)]) * 0.05
    return Grasp(ContactSet(p, -p / 0.05), object="cube", id=mu_needed_id)


def test_scores_agree_with_certify(small_pool):
    grasps = small_pool[:4] + small_pool[-4:]
    sc = score_pool(grasps)
    for g, r in zip(grasps, sc.records):
        for name, prior in DEFAULT_PRIORS.items():
            c = certify(g, prior, beta=0.9, q_beta_method=None)
            # the same computation; the QP back ends' SIMD paths depend on the buffer's alignment,
            # which moves the last bit of a distance from one array to its copy
            assert r.eps_nom == pytest.approx(c.eps_nom, rel=1e-12, abs=1e-15)
            assert r.eps_beta[name] == pytest.approx(c.eps_beta, rel=1e-12, abs=1e-15)
            assert r.v_beta[name] == c.v_beta
            assert r.certified[name] == c.certified
        assert r.id == g.id and r.object == g.object and r.flags == tuple(g.meta["flags"])


def test_certified_under_adverse_implies_nominal(small_pool):
    """v_beta(adverse) = 0.12 < v_beta(nominal) = 0.5245 < mu_nom and eps is non-decreasing in mu."""
    sc = score_pool(small_pool)
    for r in sc.records:
        assert r.eps_beta["adverse"] <= r.eps_beta["nominal"] + 1e-9 <= r.eps_nom + 2e-9
        if r.certified["adverse"]:
            assert r.certified["nominal"]
    assert sc.records[0].v_beta == pytest.approx({"nominal": 0.52450, "adverse": 0.12}, abs=1e-5)


def test_fraction_rows_count_exactly():
    def rec(i, obj, cn, ca, flags=()):
        return GraspScore(id=str(i), object=obj, n_contacts=3, flags=flags, eps_nom=0.1 if cn else -0.1,
                          v_beta={"nominal": 0.5, "adverse": 0.1}, eps_beta={"nominal": 0.1 * cn - 0.05, "adverse": 0.1 * ca - 0.05},
                          certified={"nominal": cn, "adverse": ca})
    records = (rec(0, "a", True, True), rec(1, "a", True, False, ("far",)), rec(2, "a", False, False),
               rec(3, "b", True, False), rec(4, "b", False, False))
    score = PoolScore(records, score_pool([_cube_grasp()]).settings)
    rows = {r["group"]: r for r in score.fraction_rows()}
    assert rows["a"]["n"] == 3 and rows["a"]["certified_nominal"] == pytest.approx(2 / 3)
    assert rows["a"]["certified_adverse"] == pytest.approx(1 / 3) and rows["a"]["flagged"] == 1
    assert rows["b"]["certified_nominal"] == 0.5 and rows["b"]["certified_adverse"] == 0.0
    assert rows["all"]["n"] == 5 and rows["all"]["certified_nominal"] == 0.6 and rows["all"]["certified_adverse"] == 0.2
    assert rows["all"]["fc_nominal"] == 0.6 and score.overall() == rows["all"]
    np.testing.assert_allclose(score.eps_beta_values("adverse", "b"), [-0.05, -0.05])
    assert len(score.eps_beta_values("nominal")) == 5
    by_hand = score.fraction_rows(by=lambda r: "even" if int(r.id) % 2 == 0 else "odd")
    assert [r["group"] for r in by_hand] == ["even", "odd", "all"] and by_hand[0]["n"] == 3
    with pytest.raises(ValueError, match="prior must be one of"):
        score.eps_beta_values("wet")


def test_cube_is_certified_under_any_positive_friction():
    sc = score_pool([_cube_grasp()], priors={"slippery": Uniform(0.01, 0.02), "adverse": ADVERSE})
    r = sc.records[0]
    assert r.certified == {"slippery": True, "adverse": True} and r.status == "ok"
    assert r.eps_beta["slippery"] < r.eps_beta["adverse"] < r.eps_nom


def test_resume_reuses_records_and_rejects_other_settings(small_pool, tmp_path):
    out = tmp_path / "scores.jsonl"
    first = score_pool(small_pool[:5], out=out)
    rows = list(read_jsonl(out))
    assert [d["id"] for d in rows] == [g.id for g in small_pool[:5]]
    # tamper with one stored record: a resumed run must take it from the file, not recompute it
    rows[2]["eps_nom"] = 123.0
    out.write_text("".join(json.dumps(d) + "\n" for d in rows))
    again = score_pool(small_pool[:8], out=out)
    assert again.records[2].eps_nom == 123.0
    assert again.records[:2] == first.records[:2]
    assert [d["id"] for d in read_jsonl(out)] == [g.id for g in small_pool[:8]]
    with pytest.raises(ValueError, match="scored with other settings"):
        score_pool(small_pool[:8], beta=0.95, out=out)


def test_parallel_and_reloaded_pools_score_the_same(small_pool, tmp_path):
    grasps = small_pool[:6]
    serial = score_pool(grasps)
    parallel = score_pool(grasps, workers=2).records
    # same records; a distance QP solved in another process may differ in the last bit (an exterior
    # eps of -0.1179664576736022[45] on the generated sample), never in a sign or a certificate
    for a, b in zip(parallel, serial.records, strict=True):
        assert (a.id, a.object, a.n_contacts, a.flags, a.certified, a.status, a.v_beta) == \
            (b.id, b.object, b.n_contacts, b.flags, b.certified, b.status, b.v_beta)
        assert a.eps_nom == pytest.approx(b.eps_nom, rel=1e-12, abs=1e-15)
        assert a.eps_beta == pytest.approx(b.eps_beta, rel=1e-12, abs=1e-15)
    reloaded = load_grasps(save_grasps(tmp_path / "p.jsonl", grasps))
    for a, b in zip(score_pool(reloaded).records, serial.records):
        assert a.certified == b.certified
        assert a.eps_nom == pytest.approx(b.eps_nom, abs=1e-12)


def test_bad_arguments():
    g = _cube_grasp()
    with pytest.raises(ValueError, match="unique"):
        score_pool([g, g])
    with pytest.raises(ValueError, match="beta"):
        score_pool([g], beta=1.5)
    with pytest.raises(ValueError, match="priors must be"):
        score_pool([g], priors={})
    with pytest.raises(ValueError, match="cannot parse prior"):
        score_pool([g], priors={"x": "wet"})
    with pytest.raises(ValueError, match="workers"):
        score_pool([g], workers=0)
    assert score_pool([g], priors={"n": "nominal", "a": NOMINAL}).records[0].certified == {"n": True, "a": True}
