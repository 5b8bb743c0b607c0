"""The resumable-run engine: fingerprints, the record log, the executors and the loop that joins them."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from firmopt.runs import (FINGERPRINT_SCHEME, LocalExecutor, Progress, RunLog, RunMismatch, WorkerSetup, execute,
                          fingerprint, is_current_fingerprint, make_executor)


# ---------------------------------------------------------------------------------- fingerprints
def test_fingerprint_is_canonical_and_separates_settings():
    a = fingerprint({"beta": 0.9, "n_edges": 8, "prior": {"type": "normal", "mean": 0.7}})
    assert a == fingerprint({"prior": {"mean": 0.7, "type": "normal"}, "n_edges": 8, "beta": 0.9})  # key order
    assert a == fingerprint({"beta": np.float64(0.9), "n_edges": np.int64(8), "prior": {"type": "normal", "mean": 0.7}})
    assert a != fingerprint({"beta": 0.9, "n_edges": 6, "prior": {"type": "normal", "mean": 0.7}})
    assert a != fingerprint({"beta": 0.9 + 1e-15, "n_edges": 8, "prior": {"type": "normal", "mean": 0.7}})
    assert fingerprint({"x": (1, 2)}) == fingerprint({"x": [1, 2]}) and fingerprint({"x": math.inf}) != fingerprint({})
    assert a.startswith(FINGERPRINT_SCHEME + "-") and is_current_fingerprint(a)
    for old in ("3f2a9c1d0b7e6a55", "9a8b7c6d5e4f", '{"beta": 0.9}', None, 3, a + "0", a[:-1] + "g"):
        assert not is_current_fingerprint(old), old
    with pytest.raises(ValueError, match="settings must be a mapping"):
        fingerprint([("beta", 0.9)])


def test_fingerprint_is_the_same_in_another_process():
    """The stamp of a file must mean the same in the next run: no hash seed, no object ids."""
    settings = {"beta": 0.9, "mus": [0.2, 0.3], "prior": "adverse"}
    code = "import json, sys; from firmopt.runs import fingerprint; print(fingerprint(json.loads(sys.argv[1])))"
    env = dict(os.environ, PYTHONHASHSEED="123")
    other = subprocess.run([sys.executable, "-c", code, json.dumps(settings)], capture_output=True, text=True,
                           env=env, check=True).stdout.strip()
    assert other == fingerprint(settings)


# ---------------------------------------------------------------------------------- the log
def _log(path, **kw):
    return RunLog(path, key=lambda r: r["id"], **kw)


def test_log_appends_skips_and_resumes(tmp_path):
    path = tmp_path / "sub" / "log.jsonl"
    fp = fingerprint({"a": 1})
    log = _log(path, settings=fp).open()
    assert len(log) == 0 and not path.exists()
    rows = log.append([{"id": 1, "v": np.float64(0.5), "settings": fp}, {"id": 2, "v": math.nan, "settings": fp}])
    assert rows[0]["v"] == 0.5 and type(rows[0]["v"]) is float and rows[1]["v"] == "nan"  # as a resumed run reads it
    again = _log(path, settings=fp).open()
    assert 1 in again and 2 in again and 3 not in again and list(again.records()) == rows
    # a kill mid-line: the torn line is cut, and its unit counts as not done
    with open(path, "a") as fh:
        fh.write('{"id": 3, "v": 1.0, "settings": "' + fp + '"')
    resumed = _log(path, settings=fp).open()
    assert 3 not in resumed and path.read_text().count("\n") == 2
    resumed.append({"id": 3, "v": 1.0, "settings": fp})
    assert [json.loads(x)["id"] for x in path.read_text().splitlines()] == [1, 2, 3]


def test_log_refuses_other_settings_and_older_schemes(tmp_path):
    path = tmp_path / "log.jsonl"
    fp, other = fingerprint({"a": 1}), fingerprint({"a": 2})
    _log(path, settings=fp).open().append({"id": 1, "settings": fp})
    with pytest.raises(RunMismatch, match="holds runs of a test made with other settings .line 1."):
        _log(path, settings=other, mismatch="runs of a test made with other settings").open()
    _log(path).open().append({"id": 2, "settings": other})  # a shared log keeps several settings
    assert len(_log(path).open()) == 2
    for settings in (None, fp):  # a line stamped by the scheme before this one
        path.write_text(json.dumps({"id": 1, "settings": fp}) + "\n" + json.dumps({"id": 3, "settings": "3f2a9c1d0b7e6a55"}) + "\n")
        with pytest.raises(RunMismatch, match="line 2 .*earlier firmopt"):
            _log(path, settings=settings).open()
    assert issubclass(RunMismatch, ValueError)


def test_log_finished_predicate_and_supersede(tmp_path):
    path = tmp_path / "log.jsonl"
    fp = fingerprint({})
    log = _log(path, settings=fp, finished=lambda r: r["status"] != "error").open()
    log.append({"id": 1, "status": "error", "settings": fp})
    assert 1 not in log and 1 not in _log(path, settings=fp, finished=lambda r: r["status"] != "error").open()
    log.append({"id": 1, "status": "ok", "settings": fp})
    log.append({"id": 1, "status": "better", "settings": fp})
    assert _log(path, settings=fp).open().get(1)["status"] == "better"
    with pytest.raises(RuntimeError, match="open"):
        _log(tmp_path / "x.jsonl").append({"id": 1})


def test_log_without_a_file_keeps_records_in_memory():
    log = _log(None).open()
    log.append({"id": "a"})
    assert "a" in log and len(log) == 1


# ---------------------------------------------------------------------------------- executors
def _square(x):
    return x * x


def _pid(_unit):
    return os.getpid()


def _scaled(ctx, x):
    return ctx["scale"] * x, ctx["pid"]


def _build(scale):
    return {"scale": scale, "pid": os.getpid()}


def test_local_executor_orders_and_chunks():
    units = list(range(23))
    for workers in (1, 2):
        ex = LocalExecutor(workers)
        assert sorted(ex.map_unordered(_square, units, chunksize=4)) == [u * u for u in units]
        assert list(ex.map_ordered(_square, units, chunksize=3)) == [u * u for u in units]
        assert list(ex.map_unordered(_square, [])) == []
    assert set(LocalExecutor(1).map_unordered(_pid, range(3))) == {os.getpid()}
    assert os.getpid() not in set(LocalExecutor(2).map_unordered(_pid, range(4)))
    with pytest.raises(ValueError, match="workers must be an integer >= 1"):
        LocalExecutor(0)
    with pytest.raises(ValueError, match="executor must be one of"):
        make_executor("dask")
    assert make_executor(LocalExecutor(2)).workers == 2


def test_worker_setup_is_built_once_per_process():
    setup = WorkerSetup(_build, (3,))
    out = list(LocalExecutor(2).map_ordered(_scaled, range(12), setup=setup))
    assert [v for v, _ in out] == [3 * u for u in range(12)]
    assert len({pid for _, pid in out}) <= 2 and os.getpid() not in {pid for _, pid in out}
    # in the calling process the given context is used as is (nothing is rebuilt)
    here = list(LocalExecutor(1).map_ordered(_scaled, range(3), setup=setup, local={"scale": 5, "pid": -1}))
    assert here == [(0, -1), (5, -1), (10, -1)]


# ---------------------------------------------------------------------------------- the loop
FP = fingerprint({"test": "execute"})


def _unit_records(x):
    return [{"id": f"{x}-a", "x": x, "settings": FP}, {"id": f"{x}-b", "x": x, "settings": FP}]


def test_execute_appends_every_result_and_a_rerun_does_nothing_new(tmp_path):
    path = tmp_path / "log.jsonl"
    log = _log(path).open()
    execute(_unit_records, range(5), log, executor=LocalExecutor(2),
            progress=Progress(desc="t", unit="rec", total=10, enabled=False))
    lines = path.read_text().splitlines()
    assert len(lines) == 10 and len({json.loads(x)["id"] for x in lines}) == 10
    again = _log(path).open()
    todo = [x for x in range(7) if f"{x}-a" not in again]
    assert todo == [5, 6]
    execute(_unit_records, todo, again, ordered=True)
    assert [json.loads(x)["id"] for x in path.read_text().splitlines()[10:]] == ["5-a", "5-b", "6-a", "6-b"]
