"""firmopt hands: list the built-in hands, or render one (firmopt hands show NAME --out hand.png)."""

from __future__ import annotations

import argparse
import sys

import numpy as np


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register ``list`` (default) and ``show NAME --q open|closed|v1,v2,... --out hand.png``."""
    sub = parser.add_subparsers(dest="hands_command", metavar="{list,show}")
    sub.add_parser("list", help="list the hands with their joints and fingertips (default)")
    show = sub.add_parser("show", help="render a hand to a PNG picture")
    show.add_argument("name", help="hand name (see 'firmopt hands list')")
    show.add_argument("--q", default="open",
                      help="'open', 'closed' or comma-separated actuated joint values in rad (default: open)")
    show.add_argument("--out", default="hand.png", help="output PNG file (default: hand.png)")
    show.add_argument("--width", type=int, default=640)
    show.add_argument("--height", type=int, default=480)
    show.add_argument("--backend", choices=("auto", "mujoco", "matplotlib"), default="auto",
                      help="auto: MuJoCo offscreen if a GL backend works, else a matplotlib drawing")
    show.add_argument("--primitives", action="store_true",
                      help="draw the collision primitives even where the description has visual meshes")


def _parse_q(hand, text: str) -> np.ndarray:
    if text in ("open", "closed"):
        return hand.preshape(text)
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise ValueError(f"--q must be 'open', 'closed' or {hand.n_act} comma-separated numbers, got {text!r}") from None
    return hand.check_limits(values, name="--q")


def _list() -> int:
    from . import available_hands, load

    rows = [("hand", "actuated/joints", "fingertips", "shapes", "aperture [m]")]
    for name in available_hands():
        h = load(name)
        rows.append((name, f"{h.n_act}/{h.model.nq}", ",".join(h.fingertip_names), str(len(h.collision_shapes)),
                     f"{h.max_aperture:.3f}"))
    widths = [max(len(r[c]) for r in rows) for c in range(len(rows[0]))]
    for r in rows:
        print("  ".join(cell.ljust(w) for cell, w in zip(r, widths)).rstrip())
    return 0


def _show(args: argparse.Namespace) -> int:
    from . import load
    from .render import render

    hand = load(args.name)
    result = render(hand, _parse_q(hand, args.q), args.out, width=args.width, height=args.height,
                    backend=args.backend, visual=not args.primitives)
    if result.note:
        print(result.note, file=sys.stderr)
    print(f"wrote {result.path} ({hand.name}, q={args.q}, {result.backend})")
    return 0


def run(args: argparse.Namespace) -> int:
    """Run the subcommand; a bad argument prints one line to stderr and returns 2."""
    try:
        if getattr(args, "hands_command", None) == "show":
            return _show(args)
        return _list()
    except (ValueError, RuntimeError) as exc:
        print(f"firmopt hands: error: {exc}", file=sys.stderr)
        return 2
