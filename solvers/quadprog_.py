"""quadprog back end (Goldfarb-Idnani dual active set, dense, strictly convex QPs only).

quadprog needs a positive-definite ``P``. Our programs are only positive semi-definite (the
simplex-distance QP has ``P = W'W`` of rank 6) or linear, so this back end solves the problem with
``P + delta I`` (``delta = 1e-9`` relative to ``P``'s scale, or absolute for LPs) and marks the
answer as regularized; the caller's exact polishing recovers the unregularized optimum when the
active set is right and otherwise reports the back end as not accurate enough.
"""

from __future__ import annotations

import numpy as np
import quadprog  # noqa: F401
from qpsolvers import Problem, Solution
from qpsolvers.solvers.quadprog_ import quadprog_solve_problem as _quadprog

from ._common import dense

__all__ = ["quadprog_solve_problem"]


def quadprog_solve_problem(problem: Problem, initvals: np.ndarray | None = None, verbose: bool = False, **kwargs) -> Solution:
    """Solve a (regularized) QP/LP with quadprog."""
    P = dense(problem.P)
    delta = float(kwargs.pop("regularization", 1e-9 * max(1.0, float(np.max(np.abs(np.diag(P)), initial=0.0)))))
    reg = Problem(P + delta * np.eye(P.shape[0]), problem.q, problem.G, problem.h, problem.A, problem.b, problem.lb, problem.ub)
    sol = _quadprog(reg, initvals, verbose, **kwargs)
    sol.problem = problem
    sol.extras = dict(sol.extras or {}, regularization=delta)
    return sol
