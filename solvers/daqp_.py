"""DAQP back end (dual active-set, dense).

Very fast on our problem sizes (``tests/benchmarks/test_bench_certify.py`` times every back end).
LPs are solved through DAQP's proximal-point iterations (``eps_prox > 0``; a few weights are tried in
turn). When the solution is not unique (the simplex-distance QP has a unique point ``W a`` but many
weights ``a``) its answer can be slightly off; the caller polishes and certifies every answer, and
reports a back end that cannot be polished to the needed accuracy.
"""

from __future__ import annotations

import daqp  # noqa: F401  (guarded import: registers the back end only when installed)
import numpy as np
from qpsolvers import Problem, Solution
from qpsolvers.solvers.daqp_ import daqp_solve_problem as _daqp

from ._common import dense_problem, is_lp

__all__ = ["daqp_solve_problem"]


#: Proximal weights tried in turn for LPs: degenerate min-weight LPs (balanced normals) can make
#: one weight stall where another converges.
LP_EPS_PROX = (1e-3, 1e-1, 1e-5)


def daqp_solve_problem(problem: Problem, initvals: np.ndarray | None = None, verbose: bool = False, **kwargs) -> Solution:
    """Solve a QP/LP with DAQP (LPs through proximal-point iterations, see :data:`LP_EPS_PROX`)."""
    settings = {"primal_tol": 1e-12, "iter_limit": 10000}
    settings.update(kwargs)
    dense = dense_problem(problem)
    if not is_lp(problem) or "eps_prox" in kwargs:
        sol = _daqp(dense, None, verbose, **settings)
    else:
        for eps_prox in LP_EPS_PROX:
            sol = _daqp(dense, None, verbose, **settings, eps_prox=eps_prox)
            if sol.found:
                break
    sol.problem = problem
    return sol
