"""Import reports and imported pools: counts, invariants, serialization."""

from __future__ import annotations

import json

import numpy as np

from firmopt.datasets.pool import ImportedPool, ImportReport, Skip, write_report
from firmopt.grasp import Grasp, load_grasps, save_grasps
from firmopt.wrench import ContactSet


def _grasp(k):
    return Grasp(ContactSet(np.eye(3) * (k + 1), -np.eye(3)), object="cube", id=f"g{k}")


def _report():
    rep = ImportReport(source="test", root="/data", settings={"tol": 0.005})
    rep.kept("a")
    rep.kept("a", ["far"])
    rep.skipped(Skip("/data/a.npy", 2, "a", "bad scale", "scale = -1"))
    rep.kept("b", ["far", "odd"])
    rep.skipped(Skip("/data/b.npy", 0, "b", "nan"))
    rep.skipped(Skip("/data/b.npy", 3, "b", "nan"))
    return rep


def test_counts_and_invariant():
    rep = _report()
    assert rep.records == 6 and rep.imported == 3
    assert rep.records == rep.imported + len(rep.skips)
    assert rep.skipped_by_reason() == {"bad scale": 1, "nan": 2}
    assert rep.flags == {"far": 2, "odd": 1}
    a, b = rep.per_object["a"], rep.per_object["b"]
    assert (a["records"], a["imported"], dict(a["skipped"]), dict(a["flags"])) == (3, 2, {"bad scale": 1}, {"far": 1})
    assert (b["records"], b["imported"], dict(b["skipped"])) == (3, 1, {"nan": 2})


def test_skip_message_names_file_and_index():
    s = Skip("/data/a.npy", 2, "a", "bad scale", "scale = -1")
    assert str(s) == "/data/a.npy: grasp 2: bad scale (scale = -1)"
    assert str(Skip("/x.npy", 0, "o", "nan")) == "/x.npy: grasp 0: nan"


def test_summary_table_has_a_row_per_object_and_totals():
    text = _report().summary()
    lines = [ln for ln in text.splitlines() if ln.startswith("|")]
    assert lines[0] == "| object | records | imported | skipped: bad scale | skipped: nan | flagged: far | flagged: odd |"
    assert lines[2] == "| a | 3 | 2 | 1 | 0 | 1 | 0 |"
    assert lines[3] == "| b | 3 | 1 | 0 | 2 | 1 | 1 |"
    assert lines[4] == "| all | 6 | 3 | 1 | 2 | 2 | 1 |"


def test_report_json_round_trip(tmp_path):
    path = write_report(tmp_path / "r.json", _report())
    d = json.loads(path.read_text())
    assert d["records"] == 6 and d["imported"] == 3 and d["skipped"] == {"bad scale": 1, "nan": 2}
    assert d["skips"][0] == {"file": "/data/a.npy", "index": 2, "object": "a", "reason": "bad scale",
                             "detail": "scale = -1"}
    assert d["per_object"]["b"]["flags"] == {"far": 1, "odd": 1}
    assert d["settings"] == {"tol": 0.005}


def test_imported_pool_is_a_list_with_a_report(tmp_path):
    rep = _report()
    pool = ImportedPool([_grasp(k) for k in range(3)], rep)
    assert isinstance(pool, list) and len(pool) == 3 and pool.report is rep
    back = load_grasps(save_grasps(tmp_path / "p.jsonl", pool))
    assert [g.id for g in back] == ["g0", "g1", "g2"]
