"""The resumable-run engine: fingerprints, the record log, the executors and the loop that joins them."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from firmopt.runs import (FINGERPRINT_SCHEME, LocalExecutor, LogView, Progress, RunLocked, RunLog, RunMismatch,
                          WorkerSetup, execute, fingerprint, is_current_fingerprint, lock_path, make_executor)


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


def _reopen(path, **kw):
    """Open and close at once: what a resumed run finds in the file."""
    with _log(path, **kw) as log:
        return log


def test_log_appends_skips_and_resumes(tmp_path):
    path = tmp_path / "sub" / "log.jsonl"
    fp = fingerprint({"a": 1})
    with _log(path, settings=fp) as log:
        assert len(log) == 0 and not path.exists()
        rows = log.append([{"id": 1, "v": np.float64(0.5), "settings": fp}, {"id": 2, "v": math.nan, "settings": fp}])
    assert rows[0]["v"] == 0.5 and type(rows[0]["v"]) is float and rows[1]["v"] == "nan"  # as a resumed run reads it
    again = _reopen(path, settings=fp)
    assert 1 in again and 2 in again and 3 not in again and list(again.records()) == rows
    # a kill mid-line: the torn line is cut, and its unit counts as not done
    with open(path, "a") as fh:
        fh.write('{"id": 3, "v": 1.0, "settings": "' + fp + '"')
    with _log(path, settings=fp) as resumed:
        assert 3 not in resumed and path.read_text().count("\n") == 2
        resumed.append({"id": 3, "v": 1.0, "settings": fp})
    assert [json.loads(x)["id"] for x in path.read_text().splitlines()] == [1, 2, 3]


def test_a_line_missing_only_its_newline_is_not_done_on_any_read_path(tmp_path):
    """A kill after the record but before its newline: the record parses, yet it was not committed."""
    from firmopt.records import read_jsonl

    path = tmp_path / "log.jsonl"
    fp = fingerprint({})
    path.write_text(json.dumps({"id": 1, "settings": fp}) + "\n" + json.dumps({"id": 2, "settings": fp}))
    assert [r["id"] for r in read_jsonl(path, committed_only=True)] == [1]
    assert [r["id"] for r in read_jsonl(path)] == [1, 2]  # a file of records someone wrote without a final newline
    with _log(path, settings=fp) as log:
        assert 2 not in log and len(log) == 1  # not done: solved again, not lost
        log.append({"id": 2, "settings": fp})
    assert [json.loads(x)["id"] for x in path.read_text().splitlines()] == [1, 2]


def test_log_refuses_other_settings_and_older_schemes(tmp_path):
    path = tmp_path / "log.jsonl"
    fp, other = fingerprint({"a": 1}), fingerprint({"a": 2})
    with _log(path, settings=fp) as log:
        log.append({"id": 1, "settings": fp})
    with pytest.raises(RunMismatch, match="holds runs of a test made with other settings .line 1."):
        _log(path, settings=other, mismatch="runs of a test made with other settings").open()
    with _log(path) as shared:  # a shared log keeps several settings
        shared.append({"id": 2, "settings": other})
    assert len(_reopen(path)) == 2
    for settings in (None, fp):  # a line stamped by the scheme before this one
        path.write_text(json.dumps({"id": 1, "settings": fp}) + "\n" + json.dumps({"id": 3, "settings": "3f2a9c1d0b7e6a55"}) + "\n")
        with pytest.raises(RunMismatch, match="line 2 .*earlier firmopt"):
            _log(path, settings=settings).open()
    path.write_text(json.dumps({"id": 1, "settings": fp, "schema": "x/1"}) + "\n")
    with pytest.raises(RunMismatch, match="schema 'x/1', not 'x/2'"):
        _log(path, schema="x/2").open()
    assert issubclass(RunMismatch, ValueError)
    _log(path).open().close()  # a refused open released its lock


def test_log_finished_predicate_and_supersede(tmp_path):
    path = tmp_path / "log.jsonl"
    fp = fingerprint({})
    kw = dict(settings=fp, finished=lambda r: r["status"] != "error")
    with _log(path, **kw) as log:
        log.append({"id": 1, "status": "error", "settings": fp})
        log.append({"id": 2, "status": "ok", "settings": fp})
        assert 1 not in log
    assert 1 not in _reopen(path, **kw)
    with _log(path, **kw) as log:
        log.append({"id": 1, "status": "ok", "settings": fp})
        log.append({"id": 1, "status": "better", "settings": fp})
    got = _reopen(path, **kw)
    assert got.get(1)["status"] == "better" and [r["id"] for r in got.records()] == [2, 1]  # in the order of their lines
    with pytest.raises(RuntimeError, match="open"):
        _log(tmp_path / "x.jsonl").append({"id": 1})
    with pytest.raises(RuntimeError, match="open"):
        got.append({"id": 3})  # closed: no writing without the lock


def test_log_without_a_file_keeps_records_in_memory():
    with _log(None) as log:
        log.append({"id": "a"})
        assert "a" in log and len(log) == 1


# ---------------------------------------------------------------------------------- the view
def _viewed(tmp_path):
    fp = fingerprint({})
    view = LogView(tmp_path / "pool.jsonl", lambda r: r.get("grasp"))
    return (lambda: _log(tmp_path / "runs.jsonl", settings=fp, view=view)), fp


def test_the_view_is_the_logs_lines_and_is_rebuilt_after_a_kill(tmp_path):
    log_, fp = _viewed(tmp_path)
    pool = tmp_path / "pool.jsonl"
    with log_() as log:
        for k in range(4):
            log.append({"id": k, "settings": fp, **({"grasp": {"id": f"g{k}"}} if k != 2 else {})})
    full = pool.read_text()
    assert [json.loads(x)["id"] for x in full.splitlines()] == ["g0", "g1", "g3"]
    for damaged in (full.splitlines(keepends=True)[0],          # the kill came between a run line and its grasp
                    full[: len(full) - 5],                       # ... during the grasp line
                    ""):                                         # ... or the pool file was never written
        pool.write_text(damaged)
        log_().open().close()
        assert pool.read_text() == full
    pool.unlink()
    log_().open().close()
    assert pool.read_text() == full


def test_the_view_follows_its_log_and_a_view_without_a_log_is_refused(tmp_path):
    log_, fp = _viewed(tmp_path)
    pool = tmp_path / "pool.jsonl"
    pool.write_text('{"id":"someone else\'s grasp"}\n')
    with pytest.raises(RunMismatch, match="exists without its run log"):
        log_().open()
    assert pool.read_text() == '{"id":"someone else\'s grasp"}\n'  # refused, not overwritten
    pool.unlink()
    with log_() as log:
        log.append({"id": 0, "settings": fp, "grasp": {"id": "g0"}})
    pool.write_text(pool.read_text() * 2)  # a line the log does not back: the log is the truth
    log_().open().close()
    assert pool.read_text() == '{"id":"g0"}\n'


# ---------------------------------------------------------------------------------- the lock
def test_a_second_writer_is_refused_naming_the_first(tmp_path):
    path = tmp_path / "log.jsonl"
    code = ("import sys, time; from firmopt.runs import RunLog; log = RunLog(sys.argv[1], key=id).open(); "
            "print('locked', flush=True); time.sleep(60)")
    holder = subprocess.Popen([sys.executable, "-c", code, str(path)], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        with pytest.raises(RunLocked, match=rf"being written by another run \(pid {holder.pid} on .*: .*-c"):
            _log(path).open()
        assert lock_path(path).exists() and not path.exists()  # nothing was written by the refused run
    finally:
        holder.kill()
        holder.wait()
    _log(path).open().close()  # the kernel released the dead holder's lock: no stale lock
    with _log(path):
        with pytest.raises(RunLocked):
            _log(path).open()  # one writer per file, in one process too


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
    with _log(path) as log:
        execute(_unit_records, range(5), log, executor=LocalExecutor(2),
                progress=Progress(desc="t", unit="rec", total=10, enabled=False))
    lines = path.read_text().splitlines()
    assert len(lines) == 10 and len({json.loads(x)["id"] for x in lines}) == 10
    with _log(path) as again:
        todo = [x for x in range(7) if f"{x}-a" not in again]
        assert todo == [5, 6]
        execute(_unit_records, todo, again, ordered=True)
    assert [json.loads(x)["id"] for x in path.read_text().splitlines()[10:]] == ["5-a", "5-b", "6-a", "6-b"]


# ---------------------------------------------------------------------------------- orphans
def _alive(pid):
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(")")[-1].split()[0] != "Z"
    except FileNotFoundError:
        return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc to find the workers")
def test_workers_exit_when_the_parent_is_killed(tmp_path):
    """SIGKILL of a run (no cleanup code runs in it) leaves no worker process behind."""
    import signal
    import time

    code = ("import os, time\n"
            "from firmopt.runs import LocalExecutor\n"
            "def nap(x):\n"
            "    os.write(1, b'%d\\n' % os.getpid()); time.sleep(120)\n"  # one write: lines never interleave
            "if __name__ == '__main__':\n"
            "    list(LocalExecutor(2).map_unordered(nap, range(4)))\n")
    script = tmp_path / "nap.py"
    script.write_text(code)
    parent = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True, cwd=tmp_path)
    workers = []
    try:
        workers = [int(parent.stdout.readline()) for _ in range(2)]
        assert all(_alive(w) for w in workers) and parent.pid not in workers
        parent.send_signal(signal.SIGKILL)
        parent.wait()
        deadline = time.monotonic() + 10
        while any(_alive(w) for w in workers) and time.monotonic() < deadline:
            time.sleep(0.1)
        left = [w for w in workers if _alive(w)]
        assert not left, f"workers {left} outlived their parent {parent.pid}"
    finally:
        parent.kill()
        for w in workers:  # never leave a process of the test behind, even when it fails
            if _alive(w):
                os.kill(w, signal.SIGKILL)
