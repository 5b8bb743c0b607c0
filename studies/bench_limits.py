"""Benchmark behind the input limits: the signed radius against the number of primitive wrenches.

For random contact sets on a sphere (``n`` contacts x ``n_edges`` cone edges, ``m = n n_edges``
primitive wrenches) it times :func:`firmopt.inscribed.signed_radius` with qhull (the default) and
with the facet-free LP method, and reports the median seconds per call, the LPs the LP method used
and whether the two agree. This is what sets :data:`firmopt.inscribed.MAX_GENERATORS`: both methods
grow super-linearly in ``m`` and neither scales to thousands of wrenches, so larger inputs are
refused up front (with the limit in the message) instead of running for minutes.

    OMP_NUM_THREADS=1 python -m firmopt.studies.bench_limits --contacts 4 10 20 40 64 --lp-contacts 4 10
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from firmopt.inscribed import MAX_GENERATORS, signed_radius
from firmopt.wrench import ContactSet

__all__ = ["sphere_contacts", "time_radius", "main"]


def sphere_contacts(n: int, seed: int, radius: float = 0.05) -> ContactSet:
    """``n`` random contacts on a sphere with inward normals (force-closed for ``n >= 4`` generically)."""
    rng = np.random.default_rng(seed)
    p = rng.normal(size=(n, 3))
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    return ContactSet(radius * p, -p)


def time_radius(n: int, method: str, n_edges: int = 8, mu: float = 0.5, repeats: int = 3) -> dict:
    """Median seconds of ``signed_radius`` over ``repeats`` contact sets of ``n`` contacts."""
    times, lps, values = [], [], []
    for seed in range(repeats):
        W = sphere_contacts(n, seed).basis(n_edges).W(mu)
        t0 = time.perf_counter()
        r = signed_radius(W, method=method)
        times.append(time.perf_counter() - t0)
        lps.append(r.n_lps)
        values.append(r.value)
    return {"contacts": n, "m": n * n_edges, "method": method, "median_s": statistics.median(times),
            "max_lps": max(lps), "values": values}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--contacts", nargs="+", type=int, default=[4, 10, 20, 40, 64])
    parser.add_argument("--lp-contacts", nargs="+", type=int, default=[4, 10],
                        help="contact counts timed with the LP method too (slow: thousands of LPs)")
    parser.add_argument("--n-edges", type=int, default=8)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    print(f"MAX_GENERATORS = {MAX_GENERATORS}")
    print("| contacts | m | method | median s | LPs | eps (per set) |")
    print("|---|---|---|---|---|---|")
    qhull = {}
    for n in args.contacts:
        row = time_radius(n, "qhull", args.n_edges, repeats=args.repeats)
        qhull[n] = row["values"]
        print(f"| {n} | {row['m']} | qhull | {row['median_s']:.3f} | 0 | {', '.join(f'{v:.5g}' for v in row['values'])} |",
              flush=True)
    for n in args.lp_contacts:
        row = time_radius(n, "lp", args.n_edges, repeats=args.repeats)
        agree = n not in qhull or np.allclose(row["values"], qhull[n], atol=1e-9)
        print(f"| {n} | {row['m']} | lp | {row['median_s']:.3f} | {row['max_lps']} | "
              f"{', '.join(f'{v:.5g}' for v in row['values'])}{'' if agree else ' (differs from qhull)'} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
