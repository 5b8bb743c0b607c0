"""Pool certification throughput and memory: ``firmopt certify POOL --workers W`` as a user runs it.

A reproducible pool of ``n`` random four-contact grasps (points on a 4 cm sphere, inward normals
tilted up to 30 degrees, so the pool mixes force-closed, friction-sensitive and open grasps) is
certified under one prior by the command line, in a subprocess whose resident memory (the parent
and its workers, from ``/proc``) is sampled while it runs. Reported per pool size: certificates
per second of wall time and the parent's and the largest worker's resident memory when 25, 50,
75 and 100 % of the records are written. Memory that stays flat from the small pool to the large
one is what lets a pool of ``10^4``-``10^5`` grasps be certified on a laptop.

    OMP_NUM_THREADS=1 python -m firmopt.studies.bench_certify_pool --sizes 1000,10000 --workers 2
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from firmopt.grasp import Grasp, save_grasps
from firmopt.wrench import ContactSet

from .bench_kills import children

__all__ = ["random_pool", "measure", "main"]

RADIUS = 0.04
MAX_TILT = np.radians(30.0)


def random_pool(n: int, seed: int = 0) -> list[Grasp]:
    """``n`` reproducible random grasps of four contacts on a sphere (see the module docstring)."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        d = rng.normal(size=(4, 3))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        inward = -d
        tilt = rng.normal(size=(4, 3))
        tilt -= np.sum(tilt * inward, axis=1, keepdims=True) * inward
        tilt /= np.linalg.norm(tilt, axis=1, keepdims=True)
        angle = rng.uniform(0.0, MAX_TILT, size=(4, 1))
        normals = np.cos(angle) * inward + np.sin(angle) * tilt
        out.append(Grasp(ContactSet(RADIUS * d, normals), object="sphere", provenance={"bench": "certify_pool", "index": i}))
    return out


def _rss_mb(pid: int) -> float:
    try:
        with open(f"/proc/{pid}/status") as fh:
            for line in fh:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except (FileNotFoundError, ProcessLookupError):
        pass
    return 0.0


def _lines(path: Path) -> int:
    try:
        with open(path, "rb") as fh:
            return sum(1 for _ in fh)
    except FileNotFoundError:
        return 0


def measure(n: int, workers: int, prior: str = "adverse", folder: Path | None = None) -> dict:
    """Certify a :func:`random_pool` of ``n`` grasps by the CLI; throughput and memory (see module)."""
    folder = Path(tempfile.mkdtemp(prefix="bench_certify_pool_")) if folder is None else folder
    folder.mkdir(parents=True, exist_ok=True)
    pool, records = folder / f"pool{n}.jsonl", folder / f"certs{n}.jsonl"
    save_grasps(pool, random_pool(n))
    records.unlink(missing_ok=True)
    argv = [sys.executable, "-m", "firmopt.cli", "certify", str(pool), "--prior", prior, "--q-beta", "none",
            "--workers", str(workers), "--records", str(records)]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    start = time.monotonic()
    log = folder / f"certify{n}.log"
    with open(log, "w") as err:  # a file, not a pipe: the progress bar must never block the run
        proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=err, env=env)
    marks, row = [0.25, 0.5, 0.75, 1.0], {"n": n, "workers": workers}
    parent_peak = worker_peak = 0.0
    while proc.poll() is None:
        parent = _rss_mb(proc.pid)
        worker = max((_rss_mb(c) for c in children(proc.pid)), default=0.0)
        parent_peak, worker_peak = max(parent_peak, parent), max(worker_peak, worker)
        done = _lines(records) / n
        while marks and done >= marks[0]:
            row[f"parent_mb_{int(100 * marks[0])}"] = round(parent, 1)
            row[f"worker_mb_{int(100 * marks[0])}"] = round(worker, 1)
            marks.pop(0)
        time.sleep(0.25)
    wall = time.monotonic() - start
    if proc.returncode != 0:
        raise RuntimeError(f"firmopt certify failed ({proc.returncode}): {log.read_text()[-500:]}")
    row.update(wall_s=round(wall, 1), certs_per_s=round(n / wall, 2), parent_mb_peak=round(parent_peak, 1),
               worker_mb_peak=round(worker_peak, 1), load=round(os.getloadavg()[0], 1))
    return row


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", default="1000,10000", help="pool sizes, comma-separated (default 1000,10000)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--prior", default="adverse")
    ap.add_argument("--out", type=Path, default=None, help="keep the pools and records in this folder")
    args = ap.parse_args(argv)
    sizes = [int(s) for s in args.sizes.split(",")]
    if any(s < 4 for s in sizes) or args.workers < 1:
        ap.error("--sizes must be integers >= 4 and --workers >= 1")
    for n in sizes:
        print(measure(n, args.workers, args.prior, args.out), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
