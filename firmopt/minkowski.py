"""The L-infinity wrench space's inscribed radius, exact, without the Minkowski sum's facets.

``P = sum_i conv{0, w_i1, ..., w_ik}`` (one block of cone edges per contact, contact-major columns;
see :mod:`firmopt.inscribed` for its signed convention). Its ``(k+1)^n`` vertex sums have facets
by the hundred thousand at 4 contacts x 8 edges, but the inscribed ball touches few of them: an
inner hull grown at support points (:func:`firmopt.programs.support_points`) finds them.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable

import numpy as np

from .programs import support_points

__all__ = ["LINF_MAX_ROUNDS", "LINF_POINTS_PER_ROUND", "inner_hull_radius"]

#: Most rounds of the L-infinity inner hull (:func:`inner_hull_radius`), and the most support points
#: one round adds (those of the most violated facets).
LINF_MAX_ROUNDS, LINF_POINTS_PER_ROUND = 200, 32


def inner_hull_radius(W: np.ndarray, blocks: int, tol: float,
                      facets: Callable[[np.ndarray], np.ndarray | None]) -> tuple[float, float, int] | None:
    """Exact inscribed radius of the L-infinity space ``P`` (the origin interior), without its facets.

    Points of ``P`` exposed by normals (:func:`firmopt.programs.support_points`) span an inner
    polytope ``conv(S) <= P``, so its smallest facet offset bounds the radius from below, and every
    unit normal ``u`` bounds it from above by ``h(u)``. Each round builds ``conv(S)`` by qhull
    (``facets``: the L1 path's checked facets ``[n, offset]`` of the columns of its argument, None if
    qhull fails), evaluates ``h`` at all its facet normals, and adds the support
    points of the most violated facets (offset below the upper bound). A facet's support point
    lies beyond it unless ``h(u)`` equals its offset, which the upper bound then reaches, so every
    round adds a vertex of ``P`` and the rounds end (``P`` has finitely many) with
    ``lower >= upper - tol``: the facets of ``P`` touched by its inscribed ball are found, and the
    ``(k+1)^n`` vertex sums are never enumerated. Returns ``(lower, upper, rounds)``; None when
    qhull fails (the LP method takes over).
    """
    axes = np.vstack([np.eye(6), -np.eye(6)])
    S, h = support_points(W, axes, blocks)
    upper = float(h.min())
    widened = False
    for rounds in range(1, LINF_MAX_ROUNDS + 1):
        S = np.unique(S, axis=0)
        eq = facets(S.T) if S.shape[0] >= 7 else None
        if eq is None and not widened:  # flat or too few points: add those of the 64 diagonals once
            widened = True
            X, h = support_points(W, np.array(list(itertools.product((-1.0, 1.0), repeat=6))) / 6**0.5, blocks)
            S, upper = np.unique(np.vstack([S, X]), axis=0), min(upper, float(h.min()))
            eq = facets(S.T)
        if eq is None:
            return None
        offsets = -eq[:, -1]
        X, h = support_points(W, eq[:, :-1], blocks)
        upper = min(upper, float(h.min()))
        lower = float(offsets.min())
        if lower >= upper - max(tol, 1e-12 * upper):
            return lower, upper, rounds
        bad = np.flatnonzero(offsets < upper - tol)
        new = X[bad[np.argsort(offsets[bad])]]
        _, first = np.unique(new, axis=0, return_index=True)  # neighbouring facets share support points
        S = np.vstack([S, new[np.sort(first)[:LINF_POINTS_PER_ROUND]]])
    return max(lower, 0.0), upper, rounds
