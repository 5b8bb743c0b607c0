"""Kill the commands hard and often: the resumed files equal an uninterrupted run's, nothing is lost or
written twice, no worker outlives its parent, and a second writer of one output is refused.

The kill harness is the benchmark's (``firmopt.studies.bench_kills``, which reports the counts of
100 kills); here at least 20 kills, spread over a pool (``firmopt synthesize``) and a sweep
(``firmopt validate``).
"""

from __future__ import annotations

import json
import random
import subprocess
import sys
import time

import pytest

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(not sys.platform.startswith("linux"), reason="finds the workers in /proc")]


@pytest.fixture(scope="module")
def bench():
    from firmopt.studies import bench_kills

    return bench_kills


def test_random_kills_of_a_pool_and_a_sweep_lose_and_duplicate_nothing(tmp_path, bench):
    rng = random.Random(20240611)
    pool_ref = tmp_path / "reference-synthesize"
    reports = []
    for work in bench.workloads(pool_ref / "pool.jsonl", n=6, workers=2):
        ref, duration = bench.reference(work, tmp_path / f"reference-{work.name}")
        assert all(ref.values()), work.name  # the reference wrote records to compare with
        reports.append(bench.kill_trials(work, ref, duration, kills=10, root=tmp_path, rng=rng, max_kills_per_trial=5))
    summary = {r.workload: {f: getattr(r, f) for f in ("kills", "with_workers", "trials", "lost", "duplicated",
                                                        "differing", "orphans", "refused")} for r in reports}
    print(json.dumps(summary))
    assert sum(r.kills for r in reports) >= 20
    assert all(r.with_workers for r in reports), summary  # kills that left workers to reap, not only start-ups
    for r in reports:
        assert r.clean, (summary[r.workload], r.notes)


def test_random_kills_of_a_pool_certification_lose_and_duplicate_nothing(tmp_path, bench):
    """``firmopt certify POOL --workers 2 --records``: the streamed run resumes to the uninterrupted one's records."""
    from firmopt.studies.bench_certify_pool import random_pool

    from firmopt.grasp import save_grasps

    pool = save_grasps(tmp_path / "pool.jsonl", random_pool(150, seed=2))
    work = bench.certify_workload(pool, workers=2)
    ref, duration = bench.reference(work, tmp_path / "reference")
    assert len(ref["certs.jsonl"]) == 300
    r = bench.kill_trials(work, ref, duration, kills=8, root=tmp_path, rng=random.Random(7), max_kills_per_trial=4)
    summary = {f: getattr(r, f) for f in ("kills", "with_workers", "trials", "lost", "duplicated", "differing",
                                          "orphans", "refused")}
    print(json.dumps(summary))
    assert r.kills >= 8 and r.with_workers, summary
    assert r.clean, (summary, r.notes)


def test_a_second_synthesize_on_one_pool_is_refused_naming_the_first(tmp_path, bench):
    out = tmp_path / "pool.jsonl"
    argv = [sys.executable, "-m", "firmopt.cli", "synthesize", "--hand", "realhand_l6", "--object", "cube", "--out", str(out),
            "--quiet", "-n"]
    first = subprocess.Popen(argv + ["200"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    try:
        lock = tmp_path / "pool.runs.jsonl.lock"
        deadline = time.monotonic() + 120
        while not (lock.exists() and lock.read_text().strip()) and first.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert first.poll() is None, "the first run ended before the second could try"
        second = subprocess.run(argv + ["3"], capture_output=True, text=True, cwd=tmp_path, timeout=300)
        assert first.poll() is None, "the first run ended before the second could try"
        assert second.returncode != 0
        assert f"being written by another run (pid {first.pid} on " in second.stderr
        assert "synthesize" in second.stderr.split("being written by another run", 1)[1]  # the other's command
    finally:
        first.kill()
        first.wait()
    runs = [json.loads(x) for x in (tmp_path / "pool.runs.jsonl").read_text().splitlines()]
    seeds = [r["seed"] for r in runs]
    assert len(set(seeds)) == len(seeds) and set(seeds) <= set(range(200))  # each seed once, by the first run only
    assert len(out.read_text().splitlines()) <= sum(r["status"] == "converged" for r in runs)  # the view lags at most
