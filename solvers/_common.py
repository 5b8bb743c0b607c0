"""Helpers shared by the back-end modules (not part of the public API)."""

from __future__ import annotations

import warnings
from typing import Callable

import numpy as np
import scipy.sparse as spa
from qpsolvers import Problem, Solution

__all__ = ["dense", "dense_problem", "sparse_problem", "check_problem", "is_lp", "primal_residual", "unsupported",
           "run_back_end"]


def dense(M) -> np.ndarray | None:
    """``M`` (dense or scipy sparse) as a float ndarray; None stays None."""
    if M is None:
        return None
    return np.asarray(M.todense() if spa.issparse(M) else M, dtype=float)


def _csc(M) -> spa.csc_matrix | None:
    if M is None:
        return None
    return M.tocsc() if spa.issparse(M) else spa.csc_matrix(M)


def dense_problem(problem: Problem) -> Problem:
    """``problem`` with ndarray ``P``, ``G``, ``A`` (for the dense back ends); unchanged if already dense."""
    if not problem.has_sparse:
        return problem
    P, q, G, h, A, b, lb, ub = problem.unpack()
    return Problem(dense(P), q, dense(G), h, dense(A), b, lb, ub)


def sparse_problem(problem: Problem) -> Problem:
    """``problem`` with CSC ``P``, ``G``, ``A`` (what the sparse back ends take without converting)."""
    P, q, G, h, A, b, lb, ub = problem.unpack()
    return Problem(_csc(P), q, _csc(G), h, _csc(A), b, lb, ub)


def check_problem(problem: Problem) -> None:
    """Raise ``ValueError`` naming the first part of ``problem`` that does not fit: shapes against
    ``n = q.size``, ``G`` without ``h`` (or ``A`` without ``b``), non-finite entries (``h`` and ``ub``
    may hold ``+inf``, ``lb`` may hold ``-inf``: no bound).

    Back ends disagree on a malformed problem (some raise, some silently solve another problem),
    so the front door checks it once: a caller's mistake raises instead of becoming a status.
    """
    q = np.asarray(problem.q, dtype=float)
    if q.ndim != 1 or q.size == 0:
        raise ValueError(f"q must be a non-empty vector, got shape {q.shape}")
    n = q.size

    def matrix(name: str, M, rows: int | None) -> int:
        if M.ndim != 2 or M.shape[1] != n or (rows is not None and M.shape[0] != rows):
            raise ValueError(f"{name} must have shape ({rows if rows is not None else 'm'}, {n}) "
                             f"for n = {n} variables, got {M.shape}")
        if not np.isfinite(M.data if spa.issparse(M) else M).all():
            raise ValueError(f"{name} must be finite")
        return M.shape[0]

    def vector(name: str, v, size: int, no_bound: float = np.nan) -> None:
        v = np.asarray(v, dtype=float)
        if v.shape != (size,):
            raise ValueError(f"{name} must have shape ({size},), got {v.shape}")
        if np.isfinite(v).all():  # the usual case, one pass
            return
        bad = ~np.isfinite(v) & (v != no_bound)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            allowed = "finite" if np.isnan(no_bound) else f"finite or {no_bound}"
            raise ValueError(f"{name} must be {allowed}, got {v[i]} at index {i}")

    for mat, vec in (("G", "h"), ("A", "b")):
        if (getattr(problem, mat) is None) != (getattr(problem, vec) is None):
            raise ValueError(f"{mat} and {vec} must be given together")
    matrix("P", problem.P, n)
    vector("q", q, n)
    if problem.G is not None:
        vector("h", problem.h, matrix("G", problem.G, None), np.inf)
    if problem.A is not None:
        vector("b", problem.b, matrix("A", problem.A, None))
    if problem.lb is not None:
        vector("lb", problem.lb, n, -np.inf)
    if problem.ub is not None:
        vector("ub", problem.ub, n, np.inf)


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


def run_back_end(solve: Callable[..., Solution], problem: Problem, given: Problem, *args, setup_errors=(),
                 failure_warning: str = "", reason: Callable[[Solution], str] | None = None, **kwargs) -> Solution:
    """``solve(given, *args, **kwargs)`` (a qpsolvers back-end function) as the answer to ``problem``.

    ``given`` is ``problem`` in the matrix kind the back end takes. ``setup_errors`` are the
    exceptions the back end raises when it cannot set this problem up (its failure, not the
    caller's): they give a not-found answer whose reason is the message. ``failure_warning`` is the
    start of the warning qpsolvers prints when the back end stops short of a solution: it is not
    printed, the answer says ``found = False`` and ``reason(sol)`` says why. Anything else the back
    end raises (a bad setting) propagates.
    """
    try:
        with warnings.catch_warnings():
            if failure_warning:
                warnings.filterwarnings("ignore", failure_warning, UserWarning)
            sol = solve(given, *args, **kwargs)
    except setup_errors as exc:
        sol = unsupported(problem, f"{type(exc).__name__}: {exc}")
    sol.problem = problem
    if not sol.found and reason is not None and "reason" not in (sol.extras or {}):
        sol.extras = dict(sol.extras or {}, reason=reason(sol))
    return sol
