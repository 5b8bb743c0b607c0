"""Do synthesis and MuJoCo see the same surfaces? Object surface at the contacts, hand penetration.

For every hand x object x seed a grasp is synthesized (default options; ``--collision`` picks the
YCB objects' collision pieces, ``--surface`` the surface synthesis puts the contacts on: the scan
or the union of the collision pieces, ``firmopt.objects.Mesh.contact_surface``), and for every accepted grasp, in MuJoCo (the validation scenes of
:mod:`firmopt.validate`):

* ``surface_mm``: the largest distance (mm) between a grasp's contact and the object's MuJoCo
  collision surface (``mj_geomDistance`` of the pad lift's pad spheres placed at the contacts);
  ``invalid``: above the pad lift's 2 mm tolerance, so the pad lift calls the grasp ``invalid``;
* ``penetration_mm``: the deepest penetration (mm) of any hand geometry into the object with the
  full hand model at the grasp's ``q`` and palm pose (the full-hand lift's scene before closing;
  0 when nothing penetrates), and ``tip_penetration_mm`` of the fingertip spheres alone;
* ``tip_sync_mm``: the largest distance between a fingertip sphere centre in MuJoCo and in
  Pinocchio's forward kinematics (the spheres synthesis puts on the surface are the geoms the
  simulated hand collides with: the same primitives, so the radii agree exactly).

    OMP_NUM_THREADS=1 python -m firmopt.studies.bench_surfaces --ycb-root DIR --seeds 10
    OMP_NUM_THREADS=1 python -m firmopt.studies.bench_surfaces --ycb-root DIR --surface collision --out surfaces_sim

Records (one per seed) go to ``<out>.jsonl`` (an interrupted run resumes), the table to
``<out>.md`` / ``.csv``.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

__all__ = ["main", "measure_grasp", "summarize", "COLLISIONS"]

HANDS = ("allegro", "leap", "realhand_l6", "shadow")
OBJECTS = ("002_master_chef_can", "005_tomato_soup_can", "006_mustard_bottle", "010_potted_meat_can",
           "056_tennis_ball", "box", "cylinder", "sphere")
#: Where a YCB object's collision pieces come from: the folder's ``collisions/`` files, or CoACD on
#: the watertight surface (:func:`firmopt.objects.decompose.convex_decomposition`).
COLLISIONS = ("files", "coacd")
SURFACE_TOL = 2e-3  # the pad lift's default surface_tol
COLUMNS = ("hand", "object", "seeds", "accepted", "certified", "median_surface_mm", "p90_surface_mm",
           "invalid_certified", "median_penetration_mm", "p90_penetration_mm", "median_tip_penetration_mm",
           "max_tip_sync_mm")


def load_object(name: str, ycb_root: Path | None, collision: str, surface: str = "scan"):
    """A built-in object, or a YCB object whose collision pieces come from ``collision`` and whose
    contacts go on ``surface`` (``Mesh.contact_surface``)."""
    import firmopt.objects as objects

    if name in objects.available():
        return objects.get(name)
    return objects.ycb(name, root=ycb_root, collision="coacd" if collision == "coacd" else None,
                       contact_surface=surface)


def measure_grasp(hand, obj, grasp) -> dict:
    """The MuJoCo measurements of one grasp (see the module docstring), in mm."""
    import mujoco

    from firmopt.robots import forward_kinematics
    from firmopt.validate import DEFAULT_PHYSICS
    from firmopt.validate.hand_lift import build_hand_rig
    from firmopt.validate.scene import build_pad_rig, finger_gaps, sim_object

    sim = sim_object(obj)
    pads = build_pad_rig(grasp.contacts, sim, 0.5, DEFAULT_PHYSICS, palm_pose=grasp.palm_pose, surface_tol=np.inf)
    surface = float(np.max(np.abs(finger_gaps(pads))))
    rig, names = build_hand_rig(hand, grasp.palm_pose, sim, 0.5, DEFAULT_PHYSICS)
    model, data = rig.model, mujoco.MjData(rig.model)
    for joint, value in zip(names.joints, hand.q_full(grasp.q)):
        data.qpos[model.jnt_qposadr[model.joint(joint).id]] = value
    mujoco.mj_forward(model, data)
    gaps = finger_gaps(rig, data)
    tips = [model.geom(n).id for n in names.fingertip_geoms]
    tip_gaps = finger_gaps(rig, data, tips)[:hand.n_tips]
    fk = forward_kinematics(hand, hand.data(), grasp.q, palm_pose=grasp.palm_pose).tips
    sync = float(np.max(np.linalg.norm(np.array([data.geom_xpos[g] for g in tips]) - fk, axis=1)))
    return {"surface_mm": 1e3 * surface, "invalid": bool(surface > SURFACE_TOL),
            "penetration_mm": 1e3 * max(0.0, -float(np.nanmin(gaps))),
            "tip_penetration_mm": 1e3 * max(0.0, -float(np.nanmin(tip_gaps))), "tip_sync_mm": 1e3 * sync}


def run(hands, objects, seeds: int, out: Path, ycb_root: Path | None, collision: str,
        surface: str = "scan", d_pen: float | None = None) -> list[dict]:
    import firmopt as fo
    from firmopt.records import append_jsonl, read_jsonl

    done = {(r["hand"], r["object"], r["seed"], r["collision"]): r for r in read_jsonl(out)
            if r.get("surface", "scan") == surface and r.get("d_pen") == d_pen} if out.exists() else {}
    options = {} if d_pen is None else {"d_pen": d_pen}
    for name in objects:
        obj = load_object(name, ycb_root, collision, surface)
        for hand_name in hands:
            todo = [s for s in range(seeds) if (hand_name, name, s, collision) not in done]
            if not todo:
                continue
            hand = fo.robots.load(hand_name)
            base = {"hand": hand_name, "object": name, "collision": collision, "surface": surface, "d_pen": d_pen}
            try:
                prob = fo.problems.GraspSynthesis(hand, obj, prior="adverse", beta=0.9, **options)
            except ValueError as exc:
                for s in todo:
                    append_jsonl(out, rec := {**base, "seed": s, "status": "error", "message": str(exc)})
                    done[(hand_name, name, s, collision)] = rec
                continue
            for s in todo:
                r = prob.solve(seed=s)
                rec = {**base, "seed": s, "status": r.status}
                if r.grasp is not None:
                    rec.update(certified=bool(r.certificate.certified), **measure_grasp(hand, obj, r.grasp))
                append_jsonl(out, rec)
                done[(hand_name, name, s, collision)] = rec
                print(rec, file=sys.stderr, flush=True)
    return [r for k, r in done.items() if k[0] in hands and k[1] in objects and k[2] < seeds and k[3] == collision]


def _q(values, p) -> float:
    values = [v for v in values if v is not None]
    return float(np.percentile(values, p)) if values else float("nan")


def summarize(records: list[dict]) -> list[dict]:
    """One row per hand x object and per hand (``all``)."""
    keys = sorted({(r["hand"], r["object"]) for r in records})
    groups = [(h, o, [r for r in records if (r["hand"], r["object"]) == (h, o)]) for h, o in keys]
    groups += [(h, "all", [r for r in records if r["hand"] == h]) for h in sorted({r["hand"] for r in records})]
    rows = []
    for hand, obj, recs in groups:
        ok = [r for r in recs if r["status"] == "converged"]
        cert = [r for r in ok if r.get("certified")]
        rows.append({
            "hand": hand, "object": obj, "seeds": len(recs), "accepted": len(ok), "certified": len(cert),
            "median_surface_mm": _q([r["surface_mm"] for r in ok], 50),
            "p90_surface_mm": _q([r["surface_mm"] for r in ok], 90),
            "invalid_certified": sum(r["invalid"] for r in cert),
            "median_penetration_mm": _q([r["penetration_mm"] for r in ok], 50),
            "p90_penetration_mm": _q([r["penetration_mm"] for r in ok], 90),
            "median_tip_penetration_mm": _q([r["tip_penetration_mm"] for r in ok], 50),
            "max_tip_sync_mm": _q([r["tip_sync_mm"] for r in ok], 100),
        })
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m firmopt.studies.bench_surfaces", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--hands", default=",".join(HANDS))
    parser.add_argument("--objects", default=",".join(OBJECTS))
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--collision", choices=COLLISIONS, default="files",
                        help="YCB collision pieces: the folder's collisions/ files or CoACD on the surface")
    parser.add_argument("--surface", choices=("scan", "collision"), default="scan",
                        help="YCB contact surface: the scan, or the union of the collision pieces")
    parser.add_argument("--d-pen", type=float, default=None, help="synthesis d_pen (m; default GraspSynthesis's)")
    parser.add_argument("--ycb-root", type=Path, default=None, help="YCB folder (default FIRMOPT_YCB_DIR)")
    parser.add_argument("--out", type=Path, default=Path("bench_surfaces"), help="output stem (.jsonl, .md, .csv)")
    args = parser.parse_args(argv)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from firmopt.records import write_table

    hands = [h for h in args.hands.split(",") if h]
    objects = [o for o in args.objects.split(",") if o]
    records = run(hands, objects, args.seeds, args.out.with_suffix(".jsonl"), args.ycb_root, args.collision,
                  args.surface, args.d_pen)
    title = (f"Surfaces of synthesis and MuJoCo: {args.seeds} seeds, YCB collision pieces {args.collision!r}, "
             f"contacts on the {args.surface} surface, d_pen {args.d_pen or 'default'}, "
             f"default synthesis options (risk_min_weight, adverse, beta 0.9)")
    md, _ = write_table(args.out, summarize(records), COLUMNS, title=title)
    print(md.read_text())
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
