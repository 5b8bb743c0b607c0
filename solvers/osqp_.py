"""OSQP back end (ADMM, sparse).

ADMM converges slowly to high accuracy; we ask for 1e-10 with its solution polishing on and a large
iteration budget. Expect it to be the slowest back end and occasionally inexact on LPs; the caller
certifies every answer and reports when it is not accurate enough.
"""

from __future__ import annotations

import numpy as np
import osqp  # noqa: F401
from qpsolvers import Problem, Solution
from qpsolvers.solvers.osqp_ import osqp_solve_problem as _osqp

__all__ = ["osqp_solve_problem"]


def osqp_solve_problem(problem: Problem, initvals: np.ndarray | None = None, verbose: bool = False, **kwargs) -> Solution:
    """Solve a QP/LP with OSQP at tight tolerances (polishing on)."""
    settings = {"eps_abs": 1e-10, "eps_rel": 1e-10, "max_iter": 200000, "polishing": True}
    settings.update(kwargs)
    try:
        return _osqp(problem, initvals, verbose, **settings)
    except (TypeError, ValueError):  # older OSQP releases name the option "polish"
        settings["polish"] = settings.pop("polishing")
        return _osqp(problem, initvals, verbose, **settings)
