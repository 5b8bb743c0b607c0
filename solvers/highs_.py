"""HiGHS back end (dual simplex for LPs, active-set for QPs).

The natural LP engine: basic (vertex) solutions with tight feasibility tolerances. HiGHS prints a
copyright banner from C++ when the first solver object of a process is created, before any option
can switch output off; this module creates that first object at import with the C-level standard
output sent to /dev/null, so nothing reaches a user's terminal or a CLI table. Like DAQP it can be ~1e-5 off on QPs whose minimizer is not unique in ``a``; the
caller polishes and certifies.
"""

from __future__ import annotations

import highspy  # noqa: F401
import numpy as np
import scipy.sparse as spa
from qpsolvers import Problem, Solution
from qpsolvers.solvers.highs_ import highs_solve_problem as _highs

__all__ = ["highs_solve_problem"]


def _create_first_instance_quietly() -> None:
    import os
    import sys

    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 1)
            highspy.Highs()
    finally:
        os.dup2(saved, 1)
        os.close(saved)


_create_first_instance_quietly()


def highs_solve_problem(problem: Problem, initvals: np.ndarray | None = None, verbose: bool = False, **kwargs) -> Solution:
    """Solve an LP/QP with HiGHS at tight feasibility tolerances."""
    settings = {
        "output_flag": bool(verbose),
        "primal_feasibility_tolerance": 1e-10,
        "dual_feasibility_tolerance": 1e-10,
    }
    settings.update(kwargs)
    sparse = Problem(*(spa.csc_matrix(M) if M is not None and i in (0, 2, 4) else M
                       for i, M in enumerate(problem.unpack())))  # HiGHS takes CSC matrices
    sol = _highs(sparse, initvals, verbose, **settings)
    sol.problem = problem
    return sol
