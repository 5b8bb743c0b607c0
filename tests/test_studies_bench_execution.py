"""The execution benchmark's summary: fractions from hand-made records (closed forms), and one set
of columns on every row, also when the first row has no certified grasp."""

import math

import pytest

from firmopt.records import write_table
from firmopt.studies.bench_execution import summarize

MUS = (0.7, 0.3)


def _rec(obj, certified, lifts=(True, False), shake=True, pads=(True, True)):
    rec = {"hand": "leap", "object": obj, "status": "converged", "certified": certified, "wall_time": 0.1}
    if certified:
        rec["trials"] = {"targets": {"hand_lift": list(lifts), "hand_shake": shake, "penetration": 4e-4,
                                     "force_error": 0.1}, "pads": list(pads)}
    return rec


def test_rows_share_their_columns_when_the_first_object_has_no_certified_grasp(tmp_path):
    records = [_rec("a_box", False), _rec("b_can", True), _rec("b_can", True, lifts=(True, True), shake=False)]
    rows = summarize(records, MUS, shake_mu=0.6, by_object=True)
    assert [r["object"] for r in rows] == ["a_box", "b_can"]
    assert list(rows[0]) == list(rows[1])
    assert math.isnan(rows[0]["shake_new@0.6"]) and math.isnan(rows[0]["lift_new@0.3"])
    b = rows[1]
    assert b["shake_new@0.6"] == 0.5 and b["lift_new@0.7"] == 1.0 and b["lift_new@0.3"] == 0.5
    assert b["pen_mm"] == pytest.approx(0.4) and b["n_certified"] == 2
    md, _ = write_table(tmp_path / "objects", rows)
    assert "shake_new@0.6" in md.read_text().splitlines()[0]  # the table has the column although row 1 is empty
