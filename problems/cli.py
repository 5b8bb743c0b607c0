"""Synthesize grasps for a hand and an object with CasADi + Ipopt, certify them, write the records.

Defaults: the Allegro hand on the built-in cylinder, the paper's risk-adjusted min-weight objective
under the adverse prior at beta = 0.9, one grasp. Accepted grasps go to ``--out`` (JSONL pool,
resumable), one line per seed to ``<out>.runs.jsonl``; the certificate of each grasp is printed.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

import numpy as np

__all__ = ["add_arguments", "run", "default_out", "scene_options", "DEFAULT_OUT"]

#: The pool file when ``--out`` is not given (one file per setting; shown as is by ``--help``).
DEFAULT_OUT = "firmopt_out/<hand>[-on-<arm>]_<object>_<objective>_<prior>_beta<beta>.jsonl"


def default_out(hand: str, object_name: str, objective: str, prior: str, beta: float, arm: str | None = None) -> Path:
    """:data:`DEFAULT_OUT` for these settings (characters other than ``A-Za-z0-9.,-`` of the prior
    spec become ``_``; a hand on an arm gets its own file, ``<hand>-on-<arm>``)."""
    label = re.sub(r"[^A-Za-z0-9.,-]+", "_", f"{prior}_beta{beta:g}")
    who = hand if arm is None else f"{hand}-on-{arm}"
    return Path("firmopt_out") / f"{who}_{object_name}_{objective}_{label}.jsonl"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from firmopt.runs.cli import add_executor_arguments

    from .synthesis import OBJECTIVES

    parser.add_argument("--hand", default="allegro", help="allegro, leap, realhand_l6 or shadow (default allegro)")
    parser.add_argument("--object", default="cylinder",
                        help="a built-in object (sphere, cube, box, cylinder, tennis_ball, ...), a YCB name "
                             "(006_mustard_bottle, from 'firmopt data fetch ycb' or FIRMOPT_YCB_DIR / --ycb-root) or a mesh file")
    parser.add_argument("--ycb-root", type=Path, default=None, help="YCB folder (default $FIRMOPT_YCB_DIR, else the folder 'firmopt data fetch ycb' fills)")
    parser.add_argument("--objective", choices=OBJECTIVES, default="risk_min_weight")
    parser.add_argument("--prior", default="adverse", help="nominal, adverse, normal:M,S, ... (default adverse)")
    parser.add_argument("--beta", type=float, default=0.9)
    parser.add_argument("-n", "--n", dest="n", type=int, default=1, help="number of seeds (default 1)")
    parser.add_argument("--seed", type=int, default=0, help="first seed (default 0)")
    parser.add_argument("--arm", default=None, help="synthesize with the hand on this arm in the loop (panda); "
                        "without it the hand floats")
    parser.add_argument("--table", type=float, default=None, metavar="GAP",
                        help="a table plane GAP m under the object's lowest point (0.0: the object stands on it); "
                             "every hand (and arm) shape stays above it")
    parser.add_argument("--pedestal", type=float, nargs=2, default=None, metavar=("RADIUS", "HEIGHT"),
                        help="with --arm and --table: the object stands on a pedestal (m; the paper's 0.075 0.04) "
                             "on the table; the hand stays above its top, the arm off it")
    parser.add_argument("--base", type=float, nargs="+", default=None, metavar="X Y Z [YAW]",
                        help="with --arm: the arm base's position (m) and yaw (rad) in the object frame "
                             "(default 0.5 m behind the object along -x, on the table)")
    parser.add_argument("--max-attempts", type=int, default=10)
    parser.add_argument("--time-limit", type=float, default=None, help="seconds per seed")
    add_executor_arguments(parser)
    parser.add_argument("--out", type=Path, default=None,
                        help=f"pool file (default {DEFAULT_OUT})")
    parser.add_argument("--render", action="store_true", help="write a PNG picture of each accepted grasp")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def resolve_object(name: str, ycb_root: Path | None = None):
    """A built-in object, a YCB object or a mesh file, by name."""
    import firmopt.objects as objects

    from firmopt.objects.mesh import SUPPORTED_FORMATS

    path = Path(name)
    if path.suffix.lower() in SUPPORTED_FORMATS:
        if not path.is_file():
            raise FileNotFoundError(f"--object: mesh file not found: {path}")
        return objects.Mesh.load(path)
    if name in objects.available():
        return objects.get(name)
    from firmopt.objects.ycb import FETCH_COMMAND, default_ycb_dir

    if ycb_root is None and not default_ycb_dir().is_dir():
        raise ValueError(
            f"--object {name!r} is not a built-in object ({', '.join(objects.available())}) nor a mesh file "
            f"({', '.join(SUPPORTED_FORMATS)}); for a YCB object run '{FETCH_COMMAND}' (data in "
            f"{default_ycb_dir()}), or set FIRMOPT_YCB_DIR or --ycb-root"
        )
    return objects.ycb(name, root=ycb_root)


def scene_options(args: argparse.Namespace, obj) -> dict:
    """The problem options of ``--table``, ``--arm`` and ``--base`` (``table_height`` in the object
    frame; ``arm`` and ``base_pose`` as JSON-able values, so pools fingerprint them)."""
    from firmopt.robots import available_arms

    from firmopt.validation import check_nonnegative

    options = {}
    if args.table is not None:
        gap = check_nonnegative(args.table, "--table", "m")
        options["table_height"] = float(np.min(obj.mesh.vertices[:, 2])) - gap
    if args.arm is None:
        if args.base is not None or args.pedestal is not None:
            raise ValueError("--base and --pedestal are for an arm: give --arm as well")
        return options
    if args.pedestal is not None:
        if "table_height" not in options:
            raise ValueError("--pedestal stands on the table: give --table as well")
        options["table_height"] -= float(args.pedestal[1])  # the table under the pedestal
        options["pedestal"] = [float(v) for v in args.pedestal]
    if args.arm not in available_arms():
        raise ValueError(f"--arm: unknown arm {args.arm!r}; known arms: {', '.join(available_arms())}")
    base = [-0.5, 0.0, options.get("table_height", float(np.min(obj.mesh.vertices[:, 2]))), 0.0] \
        if args.base is None else list(args.base)
    if len(base) not in (3, 4) or not np.all(np.isfinite(base)):
        raise ValueError(f"--base takes X Y Z [YAW] (m, rad), got {args.base}")
    yaw = base[3] if len(base) == 4 else 0.0
    pose = np.eye(4)
    pose[:2, :2] = [[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]]
    pose[:3, 3] = base[:3]
    options.update(arm=args.arm, base_pose=pose.tolist())
    return options


def run(args: argparse.Namespace) -> int:
    from firmopt.certificate import Certificate
    from firmopt.prior_specs import parse_prior
    from firmopt.runs.cli import executor_from_args

    from .pool import runs_path, synthesize_pool

    from firmopt.validation import check_int

    from .pool import MAX_SEED, MAX_SEEDS

    n = check_int(args.n, "-n", low=1, high=MAX_SEEDS)
    first = check_int(args.seed, "--seed", low=0, high=MAX_SEED - n + 1)
    obj = resolve_object(args.object, args.ycb_root)
    prior = parse_prior(args.prior)
    out = args.out or default_out(args.hand, obj.name, args.objective, args.prior, args.beta, args.arm)
    seeds = range(first, first + n)
    result = synthesize_pool(args.hand, obj, prior=prior, objective=args.objective, executor=executor_from_args(args),
                             out=out, seeds=seeds, max_attempts=args.max_attempts, time_limit=args.time_limit,
                             progress=not args.quiet, beta=args.beta, **scene_options(args, obj))
    for run_ in result.runs:
        print(f"seed {run_['seed']}: {run_['status']} after {run_['attempts']} attempt(s), "
              f"{run_['iterations']} Ipopt iterations, {run_['wall_time']:.2f} s"
              + (f" ({run_['message']})" if run_["status"] != "converged" and run_.get("message") else ""))
    for g in result.grasps:
        print(f"\n{g.id}")
        print(Certificate.from_dict(g.meta["certificate"]))
        if args.render:
            from firmopt.validate.render import render_grasp

            picture = render_grasp(g, obj, out.with_name(f"{out.stem}_{g.id.rsplit('/', 1)[-1]}.png"))
            print(f"picture: {picture.path} ({picture.backend}{'; ' + picture.note if picture.note else ''})")
    accepted = sum(r["status"] == "converged" for r in result.runs)
    print(f"\n{accepted}/{len(result.runs)} seeds accepted; pool: {out} (log: {runs_path(out)})",
          file=sys.stderr)
    return 0 if accepted else 1
