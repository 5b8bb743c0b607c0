"""Balanced internal grip forces: how hard each contact presses, from the grasp's stored contacts (used by the pad trials and the execution targets).

A pad pushes along its contact's inward normal ``n_i`` with a feed-forward force ``F c_i``; friction
supplies any tangential force. If the pads' normal forces do not balance (their net wrench is not
zero) the object is pushed and re-seats before the test even starts, so the shares ``c_i`` come
from an *internal force* of the grasp: contact forces ``f_i = c_i n_i + u_i`` (``u_i`` tangential)
with zero net wrench about the centre of mass,

    sum_i [f_i ; (p_i - o) x f_i] = 0,    sum_i c_i = n,    c_i >= floor.

Two small QPs on the stored contact frames decide it:

1. **normal balance** — ``u = 0``: the closest shares to uniform, ``min ||c - 1||^2``, for which the
   normal forces alone balance (a pinch, a ring of pads around a sphere). Status ``"balanced"``.
2. **least friction** — otherwise the internal force with the least tangential load,
   ``min ||u||^2 + 1e-3 ||c - 1||^2``; ``mu_grip = max_i |u_i| / c_i`` is the friction the grip itself
   needs (status ``"friction"``).

When no internal force exists even with unlimited friction (e.g. every contact on one side), the
shares fall back to uniform with status ``"unbalanced"``: the pads then push the object away, and
the trial records it. Torque rows are divided by the largest lever arm so all rows are O(1).

Both QPs go through :func:`firmopt.solvers.solve_problem` like every QP of firmopt (polished onto
the active set, the registry's feasibility check; a stage is feasible when its answer is found).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .solvers import Problem, check_solver, solve_problem
from .validation import check_number
from .wrench import ContactSet

__all__ = ["Grip", "internal_grip", "grasp_matrix", "GRIP_STATUSES", "GRIP_QP_SOLVER"]

#: How the shares were found (the module docstring says when each applies).
GRIP_STATUSES = ("balanced", "friction", "unbalanced")

#: Default back end of the two grip QPs. Both are small, dense and strictly convex, quadprog's
#: class (an exact dual active-set solve, no regularization), and the first is infeasible for every
#: grasp that needs friction: an active-set method proves that in a few steps, where a proximal or
#: interior-point method may iterate long (``tests/benchmarks/test_bench_validate.py::
#: test_grip_forces`` times every back end on two such grasps).
GRIP_QP_SOLVER = "quadprog"

_REGULARIZATION = 1e-3


@dataclass(frozen=True)
class Grip:
    """Normal-force shares of the pads and the internal force they belong to.

    Attributes
    ----------
    shares : ndarray (n,)
        Normal force of each pad relative to the mean (``sum = n``); multiply by the mean pad force.
    tangential : ndarray (n, 2)
        Tangential part ``u_i`` of the internal force in each contact's ``(t_x, t_y)`` frame, same units.
    mu_grip : float
        Friction the internal force needs, ``max_i |u_i| / c_i`` (0 when the normals balance).
    status : str
        ``"balanced"``, ``"friction"`` or ``"unbalanced"`` (see the module docstring).
    solver : str
        QP back end (:mod:`firmopt.solvers` name).
    """

    shares: np.ndarray
    tangential: np.ndarray
    mu_grip: float
    status: str
    solver: str

    def forces(self, total: float) -> np.ndarray:
        """Pad normal forces (N) whose sum is ``total`` (N)."""
        return self.shares * (float(total) / self.shares.size)

    def contact_forces(self, contacts: ContactSet, total: float) -> np.ndarray:
        """``(n, 3)`` contact forces ``f_i = F (c_i n_i + u_ix t_x + u_iy t_y)`` (N, object frame) that
        the fingers exert on the object, scaled so the normal forces sum to ``total`` (N); their net
        wrench about ``contacts.center`` is zero (an internal force)."""
        scale = float(total) / self.shares.size
        u = self.tangential
        return scale * (self.shares[:, None] * contacts.normals + u[:, :1] * contacts.tx + u[:, 1:] * contacts.ty)

    def to_dict(self) -> dict:
        return {"shares": self.shares.tolist(), "mu_grip": self.mu_grip, "status": self.status, "solver": self.solver}


def grasp_matrix(contacts: ContactSet) -> np.ndarray:
    """``(6, 3n)`` grasp matrix: contact force ``f_i`` at ``p_i`` -> force and torque about ``contacts.center``."""
    r = contacts.points - contacts.center
    n = contacts.n
    G = np.zeros((6, 3 * n))
    for i in range(n):
        G[:3, 3 * i:3 * i + 3] = np.eye(3)
        G[3:, 3 * i:3 * i + 3] = [[0.0, -r[i, 2], r[i, 1]], [r[i, 2], 0.0, -r[i, 0]], [-r[i, 1], r[i, 0], 0.0]]
    return G


def _grasp_matrices(contacts: ContactSet) -> tuple[np.ndarray, np.ndarray]:
    """Normal (6 x n) and tangential (6 x 2n) unit-force wrench matrices, torque rows scaled to O(1)."""
    G = grasp_matrix(contacts).reshape(6, contacts.n, 3)
    length = max(float(np.linalg.norm(contacts.points - contacts.center, axis=1).max()), 1e-9)
    def wrench(f):
        w = (G * f[None]).sum(axis=2)
        return np.vstack([w[:3], w[3:] / length])
    G_n = wrench(contacts.normals)
    G_t = np.stack([wrench(contacts.tx), wrench(contacts.ty)], axis=2).reshape(6, -1)  # columns (i, x/y)
    return G_n, G_t


def _solve(P, q, A, b, lb, solver) -> np.ndarray | None:
    """The QP's answer, or None when the stage is infeasible (the answer is not found)."""
    sol = solve_problem(Problem(P, q, A=A, b=b, lb=lb, ub=np.full(lb.size, np.inf)), solver)
    return np.asarray(sol.x, dtype=float) if sol.found else None


