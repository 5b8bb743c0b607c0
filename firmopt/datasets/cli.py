"""Convert an external grasp dataset (DexGraspNet) into a firmopt pool file: firmopt import SOURCE ROOT --out POOL."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..grasp import save_grasps
from .dexgraspnet import DEFAULT_CONTACT_TOL, OFF_SURFACE_POLICIES, load_dexgraspnet
from .pool import write_report

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the importers as sub-commands of ``parser`` (``firmopt import dexgraspnet ROOT --out POOL``)."""
    sources = parser.add_subparsers(dest="source", required=True, metavar="SOURCE")
    p = sources.add_parser(
        "dexgraspnet",
        help="DexGraspNet Shadow-Hand grasps (data/dataset/*.npy, data/meshdata, mjcf)",
        description="Import DexGraspNet grasps: fingertips by forward kinematics, projected onto the scaled "
        "object mesh, object frame at the centre of mass (see firmopt.datasets.dexgraspnet).",
    )
    p.add_argument("root", type=Path, help="DexGraspNet root (checkout or sample)")
    p.add_argument("--out", type=Path, required=True, help="pool file to write (.jsonl, .json, .npz or .parquet)")
    p.add_argument("--report", type=Path, default=None,
                   help="import report (JSON; default: next to --out as <name>.report.json)")
    p.add_argument("--objects", nargs="+", default=None, metavar="CODE", help="object codes (default: all)")
    p.add_argument("--max-per-object", type=int, default=None, metavar="N", help="first N grasps of every object")
    p.add_argument("--contact-tol", type=float, default=DEFAULT_CONTACT_TOL, metavar="M",
                   help=f"fingertip-to-surface distance (metres) that still counts as touching (default {DEFAULT_CONTACT_TOL})")
    p.add_argument("--off-surface", choices=OFF_SURFACE_POLICIES, default="flag",
                   help="grasps with a fingertip farther than --contact-tol: keep flagged (default), drop, "
                   "or omit those fingertips")
    p.add_argument("--dataset-dir", type=Path, default=None, help="folder of <code>.npy (default: found under ROOT)")
    p.add_argument("--mesh-dir", type=Path, default=None, help="folder of <code>/coacd/decomposed.obj")
    p.add_argument("--mjcf", type=Path, default=None, help="shadow_hand_wrist_free.xml (contact_points.json beside it)")
    p.add_argument("--quiet", action="store_true", help="no progress bar or summary table")


def _report_path(out: Path) -> Path:
    return out.with_name(out.name.split(".")[0] + ".report.json")


def run(args: argparse.Namespace) -> int:
    """Run the import; errors are reported as one line on stderr (exit status 2)."""
    try:
        pool = load_dexgraspnet(
            args.root,
            objects=args.objects,
            max_per_object=args.max_per_object,
            contact_tol=args.contact_tol,
            off_surface=args.off_surface,
            dataset_dir=args.dataset_dir,
            mesh_dir=args.mesh_dir,
            mjcf=args.mjcf,
            progress=not args.quiet,
        )
        out = save_grasps(args.out, pool)
        report = write_report(args.report or _report_path(args.out), pool.report)
    except (OSError, ValueError) as exc:
        print(f"firmopt import {args.source}: error: {exc}", file=sys.stderr)
        return 2
    if not args.quiet:
        print(pool.report.summary())
    print(f"wrote {len(pool)} grasps ({pool.report.records} records, {len(pool.report.skips)} skipped) "
          f"to {out}; report: {report}")
    return 0
