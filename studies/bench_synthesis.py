"""Benchmark of grasp synthesis per hand x object: acceptance, time per accepted grasp, quality.

For every hand and object, ``--seeds`` seeds are solved one after the other on one core (the
problem is built once per pair, as a user would). A seed counts as accepted when it returns a grasp
within its attempt budget; the time of a seed includes its rejected attempts (resampling). The
table reports the acceptance rate, the median and IQR of the wall time per accepted grasp, the
median eps_nom / eps_beta and the certified fraction (eps_beta > 0) under the problem's prior.

    python -m firmopt.studies.bench_synthesis --hands allegro,leap --objects cylinder,sphere --seeds 20

Records (one per seed) are appended to ``<out>.jsonl`` as they finish, so an interrupted run resumes.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

__all__ = ["run_benchmark", "summarize", "main"]

DEFAULT_HANDS = ("allegro", "leap", "realhand_l6", "shadow")
DEFAULT_OBJECTS = ("sphere", "cube", "box", "cylinder", "tennis_ball", "master_chef_can", "tomato_soup_can",
                   "potted_meat_can")
COLUMNS = ("hand", "object", "seeds", "accepted", "acceptance", "median_s", "iqr_s", "median_attempts",
           "median_eps_nom", "median_eps_beta", "certified")


def run_benchmark(hands, objects, seeds: int, out: Path, objective: str = "risk_min_weight", prior: str = "adverse",
                  beta: float = 0.9, max_attempts: int = 10, ycb_root: Path | None = None) -> list[dict]:
    """Solve every (hand, object, seed) not yet in ``out`` (JSONL) and return all records."""
    import firmopt as fo
    from firmopt.problems.cli import resolve_object
    from firmopt.records import append_jsonl, read_jsonl

    done = {(r["hand"], r["object"], r["seed"]): r for r in read_jsonl(out)} if out.exists() else {}
    total = len(hands) * len(objects) * seeds
    bar = tqdm(total=total, initial=sum(1 for k in done if k[0] in hands and k[1] in objects), unit="seed",
               desc="bench_synthesis", file=sys.stderr)
    for hand in hands:
        for name in objects:
            todo = [s for s in range(seeds) if (hand, name, s) not in done]
            if not todo:
                continue
            obj = resolve_object(name, ycb_root)
            try:
                prob = fo.problems.GraspSynthesis(hand, obj, prior=prior, beta=beta, objective=objective)
            except ValueError as exc:  # e.g. an object the hand cannot span: recorded, not fatal
                for s in todo:
                    rec = {"hand": hand, "object": name, "seed": s, "status": "error", "message": str(exc)}
                    append_jsonl(out, rec)
                    done[(hand, name, s)] = rec
                    bar.update(1)
                continue
            for s in todo:
                r = prob.solve(seed=s, max_attempts=max_attempts)
                rec = {"hand": hand, "object": name, "seed": s, "status": r.status, "attempts": r.attempts,
                       "iterations": r.iterations, "wall_time": r.wall_time, "message": r.message}
                if r.certificate is not None:
                    rec.update(eps_nom=r.certificate.eps_nom, eps_beta=r.certificate.eps_beta,
                               certified=r.certificate.certified)
                append_jsonl(out, rec)
                done[(hand, name, s)] = rec
                bar.update(1)
    bar.close()
    return [done[(h, o, s)] for h in hands for o in objects for s in range(seeds) if (h, o, s) in done]


def summarize(records: list[dict]) -> list[dict]:
    """One row per (hand, object) and one per hand (``object = "all"``)."""
    rows = []
    keys = sorted({(r["hand"], r["object"]) for r in records}, key=lambda k: (k[0], k[1]))
    groups = [(h, o, [r for r in records if (r["hand"], r["object"]) == (h, o)]) for h, o in keys]
    for hand in sorted({r["hand"] for r in records}):
        groups.append((hand, "all", [r for r in records if r["hand"] == hand]))
    for hand, obj, recs in groups:
        ok = [r for r in recs if r["status"] == "converged"]
        t = np.array([r["wall_time"] for r in ok])
        rows.append({
            "hand": hand, "object": obj, "seeds": len(recs), "accepted": len(ok),
            "acceptance": len(ok) / max(len(recs), 1),
            "median_s": float(np.median(t)) if ok else float("nan"),
            "iqr_s": float(np.subtract(*np.percentile(t, [75, 25]))) if ok else float("nan"),
            "median_attempts": float(np.median([r["attempts"] for r in ok])) if ok else float("nan"),
            "median_eps_nom": float(np.median([r["eps_nom"] for r in ok])) if ok else float("nan"),
            "median_eps_beta": float(np.median([r["eps_beta"] for r in ok])) if ok else float("nan"),
            "certified": sum(bool(r.get("certified")) for r in ok) / max(len(ok), 1),
        })
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m firmopt.studies.bench_synthesis", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--hands", default=",".join(DEFAULT_HANDS))
    parser.add_argument("--objects", default=",".join(DEFAULT_OBJECTS))
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--objective", default="risk_min_weight")
    parser.add_argument("--prior", default="adverse")
    parser.add_argument("--beta", type=float, default=0.9)
    parser.add_argument("--max-attempts", type=int, default=10)
    parser.add_argument("--ycb-root", type=Path, default=None)
    parser.add_argument("--out", type=Path, default=Path("bench_synthesis"), help="output stem (.jsonl, .md, .csv)")
    args = parser.parse_args(argv)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from firmopt.records import write_table

    hands = [h for h in args.hands.split(",") if h]
    objects = [o for o in args.objects.split(",") if o]
    records = run_benchmark(hands, objects, args.seeds, args.out.with_suffix(".jsonl"), args.objective, args.prior,
                            args.beta, args.max_attempts, args.ycb_root)
    rows = summarize(records)
    title = (f"Synthesis benchmark: {args.objective}, prior {args.prior}, beta {args.beta:g}, {args.seeds} seeds, "
             f"<= {args.max_attempts} attempts per seed, one core ({platform.processor() or platform.machine()})")
    md, csv = write_table(args.out, rows, COLUMNS, title=title)
    print(md.read_text())
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
