"""``firmopt view POOL [--grasp ID ...] [--out grasps.html]``: grasps in 3-D with their certificates.

Writes one self-contained HTML file (plotly.js embedded: it opens offline) showing each grasp — the
hand (visual meshes where its description has them, collision primitives otherwise), the object
(translucent), contact points, friction cones at mu_nom and at v_beta, the palm frame — beside its
certificate and its eps(mu) curve with the prior's density, v_beta and mu* marked.
"""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("pool", type=Path, help="grasp records (.jsonl, .npz, .parquet)")
    parser.add_argument("--grasp", action="append", default=None, metavar="ID",
                        help="only these grasp ids (repeat the option; default: the first --max grasps)")
    parser.add_argument("--max", type=int, default=20, help="at most this many grasps without --grasp (default 20)")
    parser.add_argument("--out", type=Path, default=Path("grasps.html"), help="the HTML file (default grasps.html)")
    parser.add_argument("--prior", default="nominal", help="friction prior of the certificate (default nominal)")
    parser.add_argument("--beta", type=float, default=0.9, help="confidence level (default 0.9)")
    parser.add_argument("--mu-nom", type=float, default=0.7, help="nominal friction (default 0.7)")


def run(args: argparse.Namespace) -> int:
    from ..grasp import load_grasps
    from ..validation import check_int
    from . import view

    check_int(args.max, "--max", low=1)
    grasps = load_grasps(args.pool)
    if not grasps:
        raise ValueError(f"{args.pool} has no grasp records: nothing to view")
    if args.grasp:
        by_id = {g.id: g for g in grasps}
        missing = [i for i in args.grasp if i not in by_id]
        if missing:
            shown = ", ".join(list(by_id)[:10]) + (", ..." if len(by_id) > 10 else "")
            raise ValueError(f"no grasp with id {', '.join(map(repr, missing))} in {args.pool}; ids there: {shown}")
        grasps = [by_id[i] for i in args.grasp]
    else:
        grasps = grasps[: args.max]
    view(grasps, args.prior, args.beta, mu_nom=args.mu_nom, out=args.out)
    print(f"wrote {args.out} ({len(grasps)} grasps; open it in a browser, no network needed)")
    return 0
