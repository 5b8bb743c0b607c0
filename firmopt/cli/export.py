"""``firmopt export POOL --format dexgraspbench --out DIR``: grasp records as other benchmarks' replay files.

``dexgraspbench`` writes ``DIR/<hand>/<object>/<k>.npy``, one dict per grasp with ``pregrasp_qpos``,
``grasp_qpos`` and ``squeeze_qpos`` (the hand root's pose first, then every joint) and the object
(:mod:`firmopt.datasets.export`). Records without execution targets get them computed from ``q``,
``palm_pose`` and their object's weight (``--object`` or each record's object id).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..grasp import GraspFormatError, load_grasps

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``firmopt export``."""
    from ..datasets.export import FORMATS

    parser.add_argument("records", type=Path, help="grasp records (JSON, JSONL, NPZ or Parquet) with hand, q, palm_pose")
    parser.add_argument("--format", choices=FORMATS, default="dexgraspbench", help="output format (default dexgraspbench)")
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    parser.add_argument("--object", default=None, metavar="ID",
                        help="object of every grasp (a firmopt.objects id; default: each record's object)")


def run(args: argparse.Namespace) -> int:
    """Write the files and print how many."""
    from ..datasets.export import export_dexgraspbench

    try:
        grasps = load_grasps(args.records)
        objects = None
        if args.object is not None:
            from ..objects import from_id

            objects = from_id(args.object)
        written = export_dexgraspbench(grasps, args.out, objects)
    except (ValueError, FileNotFoundError, GraspFormatError) as exc:
        print(f"firmopt export: error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {len(written)} {args.format} files under {args.out}")
    return 0
