"""ProxSuite back end (ProxQP, dense): the default QP back end of firmopt.

ProxQP is a proximal augmented-Lagrangian solver; we ask for an absolute accuracy
(``eps_abs = 1e-10, eps_rel = 0``: our problems are small and scaled to O(1)). Posed as an LP
(``P = 0``) it tends to stop with a spurious "primal infeasible" status;
``primal_infeasibility_solving=True`` makes it return the closest primal-feasible point instead, which we accept when its constraint residual is below 1e-8 (the
caller's exact polishing and certificates then decide the final accuracy).
"""

from __future__ import annotations

import numpy as np
import proxsuite
from qpsolvers import Problem, Solution
from qpsolvers.solvers.proxqp_ import proxqp_solve_problem

from ._common import dense_problem, is_lp, primal_residual

__all__ = ["proxsuite_solve_problem"]


def proxsuite_solve_problem(
    problem: Problem, initvals: np.ndarray | None = None, verbose: bool = False, **kwargs
) -> Solution:
    """Solve a QP/LP with ProxQP (dense back end) at firmopt's accuracy settings.

    Keyword arguments override the settings (``eps_abs``, ``eps_rel``, ``max_iter``, ...; an unknown
    name raises ``TypeError``).
    """
    settings = {"eps_abs": 1e-10, "eps_rel": 0.0, "max_iter": 20000}
    if is_lp(problem):
        settings["primal_infeasibility_solving"] = True
    settings.update(kwargs)
    sol = proxqp_solve_problem(dense_problem(problem), initvals, verbose, backend="dense", **settings)
    sol.problem = problem
    status = sol.extras["info"].status
    if status == proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE:
        sol.found = primal_residual(problem, sol.x) < 1e-8
    sol.extras["status"] = str(status)
    return sol
