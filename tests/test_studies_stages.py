"""Study configuration and the shared stages (scores, torn-tail repair, executors) on the built-in examples."""

from __future__ import annotations

import json
import math

import pytest

import firmopt as fo
from firmopt import metrics
from firmopt.examples import example_grasps
from firmopt.studies import MODES, STUDIES, config_for, study_module
from firmopt.records import repair_torn_tail
from firmopt.runs import LocalExecutor, make_executor
from firmopt.studies.analysis import v_beta
from firmopt.studies.config import StudyConfig
from firmopt.studies.scores import ScoreRequest, score


def cfg_(tmp_path, **kw) -> StudyConfig:
    base = dict(study="aggregate", hands=("realhand_l6",), objects=("cube",), n=2, out=tmp_path, progress=False)
    return StudyConfig(**(base | kw))


@pytest.mark.parametrize("kw, match", [
    ({"hands": ("robotiq",)}, "unknown hand"),
    ({"hands": ()}, "at least one hand"),
    ({"study": "nope"}, "study must be one of"),
    ({"n": 0}, "n .seeds per object. must be"),
    ({"beta": 1.0}, "beta"),
    ({"priors": ("nominal", "nominal")}, "distinct"),
    ({"priors": ("lognormal:1,2",)}, "cannot parse prior"),
    ({"mus": (0.0, 0.7)}, "mus must be trial frictions > 0"),
    ({"objective": "max_volume"}, "objective must be one of"),
    ({"arms": ("min_weight", "min_weight@adverse")}, "arms must be distinct"),
    ({"executor": "dask"}, "executor must be one of"),
    ({"workers": 0}, "workers must be an integer >= 1"),
    ({"lift_per_object": 0}, "lift_per_object"),
    ({"n_boot": 0}, "n_boot"),
    ({"qp_solver": "gurobi"}, "back end .gurobi. is not available"),
])
def test_config_rejects_bad_settings(tmp_path, kw, match):
    with pytest.raises(ValueError, match=match):
        cfg_(tmp_path, **kw)


def test_config_roles_and_presets(tmp_path):
    cfg = cfg_(tmp_path, priors=("nominal", "uniform:0.2,0.4", "adverse"), arms=("min_weight", "risk_l1"))
    assert (cfg.reference_prior, cfg.stress_prior) == ("nominal", "adverse")
    assert cfg.arms == ("min_weight@adverse", "risk_l1@adverse")  # arms default to the pool prior
    assert json.loads(json.dumps(cfg.to_dict()))["out"] == str(tmp_path)
    for name in STUDIES:
        quick, full = (study_module(name).SIZES[m] for m in MODES)
        assert len(quick["objects"]) <= 3 and quick["n"] <= 4
        # 100 seeds per object (ssec:synth_protocol); the synthesis arms at tab:synthesis's size: 125-127 grasps
        # per arm over 2 hands x 8 objects, 8 per hand x object
        seeds = 8 if name == "synthesis" else 100
        assert full["n"] == seeds and len(full["objects"]) == 7 + (name in ("aggregate", "synthesis", "cross-dataset"))
        c = config_for(name, "leap", "full", out=tmp_path)
        assert c.mode == "full" and c.n == seeds
        assert config_for(name, "leap", "quick", n=7, out=tmp_path).mode == "custom"
    assert "sphere" not in study_module("predictive").SIZES["full"]["objects"]  # its shake directions coincide
    assert "tomato_soup_can" in study_module("per-object").SIZES["full"]["objects"]


def test_pool_folder_follows_the_pool_settings(tmp_path):
    """Pools synthesized with other options or budget land in another folder (never mixed in one file)."""
    from firmopt.objects import get
    from firmopt.studies.pools import pool_path

    def path(**kw):
        cfg = cfg_(tmp_path, **kw)
        return pool_path(cfg, "realhand_l6", cfg.eval_arm, get("cube"))

    assert path() == path()
    assert path().name == "cube.jsonl" and path().parent.parent.name == "min_weight@adverse"
    for kw in ({"beta": 0.8}, {"n_edges": 6}, {"max_attempts": 3}, {"qp_solver": "daqp"}):
        assert path(**kw).parent != path().parent, kw
    assert path(n=5) == path()  # more seeds grow the same pool


def test_repair_torn_tail(tmp_path):
    p = tmp_path / "r.jsonl"
    assert not repair_torn_tail(p)  # missing file
    p.write_text('{"a": 1}\n{"b": 2}\n{"c": ')
    assert repair_torn_tail(p)
    assert p.read_text() == '{"a": 1}\n{"b": 2}\n'
    assert not repair_torn_tail(p)
    p.write_text('{"c": ')
    assert repair_torn_tail(p) and p.read_text() == ""


def test_scores_match_the_metrics_and_resume_after_a_kill(tmp_path):
    cfg = cfg_(tmp_path)
    grasps = example_grasps()
    mus = (0.2, v_beta("adverse", 0.8))
    req = ScoreRequest(certificates=(("nominal", 0.9), ("adverse", 0.9)), mus=mus, curve=True)
    requests = [("examples", g, req) for g in grasps]
    scores = score(cfg, requests, LocalExecutor(1))
    path = tmp_path / "records" / "scores.jsonl"
    lines = path.read_text().splitlines()
    assert len(lines) == len(scores) == len(grasps) * 5
    for g in grasps:
        for prior in ("nominal", "adverse"):
            ref = fo.certify(g, prior, beta=0.9, q_beta_method=None)
            got = scores.certificate("examples", g.id, prior, 0.9)
            assert got["eps_beta"] == pytest.approx(ref.eps_beta, abs=1e-12)
            assert got["certified"] == ref.certified and got["beta_c"] == pytest.approx(ref.beta_c)
        for m in mus:
            assert scores.eps("examples", g.id, m) == pytest.approx(metrics.eps(g, m), abs=1e-12)
        grid, curve = scores.curve("examples", g.id)
        assert curve[[10, 50]] == pytest.approx(metrics.eps_curve(g, grid[[10, 50]]), abs=1e-12)
    # a kill while writing: the last record torn in half, another one never written
    path.write_text("\n".join(lines[:-2]) + "\n" + lines[-2][: len(lines[-2]) // 2])
    again = score(cfg, requests, LocalExecutor(2))
    redone = path.read_text().splitlines()
    assert len(redone) == len(lines) and len(again) == len(scores)
    assert {json.loads(x)["key"] for x in redone} == {json.loads(x)["key"] for x in lines}
    # everything present: nothing recomputed
    score(cfg, requests, LocalExecutor(1))
    assert path.read_text().splitlines() == redone
    # another convention is another key, not a silent reuse
    other = score(cfg.replace(n_edges=4), requests[:1], LocalExecutor(1))
    assert len(path.read_text().splitlines()) == len(redone) + 5
    g = grasps[0]
    assert other.eps("examples", g.id, 0.2) == pytest.approx(metrics.eps(g, 0.2, n_edges=4), abs=1e-12)


def test_executors(tmp_path):
    assert sorted(LocalExecutor(2).map_unordered(math.sqrt, [4.0, 9.0, 16.0])) == [2.0, 3.0, 4.0]
    assert list(LocalExecutor(1).map_unordered(math.sqrt, [])) == []
    with pytest.raises(ValueError, match="executor must be one of"):
        make_executor("dask")
    with pytest.raises(ValueError, match="workers"):
        LocalExecutor(0)
