"""Ipopt through CasADi: the NLP runner of grasp synthesis.

:func:`ipopt_solver` compiles a CasADi ``nlpsol`` once (an NLP dict ``{x, p, f, g}`` of SX/MX
expressions); :func:`solve_nlp` runs it from an initial guess and maps Ipopt's return status to
the NLP status vocabulary (:data:`NLP_STATUSES`), which the caller branches on. Ipopt prints
nothing unless ``verbose=True``.

NLP statuses (the ``status`` of an :class:`NLPResult`, one word per way a run ends):

``"converged"``
    Ipopt's optimality test passed (to its tolerance or its acceptable level), or it found a
    feasible point of a problem without an objective.
``"infeasible"``
    Ipopt detected local infeasibility, or its restoration phase failed.
``"max_iter"``, ``"time_limit"``
    Its iteration or time budget ran out.
``"stalled"``, ``"diverged"``
    The search direction became too small, or the iterates diverged.
``"stopped"``
    A callback asked Ipopt to stop.
``"error"``
    Anything else: an evaluation error (a NaN, a failing callback), an unknown Ipopt status, or a
    "converged" answer that is not finite.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

__all__ = ["NLPResult", "ipopt_solver", "solve_nlp", "DEFAULT_IPOPT_OPTIONS", "STATUS", "NLP_STATUSES"]

#: Ipopt options used unless overridden (tolerances suit metres/radians and unit wrenches).
DEFAULT_IPOPT_OPTIONS = {
    "tol": 1e-7,
    "constr_viol_tol": 1e-7,
    "acceptable_tol": 1e-5,
    "acceptable_iter": 5,
    "max_iter": 300,
    "mu_strategy": "adaptive",
    "nlp_scaling_method": "gradient-based",
    "bound_relax_factor": 1e-9,
}

#: The NLP status vocabulary (see the module docstring).
NLP_STATUSES = ("converged", "infeasible", "max_iter", "time_limit", "stalled", "diverged", "stopped", "error")

#: Ipopt return status -> NLP status (every other return status is ``"error"``).
STATUS = {
    "Solve_Succeeded": "converged",
    "Solved_To_Acceptable_Level": "converged",
    "Feasible_Point_Found": "converged",
    "Infeasible_Problem_Detected": "infeasible",
    "Restoration_Failed": "infeasible",
    "Maximum_Iterations_Exceeded": "max_iter",
    "Maximum_CpuTime_Exceeded": "time_limit",
    "Maximum_WallTime_Exceeded": "time_limit",
    "Search_Direction_Becomes_Too_Small": "stalled",
    "Diverging_Iterates": "diverged",
    "User_Requested_Stop": "stopped",
}


@dataclass(frozen=True)
class NLPResult:
    """Outcome of one Ipopt run.

    Attributes
    ----------
    x : ndarray
        Final iterate.
    f : float
        Objective value.
    g : ndarray
        Constraint values.
    status : str
        One of :data:`NLP_STATUSES`.
    return_status : str
        Ipopt's own status string.
    iterations : int
    wall_time : float
        Seconds.
    """

    x: np.ndarray
    f: float
    g: np.ndarray
    status: str
    return_status: str
    iterations: int
    wall_time: float

    @property
    def success(self) -> bool:
        return self.status == "converged"


def ipopt_solver(nlp: dict, name: str = "nlp", options: dict | None = None, verbose: bool = False,
                 expand: bool = False) -> ca.Function:
    """Compile an Ipopt ``nlpsol`` for ``nlp = {"x", "p", "f", "g"}`` (built once, reused).

    Parameters
    ----------
    options : dict, optional
        Ipopt options overriding :data:`DEFAULT_IPOPT_OPTIONS`.
    verbose : bool
        Print Ipopt's iteration log.
    expand : bool
        Expand an MX graph to SX (faster evaluation; only when every node is SX-expandable).
    """
    ipopt = dict(DEFAULT_IPOPT_OPTIONS)
    ipopt.update(options or {})
    ipopt["print_level"] = 5 if verbose else 0
    if not verbose:
        ipopt["sb"] = "yes"
    opts = {"ipopt": ipopt, "print_time": bool(verbose), "expand": expand, "error_on_fail": False}
    return ca.nlpsol(name, "ipopt", nlp, opts)


def solve_nlp(solver: ca.Function, x0, p, lbx, ubx, lbg, ubg) -> NLPResult:
    """Run a compiled Ipopt solver; never raises on a numerical failure (``status="error"``)."""
    t0 = time.perf_counter()
    try:
        sol = solver(x0=x0, p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        stats = solver.stats()
        ret = str(stats.get("return_status", "unknown"))
        status = STATUS.get(ret, "error")
        x = np.asarray(sol["x"], dtype=float).ravel()
        f = float(sol["f"])
        g = np.asarray(sol["g"], dtype=float).ravel()
        iters = int(stats.get("iter_count", 0))
    except RuntimeError as exc:  # evaluation errors inside callbacks, NaNs, ...
        x, f, g, ret, status, iters = np.asarray(x0, dtype=float).ravel(), np.nan, np.zeros(0), str(exc)[:200], "error", 0
    if status == "converged" and not (np.all(np.isfinite(x)) and np.isfinite(f)):
        status = "error"
    return NLPResult(x, f, g, status, ret, iters, time.perf_counter() - t0)
