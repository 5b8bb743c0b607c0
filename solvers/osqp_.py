"""OSQP back end (ADMM, sparse).

ADMM converges slowly to high accuracy; we ask for 1e-10 with its solution polishing on and a large
iteration budget. Expect it to be the slowest back end and occasionally inexact on LPs; the caller
certifies every answer and reports when it is not accurate enough. OSQP takes CSC matrices: they
are converted here, so qpsolvers has nothing to convert (and to warn about). A stop short of a
solution is a status (``found = False``, ``extras["reason"]`` names OSQP's status), not the warning
qpsolvers would print for it.
"""

from __future__ import annotations

import numpy as np
import osqp
from qpsolvers import Problem, Solution
from qpsolvers.solvers.osqp_ import osqp_solve_problem as _osqp

from ._common import run_back_end, sparse_problem

__all__ = ["osqp_solve_problem"]

#: OSQP 1.0 renamed the ``polish`` setting to ``polishing`` and gave ``solve`` a ``raise_error``
#: flag whose default is about to change; older releases know neither.
OSQP_1 = int(osqp.__version__.split(".")[0]) >= 1
#: What OSQP raises when it cannot set a problem up (1.x; older releases raise a bare ValueError,
#: indistinguishable from a bad setting, so it propagates).
SETUP_ERROR = getattr(osqp, "OSQPException", ())


def osqp_solve_problem(problem: Problem, initvals: np.ndarray | None = None, verbose: bool = False, **kwargs) -> Solution:
    """Solve a QP/LP with OSQP at tight tolerances (polishing on).

    Keyword arguments override the settings (unknown names raise ``ValueError``). A problem OSQP
    cannot set up (``OSQPException``, e.g. a KKT matrix it cannot factorize) is not found.
    """
    settings = {"eps_abs": 1e-10, "eps_rel": 1e-10, "max_iter": 200000, ("polishing" if OSQP_1 else "polish"): True,
                "time_limit": 5.0}  # s: with max_iter, a stalled solve ends with a status
    if OSQP_1:
        settings["raise_error"] = False  # a failure is a status (found = False), not an exception
    settings.update(kwargs)
    return run_back_end(_osqp, problem, sparse_problem(problem), initvals, verbose, setup_errors=SETUP_ERROR,
                        failure_warning="OSQP exited with status",
                        reason=lambda sol: f"OSQP stopped with status '{sol.extras['info'].status}'", **settings)
