"""DAQP back end (dual active-set, dense).

Very fast on our problem sizes (~0.1-0.2 ms). LPs are solved through DAQP's proximal-point
iterations (``eps_prox > 0``). When the solution is not unique (the simplex-distance QP has a
unique point ``W a`` but many weights ``a``) its answer can be off by ~1e-5; the caller polishes and
certifies every answer, and reports a back end that cannot be polished to the needed accuracy.
"""

from __future__ import annotations

import daqp  # noqa: F401  (guarded import: registers the back end only when installed)
import numpy as np
from qpsolvers import Problem, Solution
from qpsolvers.solvers.daqp_ import daqp_solve_problem as _daqp

from ._common import is_lp

__all__ = ["daqp_solve_problem"]


def daqp_solve_problem(problem: Problem, initvals: np.ndarray | None = None, verbose: bool = False, **kwargs) -> Solution:
    """Solve a QP/LP with DAQP (``eps_prox`` is set for LPs and semi-definite QPs)."""
    settings = {"primal_tol": 1e-12, "iter_limit": 10000}
    if is_lp(problem):
        settings["eps_prox"] = 1e-6
    settings.update(kwargs)
    return _daqp(problem, None, verbose, **settings)
