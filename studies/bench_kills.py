"""Benchmark of resumability under SIGKILL: random kills of running commands, resumed, checked.

Each *trial* runs a command (a workload: ``firmopt synthesize`` of a pool, ``firmopt validate`` of
its grasps, ``firmopt certify`` of a random pool) into a fresh folder, SIGKILLs it at a random moment (the parent process only, as a
crash or the OOM killer would), restarts it, and so on until a run finishes by itself; the files
it leaves are then compared with those of one uninterrupted run. Per kill it also records the
worker processes alive just before the kill and whether any outlived the parent by more than
:data:`ORPHAN_GRACE` seconds, and whether the restart was refused (a lock left behind).

Counts per workload: kills (and how many of them left worker processes to reap), trials, records lost (a key of the reference missing), records
duplicated (a key written twice), records that differ from the reference (beyond timings and
round-off), orphan workers, refused restarts.

    OMP_NUM_THREADS=1 python -m firmopt.studies.bench_kills --kills 100 --out bench_kills

Only Linux (the workers are found in ``/proc``).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

__all__ = ["Workload", "KillReport", "workloads", "certify_workload", "reference", "kill_trials", "strip_timings",
           "TIMINGS", "main"]

#: Seconds a worker may take to exit after its parent was killed before it counts as an orphan.
ORPHAN_GRACE = 10.0
#: Fields that hold measured durations (they differ between any two runs).
TIMINGS = frozenset({"wall_time", "certify_time", "elapsed", "build_time", "time", "nlp_wall_time"})


@dataclass(frozen=True)
class Workload:
    """A command and the record files it writes, with the key of a record in each.

    ``argv(folder)`` is the command line writing into ``folder``; ``files`` maps a file (relative
    to the folder) to ``key(record)``.
    """

    name: str
    argv: Callable[[Path], list[str]]
    files: dict[str, Callable[[dict], tuple]]


def workloads(pool: Path, n: int = 6, workers: int = 2) -> list[Workload]:
    """The pool workload (``n`` seeds of RealHand L6 on the cube) and the sweep of the grasps in ``pool``."""
    py = [sys.executable, "-m", "firmopt.cli"]
    synth = Workload("synthesize", lambda d: py + ["synthesize", "--hand", "realhand_l6", "--object", "cube", "-n", str(n),
                                                   "--workers", str(workers), "--out", str(d / "pool.jsonl"), "--quiet"],
                     {"pool.jsonl": lambda r: (r["id"],), "pool.runs.jsonl": lambda r: (r["seed"],)})
    sweep = Workload("validate", lambda d: py + ["validate", str(pool), "--mus", "0.3,0.7", "--protocol", "shake",
                                                 "--workers", str(workers), "--out", str(d / "v"), "--quiet"],
                     {"v/trials.jsonl": lambda r: (r["grasp_id"], r["protocol"], r["mu"])})
    return [synth, sweep]


def certify_workload(pool: Path, workers: int = 2) -> Workload:
    """``firmopt certify`` of the grasps in ``pool`` under both presets into a record file (no Q_beta)."""
    py = [sys.executable, "-m", "firmopt.cli"]
    return Workload("certify", lambda d: py + ["certify", str(pool), "--prior", "adverse,nominal", "--q-beta", "none",
                                               "--workers", str(workers), "--records", str(d / "certs.jsonl")],
                    {"certs.jsonl": lambda r: (r["grasp_id"], r["prior_name"], r["settings"])})


@dataclass
class KillReport:
    """What the kills of one workload did (see the module docstring)."""

    workload: str
    kills: int = 0
    with_workers: int = 0
    trials: int = 0
    lost: int = 0
    duplicated: int = 0
    differing: int = 0
    orphans: int = 0
    refused: int = 0
    notes: list[str] = field(default_factory=list)

    @property
    def clean(self) -> bool:
        return not (self.lost or self.duplicated or self.differing or self.orphans or self.refused)


def _env() -> dict:
    return dict(os.environ, OMP_NUM_THREADS="1")


def _run(argv: list[str], folder: Path) -> subprocess.Popen:
    folder.mkdir(parents=True, exist_ok=True)
    log = open(folder / "stderr.log", "ab")
    return subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=log, cwd=folder, env=_env(), start_new_session=True)


def reference(work: Workload, folder: Path) -> tuple[dict[str, dict], float]:
    """One uninterrupted run: its records per file (by key) and its wall time."""
    t0 = time.perf_counter()
    proc = _run(work.argv(folder), folder)
    if proc.wait() != 0:
        raise RuntimeError(f"{work.name}: the reference run failed ({(folder / 'stderr.log').read_text()[-400:]})")
    return {f: _records(folder / f, key)[0] for f, key in work.files.items()}, time.perf_counter() - t0


def _records(path: Path, key) -> tuple[dict, int]:
    """Records by key, and how many keys occur more than once."""
    out, dup = {}, 0
    if path.exists():
        for line in path.read_text().splitlines():
            if line.strip():
                r = json.loads(line)
                k = key(r)
                dup += k in out
                out[k] = r
    return out, dup


def strip_timings(x):
    """``x`` (a JSON record) without its measured durations (:data:`TIMINGS`), at every depth."""
    if isinstance(x, dict):
        return {k: strip_timings(v) for k, v in x.items() if k not in TIMINGS}
    if isinstance(x, list):
        return [strip_timings(v) for v in x]
    return x


def _same(a, b, tol: float = 1e-9) -> bool:
    """Equal up to round-off (a certificate's QP distance can move by an ulp between processes)."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k], tol) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same(x, y, tol) for x, y in zip(a, b))
    if isinstance(a, float) and isinstance(b, (int, float)) and not isinstance(b, bool):
        return a == b or (math.isnan(a) and math.isnan(b)) or abs(a - b) <= tol * max(1.0, abs(a), abs(b))
    return a == b


def children(pid: int) -> list[int]:
    """The processes whose parent is ``pid`` (from ``/proc``)."""
    out = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as fh:
                    fields = fh.read().rsplit(")", 1)[1].split()
            except (FileNotFoundError, ProcessLookupError, IndexError):
                continue
            if int(fields[1]) == pid:
                out.append(int(entry))
    return out


def alive(pid: int) -> bool:
    """Whether ``pid`` is a live process (not gone, not a zombie)."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except (FileNotFoundError, ProcessLookupError):
        return False


def _kill_and_watch(proc: subprocess.Popen, report: KillReport) -> None:
    workers = children(proc.pid)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    report.kills += 1
    report.with_workers += bool(workers)
    deadline = time.monotonic() + ORPHAN_GRACE
    while any(alive(w) for w in workers) and time.monotonic() < deadline:
        time.sleep(0.05)
    left = [w for w in workers if alive(w)]
    if left:
        report.orphans += len(left)
        report.notes.append(f"workers {left} outlived their parent {proc.pid}")
        for w in left:  # leave nothing behind
            os.kill(w, signal.SIGKILL)


def _wait_for_workers(proc: subprocess.Popen, timeout: float) -> None:
    """Return once ``proc`` has a child process, has ended, or ``timeout`` seconds have passed."""
    deadline = time.monotonic() + timeout
    while proc.poll() is None and not children(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.02)


def kill_trials(work: Workload, ref: dict[str, dict], duration: float, kills: int, root: Path,
                rng: random.Random, max_kills_per_trial: int = 6) -> KillReport:
    """At least ``kills`` SIGKILLs of ``work``, each at a random moment of its run, over fresh trials.

    Kills alternate between two clocks. Odd kills come ``U(0.2, 1.1) * duration`` after the start
    (``duration``: the uninterrupted run's wall time), so they fall in start-up, mid-run and write
    phases alike; even kills come ``U(0, 0.5) * duration`` after the first worker appears, so some
    kills always leave workers to reap however slow the start-up is on a loaded machine. After
    ``max_kills_per_trial`` kills the trial is let finish. Every finished trial is compared with
    ``ref`` (:func:`reference`).
    """
    report = KillReport(work.name)
    while report.kills < kills:
        folder = root / f"{work.name}-{report.trials}"
        shutil.rmtree(folder, ignore_errors=True)
        report.trials += 1
        in_trial = 0
        while True:
            proc = _run(work.argv(folder), folder)
            if in_trial < max_kills_per_trial and report.kills < kills:
                after_workers = report.kills % 2 == 1
                if after_workers:
                    _wait_for_workers(proc, timeout=2 * duration)
                try:
                    rc = proc.wait(timeout=rng.uniform(0.0, 0.5) * duration if after_workers
                                   else rng.uniform(0.2, 1.1) * duration)
                except subprocess.TimeoutExpired:
                    _kill_and_watch(proc, report)
                    in_trial += 1
                    continue
            else:
                rc = proc.wait()
            if rc != 0:
                err = (folder / "stderr.log").read_text()
                report.refused += "being written by another run" in err
                report.notes.append(f"{work.name} trial {report.trials}: exit {rc}: {err[-300:]}")
            break
        for name, key in work.files.items():
            got, dup = _records(folder / name, key)
            want = ref[name]
            report.duplicated += dup
            report.lost += len(set(want) - set(got))
            report.differing += sum(not _same(strip_timings(got[k]), strip_timings(want[k])) for k in set(got) & set(want))
            report.differing += len(set(got) - set(want))
    return report


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--kills", type=int, default=100, help="kills in all, shared by the workloads (default 100)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the kill moments")
    ap.add_argument("--out", type=Path, default=Path("bench_kills"), help="working folder (replaced)")
    args = ap.parse_args(argv)
    if not sys.platform.startswith("linux"):
        print("bench_kills needs Linux (/proc)", file=sys.stderr)
        return 2
    shutil.rmtree(args.out, ignore_errors=True)
    rng = random.Random(args.seed)
    synth_ref_dir = args.out / "reference-synthesize"
    reports = []
    from firmopt.grasp import save_grasps

    from .bench_certify_pool import random_pool  # (it imports this module)

    certify_pool = save_grasps(args.out / "certify-pool.jsonl", random_pool(200, seed=1))
    works = [*workloads(synth_ref_dir / "pool.jsonl"), certify_workload(certify_pool)]
    for k, work in enumerate(works):
        ref, duration = reference(work, args.out / f"reference-{work.name}")
        share = args.kills // len(works) + (k < args.kills % len(works))
        reports.append(kill_trials(work, ref, duration, share, args.out, rng))
        r = reports[-1]
        print(f"{r.workload}: reference {duration:.1f} s; {r.kills} kills ({r.with_workers} with live workers) over "
              f"{r.trials} trials: {r.lost} lost, "
              f"{r.duplicated} duplicated, {r.differing} differing records, {r.orphans} orphan workers, "
              f"{r.refused} refused restarts", flush=True)
        for note in r.notes:
            print(f"  {note}")
    total = {f: sum(getattr(r, f) for r in reports) for f in ("kills", "with_workers", "lost", "duplicated", "differing",
                                                              "orphans", "refused")}
    print("all: " + ", ".join(f"{v} {k}" for k, v in total.items()))
    return 0 if all(r.clean for r in reports) else 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
