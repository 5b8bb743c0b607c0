"""The run engine streams: units are read a bounded window ahead of the results, a log holds keys
and offsets (not records), tables are written row by row, and a pool streams through ``firmopt
certify`` with the same certificates, records and table as certifying each grasp in this process."""

from __future__ import annotations

import json
import time
import tracemalloc

import pytest
from firmopt.studies.bench_certify_pool import random_pool

from firmopt import friction as F
from firmopt.certificate import Certificate, certify
from firmopt.cli import main
from firmopt.cli.certify import TABLE_COLUMNS
from firmopt.grasp import GraspFormatError, iter_grasps, load_grasps, save_grasps
from firmopt.records import csv_table, markdown_table, write_table
from firmopt.runs import LocalExecutor, RunLog, execute, fingerprint
from firmopt.runs.executors import WINDOW_PER_WORKER

FP = fingerprint({"test": "streaming"})


class Counted:
    """An iterator over ``range(n)`` that counts how far it was consumed."""

    def __init__(self, n: int):
        self.n, self.taken = n, 0

    def __iter__(self):
        return self

    def __next__(self) -> int:
        if self.taken >= self.n:
            raise StopIteration
        self.taken += 1
        return self.taken - 1


def _slow_first(x):
    # unit 0 finishes last: in input order every later result waits for it
    time.sleep(0.6 if x == 0 else 0.002)
    return {"id": x, "settings": FP}


@pytest.mark.parametrize("ordered", [True, False])
@pytest.mark.parametrize("workers,chunksize", [(1, 1), (2, 1), (2, 3)])
def test_the_engine_reads_units_a_bounded_window_ahead(tmp_path, workers, chunksize, ordered):
    n = 120
    units = Counted(n)
    window = 1 if workers == 1 else WINDOW_PER_WORKER * workers * chunksize
    ahead = []

    def record(result):
        ahead.append(units.taken - len(ahead))  # units read but not yet appended, this one included
        return result

    with RunLog(tmp_path / "log.jsonl", key=lambda r: r["id"], settings=FP) as log:
        execute(_slow_first, units, log, executor=LocalExecutor(workers), chunksize=chunksize, ordered=ordered,
                record=record)
        assert len(log) == n and sorted(r["id"] for r in log.records()) == list(range(n))
        if ordered:
            assert [r["id"] for r in log.records()] == list(range(n))
    assert max(ahead) <= window, (max(ahead), window)
    assert units.taken == n


def test_a_log_keeps_offsets_not_records(tmp_path):
    path = tmp_path / "log.jsonl"
    pad = "x" * 4000
    n = 1500
    tracemalloc.start()
    try:
        with RunLog(path, key=lambda r: r["id"], settings=FP) as log:
            before = tracemalloc.get_traced_memory()[0]
            for k in range(n):
                log.append({"id": k, "pad": pad, "v": k / 7, "settings": FP})
            grown = tracemalloc.get_traced_memory()[0] - before
            # a record held in memory costs > 4 KB; a key and an offset a few hundred bytes at most
            assert grown < n * 400, grown
            assert log.get(17) == {"id": 17, "pad": pad, "v": 17 / 7, "settings": FP}
            log.append({"id": 17, "pad": "", "v": -1.0, "settings": FP})  # supersedes: moves to its line
        with RunLog(path, key=lambda r: r["id"], settings=FP) as again:
            before = tracemalloc.get_traced_memory()[0]
            grown = 0
            ids = []
            for r in again.records():
                ids.append(r["id"])
                grown = max(grown, tracemalloc.get_traced_memory()[0] - before)
            assert grown < n * 400 + 64 * 1024, grown
    finally:
        tracemalloc.stop()
    assert ids == [k for k in range(n) if k != 17] + [17]
    assert again.get(17)["v"] == -1.0 and again.get(16)["v"] == 16 / 7 and again.get(n) is None


def test_write_table_streams_the_same_files_as_the_whole_tables(tmp_path):
    rows = [{"a": k, "b": k / 3, "c": None if k % 2 else "s,t", "d": k % 3 == 0} for k in range(25)]
    md, csv = write_table(tmp_path / "t", iter(rows), ["a", "b", "c", "d"], title="T")
    assert md.read_text() == "**T**\n\n" + markdown_table(rows, ["a", "b", "c", "d"])
    assert csv.read_text() == csv_table(rows, ["a", "b", "c", "d"])
    # the columns default to the first row's keys, from an iterator too
    md, csv = write_table(tmp_path / "u", (dict(r) for r in rows))
    assert md.read_text() == markdown_table(rows) and csv.read_text().splitlines()[0] == "a,b,c,d"
    md, csv = write_table(tmp_path / "e", iter([]))
    assert md.read_text() == markdown_table([]) and csv.read_text() == csv_table([])


