"""HiGHS back end (dual simplex for LPs, active-set for QPs, sparse).

The natural LP engine: basic (vertex) solutions with tight feasibility tolerances. Like DAQP it can
be slightly off on QPs whose minimizer is not unique in ``a``; the caller polishes and certifies.
HiGHS takes CSC matrices: they are converted here, so qpsolvers has nothing to convert.

qpsolvers passes options to HiGHS one by one and HiGHS only answers an unknown name or a bad value
with a status, so every option is first tried on a silent instance of our own (:func:`_checker`)
and a refused one raises ``ValueError``. That instance is created on the first solve (not on
import), with the C-level standard output sent to /dev/null: some HiGHS releases print a copyright
banner from C++ when the first solver object of a process is created, before any option can switch
output off, and it must not reach a user's terminal or a CLI table.

Every solve is bounded (:data:`LIMITS`: wall time and simplex / QP iterations): a solve that hits a
limit returns ``found = False`` with the reason, never hangs.
"""

from __future__ import annotations

import functools
import os
import sys

import highspy
import numpy as np
from qpsolvers import Problem, Solution
from qpsolvers.solvers.highs_ import highs_solve_problem as _highs

from ._common import sparse_problem

__all__ = ["highs_solve_problem", "LIMITS"]

#: Bounds of every HiGHS solve (override per call by keyword). Our LPs/QPs have at most a few
#: hundred columns and 7 equality rows: they take milliseconds, so these only stop a stalled solve.
LIMITS = {"time_limit": 5.0, "simplex_iteration_limit": 100_000, "qp_iteration_limit": 100_000}


@functools.cache
def _checker() -> highspy.Highs:
    """A silent HiGHS instance that validates options, created quietly on first use."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 1)
            checker = highspy.Highs()
    finally:
        os.dup2(saved, 1)
        os.close(saved)
    checker.setOptionValue("output_flag", False)
    return checker


def _check_options(options: dict) -> None:
    checker = _checker()
    try:
        for key, value in options.items():
            if key != "output_flag" and checker.setOptionValue(key, value) != highspy.HighsStatus.kOk:
                raise ValueError(f"HiGHS refuses the option {key}={value!r} (unknown name or bad value)")
    finally:
        checker.resetOptions()
        checker.setOptionValue("output_flag", False)


def highs_solve_problem(problem: Problem, initvals: np.ndarray | None = None, verbose: bool = False, **kwargs) -> Solution:
    """Solve an LP/QP with HiGHS at tight feasibility tolerances (a refused option raises ``ValueError``)."""
    settings = {
        "output_flag": bool(verbose),
        "primal_feasibility_tolerance": 1e-10,
        "dual_feasibility_tolerance": 1e-10,
        **LIMITS,
    }
    _check_options(kwargs)
    settings.update(kwargs)
    sol = _highs(sparse_problem(problem), initvals, verbose, **settings)
    sol.problem = problem
    if sol.x is not None and sol.x.size != np.size(problem.q):
        sol.x = None  # HiGHS leaves an empty primal vector when it has no solution
    if not sol.found:
        limit = float(settings["time_limit"])
        hit = sol.solve_time is not None and sol.solve_time >= 0.99 * limit
        sol.extras = dict(sol.extras or {}, reason=(
            f"HiGHS stopped at its time limit ({limit:g} s)" if hit else
            "HiGHS found no optimal answer (infeasible, unbounded, or an iteration limit: "
            f"simplex {settings['simplex_iteration_limit']}, QP {settings['qp_iteration_limit']})"))
    return sol
