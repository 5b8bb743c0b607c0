"""List the QP/LP back ends firmopt finds on this machine and what each is used for."""

from __future__ import annotations

import argparse

from . import DEFAULT_QP_SOLVER, available_solvers, default_lp_solver, exact_solvers, lp_solvers

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """No options."""


def run(args: argparse.Namespace) -> int:
    print("| back end | QP | LP | exact vertex answers | LPs go to (default) |")
    print("|---|---|---|---|---|")
    for name in available_solvers:
        mark = " (default)" if name == DEFAULT_QP_SOLVER else ""
        print(f"| {name}{mark} | yes | {'yes' if name in lp_solvers else 'regularized'} | "
              f"{'yes' if name in exact_solvers else 'no (polished)'} | {default_lp_solver(name)} |")
    return 0