def test_a_jsonl_pool_is_read_lazily_with_the_same_records(tmp_path):
    pool = tmp_path / "pool.jsonl"
    grasps = random_pool(30, seed=5)
    save_grasps(pool, grasps)
    lazy = iter_grasps(pool)
    first = next(lazy)
    with open(pool, "a") as fh:  # read line by line: a line added after the start is still read
        fh.write(grasps[0].to_json() + "\n")
    assert [first, *lazy] == [*load_grasps(pool)[:30], grasps[0]] and first == grasps[0]
    lines = pool.read_text().splitlines()
    lines[2] = "{not json"
    pool.write_text("\n".join(lines) + "\n")
    lazy = iter_grasps(pool)
    assert [next(lazy), next(lazy)] == grasps[:2]  # the lines before a bad one are read before it
    with pytest.raises(GraspFormatError, match="line 3 is not valid JSON"):
        next(lazy)
    pool.write_text(lines[0].replace('"contacts"', '"contactsX"') + "\n")
    with pytest.raises(GraspFormatError, match=r"record 0: .*\(line 1 of the file\)"):
        list(iter_grasps(pool))


def test_a_pool_streams_through_certify_with_the_answers_of_certify(tmp_path, capsys):
    """Two workers, two priors, a table file: every record and row is the in-process certificate."""
    pool = tmp_path / "pool.jsonl"
    grasps = random_pool(36, seed=11)
    save_grasps(pool, grasps)
    records = tmp_path / "certs.jsonl"
    code = main(["certify", str(pool), "--prior", "adverse,nominal", "--q-beta", "none", "--workers", "2",
                 "--records", str(records), "--out", str(tmp_path / "table")])
    out, _ = capsys.readouterr()
    assert code == 0
    lines = [json.loads(x) for x in records.read_text().splitlines()]
    want_keys = [(g.id, p) for g in grasps for p in ("adverse", "nominal")]
    assert [(r["grasp_id"], r["prior_name"]) for r in lines] == want_keys
    want = {}
    for g in grasps:
        for p in ("adverse", "nominal"):
            want[g.id, p] = c = certify(g, F.PRESETS[p], q_beta_method=None)
            got = Certificate.from_dict(lines.pop(0))
            for f in ("eps_nom", "eps_beta", "l_star", "l_star_beta", "mu_star", "beta_c", "v_beta"):
                assert getattr(got, f) == pytest.approx(getattr(c, f), rel=1e-9, abs=1e-12), f
            assert got.certified == c.certified and got.status == c.status
    csv_rows = (tmp_path / "table.csv").read_text().splitlines()
    assert csv_rows[0] == ",".join(TABLE_COLUMNS) and len(csv_rows) == 1 + 72
    md_rows = [x for x in (tmp_path / "table.md").read_text().splitlines() if x.startswith("| ")][1:]
    assert [x.split(" | ")[0][2:] for x in md_rows] == [g.id for g in grasps for _ in range(2)]
    for p in ("adverse", "nominal"):
        cert = sum(want[g.id, p].certified for g in grasps)
        fc = sum(want[g.id, p].eps_nom > 0 for g in grasps)
        assert f"  {p:<10} {cert}/36 certified ({100.0 * cert / 36:.1f}%), {fc}/36 force-closed" in out
    # a rerun certifies nothing and writes the same table from the records
    before = (tmp_path / "table.md").read_text()
    assert main(["certify", str(pool), "--prior", "adverse,nominal", "--q-beta", "none", "--records", str(records),
                 "--out", str(tmp_path / "table")]) == 0
    assert len(records.read_text().splitlines()) == 72 and (tmp_path / "table.md").read_text() == before
    # without --records the certificates go through a temporary file: the same table
    assert main(["certify", str(pool), "--prior", "adverse,nominal", "--q-beta", "none",
                 "--out", str(tmp_path / "again")]) == 0
    assert (tmp_path / "again.md").read_text() == before


def test_a_grasp_listed_twice_is_certified_once(tmp_path, capsys):
    pool = tmp_path / "pool.jsonl"
    grasps = random_pool(5, seed=3)
    save_grasps(pool, grasps)
    records = tmp_path / "certs.jsonl"
    code = main(["certify", str(pool), str(pool), "--prior", "adverse", "--q-beta", "none", "--workers", "2",
                 "--records", str(records)])
    out, _ = capsys.readouterr()
    assert code == 0
    assert [json.loads(x)["grasp_id"] for x in records.read_text().splitlines()] == [g.id for g in grasps]
    rows = [x.split(" | ")[0][2:] for x in out.splitlines() if x.startswith("| ")][1:]
    assert rows == [g.id for g in grasps] * 2  # the table still lists every input row
