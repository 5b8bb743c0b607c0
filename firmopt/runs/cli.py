"""The command-line options every resumable command shares: where its work units run."""

from __future__ import annotations

import argparse

from .executors import EXECUTORS, Executor, make_executor

__all__ = ["add_executor_arguments", "executor_options", "executor_from_args"]


def add_executor_arguments(parser: argparse.ArgumentParser) -> None:
    """``--workers``, ``--executor local|ray`` and ``--ray-address``."""
    parser.add_argument("--workers", type=int, default=None,
                        help="worker processes (local, default 1) or Ray tasks in flight (ray, default 0: unlimited)")
    parser.add_argument("--executor", choices=EXECUTORS, default="local",
                        help="where the work runs: local processes or a Ray cluster (default local)")
    parser.add_argument("--ray-address", default=None,
                        help="Ray cluster address (default $RAY_ADDRESS, else a local Ray instance)")


def executor_options(args: argparse.Namespace) -> tuple[str, int, str | None]:
    """``(executor, workers, ray_address)`` of the options, the worker count defaulted and checked."""
    workers = args.workers if args.workers is not None else (0 if args.executor == "ray" else 1)
    low = 0 if args.executor == "ray" else 1
    if workers < low:
        raise ValueError(f"--workers must be >= {low} for the {args.executor} executor, got {workers}")
    return args.executor, workers, args.ray_address


def executor_from_args(args: argparse.Namespace) -> Executor:
    """The executor the options name (Ray is started or joined here)."""
    return make_executor(*executor_options(args))
