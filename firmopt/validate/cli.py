"""``firmopt validate RECORDS``: MuJoCo lift and shake trials of stored grasps over a friction sweep."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..grasp import GraspFormatError, load_grasps
from ..records import write_table
from ..runs.cli import add_executor_arguments, executor_from_args
from ..runs.lock import holding
from .protocol import LiftProtocol, ShakeProtocol
from .records import TrialRecord
from .sweep import DEFAULT_MUS, DEFAULT_PROTOCOLS, PROTOCOLS, resolve_objects, sweep

__all__ = ["add_arguments", "run", "summarize"]


def _floats(text: str) -> tuple[float, ...]:
    try:
        return tuple(float(x) for x in text.replace(",", " ").split())
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None


def _protocols(text: str) -> tuple[str, ...]:
    names = tuple(x for x in text.replace(",", " ").split())
    bad = [n for n in names if n not in PROTOCOLS]
    if bad or not names:
        raise argparse.ArgumentTypeError(f"protocols must be among {', '.join(PROTOCOLS)}, got {text!r}")
    return names


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``firmopt validate``."""
    parser.add_argument("records", type=Path, help="grasp records (JSON, JSONL, NPZ or Parquet)")
    parser.add_argument("--mus", type=_floats, default=DEFAULT_MUS, metavar="MU,...",
                        help="friction coefficients (default: 0.2,0.3,0.4,0.7)")
    parser.add_argument("--protocol", type=_protocols, default=DEFAULT_PROTOCOLS, metavar="NAME,...",
                        help="lift, shake, hand_lift, hand_shake (default: lift,shake; hand_lift and hand_shake "
                        "need records with hand, q and palm_pose)")
    parser.add_argument("--object", default=None, metavar="ID",
                        help="object for every grasp (a firmopt.objects id; default: each record's object)")
    parser.add_argument("--out", type=Path, default=None,
                        help="output folder (default: <records stem>_validate next to RECORDS)")
    add_executor_arguments(parser)
    parser.add_argument("--grip", type=float, default=None, metavar="X",
                        help="total pad force in multiples of the object's weight (default 5)")
    parser.add_argument("--limit", type=int, default=None, metavar="N", help="first N grasps only")
    parser.add_argument("--restart", action="store_true", help="discard earlier trials in --out instead of resuming")
    parser.add_argument("--no-infer", dest="infer", action="store_false",
                        help="simulate every friction (default: once lift or shake drops a grasp at some mu, record "
                        "its lower frictions as dropped without simulating, flagged inferred)")
    parser.add_argument("--render", action="store_true",
                        help="also write a picture of the first grasp, and PNG frames and a contact sheet of its trials")
    parser.add_argument("--quiet", action="store_true", help="no progress bar or table on stdout")


def summarize(records: list[TrialRecord]) -> list[dict]:
    """Rows per (protocol, mu): trials, how many inferred / invalid / without grip, success rates (standard,
    strict), mean graded outcome."""
    rows = []
    keys = sorted({(r.protocol, r.mu) for r in records})
    for protocol, mu in keys:
        group = [r for r in records if r.protocol == protocol and r.mu == mu]
        valid = [r for r in group if r.outcome != "invalid"]
        n = len(valid)
        lifting = protocol not in ("shake", "hand_shake")
        graded = [r.pull_held if lifting else r.directions_held for r in valid]
        graded = [0.0 if g is None else float(g) for g in graded]
        rows.append({
            "protocol": protocol,
            "mu": mu,
            "trials": len(group),
            "inferred": sum(r.inferred for r in group),
            "invalid": len(group) - n,
            "no_grip": sum(r.outcome == "no_grip" for r in valid),
            "success": sum(r.success for r in valid) / n if n else float("nan"),
            "success_strict": sum(r.success_strict for r in valid) / n if n else float("nan"),
            "mean_pull_held" if lifting else "mean_directions_held": sum(graded) / n if n else float("nan"),
        })
    return rows


_TRIAL_COLUMNS = ["grasp_id", "object_id", "protocol", "mu", "outcome", "inferred", "success", "success_strict",
                  "pull_held", "pull_held_strict", "directions_held", "directions_held_strict", "reason", "wall_time"]
_SUMMARY_COLUMNS = ["protocol", "mu", "trials", "inferred", "invalid", "no_grip", "success", "success_strict",
                    "mean_pull_held", "mean_directions_held"]


def _render(grasp, objects, mus, protocols, grip, folder: Path) -> list[str]:
    from .render import render_grasp, render_trial

    picture = render_grasp(grasp, objects[grasp.id], folder / f"{grasp.id.replace('/', '_')}_grasp.png")
    lines = [f"{picture.path} ({picture.backend}){': ' + picture.note if picture.note else ''}"]
    for name in protocols:
        trial = {"lift": LiftProtocol(grip=grip), "shake": ShakeProtocol(grip=grip), "hand_lift": "hand_lift",
                 "hand_shake": "hand_shake"}[name]
        for mu in mus:
            try:
                res = render_trial(grasp, objects[grasp.id], mu, trial, folder)
            except ValueError as exc:  # e.g. an invalid grasp: nothing to draw
                lines.append(f"{name} mu={mu:g}: not rendered ({exc})")
                continue
            lines.append(f"{res.sheet} ({res.backend}){': ' + res.note if res.note else ''}")
    return lines


def run(args: argparse.Namespace) -> int:
    """Run the sweep and write ``trials.jsonl``, ``trials.md/.csv`` and ``summary.md/.csv`` under ``--out``."""
    try:
        grasps = load_grasps(args.records)
        if args.limit is not None:
            if args.limit < 1:
                raise ValueError(f"--limit must be >= 1, got {args.limit}")
            grasps = grasps[: args.limit]
        if not grasps:
            raise ValueError(f"{args.records}: no grasp records")
        objects = None
        if args.object is not None:
            from ..objects import from_id

            objects = from_id(args.object)
        grip = LiftProtocol.grip if args.grip is None else args.grip  # the protocols' default
        out = args.out if args.out is not None else args.records.with_name(args.records.name.split(".")[0] + "_validate")
        trials_path = out / "trials.jsonl"
        if args.restart:
            with holding(trials_path):  # never under a run that is writing it
                trials_path.unlink(missing_ok=True)
        records = sweep(grasps, objects, mus=args.mus, protocols=args.protocol, out=trials_path, resume=True,
                        executor=executor_from_args(args), lift_protocol=LiftProtocol(grip=grip),
                        shake_protocol=ShakeProtocol(grip=grip), infer_lower=args.infer, progress=not args.quiet)
        rows = summarize(records)
        inferred = sum(r.inferred for r in records)
        title = (f"firmopt validate {args.records.name}: {len(grasps)} grasps, {len(records)} trials, {inferred} "
                 f"inferred from a drop at a higher friction")
        write_table(out / "summary", rows, _SUMMARY_COLUMNS, title=title)
        write_table(out / "trials", [r.to_dict() for r in records], _TRIAL_COLUMNS)
        rendered = []
        if args.render:
            sims = resolve_objects(grasps[:1], objects)
            rendered = _render(grasps[0], sims, args.mus, args.protocol, grip, out / "render")
    except (ValueError, FileNotFoundError, GraspFormatError, RuntimeError) as exc:
        print(f"firmopt validate: error: {exc}", file=sys.stderr)
        return 2
    if not args.quiet:
        from ..records import markdown_table

        print(markdown_table(rows, _SUMMARY_COLUMNS), end="")
        print(f"wrote {out / 'summary.md'}, {out / 'trials.csv'}, {trials_path}")
        for line in rendered:
            print(f"render: {line}")
    return 0
