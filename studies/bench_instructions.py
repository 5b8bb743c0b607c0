"""Instructions per certificate, counted by valgrind (callgrind): a load-independent speed gauge.

Wall-clock medians on a shared, loaded machine move by tens of percent between two runs of the
same code; the number of instructions a certificate executes does not. Each case runs a Python
child under ``valgrind --tool=callgrind`` twice, certifying ``--n`` times and 0 times after the
same warm-up (imports, first calls); the difference divided by ``--n`` is the cost of one
certificate, imports and start-up excluded.

    python -m firmopt.studies.bench_instructions --n 100
    python -m firmopt.studies.bench_instructions --grasps cylinder_opposed,sphere_ring_low --full

Needs valgrind on the PATH. Instructions are not time (a cache miss costs more than an add), but
a cut in instructions on the same build is a cut in time.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

__all__ = ["instructions", "main"]

_CHILD = """
import sys
from firmopt import friction as F
from firmopt.certificate import certify
from firmopt.examples import example
grasp, prior, radii, n = example(sys.argv[1]), F.PRESETS[sys.argv[2]], sys.argv[3] == "1", int(sys.argv[4])
kw = {} if radii else {"radii": False}
for _ in range(5):
    certify(grasp, prior, q_beta_method=None, **kw)
for _ in range(n):
    certify(grasp, prior, q_beta_method=None, **kw)
"""


def _count(args: list[str], folder: Path) -> int:
    out = folder / "callgrind.out"
    cmd = ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", sys.executable, "-c", _CHILD, *args]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=dict(os.environ, OMP_NUM_THREADS="1"), check=False)
    found = re.search(r"Collected : (\d+)", proc.stderr)
    if proc.returncode != 0 or found is None:
        raise RuntimeError(f"valgrind failed ({proc.returncode}): {proc.stderr[-400:]}")
    return int(found.group(1))


def instructions(grasp: str, prior: str = "adverse", radii: bool = False, n: int = 100) -> int:
    """Instructions of one ``certify(example(grasp), PRESETS[prior], radii=radii, q_beta_method=None)``."""
    with tempfile.TemporaryDirectory(prefix="bench_instructions_") as tmp:
        base = _count([grasp, prior, "1" if radii else "0", "0"], Path(tmp))
        full = _count([grasp, prior, "1" if radii else "0", str(n)], Path(tmp))
    return round((full - base) / n)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--grasps", default="cylinder_opposed", help="built-in example grasps, comma-separated")
    ap.add_argument("--priors", default="adverse", help="presets, comma-separated (default adverse)")
    ap.add_argument("--full", action="store_true", help="the full certificate (default: sign-only, radii=False)")
    ap.add_argument("--n", type=int, default=100, help="certificates counted per case (default 100)")
    args = ap.parse_args(argv)
    if shutil.which("valgrind") is None:
        print("bench_instructions needs valgrind on the PATH", file=sys.stderr)
        return 2
    if args.n < 1:
        ap.error("--n must be >= 1")
    for grasp in args.grasps.split(","):
        for prior in args.priors.split(","):
            count = instructions(grasp, prior, radii=args.full, n=args.n)
            kind = "full" if args.full else "sign-only"
            print({"grasp": grasp, "prior": prior, "certificate": kind, "instructions": count}, flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
