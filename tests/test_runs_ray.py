"""``--executor ray`` on every command with ``--workers``: a local Ray instance gives the local records.

Ray is an optional extra (``pip install 'firmopt[ray]'``); without it only the error message is tested
and the Ray run is skipped, saying so.
"""

from __future__ import annotations

import json
import math
import sys

import pytest

from firmopt.cli import main
from firmopt.studies.bench_kills import strip_timings


def test_ray_missing_is_a_clear_error_on_every_command(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # what an environment without the extra looks like
    from firmopt.examples import example_grasps
    from firmopt.grasp import save_grasps

    pool = save_grasps(tmp_path / "p.jsonl", example_grasps()[:1])
    for argv in (["certify", "--executor", "ray"], ["synthesize", "--executor", "ray", "--out", str(tmp_path / "s.jsonl")],
                 ["validate", str(pool), "--executor", "ray", "--out", str(tmp_path / "v")]):
        assert main(argv) != 0
        assert "pip install 'firmopt[ray]'" in capsys.readouterr().err, argv
    assert main(["certify", "--workers", "0"]) == 1
    assert "--workers must be >= 1 for the local executor" in capsys.readouterr().err


def _lines(path):
    return [json.loads(x) for x in path.read_text().splitlines()]


def _by(records, *fields):
    return {tuple(r[f] for f in fields): strip_timings(r) for r in records}


def _assert_same(a, b, path="record", floats=True):
    """Equal records, floats to round-off: a seed solved in this (long-lived) test process and in a
    fresh Ray worker may differ by ~1e-10 (Coal's process-wide state; ARCHITECTURE.md, decisions).
    ``floats=False`` compares everything but the floats (MuJoCo trials amplify that round-off in
    their continuous measurements; their outcomes, flags and reasons must still agree)."""
    if isinstance(a, dict) and isinstance(b, dict):
        assert a.keys() == b.keys(), path
        for k in a:
            _assert_same(a[k], b[k], f"{path}.{k}", floats)
    elif isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        assert len(a) == len(b), path
        for k, (u, v) in enumerate(zip(a, b)):
            _assert_same(u, v, f"{path}[{k}]", floats)
    elif isinstance(a, float) or isinstance(b, float):
        assert not floats or math.isclose(a, b, rel_tol=1e-6, abs_tol=1e-8) or (math.isnan(a) and math.isnan(b)), f"{path}: {a} vs {b}"
    else:
        assert a == b, f"{path}: {a!r} vs {b!r}"


@pytest.mark.slow
def test_synthesize_certify_validate_on_ray_write_the_local_records(tmp_path, local_ray, capsys):
    runs = {}
    for name, extra in (("local", []), ("ray", ["--executor", "ray", "--workers", "0"])):
        d = tmp_path / name
        pool = d / "pool.jsonl"
        assert main(["synthesize", "-n", "2", "--out", str(pool), "--quiet", *extra]) == 0
        assert main(["certify", str(pool), "--records", str(d / "certs.jsonl"), "--q-beta", "none", *extra]) == 0
        assert main(["validate", str(pool), "--mus", "0.3,0.7", "--protocol", "shake", "--out", str(d / "v"), "--quiet",
                     *extra]) == 0
        runs[name] = d
    capsys.readouterr()
    a, b = runs["local"], runs["ray"]
    # the same grasps (synthesis is deterministic per seed), in seed or completion order
    _assert_same(_by(_lines(a / "pool.jsonl"), "id"), _by(_lines(b / "pool.jsonl"), "id"))
    assert len(_lines(a / "pool.jsonl")) == 2
    _assert_same(_by(_lines(a / "pool.runs.jsonl"), "seed"), _by(_lines(b / "pool.runs.jsonl"), "seed"))
    certs = _lines(b / "certs.jsonl")
    assert [(r["grasp_id"], r["prior_name"]) for r in certs] == [(g["id"], p) for g in _lines(b / "pool.jsonl")
                                                                   for p in ("nominal", "adverse")]  # input order
    _assert_same(_by(certs, "grasp_id", "prior_name"), _by(_lines(a / "certs.jsonl"), "grasp_id", "prior_name"))
    ta, tb = (_lines(d / "v" / "trials.jsonl") for d in (a, b))
    assert len(ta) == 4
    _assert_same(_by(ta, "grasp_id", "protocol", "mu"), _by(tb, "grasp_id", "protocol", "mu"), floats=False)
    # a rerun on Ray finds everything done and runs nothing
    before = (b / "certs.jsonl").read_text()
    assert main(["certify", str(b / "pool.jsonl"), "--records", str(b / "certs.jsonl"), "--q-beta", "none",
                 "--executor", "ray"]) == 0
    assert (b / "certs.jsonl").read_text() == before
