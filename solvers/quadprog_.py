"""quadprog back end (Goldfarb-Idnani dual active set, dense, strictly convex QPs only).

quadprog needs a positive-definite ``P``. Most of our programs are only positive semi-definite (the
simplex-distance QP has ``P = W'W`` of rank 6) or linear: a ``P`` that is singular or nearly so
(smallest eigenvalue below ``1e3 delta``) is solved as ``P + delta I`` (``delta = 1e-9`` relative
to ``P``'s scale, or absolute for LPs) and the answer is marked as regularized; the caller's exact
polishing recovers the unregularized optimum when the active set is right and otherwise reports
the back end as not accurate enough. A clearly positive-definite ``P`` (the grip QPs of
:mod:`firmopt.grip`) is solved as given. If quadprog still finds ``P`` not positive
definite (qpsolvers' ``ProblemError``) the answer is not found.
"""

from __future__ import annotations

import numpy as np
import quadprog  # noqa: F401  (guarded import: registers the back end only when installed)
from qpsolvers import Problem, ProblemError, Solution
from qpsolvers.solvers.quadprog_ import quadprog_solve_problem as _quadprog

from ._common import dense_problem, run_back_end

__all__ = ["quadprog_solve_problem"]


def quadprog_solve_problem(problem: Problem, initvals: np.ndarray | None = None, verbose: bool = False, **kwargs) -> Solution:
    """Solve a (regularized if needed) QP/LP with quadprog (``regularization=delta`` forces ``delta``)."""
    dense = dense_problem(problem)
    P = dense.P
    if "regularization" in kwargs:
        delta = float(kwargs.pop("regularization"))
    else:
        delta = 1e-9 * max(1.0, float(np.max(np.abs(np.diag(P)), initial=0.0)))
        if float(np.linalg.eigvalsh(P)[0]) >= 1e3 * delta:
            delta = 0.0  # clearly positive definite: solved as given
    if delta:
        dense = Problem(P + delta * np.eye(P.shape[0]), *dense.unpack()[1:])
    sol = run_back_end(_quadprog, problem, dense, initvals, verbose, setup_errors=ProblemError, **kwargs)
    sol.extras = dict(sol.extras or {}, regularization=delta)
    return sol
