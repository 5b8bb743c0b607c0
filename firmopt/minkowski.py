"""The L-infinity wrench space's inscribed radius, exact, without the Minkowski sum's facets.

``P = sum_i conv{0, w_i1, ..., w_ik}`` (one block of cone edges per contact, contact-major columns;
see :mod:`firmopt.inscribed` for its signed convention). Its ``(k+1)^n`` vertex sums have facets
by the hundred thousand at 4 contacts x 8 edges, but the inscribed ball touches few of them: an
inner hull grown at support points (:func:`firmopt.programs.support_points`) finds them.
"""

from __future__ import annotations

import itertools

import numpy as np

from .hull import GrowingHull
from .programs import support_points, support_values

__all__ = ["LINF_MAX_ROUNDS", "LINF_POINTS_PER_ROUND", "inner_hull_radius"]

#: Most rounds of the L-infinity inner hull (:func:`inner_hull_radius`), and the most support points
#: one round adds (those that cut the violated facets deepest, :func:`deepest_cuts`).
LINF_MAX_ROUNDS, LINF_POINTS_PER_ROUND = 400, 8

_AXES = np.vstack([np.eye(6), -np.eye(6)])
_DIAGONALS = np.array(list(itertools.product((-1.0, 1.0), repeat=6))) / 6**0.5


def deepest_cuts(X: np.ndarray, depth: np.ndarray, count: int) -> np.ndarray:
    """The ``count`` distinct rows of ``X`` with the largest total ``depth``.

    ``X[f]`` is the support point of a violated facet ``f`` of the inner hull and ``depth[f] > 0``
    how far its offset is below the upper bound. Neighbouring facets share support points, and a
    point shared by many deeply violated facets cuts them all, so each distinct point scores the
    sum of the depths of the facets it supports (ties keep the first in ``np.unique`` order).
    """
    points, which = np.unique(X, axis=0, return_inverse=True)
    score = np.bincount(which.ravel(), weights=depth, minlength=len(points))
    return points[np.argsort(-score, kind="stable")[:count]]


def inner_hull_radius(W: np.ndarray, blocks: int, tol: float) -> tuple[float, float, int] | None:
    """Exact inscribed radius of the L-infinity space ``P`` (the origin interior), without its facets.

    Points of ``P`` exposed by normals (:func:`firmopt.programs.support_points`) span an inner
    polytope ``conv(S) <= P``, so its smallest facet offset bounds the radius from below, and every
    unit normal ``u`` bounds it from above by ``h(u)``. Each round takes the facets of ``conv(S)``
    (:class:`firmopt.hull.GrowingHull`: qhull adds only the new points; the facets are checked
    when their offsets end the rounds), evaluates ``h`` at all their normals, and adds the support
    points that cut the violated facets (offset below the upper bound) deepest
    (:func:`deepest_cuts`). A facet's support point lies beyond it unless
    ``h(u)`` equals its offset, which the upper bound then reaches, so every round adds a vertex
    of ``P`` and the rounds end (``P`` has finitely many) with ``lower >= upper - tol``: the facets
    of ``P`` touched by its inscribed ball are found, and the ``(k+1)^n`` vertex sums are never
    enumerated. Returns ``(lower, upper, rounds)``; None when qhull fails (the LP method takes over).
    """
    S, h = support_points(W, _AXES, blocks)
    upper = float(h.min())
    widened = False
    with GrowingHull(S) as hull:
        for rounds in range(1, LINF_MAX_ROUNDS + 1):
            eq = hull.facets(check=False) if len(hull.points) >= 7 else None
            if eq is None and not widened:  # flat or too few points: add those of the 64 diagonals once
                widened = True
                X, h = support_points(W, _DIAGONALS, blocks)
                upper = min(upper, float(h.min()))
                hull.add(X)
                eq = hull.facets(check=False)
            if eq is None:
                return None
            offsets = -eq[:, -1]
            upper = min(upper, float(support_values(W, eq[:, :-1], blocks).min()))
            lower = float(offsets.min())
            if lower >= upper - max(tol, 1e-12 * upper):
                if hull.check():  # only the offsets of the last round's facets bound the radius
                    return lower, upper, rounds
                continue  # the hull is rebuilt (checked) from now on
            bad = np.flatnonzero(offsets < upper - tol)
            X, _ = support_points(W, eq[bad, :-1], blocks)
            if not hull.add(deepest_cuts(X, upper - offsets[bad], LINF_POINTS_PER_ROUND)) and hull.check():
                break  # no new point beyond checked facets (round-off at tol): the bounds stand
        eq = hull.facets()  # out of rounds, or stalled: the lower bound from checked facets
    return None if eq is None else (max(-float(eq[:, -1].max()), 0.0), upper, rounds)
