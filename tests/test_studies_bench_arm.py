"""The arm benchmark's summary: fractions and rates from hand-made records (closed forms)."""

import pytest

from firmopt.studies.bench_arm import summarize


def _rec(mode, obj, accepted, reachable, certified, t):
    return {"mode": mode, "object": obj, "accepted": accepted, "reachable": reachable, "certified": certified,
            "time_s": t}


def test_summary_fractions_and_rates():
    records = [
        _rec("floating", "a", True, True, True, 1.0),
        _rec("floating", "a", True, False, False, 2.0),
        _rec("floating", "b", False, False, False, 3.0),
        _rec("arm", "a", True, True, True, 0.5),
        _rec("arm", "b", True, True, False, 1.5),
    ]
    rows = {(r["mode"], r["object"]): r for r in summarize(records)}
    f = rows[("floating", "all")]
    assert f["seeds"] == 3 and f["accepted"] == pytest.approx(2 / 3) and f["reachable"] == pytest.approx(0.5)
    assert f["certified"] == pytest.approx(1 / 3) and f["median_s"] == pytest.approx(1.5)
    assert f["certified_per_s"] == pytest.approx(1 / 6.0)
    a = rows[("arm", "all")]
    assert a["accepted"] == 1.0 and a["certified_per_s"] == pytest.approx(1 / 2.0) and a["median_s"] == 1.0
    assert rows[("floating", "b")]["median_s"] != rows[("floating", "b")]["median_s"]  # nan: nothing accepted
