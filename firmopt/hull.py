"""qhull for the wrench polytopes: checked facets of a point set, built at once or grown by batches.

The one home of the qhull calls of the signed radius (:mod:`firmopt.inscribed`), the L-infinity
inner hull (:mod:`firmopt.minkowski`) and the exact Q_beta's hull nodes (:mod:`firmopt.eps_planes`).
Facets are planes ``[n, offset]`` with ``n'x + offset = 0`` and unit outward ``n``.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull, QhullError

__all__ = ["HULL_CHECK_TOL", "QHULL_OPTIONS", "GrowingHull", "facet_planes", "hull_facets", "supports_points"]

#: qhull options tried in turn. First without pre-merging (``Q0``, triangulated: a few times faster
#: than merging in 6-D), accepted only when every point satisfies every facet inequality to
#: :data:`HULL_CHECK_TOL` -- a closed triangulated surface whose facets all support the points is the
#: hull's boundary, so the check certifies the facets. Then scipy's default for 6-D, then the same
#: allowing wide merges. Grasps with several contacts on one face (parallel normals) give many
#: coplanar wrenches; at low friction qhull then stops on a merge it finds too wide ("QH6347 ...
#: Allow with 'Q12'") although the merge widths are below ``inscribed.DEFAULT_TOL`` (a RealHand L6
#: box grasp: ``tests/test_solvers.py::test_coplanar_wrenches_that_stop_a_bare_qhull_stay_on_the_qhull_path``).
#: Retrying keeps such grasps off the LP method, which costs ray-shooting LPs by the thousand
#: (``tests/benchmarks/test_bench_certify.py`` times both methods).
QHULL_OPTIONS = ("Qt Q0", "Qx", "Qx Q12")
#: Largest violation ``n'w + offset`` of a facet inequality by a point (relative to the largest
#: point norm) for the unmerged hull to be accepted.
HULL_CHECK_TOL = 1e-13


def supports_points(eq: np.ndarray, W: np.ndarray) -> bool:
    """Whether every column of ``W`` (6 x m) satisfies every facet inequality of ``eq`` to
    :data:`HULL_CHECK_TOL` times the largest column norm: the check that certifies unmerged facets."""
    scale = float(np.max(np.linalg.norm(W, axis=0)))
    return float(np.max(eq @ np.vstack([W, np.ones((1, W.shape[1]))]))) <= HULL_CHECK_TOL * scale


def hull_facets(W: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """The hull of the columns of ``W`` (6 x m) as ``(equations, simplices)``: facet planes and, per
    facet, the indices of 6 of its vertices (columns of ``W``; a facet with more vertices is split
    into simplices on the same plane, which may be degenerate). Tried with :data:`QHULL_OPTIONS` in
    turn; None if qhull fails."""
    for options in QHULL_OPTIONS:
        try:
            hull = ConvexHull(W.T, qhull_options=options)
        except (QhullError, ValueError):
            continue
        eq = hull.equations
        if "Q0" in options and not supports_points(eq, W):
            continue  # unmerged facets that do not all support the points: merge instead
        return eq, hull.simplices
    return None


def facet_planes(W: np.ndarray) -> np.ndarray | None:
    """The facet planes of the hull of the columns of ``W`` (:func:`hull_facets`), None if qhull fails."""
    found = hull_facets(W)
    return None if found is None else found[0]


class GrowingHull:
    """The hull of a point set that grows by batches, rebuilt only where the new points change it.

    qhull's incremental mode without merging (``Q0``) adds each batch to the facets it has; the
    facets are accepted under the same check as :func:`hull_facets`. When qhull fails or the check
    does, the hull is rebuilt from scratch by :func:`hull_facets` (merging allowed) from then on.
    Call :meth:`close` (or use it as a context manager) to free qhull's memory.

    Parameters
    ----------
    points : (m, 6) array
        The first points (rows); repeated rows are dropped.
    """

    def __init__(self, points: np.ndarray):
        self.points = np.unique(np.asarray(points, dtype=float), axis=0)
        self._qhull: ConvexHull | None = None
        self._incremental = True
        self._start()

    def _start(self) -> None:
        try:
            self._qhull = ConvexHull(self.points, incremental=True, qhull_options="Q0")
        except (QhullError, ValueError):  # flat or too few points: retried when points are added
            self._qhull = None

    def _stop(self) -> None:
        """Leave the incremental mode for good (qhull failed on a batch, or its facets failed the check)."""
        self.close()
        self._incremental = False

    def add(self, new: np.ndarray) -> int:
        """Add the rows of ``new`` that are not points yet; returns how many were added."""
        new = np.unique(np.asarray(new, dtype=float).reshape(-1, self.points.shape[1]), axis=0)
        new = new[~(new[:, None, :] == self.points[None, :, :]).all(axis=2).any(axis=1)]
        if not len(new):
            return 0
        self.points = np.vstack([self.points, new])
        if self._qhull is not None:
            try:
                self._qhull.add_points(new)
            except (QhullError, ValueError):
                self._stop()
        elif self._incremental:
            self._start()
        return len(new)

    def facets(self, check: bool = True) -> np.ndarray | None:
        """The facet planes ``[n, offset]`` of the hull of the points; None if qhull fails.

        With ``check=False`` the incremental facets come unchecked: their normals still give valid
        support values, but :meth:`check` them before trusting their offsets."""
        if self._qhull is not None and (not check or self.check()):
            return self._qhull.equations
        return facet_planes(self.points.T)

    def check(self) -> bool:
        """Whether the incremental facets support every point (:func:`supports_points`); if not,
        the hull leaves the incremental mode and :meth:`facets` rebuilds it from then on. True
        when the facets are rebuilt ones (:func:`hull_facets` checks them)."""
        if self._qhull is None or supports_points(self._qhull.equations, self.points.T):
            return True
        self._stop()
        return False

    def close(self) -> None:
        """Free qhull's memory. The points stay: :meth:`facets` rebuilds from scratch until the next
        :meth:`add` starts a new incremental hull (unless the mode was left for good)."""
        if self._qhull is not None:
            self._qhull.close()
            self._qhull = None

    def __enter__(self) -> GrowingHull:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
