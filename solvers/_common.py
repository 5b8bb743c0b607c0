"""Helpers shared by the back-end modules (not part of the public API)."""

from __future__ import annotations

import numpy as np
import scipy.sparse as spa
from qpsolvers import Problem, Solution

__all__ = ["dense", "is_lp", "primal_residual", "unsupported"]


def dense(M) -> np.ndarray | None:
    """``M`` (dense or scipy sparse) as a float ndarray; None stays None."""
    if M is None:
        return None
    return np.asarray(M.todense() if spa.issparse(M) else M, dtype=float)


def is_lp(problem: Problem) -> bool:
    """True when the problem has no quadratic term (an LP posed in QP form, ``P = 0``)."""
    P = problem.P
    return not np.any(P.data if spa.issparse(P) else P)


def primal_residual(problem: Problem, x: np.ndarray | None) -> float:
    """Largest violation of the equality, inequality and box constraints at ``x`` (inf if None)."""
    if x is None or not np.all(np.isfinite(x)):
        return float("inf")
    res = 0.0
    if problem.A is not None:
        res = max(res, float(np.max(np.abs(problem.A @ x - problem.b), initial=0.0)))
    if problem.G is not None:
        res = max(res, float(np.max(problem.G @ x - problem.h, initial=0.0)))
    if problem.lb is not None:
        res = max(res, float(np.max(problem.lb - x, initial=0.0)))
    if problem.ub is not None:
        res = max(res, float(np.max(x - problem.ub, initial=0.0)))
    return res


def unsupported(problem: Problem, reason: str) -> Solution:
    """A not-found :class:`qpsolvers.Solution` whose ``extras["reason"]`` says why there is no answer."""
    sol = Solution(problem)
    sol.found = False
    sol.extras = {"reason": reason}
    return sol
