"""Clarabel back end (interior point, conic, sparse).

Interior-point answers are accurate to the tolerances below but never exactly on the active
constraints; the caller's polishing snaps them onto the active set. Clarabel takes CSC matrices:
they are converted here, once per problem, so qpsolvers has nothing to convert (and to warn about).
A stop short of a solution is a status (``found = False``, ``extras["reason"]`` names Clarabel's
status), not the warning qpsolvers would print for it.
"""

from __future__ import annotations

import clarabel  # noqa: F401  (guarded import: registers the back end only when installed)
import numpy as np
from qpsolvers import Problem, ProblemError, Solution
from qpsolvers.solvers.clarabel_ import clarabel_solve_problem as _clarabel

from ._common import run_back_end, sparse_problem

__all__ = ["clarabel_solve_problem"]


def clarabel_solve_problem(problem: Problem, initvals: np.ndarray | None = None, verbose: bool = False, **kwargs) -> Solution:
    """Solve a QP/LP with Clarabel at tight tolerances.

    Keyword arguments override the settings (unknown names raise ``AttributeError``). A problem
    Clarabel cannot set up (it panics, reported by qpsolvers as ``ProblemError``) is not found.
    """
    settings = {"tol_gap_abs": 1e-11, "tol_gap_rel": 1e-11, "tol_feas": 1e-11, "max_iter": 200,
                "time_limit": 5.0}  # s: with max_iter, a stalled solve ends with a status
    settings.update(kwargs)
    return run_back_end(_clarabel, problem, sparse_problem(problem), None, verbose, setup_errors=ProblemError,
                        failure_warning="Clarabel.rs terminated with status",
                        reason=lambda sol: f"Clarabel stopped with status {sol.extras['status']}", **settings)
