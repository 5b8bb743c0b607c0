"""``eps(mu)`` on the force-closed side as a piecewise-smooth function: one hull per piece end.

For ``mu`` above the critical friction the signed radius is the distance of the nearest facet of
``conv(W(mu))``. A facet's plane passes through 6 of its vertices, columns of
``W(mu) = s(mu) (W_n + mu W_t)``, so as long as the same planes stay nearest, ``eps(mu)`` is the
smooth function ``d_S(mu) = s(mu) min_{f in S} dist(0, plane_f(mu))``, which costs microseconds
instead of a qhull. ``conv(W(mu))``'s triangulation changes at almost every step in ``mu`` on a
symmetric grasp, but its nearest *planes* change only at a few kinks, where two sets of planes cross.

:func:`build_pieces` covers ``[lo, hi]`` with :class:`Piece` objects from a few hulls. Two hull
nodes ``a < b`` whose candidate planes (every facet simplex within :data:`~firmopt.eps_planes.NODE_MARGIN` of the
nearest, ties included) reproduce each other's ``eps`` bound one smooth piece. Else the kink
between them is located on the cheap functions -- a *flip* (a vertex crosses ``a``'s nearest plane,
or ``b``'s starts to support the points: Brent's method on that violation) or a *crossing* of the
two sets' distances -- and a hull there confirms it on either side (else that side is split again;
after :data:`MAX_DEPTH` levels it is left to a hull at every evaluation, always exact). Inside an
accepted piece, where the nearest planes change over, the kink becomes a breakpoint without a hull.
A piece evaluates only the candidates that still *support* the points (a supporting plane is never
nearer than the nearest facet), clipped to the exact ``eps`` at its ends (``eps`` is non-decreasing);
with none supporting it calls the exact radius. Towards the critical friction, where the hull
degenerates and its structure changes fast, hulls follow a geometric sequence until the rest of the
tail's mass is small enough for a line between exact ends (error bound :data:`NEGLIGIBLE_SHARE`).
:class:`PiecewiseEps` is the callable for :meth:`firmopt.prior_base.Prior.tail_mean`, with the
piece ends as breakpoints; below the critical friction it calls the exact radius at every node.

On each piece the planes are kept in closed form: with ``X(mu) = X_0 + mu X_1`` the 6 x 6 matrix of a
plane's vertices, the plane is ``a'x = 1`` with ``a = adj(X') 1 / det(X')``, whose numerator and
denominator are polynomials of degree <= 6 in ``mu``, interpolated exactly at 7 Chebyshev nodes.
"""

from __future__ import annotations

import bisect
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .eps_planes import (
    SUPPORT_TOL,
    Node,
    agree,
    hull_node,
    locate_kink,
    plane_distance,
    solve_ones,
    synthetic_node,
    vertex_matrices,
)
from .prior_base import Prior
from .wrench import WrenchBasis

__all__ = ["MAX_DEPTH", "MAX_LEFT", "NEGLIGIBLE_SHARE", "Piece", "PiecewiseEps", "build_pieces"]

#: Towards the critical friction (no interior hull there) eps is interpolated linearly between exact
#: ends where that moves the tail mean by at most this, relatively (a bound from monotonicity).
NEGLIGIBLE_SHARE = 1e-7
#: Hulls at most towards the critical friction (each a quarter of the way closer) before the rest is
#: left to a hull at every evaluation.
MAX_LEFT = 30
#: Levels of crossing / bisection before a sub-interval is left to a hull at every evaluation.
MAX_DEPTH = 6
_DEGREE = 6
_CHEB = np.cos(np.pi * (np.arange(_DEGREE + 1) + 0.5) / (_DEGREE + 1))  # nodes in [-1, 1]
_VANDER_INV = np.linalg.inv(np.vander(_CHEB, _DEGREE + 1, increasing=True))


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
        X = vertex_matrices(B, planes, m)
        dets[i] = np.linalg.det(X)
        nums[i] = dets[i][:, None] * solve_ones(X)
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


