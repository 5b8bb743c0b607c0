"""The facet planes of ``conv(W(mu))`` as functions of friction, for :mod:`firmopt.eps_pieces`.

A hull node (:func:`hull_node`) is one qhull of ``W(mu)`` with its candidate planes: facet simplices
(6 column indices of ``W``) near the nearest one. A plane through 6 columns of
``W(mu) = s(mu) (W_n + mu W_t)`` is ``a'x = 1`` with ``X(mu) a = 1`` (rows of ``X`` its vertices),
so its distance ``s(mu) / |a|`` and its violation ``max_k a'w_k - 1`` by the columns cost one 6 x 6
solve at any friction (:func:`plane_values`). :func:`locate_kink` finds where the nearest planes
of two nodes change over: a *flip* of the hull (a vertex crosses a plane, or a plane starts to
support the points) or a crossing of their distances.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .hull import hull_facets
from .wrench import WrenchBasis

__all__ = ["MATCH_ATOL", "MATCH_RTOL", "NODE_MARGIN", "SUPPORT_TOL", "SWITCH_TOL", "Node", "agree", "hull_node",
           "locate_kink", "plane_distance", "plane_values", "solve_ones", "synthetic_node", "vertex_matrices",
           "violation"]

#: Candidate planes at a hull node: every facet simplex within this fraction of the nearest.
NODE_MARGIN = 0.05
#: Two values of ``eps`` agree (a piece is smooth) when they differ by at most this, relatively
#: (plus :data:`MATCH_ATOL` times the largest wrench norm).
MATCH_RTOL, MATCH_ATOL = 1e-9, 1e-13
#: A plane supports the points when no point is beyond it by more than this (``a'w <= 1 + tol``).
SUPPORT_TOL = 1e-9
#: The same, to locate where a plane stops (or starts) supporting the points.
SWITCH_TOL = 1e-10


@dataclass(frozen=True)
class Node:
    """One hull: ``eps`` at ``mu`` and the candidate planes (rows of 6 column indices of ``W``,
    nearest first; empty when the origin is not interior or qhull failed), the first ``nearest``
    of them at distance ``eps`` (ties)."""

    mu: float
    eps: float
    planes: np.ndarray
    nearest: int = 0


def vertex_matrices(B: WrenchBasis, planes: np.ndarray, mu: float) -> np.ndarray:
    """``X(mu)'`` of each plane, shape (k, 6, 6): row ``r`` is the plane's ``r``-th vertex (unscaled)."""
    return np.moveaxis(B.W_n[:, planes] + mu * B.W_t[:, planes], 0, -1)


def plane_distance(B: WrenchBasis, planes: np.ndarray, mu: float, supporting: bool = True) -> float:
    """``s(mu) min dist(0, plane)`` over the planes through the given vertices (only those that
    support ``W(mu)``'s columns unless ``supporting`` is False; ``inf`` when none does), by a direct solve."""
    d, viol = plane_values(B, planes, mu)
    d = d[viol <= SUPPORT_TOL] if supporting else d
    return float(np.min(d)) if d.size else np.inf


def plane_values(B: WrenchBasis, planes: np.ndarray, mu: float) -> tuple[np.ndarray, np.ndarray]:
    """Per plane: ``s(mu) dist(0, plane)`` and its largest violation ``max_k a'w_k - 1`` by
    ``W(mu)``'s columns (``inf`` for a degenerate vertex set)."""
    a = solve_ones(vertex_matrices(B, planes, mu))
    with np.errstate(all="ignore"):
        viol = np.max(a @ (B.W_n + mu * B.W_t), axis=1, initial=-np.inf) - 1.0
        d = B.scale(mu) / np.linalg.norm(a, axis=1)
    bad = ~(np.isfinite(viol) & np.isfinite(d))
    viol[bad], d[bad] = np.inf, np.inf
    return d, viol


def violation(B: WrenchBasis, planes: np.ndarray, mu: float) -> float:
    """The largest violation of the planes by ``W(mu)``'s columns (:func:`plane_values`)."""
    return float(np.max(plane_values(B, planes, mu)[1], initial=-np.inf))


def solve_ones(X: np.ndarray) -> np.ndarray:
    """``a`` with ``X a = 1`` per matrix (least squares for a singular one)."""
    with np.errstate(all="ignore"):
        try:
            return np.linalg.solve(X, np.ones(X.shape[:2] + (1,)))[..., 0]
        except np.linalg.LinAlgError:
            return np.stack([np.linalg.lstsq(x, np.ones(x.shape[0]), rcond=None)[0] for x in X])


def hull_node(B: WrenchBasis, mu: float) -> Node:
    """The hull of ``W(mu)`` with the facet simplices within :data:`NODE_MARGIN` of the nearest
    whose own vertices reproduce their facet's plane (degenerate simplices dropped), nearest first
    (no planes if the origin is not interior or qhull fails)."""
    W = B.W(mu)
    _, first = np.unique(np.round(W, 15), axis=1, return_index=True)
    found = hull_facets(W[:, first]) if first.size > 6 else None  # fewer than 7 points: flat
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
    X = vertex_matrices(B, cols, mu)
    a = solve_ones(X) / B.scale(mu)
    # the simplex's plane a'x = 1 is the facet's n'x = d: a = n / d (else the simplex is degenerate)
    good = np.all(np.abs(a * dist[near, None] - eq[near, :-1]) <= 1e-8, axis=1)
    cols = np.sort(cols[good], axis=1)
    _, keep = np.unique(cols, axis=0, return_index=True)
    keep = np.sort(keep)
    scale = float(np.max(np.linalg.norm(W, axis=0)))
    ties = int(np.sum(dist[near[good]][keep] <= eps * (1.0 + MATCH_RTOL) + MATCH_ATOL * scale))
    return Node(mu, eps, cols[keep], ties)


def agree(value: float, node: Node, scale: float) -> bool:
    """Whether ``value`` is the node's ``eps`` to :data:`MATCH_RTOL` (``scale``: the largest wrench norm)."""
    return abs(value - node.eps) <= MATCH_RTOL * abs(node.eps) + MATCH_ATOL * scale


def synthetic_node(B: WrenchBasis, planes: np.ndarray, mu: float, scale: float) -> Node:
    """A node at ``mu`` from known candidate planes (no hull): ``eps`` their nearest supporting
    distance, the planes ordered by distance (unsupported last), the ties counted."""
    d, viol = plane_values(B, planes, mu)
    d = np.where(viol <= SUPPORT_TOL, d, np.inf)
    order = np.argsort(d, kind="stable")
    eps = float(d[order[0]]) if d.size else np.inf
    ties = int(np.sum(d <= eps * (1.0 + MATCH_RTOL) + MATCH_ATOL * scale))
    return Node(mu, eps, planes[order], ties)


def locate_kink(B: WrenchBasis, a: Node, b: Node) -> tuple[float, str]:
    """Where the nearest planes of ``a`` give way to those of ``b`` in ``(a.mu, b.mu)``, and how:
    ``"stops"`` where one of ``a``'s nearest planes stops supporting the points (a flip of the hull:
    another vertex crosses it; ``a``'s side is then one family up to it), else ``"starts"`` where
    the last of ``b``'s starts to (``b``'s side is one family from it), else ``"crossing"`` where
    the two distances cross (Brent's method), else ``"midpoint"``."""
    lo, hi = a.mu, b.mu
    pa, pb = a.planes[: a.nearest], b.planes[: b.nearest]
    pa, pb = _distinct(B, pa, lo), _distinct(B, pb, hi)
    if violation(B, pa, hi) > SWITCH_TOL:
        c, how = _switch(B, pa, lo, hi, True), "stops"
    elif violation(B, pb, lo) > SWITCH_TOL:
        c, how = _switch(B, pb, lo, hi, False), "starts"
    else:
        c, how = _crossing(B, pa, pb, lo, hi), "crossing"
    margin = 1e-11 * max(1.0, hi)
    return (c, how) if lo + margin < c < hi - margin else (0.5 * (lo + hi), "midpoint")  # c nan: midpoint


def _distinct(B: WrenchBasis, planes: np.ndarray, mu: float) -> np.ndarray:
    """One simplex per distinct plane at ``mu`` (tied simplices of one facet span the same plane)."""
    if planes.shape[0] < 2:
        return planes
    a = solve_ones(vertex_matrices(B, planes, mu))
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

    past = (lambda m: violation(B, planes, m) > SWITCH_TOL) if stops else \
        (lambda m: violation(B, planes, m) <= SWITCH_TOL)  # true past the switch
    xtol = 1e-13 * max(1.0, hi)
    for _ in range(6):
        # the (plane, column) pair most violated past the switch decides it, if nothing crosses first
        end = hi if stops else lo
        side = solve_ones(vertex_matrices(B, planes, end)) @ (B.W_n + end * B.W_t)
        j, k = np.unravel_index(np.argmax(side), side.shape)

        def pair(m: float, j: int = j, k: int = k) -> float:
            a = solve_ones(vertex_matrices(B, planes[j : j + 1], m))[0]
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
