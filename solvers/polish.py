"""Exact active-set polishing of QP/LP answers.

Interior-point and ADMM back ends stop *near* the optimum; active-set back ends can pick a
slightly wrong face when the minimizer is not unique. Given any approximate answer ``x0`` we guess
the active set (inequalities and bounds within ``tol`` of being tight), fix the active bounds, and
solve the equality-constrained KKT system for the correction with least squares::

    [P_FF  C'] [dx] = [-(P x0 + q)_F]      C = [A ; G_active] on the free variables F
    [C     0 ] [ l]   [ d - C x0_F    ]

The polished point replaces ``x0`` only if it is at least as feasible (to 1e-12) and no worse in
objective, so polishing can never make an answer wrong; whether the final answer is accurate
enough is decided by the certificates of each program (:mod:`.programs`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from qpsolvers import Problem, Solution

from ._common import dense, primal_residual

__all__ = ["polish_solution"]


def _objective(P: np.ndarray, q: np.ndarray, x: np.ndarray) -> float:
    return float(0.5 * x @ P @ x + q @ x)


def polish_solution(problem: Problem, sol: Solution, tols: tuple[float, ...] = (1e-9, 1e-7, 1e-5)) -> bool:
    """Polish ``sol.x`` in place; return True when a polished point was accepted.

    Active sets are guessed at each tolerance of ``tols``; the most accurate feasible candidate
    that is no worse in objective than the back end's answer wins.
    """
    x0 = np.asarray(sol.x, dtype=float)
    dp = _DenseProblem.of(problem)
    res0, f0 = primal_residual(problem, x0), _objective(dp.P, dp.q, x0)
    scale = 1.0 + abs(f0)
    best = None
    for tol in tols:
        x_new = _kkt_snap(dp, x0, tol)
        res1, f1 = primal_residual(problem, x_new), _objective(dp.P, dp.q, x_new)
        if res1 <= max(res0, 1e-12) and f1 <= f0 + 1e-12 * scale + res0 * scale:
            if best is None or (res1, f1) < (best[1], best[2]):
                best = (x_new, res1, f1)
            if res1 <= 1e-14:
                break
    if best is not None and not np.array_equal(best[0], x0):
        sol.x = best[0]
        sol.extras = dict(sol.extras or {}, polished=True, residual=best[1])
        return True
    sol.extras = dict(sol.extras or {}, residual=res0)
    return False


@dataclass(frozen=True)
class _DenseProblem:
    P: np.ndarray
    q: np.ndarray
    A: np.ndarray | None
    b: np.ndarray | None
    G: np.ndarray | None
    h: np.ndarray | None
    lb: np.ndarray
    ub: np.ndarray

    @classmethod
    def of(cls, problem: Problem) -> "_DenseProblem":
        n = np.asarray(problem.q).size
        return cls(
            dense(problem.P), np.asarray(problem.q, dtype=float), dense(problem.A),
            None if problem.b is None else np.asarray(problem.b, dtype=float), dense(problem.G),
            None if problem.h is None else np.asarray(problem.h, dtype=float),
            np.full(n, -np.inf) if problem.lb is None else np.asarray(problem.lb, dtype=float),
            np.full(n, np.inf) if problem.ub is None else np.asarray(problem.ub, dtype=float),
        )


def _kkt_snap(dp: _DenseProblem, x0: np.ndarray, tol: float) -> np.ndarray:
    """Snap ``x0`` onto the active set guessed at tolerance ``tol`` (equality-constrained KKT)."""
    P, q, A, b, G, h, lb, ub = dp.P, dp.q, dp.A, dp.b, dp.G, dp.h, dp.lb, dp.ub

    x_fix = x0.copy()
    at_lb = np.isfinite(lb) & (x0 - lb <= tol)
    at_ub = np.isfinite(ub) & (ub - x0 <= tol)
    x_fix[at_lb] = lb[at_lb]
    x_fix[at_ub] = ub[at_ub]
    fixed = at_lb | at_ub
    free = ~fixed
    if not np.any(free):
        x_new = x_fix
    else:
        rows, rhs = [], []
        if A is not None:
            rows.append(A)
            rhs.append(b)
        if G is not None:
            active = G @ x0 - h >= -tol
            if np.any(active):
                rows.append(G[active])
                rhs.append(h[active])
        C = np.vstack(rows) if rows else np.zeros((0, x0.size))
        d = np.concatenate(rhs) if rhs else np.zeros(0)
        Cf = C[:, free]
        d_f = d - C[:, fixed] @ x_fix[fixed] - Cf @ x0[free]
        grad = P @ x_fix + q  # x_fix agrees with x0 on the free set
        k, r = int(free.sum()), Cf.shape[0]
        K = np.zeros((k + r, k + r))
        K[:k, :k] = P[np.ix_(free, free)]
        K[:k, k:] = Cf.T
        K[k:, :k] = Cf
        sol_kkt, *_ = np.linalg.lstsq(K, np.concatenate([-grad[free], d_f]), rcond=None)
        x_new = x_fix.copy()
        x_new[free] = x0[free] + sol_kkt[:k]
    return np.clip(x_new, lb, ub)
