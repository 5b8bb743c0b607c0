"""``--executor ray``: the same work units on a local Ray instance give the same records as the local executor.

Ray is an optional extra (``pip install 'firmopt[ray]'``); without it only the error message is tested.
"""

from __future__ import annotations

import json
import sys

import pytest

from firmopt.examples import example_grasps
from firmopt.grasp import save_grasps
from firmopt.studies import run_study
from firmopt.studies.simulation import simulate


def test_ray_missing_is_a_clear_error(monkeypatch, tmp_path):
    from firmopt.studies import run_study as run
    from firmopt.runs import RayExecutor

    monkeypatch.setitem(sys.modules, "ray", None)  # what an environment without the extra looks like
    with pytest.raises(ImportError, match=r"pip install 'firmopt\[ray\]'"):
        RayExecutor()
    with pytest.raises(ImportError, match="needs Ray"):
        run("cross-dataset", "shadow", "quick", out=tmp_path, executor="ray", own_pool=False,
            pools=((None, save_grasps(tmp_path / "p.jsonl", example_grasps())),), progress=False)


def _lines(path):
    return [json.loads(x) for x in path.read_text().splitlines()]


@pytest.mark.slow
def test_ray_executor_reproduces_the_local_records(tmp_path, local_ray):
    kw = dict(objects=("cube",), n=2, n_boot=20, progress=False)
    local = run_study("aggregate", "realhand_l6", "quick", out=tmp_path / "local", **kw)
    remote = run_study("aggregate", "realhand_l6", "quick", out=tmp_path / "ray", executor="ray", workers=0, **kw)
    (pa,), (pb,) = ((tmp_path / run / "pools" / "realhand_l6" / "min_weight@adverse").glob("*/cube.jsonl")
                    for run in ("local", "ray"))
    assert pa.parent.name == pb.parent.name  # the same pool settings: the executor is not one of them
    a, b = _lines(pa), _lines(pb)
    assert sorted(g["id"] for g in a) == sorted(g["id"] for g in b) and len(a) == 2
    ra = {g["id"]: g["meta"]["certificate"]["eps_beta"] for g in a}
    rb = {g["id"]: g["meta"]["certificate"]["eps_beta"] for g in b}
    assert ra == pytest.approx(rb, abs=1e-9)
    sa = {r["key"]: r["result"] for r in _lines(tmp_path / "local" / "records" / "scores.jsonl")}
    sb = {r["key"]: r["result"] for r in _lines(tmp_path / "ray" / "records" / "scores.jsonl")}
    assert sa.keys() == sb.keys()
    for k in sa:
        if "eps" in sa[k]:
            assert sb[k]["eps"] == pytest.approx(sa[k]["eps"], abs=1e-12)
    assert [h.ours for h in remote.headline] == pytest.approx([h.ours for h in local.headline], abs=1e-9, nan_ok=True)

    # trials through Ray tasks, then resumed by the local sweep without rerunning anything
    from firmopt.grasp import load_grasps
    from firmopt.objects import get
    from firmopt.studies import config_for

    grasps = load_grasps(pb)
    cfg = config_for("predictive", "realhand_l6", "quick", out=tmp_path / "ray", executor="ray", workers=0, mus=(0.3, 0.7),
                     **kw)
    trials = simulate(cfg, grasps, {"cube": get("cube")}, ("shake",))
    recorded = _lines(tmp_path / "ray" / "records" / "trials.jsonl")
    assert len(trials) == len(recorded) == 4
    cfg_local = cfg.replace(out=tmp_path / "local", executor="local", workers=1)
    again = simulate(cfg_local, grasps, {"cube": get("cube")}, ("shake",))
    assert {k: t.directions_held for k, t in again.items()} == {k: t.directions_held for k, t in trials.items()}

    # cross-dataset scoring in Ray tasks (score_pool's record format, resumed by score_pool)
    pool_file = save_grasps(tmp_path / "examples.jsonl", example_grasps())
    res = run_study("cross-dataset", "shadow", "quick", out=tmp_path / "ray", executor="ray", workers=0, own_pool=False,
                    pools=((None, pool_file),), progress=False)
    ref = run_study("cross-dataset", "shadow", "quick", out=tmp_path / "local", own_pool=False, pools=((None, pool_file),),
                    progress=False)
    assert [h.ours for h in res.headline] == [h.ours for h in ref.headline]
    assert len(_lines(tmp_path / "ray" / "records" / "crosscorpus" / "examples.jsonl")) == 6