def build_pieces(B: WrenchBasis, lo: float, hi: float, prior: Prior | None = None, alpha: float = 1.0,
                 node: Callable[[float], Node] | None = None) -> tuple[list[Piece], int]:
    """Pieces covering ``[lo, hi]`` (``lo`` at or above the critical friction) and the number of hulls
    built. With ``prior`` and ``alpha`` (the distribution integrated and its tail mass ``1 - beta``,
    ``hi`` its quantile), a piece at a left end without an interior hull (the critical friction)
    is linear where it moves the tail mean by at most :data:`NEGLIGIBLE_SHARE`. ``node(mu)`` builds
    a hull node (default :func:`hull_node`; a test may wrap it)."""
    node = node or (lambda m: hull_node(B, m))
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

    def add(a: Node, b: Node, kind: str = "planes", bounds: tuple[float, float] | None = None) -> None:
        planes = np.unique(np.vstack([a.planes, b.planes]), axis=0) if kind == "planes" else np.empty((0, 6), int)
        low, high = bounds or (a.eps, b.eps)
        pieces.append(_fit(B, a.mu, b.mu, planes, (max(low, 0.0) if np.isfinite(low) else 0.0,
                                                    high if np.isfinite(high) else np.inf), kind))

    def accept(a: Node, b: Node, depth: int, bounds: tuple[float, float] | None = None) -> None:
        """One smooth piece of the candidates of ``a`` and ``b``; where their nearest planes change
        over, a kink of the same function is a breakpoint of the quadrature (no hull needed; the
        piece keeps the exact ``eps`` of its hull ends as bounds)."""
        bounds = bounds or (a.eps, b.eps)
        if depth < MAX_DEPTH and not agree(plane_distance(B, a.planes[: a.nearest], b.mu), b, scale):
            k, _ = locate_kink(B, a, b)
            if a.mu < k < b.mu:
                mid = synthetic_node(B, np.unique(np.vstack([a.planes, b.planes]), axis=0), k, scale)
                if np.isfinite(mid.eps):
                    accept(a, mid, depth + 1, bounds)
                    accept(mid, b, depth + 1, bounds)
                    return
        add(a, b, bounds=bounds)

    def cover(a: Node, b: Node, depth: int, steps: int = 0) -> None:
        if b.planes.shape[0] == 0 or depth > MAX_DEPTH or steps > MAX_LEFT or not b.mu > a.mu:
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
            cover(a, c, depth, steps + 1)
        elif agree(plane_distance(B, a.planes, b.mu), b, scale) and agree(plane_distance(B, b.planes, a.mu), a, scale):
            accept(a, b, 0)
        else:
            k, how = locate_kink(B, a, b)
            c = at(k)
            # the kink confirmed by the hull on the side its kind vouches for: a's planes nearest up
            # to a flip of theirs, b's from where theirs start, both at a crossing of distances
            sides = {"stops": ("a",), "starts": ("b",), "crossing": ("a", "b")}.get(how, ())
            for side, end, lo_end, hi_end in (("a", a, a, c), ("b", b, c, b)):
                if side in sides and c.planes.shape[0] and agree(plane_distance(B, end.planes, c.mu), c, scale):
                    accept(lo_end, hi_end, 0)
                else:
                    cover(lo_end, hi_end, depth + 1)

    cover(at(lo), at(hi), 0)
    pieces.sort(key=lambda p: p.lo)
    return pieces, count


class PiecewiseEps:
    """``eps(mu)`` from :func:`build_pieces` on ``[lo, hi]`` and ``exact(mu)`` elsewhere (below the
    critical friction, on fallback pieces, and wherever no candidate plane supports the points).

    Parameters
    ----------
    B : WrenchBasis
        The contacts' wrench basis (L1 space).
    lo, hi : float
        The friction interval of the pieces: ``lo`` at or above the critical friction, ``hi`` the
        tail's quantile ``var(beta)``.
    exact : callable
        The exact signed radius ``eps(mu)`` (the fallback).
    tol : float
        The sign tolerance of the radius (a value within it is 0, the boundary, as for ``exact``).
    prior, alpha : Prior and float, optional
        The distribution integrated and its tail mass ``1 - beta`` (they bound the linear piece
        at the critical friction; without them that stretch is left to ``exact``).
    node : callable, optional
        Builds a hull node at a friction (default :func:`firmopt.eps_planes.hull_node`).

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
        self._B, self._exact, self._tol = B, exact, tol
        self.pieces, self.n_hulls = build_pieces(B, lo, hi, prior, alpha, node) if hi > lo else ([], 0)
        self._starts = [p.lo for p in self.pieces]
        self.breakpoints = tuple(sorted({p.lo for p in self.pieces} | {p.hi for p in self.pieces}))
        self.n_exact = 0

    def __call__(self, mu: float) -> float:
        i = bisect.bisect_right(self._starts, mu) - 1
        if i >= 0 and mu <= self.pieces[i].hi and self.pieces[i].kind != "exact":
            value = _piece_value(self._B, self.pieces[i], mu)
            if np.isfinite(value):
                return value if value > self._tol else 0.0  # within the sign tolerance: boundary, as eps()
        self.n_exact += 1
        return self._exact(mu)
