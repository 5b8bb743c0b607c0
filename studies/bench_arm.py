"""Benchmark of grasp synthesis for a hand on an arm: floating hand + reachability gate vs the arm in the loop.

Each object stands on a table (the plane at its lowest point) with the arm's base on the table
``--distance`` m behind it along -x. For every object, ``--seeds`` seeds are solved one after the
other on one core in two modes (each problem built once, the build timed apart):

``floating``
    :class:`firmopt.problems.GraspSynthesis` of the floating hand above the table, then the
    reachability gate (:class:`firmopt.problems.reach.ReachabilityGate`) on every accepted grasp;
    a seed's time is its synthesis plus its gate.
``arm``
    :class:`firmopt.problems.arm_synthesis.ArmGraspSynthesis`: the arm's joints in the program.

Per mode and object (and ``all``): the accepted fraction (a grasp within the attempt budget), the
certified fraction of the seeds (accepted, reachable and ``eps_beta > 0`` under the prior), the
gate-reachable fraction of the accepted floating grasps, the median seconds per accepted seed
(rejected attempts included; the floating mode's includes the gate), and certified-reachable grasps
per second of total solve time (rejected seeds included); with ``--lift``, the fraction of the
accepted arm grasps the arm lifts in MuJoCo (``held``) at mu 0.7 and 0.3.

    OMP_NUM_THREADS=1 python -m firmopt.studies.bench_arm --seeds 20
    OMP_NUM_THREADS=1 python -m firmopt.studies.bench_arm --seeds 10 --ycb-root DIR   # + the five YCB scans

``--ycb-root`` (or ``FIRMOPT_SHARED_ASSETS``, whose ``ycb`` folder is used) adds the YCB scans of
:data:`firmopt.studies.bench_synthesis.YCB_OBJECTS`. Records go to ``<out>.jsonl`` (one per seed
and mode), the table to stdout.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

from .bench_synthesis import YCB_OBJECTS

__all__ = ["DEFAULT_OBJECTS", "MODES", "main", "run_object", "summarize"]

DEFAULT_OBJECTS = ("sphere", "cube", "box", "cylinder", "tennis_ball")
MODES = ("floating", "arm")
#: Frictions of the arm lifts (``--lift``).
LIFT_MUS = (0.7, 0.3)
COLUMNS = ("mode", "object", "seeds", "accepted", "certified", "reachable", "median_s", "certified_per_s")


def _scene(obj, distance: float):
    table = float(np.min(obj.mesh.vertices[:, 2]))
    base = np.eye(4)
    base[:3, 3] = [-distance, 0.0, table]
    return table, base


def run_object(hand: str, obj, seeds: int, distance: float = 0.5, prior: str = "adverse", beta: float = 0.9,
               max_attempts: int = 10, lift: bool = False) -> list[dict]:
    """The records of both modes for one object (one per seed and mode); with ``lift`` each accepted
    arm-in-the-loop grasp is also executed in MuJoCo (:func:`firmopt.validate.arm_lift` at
    :data:`LIFT_MUS`), its outcomes in ``lift``."""
    import firmopt.robots as robots
    from firmopt.problems import GraspSynthesis
    from firmopt.problems.reach import ReachabilityGate

    table, base = _scene(obj, distance)
    assembly = robots.load(hand, arm="panda", base_pose=base)
    records = []
    floating = GraspSynthesis(hand, obj, prior=prior, beta=beta, table_height=table)
    arm = GraspSynthesis(assembly, obj, prior=prior, beta=beta, table_height=table)
    gate = ReachabilityGate(assembly, obj, table_height=table)
    for mode, problem in (("floating", floating), ("arm", arm)):
        build = problem.build()
        for seed in range(seeds):
            result = problem.solve(seed=seed, max_attempts=max_attempts)
            rec = {"mode": mode, "hand": hand, "object": obj.id, "seed": seed, "status": result.status,
                   "accepted": result.success, "synth_s": result.wall_time, "build_s": build, "gate_s": 0.0,
                   "reachable": result.success, "certified": bool(result.success and result.certificate.certified),
                   "eps_beta": result.certificate.eps_beta if result.success else None}
            if mode == "floating" and result.success:
                reach = gate.check(result.grasp, seed=seed)
                rec.update(reachable=reach.reachable, gate_status=reach.status, gate_s=reach.time)
                rec["certified"] = rec["certified"] and reach.reachable
            if lift and mode == "arm" and result.success:
                from firmopt.validate import arm_lift

                rec["lift"] = {f"{mu:g}": arm_lift(result.grasp, obj, mu, assembly, table_height=table).outcome
                               for mu in LIFT_MUS}
            rec["time_s"] = rec["synth_s"] + rec["gate_s"]
            records.append(rec)
            build = 0.0
    return records


def summarize(records: list[dict]) -> list[dict]:
    """One row per mode and object, then per mode over every object (``all``)."""
    rows = []
    for mode in MODES:
        mine = [r for r in records if r["mode"] == mode]
        for name in [*dict.fromkeys(r["object"] for r in mine), "all"]:
            rs = [r for r in mine if name in ("all", r["object"])]
            if not rs:
                continue
            acc = [r for r in rs if r["accepted"]]
            total = sum(r["time_s"] for r in rs)
            rows.append({
                "mode": mode, "object": name, "seeds": len(rs), "accepted": len(acc) / len(rs),
                "certified": sum(r["certified"] for r in rs) / len(rs),
                "reachable": sum(r["reachable"] for r in acc) / len(acc) if acc else float("nan"),
                "median_s": float(np.median([r["time_s"] for r in acc])) if acc else float("nan"),
                "certified_per_s": sum(r["certified"] for r in rs) / total if total > 0 else float("nan"),
            })
            lifted = [r["lift"] for r in acc if "lift" in r]
            for mu in LIFT_MUS:
                rows[-1][f"held@{mu:g}"] = (sum(x[f"{mu:g}"] == "held" for x in lifted) / len(lifted)
                                            if lifted else float("nan"))
    return rows


def _print(rows: list[dict]) -> None:
    columns = COLUMNS + tuple(f"held@{mu:g}" for mu in LIFT_MUS)
    print(" ".join(f"{c:>16}" for c in columns))
    for r in rows:
        print(" ".join(f"{r[c]:>16.3f}" if isinstance(r[c], float) else f"{r[c]!s:>16}" for c in columns))


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    parser = argparse.ArgumentParser(prog="python -m firmopt.studies.bench_arm", description=__doc__.split("\n")[0])
    parser.add_argument("--hand", default="allegro")
    parser.add_argument("--objects", default=",".join(DEFAULT_OBJECTS))
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--distance", type=float, default=0.5, help="m from the arm's base to the object (default 0.5)")
    parser.add_argument("--max-attempts", type=int, default=10)
    parser.add_argument("--ycb-root", type=Path, default=None,
                        help="YCB folder: adds the five YCB scans (default FIRMOPT_SHARED_ASSETS/ycb when set)")
    parser.add_argument("--lift", action="store_true",
                        help="also lift every accepted arm-in-the-loop grasp in MuJoCo at mu 0.7 and 0.3")
    parser.add_argument("--out", type=Path, default=Path("bench_arm"))
    args = parser.parse_args(argv)
    from firmopt.problems.cli import resolve_object

    root = args.ycb_root
    if root is None and os.environ.get("FIRMOPT_SHARED_ASSETS"):
        root = Path(os.environ["FIRMOPT_SHARED_ASSETS"]) / "ycb"
    names = [o for o in args.objects.split(",") if o] + (list(YCB_OBJECTS) if root is not None else [])
    print(f"# {platform.processor() or platform.machine()}, python {sys.version.split()[0]}, "
          f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS')}, hand {args.hand} on panda, {args.seeds} seeds",
          file=sys.stderr)
    records, out = [], args.out.with_suffix(".jsonl")
    out.parent.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    with open(out, "a") as fh:
        for name in names:
            for rec in run_object(args.hand, resolve_object(name, root), args.seeds, args.distance,
                                  max_attempts=args.max_attempts, lift=args.lift):
                fh.write(json.dumps(rec) + "\n")
                records.append(rec)
            print(f"# {name} done ({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    _print(summarize(records))
    return 0


if __name__ == "__main__":
    sys.exit(main())
