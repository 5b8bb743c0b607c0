"""Benchmark of grasp synthesis per hand x object: acceptance, time per accepted grasp, quality.

For every hand and object, ``--seeds`` seeds are solved one after the other on one core (the
problem is built once per pair, as a user would; the build is timed apart). A seed counts as
accepted when it returns a grasp within its attempt budget; the time of a seed includes its
rejected attempts (resampling) and the certificate of the accepted grasp. The table reports per
hand x object and per hand (``all``): the acceptance rate, the median and IQR of the wall time per
accepted seed, the median time without the certificate, the median attempts, Ipopt iterations
and collision re-solves, the median eps_nom / eps_beta, the certified fraction (eps_beta > 0)
under the problem's prior and the build time.

    OMP_NUM_THREADS=1 python -m firmopt.studies.bench_synthesis --hands allegro,leap --objects cylinder,sphere --seeds 20
    OMP_NUM_THREADS=1 python -m firmopt.studies.bench_synthesis --ycb --ycb-root DIR  # + YCB meshes (DIR in the layout fo.objects.ycb reads)

(``OMP_NUM_THREADS`` belongs in the environment: numpy's BLAS reads it when it is imported, before
this module runs; the benchmark only sets it, for the plugins CasADi loads later, when missing.)

    OMP_NUM_THREADS=1 python -m firmopt.studies.bench_synthesis --hands allegro --pad-angle none --out no_pads

``--pad-angle`` (rad, ``none`` for no pad cone), ``--edge-margin`` (m), ``--d-pen`` (m) and
``--table-height`` (m, object frame) set the synthesis options of those names (:class:`firmopt.problems.GraspSynthesis`);
``--disturbance-retries`` sets ``disturbance_retries``.

Records (one per seed) are appended to ``<out>.jsonl`` as they finish, so an interrupted run resumes;
records of another objective, prior, beta or options in the same file are kept apart.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

__all__ = ["main", "run_benchmark", "summarize"]

DEFAULT_HANDS = ("allegro", "leap", "realhand_l6", "shadow")
DEFAULT_OBJECTS = ("sphere", "cube", "box", "cylinder", "tennis_ball", "master_chef_can", "tomato_soup_can",
                   "potted_meat_can")
YCB_OBJECTS = ("002_master_chef_can", "005_tomato_soup_can", "006_mustard_bottle", "010_potted_meat_can",
               "056_tennis_ball")
COLUMNS = ("hand", "object", "seeds", "accepted", "acceptance", "median_s", "iqr_s", "median_synth_s",
           "median_attempts", "median_iterations", "median_rounds", "median_eps_nom", "median_eps_beta", "certified",
           "build_s")


def _options_key(options: dict | None) -> tuple | None:
    return None if options is None else tuple(sorted(options.items()))


def _key(rec: dict) -> tuple:
    return (rec["hand"], rec["object"], rec["seed"], rec.get("objective"), rec.get("prior"), rec.get("beta"),
            _options_key(rec.get("options")))


def run_benchmark(hands, objects, seeds: int, out: Path, objective: str = "risk_min_weight", prior: str = "adverse",
                  beta: float = 0.9, max_attempts: int = 10, ycb_root: Path | None = None,
                  progress: bool = True, options: dict | None = None) -> list[dict]:
    """Solve every (hand, object, seed) not yet in ``out`` (JSONL) and return this run's records.

    ``options`` are further :class:`~firmopt.problems.GraspSynthesis` keywords (``pad_angle``,
    ``edge_margin``, ``table_height``, ``d_pen``), recorded with every record."""
    import firmopt.problems as problems

    options = {"pad_angle": problems.DEFAULT_PAD_ANGLE, **(options or {})}
    import firmopt as fo
    from firmopt.problems.cli import resolve_object
    from firmopt.records import append_jsonl, read_jsonl

    done = {_key(r): r for r in read_jsonl(out)} if out.exists() else {}

    def key(hand, name, s):
        return hand, name, s, objective, prior, beta, _options_key(options)

    total = len(hands) * len(objects) * seeds
    bar = tqdm(total=total, initial=sum(key(h, o, s) in done for h in hands for o in objects for s in range(seeds)),
               unit="seed", desc="bench_synthesis", file=sys.stderr, disable=not progress)

    def keep(rec: dict) -> None:
        append_jsonl(out, rec)
        done[_key(rec)] = rec
        bar.update(1)

    for hand in hands:
        for name in objects:
            todo = [s for s in range(seeds) if key(hand, name, s) not in done]
            if not todo:
                continue
            base = {"hand": hand, "object": name, "objective": objective, "prior": prior, "beta": beta,
                    "options": options}
            try:
                t0 = time.perf_counter()
                prob = fo.problems.GraspSynthesis(hand, resolve_object(name, ycb_root), prior=prior, beta=beta,
                                                  objective=objective, **options)
                prob.build()
                build = time.perf_counter() - t0
            except ValueError as exc:  # e.g. an object the hand cannot span: recorded, not fatal
                for s in todo:
                    keep({**base, "seed": s, "status": "error", "message": str(exc)})
                continue
            for s in todo:
                r = prob.solve(seed=s, max_attempts=max_attempts)
                rec = {**base, "seed": s, "status": r.status, "attempts": r.attempts, "iterations": r.iterations,
                       "rounds": sum(a.rounds for a in r.log), "wall_time": r.wall_time,
                       "certify_time": r.certify_time, "build_time": build, "message": r.message}
                if r.certificate is not None:
                    rec.update(eps_nom=r.certificate.eps_nom, eps_beta=r.certificate.eps_beta,
                               certified=r.certificate.certified)
                keep(rec)
    bar.close()
    return [done[key(h, o, s)] for h in hands for o in objects for s in range(seeds) if key(h, o, s) in done]


def _median(values) -> float:
    values = [v for v in values if v is not None]
    return float(np.median(values)) if values else float("nan")


def summarize(records: list[dict]) -> list[dict]:
    """One row per (hand, object) and one per hand (``object = "all"``)."""
    rows = []
    keys = sorted({(r["hand"], r["object"]) for r in records})
    groups = [(h, o, [r for r in records if (r["hand"], r["object"]) == (h, o)]) for h, o in keys]
    for hand in sorted({r["hand"] for r in records}):
        groups.append((hand, "all", [r for r in records if r["hand"] == hand]))
    for hand, obj, recs in groups:
        ok = [r for r in recs if r["status"] == "converged"]
        t = np.array([r["wall_time"] for r in ok])
        builds = {(r["hand"], r["object"]): r.get("build_time") for r in recs}
        rows.append({
            "hand": hand, "object": obj, "seeds": len(recs), "accepted": len(ok),
            "acceptance": len(ok) / max(len(recs), 1),
            "median_s": _median(t),
            "iqr_s": float(np.subtract(*np.percentile(t, [75, 25]))) if ok else float("nan"),
            "median_synth_s": _median([r["wall_time"] - r.get("certify_time", 0.0) for r in ok]),
            "median_attempts": _median([r["attempts"] for r in ok]),
            "median_iterations": _median([r["iterations"] for r in ok]),
            "median_rounds": _median([r.get("rounds") for r in ok]),
            "median_eps_nom": _median([r["eps_nom"] for r in ok]),
            "median_eps_beta": _median([r["eps_beta"] for r in ok]),
            "certified": sum(bool(r.get("certified")) for r in ok) / max(len(ok), 1),
            "build_s": _median(builds.values()),
        })
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m firmopt.studies.bench_synthesis", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--hands", default=",".join(DEFAULT_HANDS))
    parser.add_argument("--objects", default=",".join(DEFAULT_OBJECTS))
    parser.add_argument("--ycb", action="store_true", help=f"also the YCB meshes {', '.join(YCB_OBJECTS)}")
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--objective", default="risk_min_weight")
    parser.add_argument("--prior", default="adverse")
    parser.add_argument("--beta", type=float, default=0.9)
    parser.add_argument("--max-attempts", type=int, default=10)
    parser.add_argument("--ycb-root", type=Path, default=None, help="YCB folder (default FIRMOPT_YCB_DIR)")
    parser.add_argument("--out", type=Path, default=Path("bench_synthesis"), help="output stem (.jsonl, .md, .csv)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--pad-angle", default=None, help="pad-cone half-angle (rad), 'none' for no cone "
                        "(default: GraspSynthesis's)")
    parser.add_argument("--edge-margin", type=float, default=None, help="contacts' margin from edges (m)")
    parser.add_argument("--table-height", type=float, default=None, help="table plane z (m, object frame)")
    parser.add_argument("--d-pen", type=float, default=None, help="largest fingertip penetration (m)")
    parser.add_argument("--disturbance-retries", type=int, default=None,
                        help="attempts spent looking for a grasp that resists the axis pushes (default: GraspSynthesis's)")
    parser.add_argument("--centroid-weight", type=float, default=None,
                        help="weight of the cost centring the contacts on the centre of mass (0: off; default: "
                             "the hand description's [synthesis] centroid_weight)")
    args = parser.parse_args(argv)
    options = {k: v for k, v in (("edge_margin", args.edge_margin), ("table_height", args.table_height),
                                 ("d_pen", args.d_pen)) if v is not None}
    if args.disturbance_retries is not None:
        options["disturbance_retries"] = args.disturbance_retries
    if args.centroid_weight is not None:
        options["centroid_weight"] = args.centroid_weight
    if args.pad_angle is not None:
        options["pad_angle"] = None if args.pad_angle.lower() == "none" else float(args.pad_angle)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from firmopt.records import write_table

    hands = [h for h in args.hands.split(",") if h]
    objects = [o for o in args.objects.split(",") if o] + (list(YCB_OBJECTS) if args.ycb else [])
    records = run_benchmark(hands, objects, args.seeds, args.out.with_suffix(".jsonl"), args.objective, args.prior,
                            args.beta, args.max_attempts, args.ycb_root, progress=not args.quiet, options=options)
    rows = summarize(records)
    title = (f"Synthesis benchmark: {args.objective}, prior {args.prior}, beta {args.beta:g}, {args.seeds} seeds, "
             f"<= {args.max_attempts} attempts per seed, options {options or 'default'}, one core ({platform.processor() or platform.machine()})")
    md, _ = write_table(args.out, rows, COLUMNS, title=title)
    print(md.read_text())
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
