"""Benchmark of executable grasps per hand x object: synthesis, then the real hand and the pads in MuJoCo.

For every hand, object and seed: synthesize (``risk_min_weight``, adverse prior, beta 0.9 by
default; the effort-limit post-check on unless ``--no-effort-check``, ``--disturbance-retries``
attempts spent looking for a grasp whose limits allow the squeeze that resists the axis pushes,
``--centroid-weight`` the weight of the cost centring the contacts on the centre of mass),
then for every certified
grasp (``eps_beta > 0``) run

* ``hand_lift`` (the raise; a lift's verdict, the graded pull is skipped) at each ``--mus`` with the grasp's execution targets (``closing="targets"``) and
  with the earlier close-toward-the-closed-preshape rule (``closing="preshape"``);
* ``hand_shake`` (10 m N along +-x, +-y, +-z, gravity off) at ``--shake-mu`` with both closings;
* the contact-pad ``lift`` (the raise) at each ``--mus`` (the certificate's friction test).

One record per seed is appended to ``<out>.jsonl`` through :class:`firmopt.runs.RunLog` (resumable:
a rerun does only the missing seeds; other settings in the same file are refused). The tables
(``<out>.md/.csv`` per hand, ``<out>_objects.md/.csv`` per hand x object) report the accepted
fraction of seeds, the certified fraction of accepted grasps, the median synthesis time per
accepted seed, the attempts rejected by the effort check and those short of the squeeze that
resists the axis pushes (``push_rejects``), the median squeeze (weights) and the fraction of
certified grasps whose limits give the pushed squeeze (``resisting``), the fraction of certified grasps held
by each trial, the median deepest penetration of the hand into the object once squeezed
(MuJoCo, full hand model) and the median relative error of the measured fingertip normal forces
against the commanded ones.

    OMP_NUM_THREADS=1 python -m firmopt.studies.bench_execution --ycb-root DIR --seeds 10
    OMP_NUM_THREADS=1 python -m firmopt.studies.bench_execution --hands allegro --objects cylinder,sphere --seeds 3
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

__all__ = ["main", "run_benchmark", "summarize", "DEFAULT_OBJECTS", "MUS"]

DEFAULT_HANDS = ("allegro", "leap", "realhand_l6", "shadow")
DEFAULT_OBJECTS = ("box", "cylinder", "sphere", "002_master_chef_can", "005_tomato_soup_can", "006_mustard_bottle",
                   "010_potted_meat_can", "056_tennis_ball")
MUS = (0.7, 0.5, 0.3, 0.2)
CLOSINGS = ("targets", "preshape")


def _context(ycb_root, objective, prior, beta, max_attempts, effort_check, mus, shake_mu, disturbance_retries=3,
             closings=CLOSINGS, centroid_weight=None):
    return {"problems": {}, "ycb_root": ycb_root, "objective": objective, "prior": prior, "beta": beta,
            "max_attempts": max_attempts, "effort_check": effort_check, "mus": mus, "shake_mu": shake_mu,
            "disturbance_retries": disturbance_retries, "closings": closings, "centroid_weight": centroid_weight}


def _problem(ctx, hand: str, name: str):
    """The synthesis problem of a pair (built once per worker), or the error that prevents it."""
    key = (hand, name)
    if key not in ctx["problems"]:
        import firmopt as fo
        from firmopt.problems.cli import resolve_object

        t0 = time.perf_counter()
        try:
            prob = fo.problems.GraspSynthesis(hand, resolve_object(name, ctx["ycb_root"]), prior=ctx["prior"],
                                              beta=ctx["beta"], objective=ctx["objective"],
                                              effort_check=ctx["effort_check"],
                                              disturbance_retries=ctx["disturbance_retries"],
                                              **({} if ctx["centroid_weight"] is None
                                                 else {"centroid_weight": ctx["centroid_weight"]}))
            prob.build()
            ctx["problems"][key] = (prob, time.perf_counter() - t0, "")
        except ValueError as exc:  # e.g. an object the hand cannot span: recorded, not fatal
            ctx["problems"][key] = (None, 0.0, str(exc))
    return ctx["problems"][key]


def _force_error(trial) -> float | None:
    """Median relative error of the measured fingertip normal forces against the commanded ones."""
    grip, commanded = trial.contacts.get("grip"), trial.contacts.get("commanded")
    if not grip or not commanded:
        return None
    cmd, meas = np.asarray(commanded[:-1]), np.asarray(grip["normal_force"][:-1])
    used = cmd > 0
    return float(np.median(np.abs(meas[used] - cmd[used]) / cmd[used])) if used.any() else None


def _trials(prob, grasp, mus, shake_mu, closings=CLOSINGS) -> dict:
    import firmopt.validate as fv

    raise_only = fv.LiftProtocol(pull_multiples=())
    out: dict = {}
    for closing in closings:
        lifts = [fv.hand_lift(grasp, prob.obj, mu, hand=prob.hand, closing=closing, protocol=raise_only)
                 for mu in mus]
        shake = fv.hand_shake(grasp, prob.obj, shake_mu, hand=prob.hand, closing=closing)
        out[closing] = {
            "hand_lift": [bool(t.success) for t in lifts],
            "outcomes": [t.outcome for t in lifts],
            "hand_shake": bool(shake.success),
            "directions_held": shake.directions_held,
            "penetration": lifts[0].contacts.get("grip", {}).get("penetration"),
            "force_error": _force_error(lifts[0]),
        }
    out["pads"] = [bool(fv.lift(grasp, prob.obj, mu, protocol=raise_only).success) for mu in mus]
    return out


def _run_seed(ctx, unit: tuple[str, str, int]) -> dict:
    hand, name, seed = unit
    base = {"hand": hand, "object": name, "seed": seed}
    prob, build, error = _problem(ctx, hand, name)
    if prob is None:
        return {**base, "status": "error", "message": error}
    r = prob.solve(seed=seed, max_attempts=ctx["max_attempts"])
    torque = sum(any(f.startswith("joint torque over") for f in a.failed_checks) for a in r.log)
    pushed = sum(any(f.startswith("squeeze cannot resist") for f in a.failed_checks) for a in r.log)
    rec = {**base, "status": r.status, "attempts": r.attempts, "torque_rejected": torque,
           "disturbance_rejected": pushed, "wall_time": r.wall_time,
           "build_time": build, "message": r.message}
    if r.certificate is None:
        return rec
    grasp = r.grasp
    rec.update(eps_beta=r.certificate.eps_beta, certified=bool(r.certificate.eps_beta > r.certificate.tol),
               torque_ratio=float(grasp.targets.torque_ratio.max()), grip=grasp.targets.grip,
               resists=grasp.targets.resists_disturbance, grasp=grasp.to_dict())
    if rec["certified"]:
        rec["trials"] = _trials(prob, grasp, ctx["mus"], ctx["shake_mu"], ctx["closings"])
    return rec


def run_benchmark(hands, objects, seeds: int, out: Path, *, objective: str = "risk_min_weight",
                  prior: str = "adverse", beta: float = 0.9, max_attempts: int = 10, effort_check: bool = True,
                  mus=MUS, shake_mu: float = 0.6, ycb_root: Path | None = None, workers: int = 1,
                  progress: bool = True, disturbance_retries: int = 3, closings=CLOSINGS,
                  centroid_weight: float | None = None) -> list[dict]:
    """Run every (hand, object, seed) not yet in ``out`` (JSONL) and return all records of these settings
    (``centroid_weight`` None: the synthesis default)."""
    from firmopt.runs import Progress, RunLog, WorkerSetup, execute, fingerprint, make_executor
    from firmopt.targets import DISTURBANCE_MARGIN, GRIP_BUDGET

    settings = {"objective": objective, "prior": prior, "beta": beta, "max_attempts": max_attempts,
                "effort_check": bool(effort_check), "mus": list(mus), "shake_mu": shake_mu, "grip": GRIP_BUDGET,
                "bench": "execution/3", "lift": "raise only", "disturbance_retries": int(disturbance_retries),
                "closings": list(closings), "disturbance_margin": DISTURBANCE_MARGIN,
                "centroid_weight": "per hand" if centroid_weight is None else float(centroid_weight)}
    stamp = fingerprint(settings)
    units = [(h, o, s) for h in hands for o in objects for s in range(seeds)]
    with RunLog(out, key=lambda d: (d["hand"], d["object"], d["seed"]), settings=stamp,
                mismatch="records of other benchmark settings") as log:
        todo = [u for u in units if u not in log]
        execute(_run_seed, todo, log, executor=make_executor("local", workers),
                record=lambda rec: {**rec, "settings": stamp},
                setup=WorkerSetup(_context, (ycb_root, objective, prior, beta, max_attempts, bool(effort_check),
                                             tuple(mus), shake_mu, int(disturbance_retries), tuple(closings),
                                             centroid_weight)),
                progress=Progress(desc="bench_execution", unit="seed", total=len(units),
                                  initial=len(units) - len(todo), enabled=progress))
        return [log.get(u) for u in units if u in log]


def _fraction(values) -> float:
    values = list(values)
    return sum(values) / len(values) if values else float("nan")


def _median(values) -> float:
    values = [v for v in values if v is not None]
    return float(np.median(values)) if values else float("nan")


def summarize(records: list[dict], mus=MUS, shake_mu: float = 0.6, by_object: bool = False) -> list[dict]:
    """One row per hand (or per hand x object with ``by_object``), see the module docstring."""
    keys = sorted({(r["hand"], r["object"] if by_object else "all") for r in records})
    # the closings run on any certified grasp: every row gets their columns (nan where it has none),
    # so a table whose first row has no certified grasp keeps them (write_table takes the first row's)
    closings = [c for c in ("targets", "preshape") if any(c in r.get("trials", {}) for r in records)]
    rows = []
    for hand, obj in keys:
        recs = [r for r in records if r["hand"] == hand and (obj == "all" or r["object"] == obj)]
        ok = [r for r in recs if r["status"] == "converged"]
        cert = [r for r in ok if r.get("certified") and "trials" in r]
        row = {"hand": hand, "object": obj, "seeds": len(recs), "accepted": _fraction(r in ok for r in recs),
               "certified": _fraction(r.get("certified", False) for r in ok), "n_certified": len(cert),
               "median_s": _median(r["wall_time"] for r in ok),
               "torque_rejects": sum(r.get("torque_rejected", 0) for r in recs),
               "push_rejects": sum(r.get("disturbance_rejected", 0) for r in recs),
               "median_grip": _median(r.get("grip") for r in cert),
               "resisting": _fraction(r.get("resists", True) for r in cert)}
        for closing, tag in (("targets", "new"), ("preshape", "old")):
            if closing not in closings:
                continue
            for k, mu in enumerate(mus):
                row[f"lift_{tag}@{mu:g}"] = _fraction(r["trials"][closing]["hand_lift"][k] for r in cert)
            row[f"shake_{tag}@{shake_mu:g}"] = _fraction(r["trials"][closing]["hand_shake"] for r in cert)
        for k, mu in enumerate(mus):
            row[f"pads@{mu:g}"] = _fraction(r["trials"]["pads"][k] for r in cert)
        row["pen_mm"] = 1e3 * _median(r["trials"]["targets"]["penetration"] for r in cert)
        row["force_err"] = _median(r["trials"]["targets"]["force_error"] for r in cert)
        rows.append(row)
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m firmopt.studies.bench_execution", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--hands", default=",".join(DEFAULT_HANDS))
    parser.add_argument("--objects", default=",".join(DEFAULT_OBJECTS),
                        help="built-in objects and YCB names (default: box, cylinder, sphere and five YCB scans)")
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--objective", default="risk_min_weight")
    parser.add_argument("--prior", default="adverse")
    parser.add_argument("--beta", type=float, default=0.9)
    parser.add_argument("--max-attempts", type=int, default=10)
    parser.add_argument("--no-effort-check", dest="effort_check", action="store_false",
                        help="accept grasps whose joint torques exceed the effort limits (only record them)")
    parser.add_argument("--disturbance-retries", type=int, default=3,
                        help="attempts spent looking for a grasp that resists the axis pushes (0: keep the first)")
    parser.add_argument("--centroid-weight", type=float, default=None,
                        help="weight of the synthesis cost centring the contacts on the centre of mass (0: off; "
                             "default: GraspSynthesis's)")
    parser.add_argument("--closings", default=",".join(CLOSINGS),
                        help="closings of the full-hand trials (targets, preshape: the earlier rule, for comparison)")
    parser.add_argument("--mus", default=",".join(f"{m:g}" for m in MUS), help="frictions of the lifts")
    parser.add_argument("--shake-mu", type=float, default=0.6)
    parser.add_argument("--ycb-root", type=Path, default=None, help="YCB folder (default FIRMOPT_YCB_DIR)")
    parser.add_argument("--workers", type=int, default=1, help="worker processes (1: this process)")
    parser.add_argument("--out", type=Path, default=Path("bench_execution"), help="output stem (.jsonl, .md, .csv)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from firmopt.records import write_table

    hands = [h for h in args.hands.split(",") if h]
    objects = [o for o in args.objects.split(",") if o]
    mus = tuple(float(m) for m in args.mus.split(",") if m)
    records = run_benchmark(hands, objects, args.seeds, args.out.with_suffix(".jsonl"), objective=args.objective,
                            prior=args.prior, beta=args.beta, max_attempts=args.max_attempts,
                            effort_check=args.effort_check, mus=mus, shake_mu=args.shake_mu, ycb_root=args.ycb_root,
                            workers=args.workers, progress=not args.quiet, disturbance_retries=args.disturbance_retries,
                            closings=tuple(c for c in args.closings.split(",") if c),
                            centroid_weight=args.centroid_weight)
    title = (f"Execution benchmark: {args.objective}, prior {args.prior}, beta {args.beta:g}, {args.seeds} seeds x "
             f"{len(objects)} objects, effort check {'on' if args.effort_check else 'off'}; lift/shake fractions of "
             f"certified grasps, new = execution targets, old = close toward the closed preshape "
             f"({platform.processor() or platform.machine()})")
    md, _ = write_table(args.out, summarize(records, mus, args.shake_mu), title=title)
    write_table(args.out.with_name(args.out.name + "_objects"), summarize(records, mus, args.shake_mu, by_object=True),
                title=title)
    print(md.read_text())
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
