"""The ``firmopt`` command: one console script dispatching to subcommand modules.

Each subcommand lives in its own module exposing ``add_arguments(parser)`` and ``run(args) -> int``;
only the chosen one is imported, so ``firmopt certify`` does not pay for MuJoCo or Pinocchio.
Errors reach the user as one line (``firmopt <command>: error: ...``); set ``FIRMOPT_DEBUG=1`` to
see the traceback instead.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

__all__ = ["main", "SUBCOMMANDS"]

#: name -> (module, one-line help)
SUBCOMMANDS: dict[str, tuple[str, str]] = {
    "certify": ("firmopt.cli.certify", "certify grasp records against friction priors (table of certificates)"),
    "synthesize": ("firmopt.problems.cli", "synthesize grasps for a hand and an object (CasADi + Ipopt)"),
    "validate": ("firmopt.validate.cli", "MuJoCo lift/shake trials of grasp records over a friction sweep"),
    "study": ("firmopt.studies.cli", "run one of the paper's studies for a hand (tables, figures, summary)"),
    "export": ("firmopt.cli.export", "export grasp records for other benchmarks (DexGraspBench replay files)"),
    "import": ("firmopt.datasets.cli", "import external grasp pools (DexGraspNet) as firmopt records"),
    "view": ("firmopt.viewer.cli", "grasps in 3-D with their certificates and eps(mu) curves (one HTML file)"),
    "hands": ("firmopt.robots.cli", "list the built-in hands or render one"),
    "data": ("firmopt.fetch.cli", "download the data the paper uses: 'firmopt data fetch ycb' (YCB scans)"),
    "solvers": ("firmopt.solvers.cli", "list the QP/LP back ends installed"),
}


def _top_parser() -> argparse.ArgumentParser:
    lines = "\n".join(f"  {name:<11} {help_}" for name, (_, help_) in SUBCOMMANDS.items())
    parser = argparse.ArgumentParser(
        prog="firmopt",
        description="Grasp synthesis and certification under friction uncertainty.",
        epilog=f"commands:\n{lines}\n\nRun 'firmopt COMMAND --help' for the options of a command.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("command", nargs="?", help="the command to run")
    from firmopt import __version__

    parser.add_argument("--version", action="version", version=f"firmopt {__version__}")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``firmopt`` console script; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    top = _top_parser()
    if not argv or argv[0].startswith("-"):
        top.parse_args(argv)  # handles --help/--version
        top.print_help()
        return 2
    name, rest = argv[0], argv[1:]
    if name not in SUBCOMMANDS:
        top.error(f"unknown command {name!r}; choose from {', '.join(SUBCOMMANDS)}")
    module_name, help_ = SUBCOMMANDS[name]
    debug = os.environ.get("FIRMOPT_DEBUG", "") not in ("", "0")
    try:
        module = importlib.import_module(module_name)
        parser = argparse.ArgumentParser(prog=f"firmopt {name}", description=module.__doc__ or help_,
                                         formatter_class=argparse.RawDescriptionHelpFormatter)
        module.add_arguments(parser)
        args = parser.parse_args(rest)
        return int(module.run(args) or 0)
    except KeyboardInterrupt:
        print(f"firmopt {name}: interrupted (records written so far are kept; rerun to resume)", file=sys.stderr)
        return 130
    except Exception as exc:  # one clear line for the user, never a solver traceback
        if debug:
            raise
        kind = "error" if isinstance(exc, (ValueError, FileNotFoundError, OSError, KeyError)) else type(exc).__name__
        print(f"firmopt {name}: {kind}: {exc}", file=sys.stderr)
        return 1
