"""Why are our pools less friction-sensitive than the paper's? Arms that each change one factor of ours.

    FIRMOPT_YCB_DIR=DIR OMP_NUM_THREADS=1 python -m firmopt.studies.sensitivity_factors --hands leap,allegro --n 3 --out DIR

Every arm synthesizes seeds ``0..n-1`` per hand x object (same budget: 10 attempts per seed) and
scores every accepted grasp under the adverse prior at beta = 0.9 (:func:`firmopt.certify`, no
``Q_beta``). Per arm and hand group: the friction-sensitive fraction (force-closed at mu_nom with
``eps_beta <= tol``) with a 95% percentile bootstrap interval over grasps, and the difference to
``ours`` with an interval (arms resampled apart). Arms (:data:`ARMS`):

- ``ours``: the evaluated pool of ``firmopt study --full`` (min-weight objective, our sampler,
  70 degree pad cone, contacts allowed up to edges and rims, the paper's eight objects as our
  presets: three of the four YCB objects are primitive stand-ins, the mustard bottle is its scan);
- one factor changed each: ``objective`` (risk min-weight under the nominal prior), ``sampler``
  (a wider initial-condition distribution), ``contacts`` (no pad cone: anywhere on the fingertip
  sphere), ``placement`` (contacts kept 5 mm off edges and rims: faces only), ``objects`` (the YCB
  scans of the tennis ball, master chef can and potted meat can instead of the stand-ins);
- ``frogger-style``: the paper's description of its pools (FRoGGeR min-weight, accepted when
  ``l* > 0`` at convergence, no pad cone, no actuator-effort check) on our sampler, which follows
  FRoGGeR's; an approximation from the paper's text, not FRoGGeR's code.

The object set is also read without new pools: our arm on the ``--quick`` objects only (cube,
cylinder, tennis ball), where the studies first measured our pools as far less sensitive. The
``moves_the_fraction`` column says ``lower`` / ``higher`` when the difference's interval excludes 0.
The number of contacts is fixed by the hand (4 fingertips on LEAP and Allegro), so it is not an arm here.
Writes ``<out>/factors.md`` and ``.csv`` and the raw pools under ``<out>/pools`` (resumable).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

__all__ = ["ARMS", "OBJECTS", "QUICK_OBJECTS", "YCB_SCANS", "main", "run"]

#: The paper's eight objects as ``firmopt study --full`` names them.
OBJECTS = ("sphere", "cube", "box", "cylinder", "tennis_ball", "master_chef_can", "potted_meat_can", "mustard_bottle")
#: The objects of the studies' ``--quick`` presets (where our pools first looked far less sensitive).
QUICK_OBJECTS = ("cube", "cylinder", "tennis_ball")
#: The YCB scans that replace the stand-ins in the ``objects`` arm.
YCB_SCANS = {"tennis_ball": "056_tennis_ball", "master_chef_can": "002_master_chef_can",
             "potted_meat_can": "010_potted_meat_can"}


def _wide_sampler():
    from firmopt.problems.samplers import SamplerConfig

    return SamplerConfig(preshape=(0.0, 0.9), clearance=(0.0, 0.04), tip_depth=(-0.5, 0.5), lateral_noise=0.015,
                         q_noise=0.15, approach_jitter=0.7)


#: Arm -> (what changes, objective, synthesis options, YCB scans instead of stand-ins).
ARMS = {
    "ours": ("nothing (the study's evaluated pool)", "min_weight", {}, False),
    "objective": ("risk min-weight objective, nominal prior", "risk_min_weight@nominal", {}, False),
    "sampler": ("wider initial conditions (preshape 0-0.9, 2x noise and jitter)", "min_weight", {"sampler": _wide_sampler},
                False),
    "contacts": ("no pad cone (pad_angle None)", "min_weight", {"pad_angle": None}, False),
    "placement": ("contacts 5 mm off edges and rims (edge_margin 0.005)", "min_weight", {"edge_margin": 0.005}, False),
    "objects": ("YCB scans for tennis ball, master chef can, potted meat can", "min_weight", {}, True),
    "frogger-style": ("min-weight, l* > 0 acceptance, no pad cone, no effort check", "min_weight",
                      {"pad_angle": None, "accept_l_star": 0.0, "effort_check": False}, False),
}


def _pool(hand, obj, arm: str, n: int, out: Path, executor):
    from firmopt.problems import synthesize_pool
    from firmopt.studies.config import file_name

    _, objective, options, _ = ARMS[arm]
    objective, _, prior = objective.partition("@")
    kw = {k: (v() if callable(v) else v) for k, v in options.items()}
    return synthesize_pool(hand, obj, prior=prior or "adverse", objective=objective, seeds=range(n), max_attempts=10,
                           out=out / "pools" / arm / hand / f"{file_name(obj.name)}.jsonl", executor=executor,
                           progress=False, **kw)


def run(hands, n: int, out: Path, arms=tuple(ARMS), workers: int = 1, ycb_root: Path | None = None,
        n_boot: int = 2000) -> list[dict]:
    """Synthesize and score every arm; returns the table rows (also written to ``out/factors``)."""
    from firmopt.problems.cli import resolve_object
    from firmopt.robots import load

    from firmopt import objects
    from firmopt.certificate import certify
    from firmopt.records import write_table
    from firmopt.runs import make_executor

    from .analysis import hand_groups
    from .stats import bootstrap_groups

    executor = make_executor("local", workers)
    grasps = []
    for arm in arms:
        for hand in hands:
            aperture = load(hand).max_aperture
            for name in OBJECTS:
                scan = ARMS[arm][3] and name in YCB_SCANS
                obj = objects.ycb(YCB_SCANS[name], root=ycb_root) if scan else resolve_object(name, ycb_root)
                if float(np.min(obj.extents)) > aperture:
                    continue
                for g in _pool(hand, obj, arm, n, out, executor).grasps:
                    c = certify(g, "adverse", beta=0.9, q_beta_method=None)
                    fc = c.eps_nom > c.tol
                    grasps.append({"arm": arm, "hand": hand, "object": name, "force_closed": fc,
                                   "sensitive": fc and not c.certified, "eps_beta": c.eps_beta})
    rows = []
    # the object set as its own factor without new pools: our arm on the --quick preset's objects only
    subsets = [(arm, None) for arm in arms] + ([("ours", QUICK_OBJECTS)] if "ours" in arms else [])
    for arm, only in subsets:
        chosen = [g for g in grasps if g["arm"] == arm and (only is None or g["object"] in only)]
        for group, rs in hand_groups(tuple(hands), chosen):
            fc = [float(r["sensitive"]) for r in rs if r["force_closed"]]
            # the subset row is compared with the rest of our pool (disjoint grasps), every other arm with all of it
            base = [float(r["sensitive"]) for r in grasps if r["arm"] == "ours" and r["force_closed"]
                    and (group == "combined" or r["hand"] == group) and (only is None or r["object"] not in only)]
            est, lo, hi = bootstrap_groups([fc], np.mean, n_boot=n_boot, seed=1)
            d, dlo, dhi = (bootstrap_groups([fc, base], lambda a, b: a.mean() - b.mean(), n_boot=n_boot, seed=2)
                           if (arm, only) != ("ours", None) else (np.nan, np.nan, np.nan))
            moves = ("" if not np.isfinite(dlo) else "lower" if dhi < 0 else "higher" if dlo > 0 else "not resolved")
            rows.append({"arm": arm if only is None else f"{arm} ({', '.join(only)} only)",
                         "changes": ARMS[arm][0] if only is None else "the --quick objects of our pool vs its other objects",
                         "hand": group, "force_closed": len(fc), "friction_sensitive": int(sum(fc)), "fraction": est,
                         "lo": lo, "hi": hi, "minus_ours": d, "minus_ours_lo": dlo, "minus_ours_hi": dhi,
                         "moves_the_fraction": moves})
    write_table(out / "factors", rows, title=f"Friction-sensitive fraction per arm (adverse prior, beta = 0.9; "
                                             f"{n} seeds per hand x object; 95% bootstrap intervals over grasps)")
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--hands", default="leap,allegro")
    ap.add_argument("--n", type=int, default=3, help="seeds per hand x object per arm")
    ap.add_argument("--arms", nargs="+", default=list(ARMS), choices=list(ARMS))
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--ycb-root", type=Path, default=None)
    args = ap.parse_args(argv)
    rows = run(tuple(h.strip() for h in args.hands.split(",")), args.n, args.out, tuple(args.arms), args.workers,
               args.ycb_root)
    print((args.out / "factors.md").read_text())
    return 0 if rows else 1


if __name__ == "__main__":
    raise SystemExit(main())
