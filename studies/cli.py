"""Run one of the paper's studies for a hand: firmopt study NAME --hand H [options].

Studies: aggregate, per-object, synthesis, predictive, lift-certification, cross-dataset (or
"all": every study into one output folder, sharing pools and records). --quick (the default) is a
small run of a few minutes per hand; --full uses the paper's sizes (100 seeds per object; the
synthesis study's arms 8, as the paper's tab:synthesis) on every core (--workers overrides).
Everything goes under --out (default firmopt_studies/<hands>): pools/, records/ (resumable JSONL:
rerun the same command to continue a killed run) and <study>/ with tables (.md, .csv), figures
(.png, .svg) and summary.md. Explicit options override the --quick/--full presets.
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
from pathlib import Path

from firmopt.prior_specs import split_prior_specs
from firmopt.runs.cli import add_executor_arguments, executor_options

__all__ = ["add_arguments", "run"]


def _floats(text: str) -> tuple[float, ...]:
    try:
        return tuple(float(t) for t in text.replace(",", " ").split())
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None


def _pool(text: str) -> tuple[str | None, Path]:
    path, sep, label = text.partition("=")
    return (label or None, Path(path)) if sep else (None, Path(text))


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from . import STUDIES

    parser.add_argument("name", choices=[*STUDIES, "all"], help="the study to run")
    parser.add_argument("--hand", required=True,
                        help="hand(s): allegro, leap, realhand_l6, shadow; comma-separated for a combined analysis")
    size = parser.add_mutually_exclusive_group()
    size.add_argument("--quick", dest="mode", action="store_const", const="quick",
                      help="small run (default): a few objects and seeds, minutes per hand")
    size.add_argument("--full", dest="mode", action="store_const", const="full",
                      help="the paper's sizes (its object sets, 100 seeds per object)")
    parser.set_defaults(mode="quick")
    parser.add_argument("--objects", nargs="+", default=None, metavar="OBJ",
                        help="objects: presets (cube, cylinder, ...), YCB names (mustard_bottle) or mesh files")
    parser.add_argument("--n", type=int, default=None, help="synthesis seeds per hand x object")
    parser.add_argument("--priors", default=None,
                        help="comma-separated priors (names, normal:M,S, ..., JSON descriptions), reference first, "
                             "stress last (default nominal,adverse)")
    parser.add_argument("--beta", type=float, default=None, help="confidence level (default 0.9)")
    parser.add_argument("--beta-grid", type=_floats, default=None, help="confidence levels of the beta sweeps")
    parser.add_argument("--mu-nom", type=float, default=None, help="nominal friction (default 0.7)")
    parser.add_argument("--mus", type=_floats, default=None, help="trial frictions (default 0.2,0.3,0.4,0.7)")
    parser.add_argument("--objective", default=None, help="objective of the evaluated pool (default min_weight)")
    parser.add_argument("--pool-prior", default=None, help="prior the evaluated pool is synthesized with (default adverse)")
    parser.add_argument("--arms", nargs="+", default=None, metavar="OBJECTIVE[@PRIOR]",
                        help="synthesis-study arms (default min_weight risk_min_weight@nominal "
                             "risk_min_weight@adverse risk_l1@adverse)")
    parser.add_argument("--max-attempts", type=int, default=None, help="initial conditions per seed (default 10)")
    parser.add_argument("--time-limit", type=float, default=None, help="seconds per seed")
    parser.add_argument("--lift-per-object", type=int, default=None, help="grasps per object in the lift subset")
    parser.add_argument("--pools", nargs="+", type=_pool, default=None, metavar="FILE[=LABEL]",
                        help="cross-dataset: pool files (firmopt records, e.g. from 'firmopt import')")
    parser.add_argument("--no-own-pool", dest="own_pool", action="store_false", default=None,
                        help="cross-dataset: do not synthesize and score a pool for --hand")
    parser.add_argument("--n-boot", type=int, default=None, help="bootstrap resamples (default 2000)")
    parser.add_argument("--seed", type=int, default=None, help="bootstrap seed (default 0)")
    parser.add_argument("--out", type=Path, default=None, help="output folder (default firmopt_studies/<hands>)")
    add_executor_arguments(parser)
    parser.add_argument("--ycb-root", type=Path, default=None, help="YCB folder (default $FIRMOPT_YCB_DIR)")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")


def run(args: argparse.Namespace) -> int:
    from . import STUDIES, config_for, study_module
    from .config import StudyError
    from .output import fmt

    hands = tuple(h.strip() for h in args.hand.split(",") if h.strip())
    if args.workers is None and args.mode == "full" and args.executor == "local":
        args.workers = os.cpu_count() or 1  # a --full run uses every core unless told otherwise
    executor, workers, address = executor_options(args)
    overrides = dict(
        objects=None if args.objects is None else tuple(args.objects), n=args.n,
        priors=None if args.priors is None else tuple(split_prior_specs(args.priors)),
        beta=args.beta, beta_grid=args.beta_grid, mu_nom=args.mu_nom, mus=args.mus, objective=args.objective,
        pool_prior=args.pool_prior, arms=None if args.arms is None else tuple(args.arms), max_attempts=args.max_attempts,
        time_limit=args.time_limit, lift_per_object=args.lift_per_object,
        pools=None if args.pools is None else tuple(args.pools), own_pool=args.own_pool, n_boot=args.n_boot,
        seed=args.seed, out=args.out, workers=workers, executor=executor, ray_address=address,
        ycb_root=args.ycb_root, progress=not args.quiet,
        command=shlex.join(["firmopt", "study", *sys.argv[2:]]) if len(sys.argv) > 1 and sys.argv[1] == "study" else "",
    )
    names = list(STUDIES) if args.name == "all" else [args.name]
    configs = [config_for(name, hands, args.mode, **overrides) for name in names]  # validate all before running any
    status = 0
    for cfg in configs:
        try:
            result = study_module(cfg.study).run(cfg)
        except StudyError as exc:
            print(f"firmopt study {cfg.study}: failed: {exc}", file=sys.stderr)
            status = 1
            continue
        print(f"{cfg.study}: {result.summary}")
        for h in result.headline:
            print(f"  {h.quantity}: {fmt(h.ours)}" + (f"  (paper {fmt(h.paper)}, {h.source})" if h.paper is not None else ""))
    return status
