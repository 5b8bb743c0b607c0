"""The small convex programs of wrench-space analysis, each with a certificate of its answer.

For a primitive wrench matrix ``W`` (6 x m, columns ``w_k``):

- :func:`simplex_distance` — the QP ``min ||W a||  s.t.  a >= 0, 1'a = 1``: the distance from the
  origin to ``conv{w_k}``. Certified by the interval ``[max(0, min_k d'w_k), ||W a||]`` with
  ``d = W a / ||W a||`` (a separating hyperplane gives the lower bound, a feasible point the upper).
- :func:`min_weight` — FRoGGeR's LP ``max l  s.t.  W a = 0, 1'a = 1, a >= l`` (the min-weight
  metric ``l_star``); ``-inf`` when the origin is not even in the affine hull of the ``w_k``.
- :func:`ray_shoot` — the LP ``max t  s.t.  W a = t d, 1'a = 1, a >= 0``: the radial function
  ``rho(d)`` of the polytope (distance from the origin to the boundary along ``d``), with the
  supporting hyperplane its dual certifies. With a *generator structure* ``blocks = n`` (one block
  of columns per contact) the polytope is the L-infinity wrench space ``sum_i conv{0, w_i.}`` and
  the LP has one budget ``sum_j a_ij <= 1`` per block; :func:`support` is its support function.

Every function takes the back-end name (see :mod:`firmopt.solvers`) and reports its status, one
of :data:`PROGRAM_STATUSES`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .solvers import DEFAULT_QP_SOLVER, Problem, check_solver, solve_problem

#: Largest entry of ``W`` the distance QP is posed on as given (larger ones: scaled by a power of 2).
SCALE_ABOVE = 1e3

#: |l_star| below which a non-simplex back end's answer is re-solved by HiGHS.
NEAR_ZERO = 1e-6

#: The status of every program's answer: ``"optimal"`` (the back end solved it), ``"infeasible"``
#: (the program has no feasible point: the min-weight LP when the origin is outside the affine
#: hull, value ``-inf``), ``"failed"`` (no back end answered; the result says what still holds).
PROGRAM_STATUSES = ("optimal", "infeasible", "failed")

__all__ = ["DistanceResult", "MinWeightResult", "RayResult", "simplex_distance", "min_weight", "ray_shoot",
           "support", "support_points", "support_values", "PROGRAM_STATUSES"]


class _Answer:
    """``found`` of a result with a :data:`PROGRAM_STATUSES` status (qpsolvers' spelling)."""

    status: str

    @property
    def found(self) -> bool:
        """``status == "optimal"``."""
        return self.status == "optimal"


@dataclass(frozen=True)
class DistanceResult(_Answer):
    """Distance from the origin to ``conv(W)`` with a certified interval.

    Attributes
    ----------
    distance : float
        Upper bound ``||W a||`` at a feasible ``a`` (the reported value).
    lower : float
        Certified lower bound (a separating hyperplane's offset, 0 if none found).
    weights : ndarray
        The convex weights ``a`` (feasible: non-negative, summing to 1).
    solver : str
        Back end used.
    status : str
        ``"optimal"``, or ``"failed"`` when the back end gave no answer (the weights are then
        uniform: the interval still holds, only wider). The QP is always feasible.
    """

    distance: float
    lower: float
    weights: np.ndarray
    solver: str
    status: str

    @property
    def gap(self) -> float:
        return self.distance - self.lower


@dataclass(frozen=True)
class MinWeightResult(_Answer):
    """Value of the min-weight LP (``l_star``) and its weights.

    ``status`` is ``"optimal"``, ``"infeasible"`` (origin outside the affine hull: ``value = -inf``)
    or ``"failed"`` (the back end did not solve it: ``value = nan``). ``residual`` is
    ``max(||W a||_inf, |1'a - 1|)`` at the returned weights.
    """

    value: float
    weights: np.ndarray | None
    status: str
    residual: float
    solver: str


@dataclass(frozen=True)
class RayResult(_Answer):
    """Radial function ``rho(d)`` and a supporting hyperplane ``{x : normal'x = offset}``.

    ``normal`` is a unit vector with ``normal'w_k <= offset`` for every column (exact by
    construction: ``offset = max_k normal'w_k``), so ``offset`` is an upper bound on the inscribed
    radius; ``point = t d`` is the boundary point hit along ``d``. ``status`` is ``"optimal"`` or
    ``"failed"`` (no answer from the back end: ``t`` may be nan, the hyperplane still holds).
    """

    t: float
    point: np.ndarray
    normal: np.ndarray
    offset: float
    status: str
    solver: str


def _simplex_projection(a: np.ndarray) -> np.ndarray:
    """Nearest point of the probability simplex (Euclidean projection)."""
    a = np.asarray(a, dtype=float)
    u = np.sort(a)[::-1]
    css = np.cumsum(u) - 1.0
    k = np.arange(1, a.size + 1)
    rho = np.nonzero(u - css / k > 0)[0][-1]
    return np.maximum(a - css[rho] / (rho + 1), 0.0)


#: Certified-interval width of :func:`simplex_distance` above which the back end's answer is
#: finished by the exact active-set method (:func:`_nearest_point_active_set`).
DISTANCE_GAP = 1e-10


def simplex_distance(W: np.ndarray, solver: str = DEFAULT_QP_SOLVER) -> DistanceResult:
    """Distance from the origin to the convex hull of the columns of ``W`` (certified).

    The back end's answer is certified by the interval ``[lower, distance]``; when that interval is
    wider than :data:`DISTANCE_GAP` (DAQP on the semi-definite ``W'W`` can stop percents away from
    the minimum; any back end leaves ``sqrt`` of its objective tolerance, ~1e-6, when the origin is
    on the hull's boundary) the exact active-set method takes over and the better bounds are kept,
    so the answer is exact to round-off whichever back end answered (the lower bound itself
    carries round-off of order ``1e-16 |W|^2 / distance``).

    Parameters
    ----------
    W : ndarray, shape (6, m)
        Primitive wrenches as columns.
    solver : str
        QP back end.
    """
    m = W.shape[1]
    # Large inputs (high friction, long lever arms, big torque scales) are solved as W / 2^k, an
    # exact scaling (the weights are scale-free), and the distance scaled back: a back end's
    # absolute tolerances are meant for entries of order 1, and W'W overflows beyond ~1e154.
    big = float(np.max(np.abs(W))) if W.size else 0.0
    scale = 2.0 ** math.ceil(math.log2(big)) if big > SCALE_ABOVE and math.isfinite(big) else 1.0
    Ws = W / scale
    problem = Problem(Ws.T @ Ws, np.zeros(m), None, None, np.ones((1, m)), np.ones(1), np.zeros(m), None)
    sol = solve_problem(problem, solver)
    if sol.x is None or not np.all(np.isfinite(sol.x)):
        a = np.full(m, 1.0 / m)
        status = "failed"
    else:
        a = _simplex_projection(sol.x)
        status = "optimal" if sol.found else "failed"
    dist, lower = _distance_bounds(Ws, a)
    if dist - lower > DISTANCE_GAP:
        b = _nearest_point_active_set(Ws)
        dist_b, lower_b = _distance_bounds(Ws, b)
        if dist_b < dist:
            a, dist = b, dist_b
        lower = max(lower, lower_b)
    return DistanceResult(scale * dist, scale * min(lower, dist), a, sol.extras["solver"], status)


def _distance_bounds(W: np.ndarray, a: np.ndarray) -> tuple[float, float]:
    """``(||W a||, lower)``: a feasible point's distance and the separating hyperplane's bound."""
    y = W @ a
    dist = float(np.linalg.norm(y))
    lower = max(0.0, float(np.min((y / dist) @ W))) if dist > 0.0 else 0.0
    return dist, min(lower, dist)


def _nearest_point_active_set(W: np.ndarray, max_iter: int = 500) -> np.ndarray:
    """Convex weights of the point of ``conv(W)`` nearest the origin, by the exact active-set method
    for this QP (Wolfe's nearest-point algorithm): grow an affinely independent support by the
    column most violating optimality, move to the support's affine minimizer, and drop the weights
    that would turn negative on the way. Finite; exact to round-off."""
    m = W.shape[1]
    G = W.T @ W
    scale = max(1.0, float(np.sqrt(np.max(np.diag(G)))))
    support = [int(np.argmin(np.diag(G)))]
    weights = np.array([1.0])
    for _ in range(max_iter):
        x = W[:, support] @ weights
        k = int(np.argmin(x @ W))
        norm = float(np.linalg.norm(x))
        # optimal when no column is below the plane through x normal to it (to round-off of |x|)
        if norm <= 1e-15 * scale or x @ x - x @ W[:, k] <= 1e-14 * scale * norm or k in support:
            break
        support.append(k)
        weights = np.append(weights, 0.0)
        for _ in range(len(support)):  # each pass that does not stop drops a support column
            n = len(support)
            K = np.ones((n + 1, n + 1))
            K[:n, :n] = G[np.ix_(support, support)]
            K[n, n] = 0.0
            rhs = np.zeros(n + 1)
            rhs[n] = 1.0
            v = np.linalg.lstsq(K, rhs, rcond=None)[0][:n]
            if np.all(v > 1e-15):
                weights = v
                break
            # step from the current weights towards v until the first weight reaches 0
            neg = (v <= 1e-15) & (weights > v)
            step = min(1.0, float(np.min(weights[neg] / (weights[neg] - v[neg])))) if np.any(neg) else 0.0
            weights = weights + step * (v - weights)
            keep = weights > 1e-15
            support = [s for s, kept in zip(support, keep) if kept]
            weights = weights[keep] / weights[keep].sum()
    a = np.zeros(m)
    a[support] = weights
    return a


def _weights_and_scalar(W: np.ndarray, column: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(q, A, b)`` of an LP over ``z = (a, s)`` maximizing the scalar ``s`` subject to
    ``W a + column s = 0`` and ``1'a = 1`` (the min-weight and ray-shooting LPs share this form)."""
    m = W.shape[1]
    q = np.zeros(m + 1)
    q[-1] = -1.0
    A = np.zeros((7, m + 1))
    A[:6, :m] = W
    A[:6, m] = column
    A[6, :m] = 1.0
    b = np.zeros(7)
    b[6] = 1.0
    return q, A, b


def min_weight(W: np.ndarray, solver: str = "highs", fallback: bool = True, refine: bool = True) -> MinWeightResult:
    """FRoGGeR's min-weight LP ``l_star = max l  s.t.  W a = 0, 1'a = 1, a >= l``.

    If the back end fails (``fallback``), or its value is within ``NEAR_ZERO`` of 0 (``refine``;
    DAQP's proximal iterations can shrink a tiny value below the sign tolerance, the sign kept:
    ``tests/test_solvers.py::MIN_WEIGHT_KNOWN_WRONG``), HiGHS answers instead (``solver`` then reads ``"<name>->highs"``). Root finding on the sign only
    (``mu_star``) turns ``refine`` off: it costs a simplex solve per step near the root.

    Positive iff the origin is a strictly positive combination of every generator (the relative
    interior of the hull); negative when the origin is outside the hull; ``-inf`` when it is outside
    the affine hull (e.g. a single contact).
    """
    solver = check_solver(solver)  # canonical name: an alias of HiGHS is HiGHS below
    m = W.shape[1]
    q, A, b = _weights_and_scalar(W, np.zeros(6))
    G = np.hstack([-np.eye(m), np.ones((m, 1))])  # l - a_k <= 0
    problem = Problem(np.zeros((m + 1, m + 1)), q, G, np.zeros(m), A, b, None, None)
    sol = solve_problem(problem, solver)
    name = sol.extras["solver"]
    if sol.x is not None and np.all(np.isfinite(sol.x)):
        a = sol.x[:m]
        residual = max(float(np.max(np.abs(W @ a))), abs(float(a.sum()) - 1.0))
        value = float(min(sol.x[-1], a.min()))
        if sol.found and residual <= 1e-8 and (abs(value) > NEAR_ZERO or solver == "highs" or not refine):
            return MinWeightResult(value, a, "optimal", residual, name)
    if solver != "highs" and fallback:
        # a back end that fails on a (degenerate) instance, or answers so close to 0 that the sign
        # (force closure) hinges on its stopping rule: the exact simplex answers instead
        alt = min_weight(W, "highs", fallback=False, refine=False)
        if alt.status != "failed":
            return MinWeightResult(alt.value, alt.weights, alt.status, alt.residual, f"{name}->highs")
    # Distinguish a genuinely infeasible LP (origin outside the affine hull) from a solver failure.
    M = np.vstack([W, np.ones((1, m))])
    rhs = np.zeros(7)
    rhs[6] = 1.0
    z, *_ = np.linalg.lstsq(M, rhs, rcond=None)
    aff_residual = float(np.max(np.abs(M @ z - rhs)))
    if aff_residual > 1e-9:
        return MinWeightResult(-np.inf, None, "infeasible", aff_residual, name)
    return MinWeightResult(np.nan, None, "failed", np.inf, name)


def _check_blocks(W: np.ndarray, blocks: int | None) -> int | None:
    """``blocks`` of a wrench space: None (the hull of the columns) or a count dividing the columns."""
    if blocks is None:
        return None
    if isinstance(blocks, bool) or not isinstance(blocks, (int, np.integer)) or blocks < 1 or W.shape[1] % blocks:
        raise ValueError(f"blocks must be None or a positive integer dividing the {W.shape[1]} columns of W "
                         f"(one block of cone edges per contact), got {blocks!r}")
    return int(blocks)


def support(W: np.ndarray, u: np.ndarray, blocks: int | None = None) -> float:
    """Support function ``h(u) = max{u'x : x in P}`` of a wrench space with generator structure ``blocks``.

    ``blocks=None``: ``P = conv{w_k}`` (the L1 space), ``h(u) = max_k u'w_k``. ``blocks = n``: the
    columns are ``n`` equal contact-major blocks and ``P = sum_i conv{0, w_i1, ..., w_ik}`` (the
    L-infinity space, a Minkowski sum), ``h(u) = sum_i max(0, max_j u'w_ij)``.
    """
    return float(support_values(W, np.asarray(u, dtype=float)[None, :], blocks)[0])


def support_values(W: np.ndarray, U: np.ndarray, blocks: int | None = None) -> np.ndarray:
    """:func:`support` at every row ``u`` of ``U`` (q x 6): ``h`` of shape (q,), without the points of
    :func:`support_points` (the products are reduced over contiguous rows of ``W' U'``)."""
    p = W.T @ U.T  # (m, q)
    if blocks is None:
        return p.max(axis=0)
    best = p.reshape(blocks, W.shape[1] // blocks, len(U)).max(axis=1)  # (blocks, q)
    return np.maximum(best, 0.0).sum(axis=0)


def support_points(W: np.ndarray, U: np.ndarray, blocks: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """For each row ``u`` of ``U`` (q x 6), a point of ``P`` where ``u'x`` is largest and the value
    ``h(u)`` (:func:`support`): ``(X, h)`` of shapes (q, 6) and (q,). For the L-infinity space the
    point is a vertex sum ``sum_i x_i`` with ``x_i`` the generator of block ``i`` maximizing ``u``, or
    0 when no generator of the block has ``u'w > 0``."""
    p = U @ W
    if blocks is None:
        j = np.argmax(p, axis=1)
        return W[:, j].T, p[np.arange(len(U)), j]
    k = W.shape[1] // blocks
    pb = p.reshape(len(U), blocks, k)
    j = np.argmax(pb, axis=2)  # (q, blocks)
    best = np.take_along_axis(pb, j[:, :, None], axis=2)[:, :, 0]
    use = best > 0.0
    cols = j + k * np.arange(blocks)[None, :]
    X = np.einsum("dqb,qb->qd", W[:, cols], use.astype(float))
    return X, np.sum(np.where(use, best, 0.0), axis=1)


def ray_shoot(W: np.ndarray, d: np.ndarray, solver: str = "highs", blocks: int | None = None) -> RayResult:
    """Radial function ``rho(d) = max{t : t d in P}`` for a unit direction ``d``.

    ``P`` is the wrench space of generator structure ``blocks`` (see :func:`support`): the LP is
    ``max t  s.t.  W a = t d, a >= 0`` with ``1'a = 1`` (``blocks=None``, ``P = conv(W)``) or one
    budget ``sum_j a_ij <= 1`` per block (``P = sum_i conv{0, w_i.}``). The origin must be interior
    for ``rho`` to be positive. The supporting hyperplane comes from the LP dual (``n'd = 1``); if
    the back end gives no dual, ``d`` itself is used. It is refined to the face through the hit
    point (``n`` orthogonal to the differences of the active vertices of each block) and its offset
    recomputed exactly as :func:`support`, so it is always a valid supporting hyperplane.
    """
    blocks = _check_blocks(W, blocks)
    m = W.shape[1]
    d = np.asarray(d, dtype=float)
    lb = np.zeros(m + 1)
    lb[-1] = -np.inf
    if blocks is None:
        q, A, b = _weights_and_scalar(W, -d)
        G = h = None
    else:
        q = np.zeros(m + 1)
        q[-1] = -1.0
        A = np.hstack([W, -d[:, None]])
        b = np.zeros(6)
        G = np.zeros((blocks, m + 1))
        G[:, :m] = np.kron(np.eye(blocks), np.ones(m // blocks))
        h = np.ones(blocks)
    problem = Problem(np.zeros((m + 1, m + 1)), q, G, h, A, b, lb, None)
    sol = solve_problem(problem, solver)
    name = sol.extras["solver"]
    ok = sol.x is not None and np.all(np.isfinite(sol.x))
    t = float(sol.x[-1]) if ok else np.nan
    candidates = [d]
    if sol.y is not None and np.all(np.isfinite(sol.y)):
        candidates.append(-np.asarray(sol.y[:6], dtype=float))  # dual: n'd = 1, n'w <= support
    if ok:
        # the face through the hit point: n orthogonal to the differences of each block's active
        # vertices (its generators with positive weight, and 0 when a budget is slack)
        rows = []
        size = m if blocks is None else m // blocks
        for i, a in enumerate(np.split(sol.x[:m], m // size)):
            verts = W[:, i * size:(i + 1) * size][:, a > 1e-12]
            if blocks is not None and a.sum() < 1.0 - 1e-12:
                verts = np.hstack([np.zeros((6, 1)), verts])
            rows.extend((verts[:, 1:] - verts[:, :1]).T)
        M = np.array(rows).reshape(-1, 6)
        _, sv, Vt = np.linalg.svd(M) if M.shape[0] else (None, np.zeros(0), np.eye(6))
        null = Vt[np.sum(sv > 1e-12 * max(1.0, sv.max(initial=0.0))):]
        if null.shape[0] >= 1:
            # within the null space, the direction closest to the dual normal (or d)
            ref = candidates[-1]
            cand = null.T @ (null @ ref)
            candidates.append(cand if np.linalg.norm(cand) > 0 else null[0])
    best_normal, best_offset = d, support(W, d, blocks)
    for cand in candidates:
        nn = np.linalg.norm(cand)
        if nn == 0.0 or not np.isfinite(nn):
            continue
        unit = cand / nn if cand @ d >= 0 else -cand / nn
        off = support(W, unit, blocks)
        if off < best_offset:
            best_normal, best_offset = unit, off
    return RayResult(t, t * d, best_normal, best_offset, "optimal" if sol.found and ok else "failed", name)
