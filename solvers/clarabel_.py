"""Clarabel back end (interior point, conic).

Interior-point answers are accurate to the tolerances below (~1e-10) but never exactly on the
active constraints; the caller's polishing snaps them onto the active set.
"""

from __future__ import annotations

import clarabel  # noqa: F401
import numpy as np
from qpsolvers import Problem, Solution
from qpsolvers.solvers.clarabel_ import clarabel_solve_problem as _clarabel

__all__ = ["clarabel_solve_problem"]


def clarabel_solve_problem(problem: Problem, initvals: np.ndarray | None = None, verbose: bool = False, **kwargs) -> Solution:
    """Solve a QP/LP with Clarabel at tight tolerances."""
    settings = {"tol_gap_abs": 1e-11, "tol_gap_rel": 1e-11, "tol_feas": 1e-11, "max_iter": 200}
    settings.update(kwargs)
    return _clarabel(problem, None, verbose, **settings)
