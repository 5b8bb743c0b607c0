"""``eps(mu)`` on the force-closed side as a piecewise-smooth function: one hull per piece end.

For ``mu`` above the critical friction the signed radius is the distance of the nearest facet of
``conv(W(mu))``. A facet's plane passes through 6 of its vertices, columns of
``W(mu) = s(mu) (W_n + mu W_t)``, so as long as the same planes stay nearest, ``eps(mu)`` is the
smooth function ``d_S(mu) = s(mu) min_{f in S} dist(0, plane_f(mu))``, which costs microseconds
instead of a qhull. ``conv(W(mu))``'s triangulation changes at almost every step in ``mu`` on a
symmetric grasp, but its nearest *planes* change only at a few kinks, where two sets of planes cross.

:func:`build_pieces` covers ``[lo, hi]`` with :class:`Piece` objects from a few hulls: at two hull
nodes ``a < b`` whose candidate planes (the planes within :data:`NODE_MARGIN` of the nearest one,
ties included) reproduce each other's ``eps``, ``[a, b]`` is one smooth piece; else the crossing of
the two sets' distances is found on the cheap functions (Brent's method), a hull there confirms
it, and both halves are checked again (bisection when there is no crossing); after
:data:`MAX_DEPTH` levels the sub-interval is left to a hull at every evaluation (always exact).
A piece evaluates only the candidate planes that still *support* the points (all on one side;
such a plane is never nearer than the nearest facet), and with none left it calls the exact
radius too. :class:`PiecewiseEps` is the resulting callable for the quadrature of
:meth:`firmopt.prior_base.Prior.tail_mean`, with the piece ends as its breakpoints.

On each piece the planes are kept in closed form: with ``X(mu) = X_0 + mu X_1`` the 6 x 6 matrix of a
plane's vertices, the plane is ``a'x = 1`` with ``a = adj(X') 1 / det(X')``, whose numerator and
denominator are polynomials of degree <= 6 in ``mu``, interpolated exactly at 7 Chebyshev nodes.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass
from collections.abc import Callable

import numpy as np

from .inscribed import hull_facets
from .prior_base import Prior
from .wrench import WrenchBasis

__all__ = ["Node", "Piece", "PiecewiseEps", "build_pieces", "hull_node", "plane_distance",
           "NODE_MARGIN", "NEGLIGIBLE_SHARE", "MAX_LEFT", "MATCH_RTOL", "MAX_DEPTH", "SUPPORT_TOL"]

#: Candidate planes at a hull node: every distinct facet plane within this fraction of the nearest.
NODE_MARGIN = 0.05
#: Two values of ``eps`` agree (a piece is smooth) when they differ by at most this, relatively
#: (plus :data:`MATCH_ATOL` times the largest wrench norm).
MATCH_RTOL, MATCH_ATOL = 1e-9, 1e-13
#: Towards the critical friction (no interior hull there) eps is interpolated linearly between exact
#: ends where that moves the tail mean by at most this, relatively (a bound from monotonicity).
NEGLIGIBLE_SHARE = 1e-7
#: Hulls at most towards the critical friction (each a quarter of the way closer) before the rest is
#: left to a hull at every evaluation.
MAX_LEFT = 30
#: Levels of crossing / bisection before a sub-interval is left to a hull at every evaluation.
MAX_DEPTH = 6
#: A plane supports the points when no point is beyond it by more than this (``a'w <= 1 + tol``).
SUPPORT_TOL = 1e-9
#: The same, to locate where a plane stops (or starts) supporting the points.
SWITCH_TOL = 1e-12
_DEGREE = 6
_CHEB = np.cos(np.pi * (np.arange(_DEGREE + 1) + 0.5) / (_DEGREE + 1))  # nodes in [-1, 1]
_VANDER_INV = np.linalg.inv(np.vander(_CHEB, _DEGREE + 1, increasing=True))


@dataclass(frozen=True)
class Node:
    """One hull: ``eps`` at ``mu`` and the candidate planes (rows of 6 column indices of ``W``,
    nearest first; empty when the origin is not interior or qhull failed), the first ``nearest``
    of them at distance ``eps`` (ties)."""

    mu: float
    eps: float
    planes: np.ndarray
    nearest: int = 0


@dataclass(frozen=True)
class Piece:
    """``eps`` on ``[lo, hi]``: the nearest supporting plane of ``planes`` (closed form in
    ``det_coef`` / ``num_coef``, clipped to ``bounds``), the exact radius at every evaluation
    (``kind="exact"``), or the line between ``bounds`` where the prior's mass is negligible
    (``kind="linear"``)."""

    lo: float
    hi: float
    planes: np.ndarray
    det_coef: np.ndarray  # (k, 7): det(X(mu)') in powers of x = (2 mu - lo - hi) / (hi - lo)
    num_coef: np.ndarray  # (k, 6, 7): adj(X(mu)') 1
    bounds: tuple[float, float]  # eps at the ends (exact): eps is non-decreasing, so it stays between them
    kind: str = "planes"  # or "exact" (a hull at every evaluation) or "linear" (negligible mass)


def _vertex_matrices(B: WrenchBasis, planes: np.ndarray, mu: float) -> np.ndarray:
    """``X(mu)'`` of each plane, shape (k, 6, 6): row ``r`` is the plane's ``r``-th vertex (unscaled)."""
    return np.moveaxis(B.W_n[:, planes] + mu * B.W_t[:, planes], 0, -1)


def plane_distance(B: WrenchBasis, planes: np.ndarray, mu: float, supporting: bool = True) -> float:
    """``s(mu) min dist(0, plane)`` over the planes through the given vertices (only those that
    support ``W(mu)``'s columns unless ``supporting`` is False; ``inf`` when none does), by a direct solve."""
    d, violation = _plane_values(B, planes, mu)
    d = d[violation <= SUPPORT_TOL] if supporting else d
    return float(np.min(d)) if d.size else np.inf


def _plane_values(B: WrenchBasis, planes: np.ndarray, mu: float) -> tuple[np.ndarray, np.ndarray]:
    """Per plane: ``s(mu) dist(0, plane)`` and its largest violation ``max_k a'w_k - 1`` by
    ``W(mu)``'s columns (``inf`` for a degenerate vertex set)."""
    a = _solve_ones(_vertex_matrices(B, planes, mu))
    with np.errstate(all="ignore"):
        violation = np.max(a @ (B.W_n + mu * B.W_t), axis=1, initial=-np.inf) - 1.0
        d = B.scale(mu) / np.linalg.norm(a, axis=1)
    bad = ~(np.isfinite(violation) & np.isfinite(d))
    violation[bad], d[bad] = np.inf, np.inf
    return d, violation


def _violation(B: WrenchBasis, planes: np.ndarray, mu: float) -> float:
    """The largest violation of the planes by ``W(mu)``'s columns (:func:`_plane_values`)."""
    return float(np.max(_plane_values(B, planes, mu)[1], initial=-np.inf))


def _solve_ones(X: np.ndarray) -> np.ndarray:
    """``a`` with ``X a = 1`` per matrix (least squares for a singular one)."""
    with np.errstate(all="ignore"):
        try:
            return np.linalg.solve(X, np.ones(X.shape[:2] + (1,)))[..., 0]
        except np.linalg.LinAlgError:
            return np.stack([np.linalg.lstsq(x, np.ones(x.shape[0]), rcond=None)[0] for x in X])


def _nearest_supporting(B: WrenchBasis, num: np.ndarray, det: np.ndarray, mu: float) -> float:
    """``s(mu) min |det| / |num|`` over the planes ``a = num / det`` with ``a'w <= 1 + SUPPORT_TOL``
    for every column (``inf`` when none)."""
    with np.errstate(all="ignore"):
        side = (num @ (B.W_n + mu * B.W_t)) / det[:, None]
        ok = np.all(np.isfinite(side), axis=1) & (np.max(side, axis=1) <= 1.0 + SUPPORT_TOL) & (det != 0.0)
        if not np.any(ok):
            return np.inf
        d = np.abs(det[ok]) / np.linalg.norm(num[ok], axis=1)
    return float(B.scale(mu) * np.min(d))


def hull_node(B: WrenchBasis, mu: float, tol: float) -> Node:
    """The hull of ``W(mu)`` with the facet simplices within :data:`NODE_MARGIN` of the nearest
    whose own vertices reproduce their facet's plane (degenerate simplices dropped), nearest first
    (no planes if the origin is not interior or qhull fails; ``tol`` is the sign tolerance)."""
    W = B.W(mu)
    _, first = np.unique(np.round(W, 15), axis=1, return_index=True)
    found = hull_facets(W[:, first])
    if found is None:
        return Node(mu, np.nan, np.empty((0, 6), dtype=int))
    eq, simplices = found
    dist = -eq[:, -1]
    eps = float(dist.min())
    if not eps > 0.0:
        return Node(mu, eps, np.empty((0, 6), dtype=int))
    near = np.flatnonzero(dist <= eps * (1.0 + NODE_MARGIN))
    near = near[np.argsort(dist[near], kind="stable")]
    cols = first[simplices[near]]
    X = _vertex_matrices(B, cols, mu)
    a = _solve_ones(X) / B.scale(mu)
    # the simplex's plane a'x = 1 is the facet's n'x = d: a = n / d (else the simplex is degenerate)
    good = np.all(np.abs(a * dist[near, None] - eq[near, :-1]) <= 1e-8, axis=1)
    cols = np.sort(cols[good], axis=1)
    _, keep = np.unique(cols, axis=0, return_index=True)
    keep = np.sort(keep)
    scale = float(np.max(np.linalg.norm(W, axis=0)))
    ties = int(np.sum(dist[near[good]][keep] <= eps * (1.0 + MATCH_RTOL) + MATCH_ATOL * max(scale, tol)))
    return Node(mu, eps, cols[keep], ties)


def _fit(B: WrenchBasis, lo: float, hi: float, planes: np.ndarray, bounds: tuple[float, float],
         kind: str = "planes") -> Piece:
    """The closed form of the planes on ``[lo, hi]`` (exact interpolation of the polynomials)."""
    k = planes.shape[0]
    if k == 0:
        return Piece(lo, hi, planes, np.empty((0, _DEGREE + 1)), np.empty((0, 6, _DEGREE + 1)), bounds, kind)
    mus = 0.5 * (lo + hi) + 0.5 * (hi - lo) * _CHEB
    dets = np.empty((_DEGREE + 1, k))
    nums = np.empty((_DEGREE + 1, k, 6))
    for i, m in enumerate(mus):
        X = _vertex_matrices(B, planes, m)
        dets[i] = np.linalg.det(X)
        nums[i] = dets[i][:, None] * np.linalg.solve(X, np.ones((k, 6, 1)))[..., 0]
    det_coef = (_VANDER_INV @ dets).T  # (k, 7)
    num_coef = np.einsum("pi,ikc->kcp", _VANDER_INV, nums)  # (k, 6, 7)
    return Piece(lo, hi, planes, det_coef, num_coef, bounds, kind)


def _piece_value(B: WrenchBasis, piece: Piece, mu: float) -> float:
    """``eps(mu)`` on the piece (``inf`` when no plane supports the points there)."""
    x = (2.0 * mu - piece.lo - piece.hi) / (piece.hi - piece.lo) if piece.hi > piece.lo else 0.0
    low, high = piece.bounds
    if piece.kind == "linear":
        return low + 0.5 * (x + 1.0) * (high - low)
    powers = x ** np.arange(_DEGREE + 1)
    value = _nearest_supporting(B, piece.num_coef @ powers, piece.det_coef @ powers, mu)
    return min(max(value, low), high) if np.isfinite(value) else value


def _agree(value: float, node: Node, scale: float) -> bool:
    return abs(value - node.eps) <= MATCH_RTOL * abs(node.eps) + MATCH_ATOL * scale


def build_pieces(B: WrenchBasis, lo: float, hi: float, tol: float, prior: Prior | None = None,
                 alpha: float = 1.0, node: Callable[[float], Node] | None = None) -> tuple[list[Piece], int]:
    """Pieces covering ``[lo, hi]`` (``lo`` at or above the critical friction) and the number of hulls
    built. With ``prior`` and ``alpha`` (the distribution integrated and its tail mass ``1 - beta``,
    ``hi`` its quantile), a piece at a left end without an interior hull (the critical friction)
    is linear where it moves the tail mean by at most :data:`NEGLIGIBLE_SHARE`. ``node(mu)`` builds
    a hull node (default :func:`hull_node`; a test may wrap it)."""
    node = node or (lambda m: hull_node(B, m, tol))
    scale = float(np.max(np.linalg.norm(B.W(hi), axis=0)))
    count = 0
    # a lower bound of alpha Q_beta: eps >= eps(n) on the tail's mass alpha - P[mu <= n] above a node n
    floor = 0.0

    def at(m: float) -> Node:
        nonlocal count, floor
        count += 1
        n = node(m)
        if prior is not None and n.eps > 0.0:
            floor = max(floor, n.eps * (alpha - float(prior.cdf(m))))
        return n

    pieces: list[Piece] = []

    def add(a: Node, b: Node, kind: str = "planes") -> None:
        planes = np.unique(np.vstack([a.planes, b.planes]), axis=0) if kind == "planes" else np.empty((0, 6), int)
        bounds = (max(a.eps, 0.0) if np.isfinite(a.eps) else 0.0, b.eps if np.isfinite(b.eps) else np.inf)
        pieces.append(_fit(B, a.mu, b.mu, planes, bounds, kind))

    def accept(a: Node, b: Node, depth: int) -> None:
        """One smooth piece of the candidates of ``a`` and ``b``; where their nearest planes change
        over, a kink of the same function is a breakpoint of the quadrature (no hull needed)."""
        if depth < MAX_DEPTH and not _agree(plane_distance(B, a.planes[: a.nearest], b.mu), b, scale):
            k = _kink(B, a, b)
            if a.mu < k < b.mu:
                mid = _synthetic(B, np.unique(np.vstack([a.planes, b.planes]), axis=0), k, scale)
                if np.isfinite(mid.eps):
                    accept(a, mid, depth + 1)
                    accept(mid, b, depth + 1)
                    return
        add(a, b)

    def cover(a: Node, b: Node, depth: int, left: int = 0) -> None:
        if b.planes.shape[0] == 0 or depth > MAX_DEPTH or left > MAX_LEFT or not b.mu > a.mu:
            add(a, b, "exact")
        elif a.planes.shape[0] == 0:
            # no interior hull at the left end (the critical friction), where the hull degenerates
            # and its structure changes fast: hulls at a geometric sequence of frictions towards it,
            # until eps <= eps(b) on a mass so small that a line between the exact ends moves the
            # tail mean by at most NEGLIGIBLE_SHARE (eps is non-decreasing)
            if prior is not None and b.eps * (float(prior.cdf(b.mu)) - float(prior.cdf(a.mu))) <= NEGLIGIBLE_SHARE * floor:
                add(a, b, "linear")
                return
            c = at(a.mu + 0.25 * (b.mu - a.mu))
            cover(c, b, 0)
            cover(a, c, depth, left + 1)
        elif _agree(plane_distance(B, a.planes, b.mu), b, scale) and _agree(plane_distance(B, b.planes, a.mu), a, scale):
            accept(a, b, 0)
        else:
            c = at(_kink(B, a, b))
            # a kink confirmed on a side: a's planes are nearest up to it, or b's from it on
            for end, left, right in ((a, a, c), (b, c, b)):
                if c.planes.shape[0] and _agree(plane_distance(B, end.planes, c.mu), c, scale):
                    accept(left, right, 0)
                else:
                    cover(left, right, depth + 1)

    cover(at(lo), at(hi), 0)
    pieces.sort(key=lambda p: p.lo)
    return pieces, count


def _synthetic(B: WrenchBasis, planes: np.ndarray, mu: float, scale: float) -> Node:
    """A node at ``mu`` from known candidate planes (no hull): ``eps`` their nearest supporting
    distance, the planes ordered by distance (unsupported last), the ties counted."""
    d, violation = _plane_values(B, planes, mu)
    d = np.where(violation <= SUPPORT_TOL, d, np.inf)
    order = np.argsort(d, kind="stable")
    eps = float(d[order[0]]) if d.size else np.inf
    ties = int(np.sum(d <= eps * (1.0 + MATCH_RTOL) + MATCH_ATOL * scale))
    return Node(mu, eps, planes[order], ties)


def _kink(B: WrenchBasis, a: Node, b: Node) -> float:
    """Where the nearest planes of ``a`` give way to those of ``b`` in ``(a.mu, b.mu)``: where
    one of ``a``'s nearest planes stops supporting the points (a flip of the hull: another vertex
    crosses it), else where the last of ``b``'s starts to, else the crossing of the two
    distances (Brent's method); the midpoint when none is found inside the interval."""
    lo, hi = a.mu, b.mu
    pa, pb = a.planes[: a.nearest], b.planes[: b.nearest]
    pa, pb = _distinct(B, pa, lo), _distinct(B, pb, hi)
    if _violation(B, pa, hi) > SWITCH_TOL:
        c = _switch(B, pa, lo, hi, True)
    elif _violation(B, pb, lo) > SWITCH_TOL:
        c = _switch(B, pb, lo, hi, False)
    else:
        c = _crossing(B, pa, pb, lo, hi)
    margin = 1e-11 * max(1.0, hi)
    return c if lo + margin < c < hi - margin else 0.5 * (lo + hi)  # nan: the midpoint


def _distinct(B: WrenchBasis, planes: np.ndarray, mu: float) -> np.ndarray:
    """One simplex per distinct plane at ``mu`` (tied simplices of one facet span the same plane)."""
    if planes.shape[0] < 2:
        return planes
    a = _solve_ones(_vertex_matrices(B, planes, mu))
    _, first = np.unique(np.round(a / np.linalg.norm(a, axis=1, keepdims=True), 12), axis=0, return_index=True)
    return planes[np.sort(first)]


def _switch(B: WrenchBasis, planes: np.ndarray, lo: float, hi: float, stops: bool) -> float:
    """Where the planes stop supporting ``W(mu)``'s columns (``stops``: all do at ``lo``, not at
    ``hi``) or start to (the reverse), to :data:`SWITCH_TOL`: the first friction past the switch,
    within ~1e-13 relative, so that a hull there has the new facets while the old planes still
    support the points within :data:`SUPPORT_TOL`. Brent's method on the (smooth) violation of the
    plane and column most violated past the switch, checked on all of them (again on the pair that
    switches first if another does), else bisection."""
    from scipy.optimize import brentq

    past = (lambda m: _violation(B, planes, m) > SWITCH_TOL) if stops else \
        (lambda m: _violation(B, planes, m) <= SWITCH_TOL)  # true past the switch
    xtol = 1e-13 * max(1.0, hi)
    for _ in range(6):
        # the (plane, column) pair most violated past the switch decides it, if nothing crosses first
        end = hi if stops else lo
        side = _solve_ones(_vertex_matrices(B, planes, end)) @ (B.W_n + end * B.W_t)
        j, k = np.unravel_index(np.argmax(side), side.shape)

        def pair(m: float, j: int = j, k: int = k) -> float:
            a = _solve_ones(_vertex_matrices(B, planes[j : j + 1], m))[0]
            return float(a @ (B.W_n[:, k] + m * B.W_t[:, k])) - 1.0 - SWITCH_TOL

        try:
            x = float(brentq(pair, lo, hi, xtol=xtol, rtol=4.0 * np.finfo(float).eps))
        except (ValueError, RuntimeError):
            break
        before, after = max(x - 3.0 * xtol, lo), min(x + xtol, hi)
        if past(after) and not past(before):
            return after
        if stops and past(before):
            hi = before  # another pair crossed first
        elif not stops and not past(after):
            lo = after  # another pair is still violated
        else:
            break
    while hi - lo > xtol:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if past(mid) else (mid, hi)
    return hi


def _crossing(B: WrenchBasis, pa: np.ndarray, pb: np.ndarray, lo: float, hi: float) -> float:
    """The crossing of the two sets' plane distances in ``(lo, hi)`` (nan when they do not cross)."""
    from scipy.optimize import brentq

    h = lambda m: plane_distance(B, pa, m, False) - plane_distance(B, pb, m, False)
    h_lo, h_hi = h(lo), h(hi)
    if not (np.isfinite(h_lo) and np.isfinite(h_hi) and h_lo * h_hi < 0.0):
        return np.nan
    try:
        return float(brentq(h, lo, hi, xtol=1e-13 * max(1.0, hi), rtol=1e-13))
    except (ValueError, RuntimeError):
        return np.nan


class PiecewiseEps:
    """``eps(mu)`` from :func:`build_pieces` on ``[lo, hi]`` and ``exact(mu)`` elsewhere (below the
    critical friction, on fallback pieces, and wherever no candidate plane supports the points).

    Attributes
    ----------
    pieces : list of Piece
    breakpoints : tuple of float
        The piece ends (the quadrature splits there).
    n_hulls : int
        Hulls built for the pieces.
    n_exact : int
        Calls of ``exact`` so far.
    """

    def __init__(self, B: WrenchBasis, lo: float, hi: float, exact: Callable[[float], float], tol: float,
                 prior: Prior | None = None, alpha: float = 1.0, node: Callable[[float], Node] | None = None):
        self._B, self._exact = B, exact
        self.pieces, self.n_hulls = build_pieces(B, lo, hi, tol, prior, alpha, node) if hi > lo else ([], 0)
        self._starts = [p.lo for p in self.pieces]
        self.breakpoints = tuple(sorted({p.lo for p in self.pieces} | {p.hi for p in self.pieces}))
        self.n_exact = 0

    def __call__(self, mu: float) -> float:
        i = bisect.bisect_right(self._starts, mu) - 1
        if i >= 0 and mu <= self.pieces[i].hi and self.pieces[i].kind != "exact":
            value = _piece_value(self._B, self.pieces[i], mu)
            if np.isfinite(value):
                return value
        self.n_exact += 1
        return self._exact(mu)
