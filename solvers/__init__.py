"""QP/LP back ends behind one interface each, and the one front door to them.

Modelled on qpsolvers: one module per back end (``<name>_.py``) exposing
``<name>_solve_problem(problem, initvals, verbose, **kwargs) -> Solution`` on
:class:`qpsolvers.Problem`; a registry (:data:`solve_function`, :data:`available_solvers`) filled by
guarded imports; one :class:`SolverNotFound` error listing what is installed. Each module sets the
accuracy options our certificates need, gives its back end the matrices it takes (CSC for
Clarabel, OSQP and HiGHS; arrays for the others) and handles its quirks (LPs posed with ``P = 0``,
semi-definite ``P``, failure reports). :func:`solve_problem` checks the problem
(:func:`check_problem`), dispatches by name and snaps every answer onto its active set
(:mod:`.polish`), so back ends agree to round-off whenever they find the right active set; the
wrench-space programs built on it (:mod:`firmopt.programs`, :mod:`firmopt.inscribed`) then
*certify* each answer (bounds, residuals) instead of trusting it.

Status of this layer: qpsolvers' ``Solution.found``, with ``extras["reason"]`` in words when it is
False. Caller errors (a malformed problem, an unknown back end or setting) raise; a back end's own
failure (infeasible, stopped short, could not set the problem up) is ``found = False``.
"""

from __future__ import annotations

import importlib
from typing import Callable

import numpy as np
from qpsolvers import Problem, Solution

from ._common import check_problem, is_lp, primal_residual
from .polish import polish_solution

__all__ = [
    "Problem",
    "Solution",
    "SolverNotFound",
    "solve_function",
    "available_solvers",
    "lp_solvers",
    "exact_solvers",
    "DEFAULT_QP_SOLVER",
    "solve_problem",
    "check_solver",
    "check_problem",
    "default_lp_solver",
]

#: Back-end name -> ``<name>_solve_problem`` function (filled by guarded imports below).
solve_function: dict[str, Callable[..., Solution]] = {}

#: Names of the back ends importable on this machine.
available_solvers: list[str] = []

#: Back ends that solve LPs (``P = 0``); quadprog only does so through regularization.
lp_solvers: list[str] = []

#: Back ends whose answers are vertex/active-set solutions (no polishing needed when feasible).
exact_solvers: list[str] = []

#: Alternative spellings accepted by :func:`check_solver`.
ALIASES = {"proxqp": "proxsuite", "highspy": "highs"}

DEFAULT_QP_SOLVER = "proxsuite"

#: Largest constraint violation of an answer reported as found.
FEASIBILITY_TOL = 1e-8


class SolverNotFound(ValueError):
    """Unknown or uninstalled back end; the message lists the installed ones."""


# (name, supports LPs, exact: active-set/simplex answers that sit on their active set, so
# polishing is only needed when their residual says otherwise). Each module imports its native
# package at the top, so an ImportError means "not installed" and the back end is not registered.
_BACKENDS = (
    ("proxsuite", True, False),
    ("daqp", True, True),
    ("clarabel", True, False),
    ("highs", True, True),
    ("osqp", True, False),
    ("quadprog", False, False),
)
for _name, _lp, _exact in _BACKENDS:
    try:
        _module = importlib.import_module(f".{_name}_", __name__)
    except ImportError:  # pragma: no cover - depends on the installation
        continue
    solve_function[_name] = getattr(_module, f"{_name}_solve_problem")
    available_solvers.append(_name)
    if _lp:
        lp_solvers.append(_name)
    if _exact:
        exact_solvers.append(_name)


def check_solver(name: str) -> str:
    """Return the canonical back-end name, or raise :class:`SolverNotFound` listing the installed ones."""
    key = ALIASES.get(str(name).lower(), str(name).lower())
    if key not in solve_function:
        raise SolverNotFound(
            f"QP/LP back end {name!r} is not available; installed back ends: {', '.join(available_solvers)}"
        )
    return key


def solve_problem(
    problem: Problem,
    solver: str = DEFAULT_QP_SOLVER,
    initvals: np.ndarray | None = None,
    verbose: bool = False,
    polish: bool = True,
    **kwargs,
) -> Solution:
    """Solve a QP/LP with the named back end and polish the answer onto its active set.

    Parameters
    ----------
    problem : qpsolvers.Problem
        ``min 1/2 x'Px + q'x  s.t.  Gx <= h, Ax = b, lb <= x <= ub`` (dense or scipy sparse
        matrices: each back end gets the kind it takes).
    solver : str
        Back-end name (see :data:`available_solvers`).
    polish : bool
        Snap the answer onto its active set (exact KKT solve) when that improves it.
    **kwargs
        Back-end settings, passed on (see each ``<name>_.py``).

    Returns
    -------
    qpsolvers.Solution
        The layer's status is qpsolvers' ``found``: True when ``x`` is a solution (the back end
        says so and the constraint residual is at most :data:`FEASIBILITY_TOL`); False otherwise,
        with ``extras["reason"]`` saying why in words. ``extras["solver"]`` names the back end and
        ``extras["polished"]`` says whether polishing changed the answer.

    Raises
    ------
    SolverNotFound
        ``solver`` is not an installed back end.
    ValueError
        The problem is malformed (shapes, non-finite data; see :func:`check_problem`) or a
        setting is refused. Caller errors raise; only the back end's own failures become
        ``found = False``.
    """
    name = check_solver(solver)
    check_problem(problem)
    sol = solve_function[name](problem, initvals, verbose, **kwargs)
    sol.extras = dict(sol.extras or {}, solver=name, polished=False)
    residual = primal_residual(problem, sol.x)  # inf when there is no finite answer
    if polish and sol.x is not None and np.all(np.isfinite(sol.x)):
        # exact LP engines answer at a vertex; QPs (non-unique minimizers) and residuals get polished
        if name not in exact_solvers or not is_lp(problem) or residual > 1e-12:
            polish_solution(problem, sol)
            residual = sol.extras["residual"]  # of the (possibly polished) final answer
    if sol.found and residual > FEASIBILITY_TOL:
        sol.found = False  # a back end that claims success at an infeasible point
        sol.extras["reason"] = "primal residual above the feasibility tolerance"
    elif not sol.found:
        sol.extras.setdefault("reason", f"{name} reported no solution")
    return sol


def default_lp_solver(qp_solver: str) -> str:
    """The LP back end paired with a QP back end.

    An exact LP engine (active set / simplex: DAQP, HiGHS) is used as chosen; the others
    (ProxQP, Clarabel, OSQP, quadprog) are not LP engines (no vertex solutions, slow or inexact on
    LPs), so their LPs go to DAQP (HiGHS if DAQP is missing). Pass ``lp_solver`` to override.
    """
    name = check_solver(qp_solver)
    if name in exact_solvers:
        return name
    return "daqp" if "daqp" in lp_solvers else "highs"
