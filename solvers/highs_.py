"""HiGHS back end (dual simplex for LPs, active-set for QPs).

The natural LP engine: basic (vertex) solutions with tight feasibility tolerances. Its banner is
switched off. Like DAQP it can be ~1e-5 off on QPs whose minimizer is not unique in ``a``; the
caller polishes and certifies.
"""

from __future__ import annotations

import highspy  # noqa: F401
import numpy as np
from qpsolvers import Problem, Solution
from qpsolvers.solvers.highs_ import highs_solve_problem as _highs

__all__ = ["highs_solve_problem"]


def highs_solve_problem(problem: Problem, initvals: np.ndarray | None = None, verbose: bool = False, **kwargs) -> Solution:
    """Solve an LP/QP with HiGHS at tight feasibility tolerances."""
    settings = {
        "output_flag": bool(verbose),
        "primal_feasibility_tolerance": 1e-10,
        "dual_feasibility_tolerance": 1e-10,
    }
    settings.update(kwargs)
    return _highs(problem, initvals, verbose, **settings)