def internal_grip(contacts: ContactSet, floor: float = 0.2, solver: str = GRIP_QP_SOLVER) -> Grip:
    """Pad force shares from the grasp's balanced internal forces (see the module docstring).

    Parameters
    ----------
    contacts : ContactSet
        Contact points, inward normals and tangent frames (object frame, torques about ``center``).
    floor : float
        Smallest share a pad may get, relative to the mean (``0 <= floor < 1``).
    solver : str
        Back end of the two QPs (a :mod:`firmopt.solvers` name; default :data:`GRIP_QP_SOLVER`).

    Returns
    -------
    Grip
    """
    if not isinstance(contacts, ContactSet):
        raise ValueError(f"contacts must be a ContactSet, got {type(contacts).__name__}")
    floor = check_number(floor, "floor", low=0.0, high=1.0, high_open=True)
    solver = check_solver(solver)
    n = contacts.n
    G_n, G_t = _grasp_matrices(contacts)
    ones = np.ones(n)
    b = np.r_[np.zeros(6), n]
    # 1. normal forces alone
    c = _solve(np.eye(n), -ones, np.vstack([G_n, ones]), b, np.full(n, floor), solver)
    if c is not None:
        return Grip(c, np.zeros((n, 2)), 0.0, "balanced", solver)
    # 2. least tangential load
    P = np.diag(np.r_[np.full(n, _REGULARIZATION), np.ones(2 * n)])
    q = np.r_[-_REGULARIZATION * ones, np.zeros(2 * n)]
    A = np.vstack([np.hstack([G_n, G_t]), np.r_[ones, np.zeros(2 * n)]])
    lb = np.r_[np.full(n, floor), np.full(2 * n, -np.inf)]
    x = _solve(P, q, A, b, lb, solver)
    if x is None:
        return Grip(ones, np.zeros((n, 2)), float("inf"), "unbalanced", solver)
    c, u = x[:n], x[n:].reshape(n, 2)
    return Grip(c, u, float(np.max(np.linalg.norm(u, axis=1) / c)), "friction", solver)
