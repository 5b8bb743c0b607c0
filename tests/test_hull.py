"""The qhull front door (:mod:`firmopt.hull`): a hull grown by batches in qhull's incremental mode
equals the one-shot hull of the same points, and falls back to rebuilding when its check fails.

References: scipy's ``ConvexHull`` with its default (merging) options on points in general
position, where the facets are simplices, and the L-infinity radius on the same grasp with the
incremental mode forced off.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from firmopt import hull as H
from firmopt import metrics as M
from firmopt.examples import example
from firmopt.minkowski import deepest_cuts


def planes(eq: np.ndarray) -> np.ndarray:
    """Facet planes as a sorted array (rounded: two triangulations of one facet give one plane)."""
    return np.unique(np.round(eq, 9), axis=0)


def general_position(seed: int, m: int) -> np.ndarray:
    return np.random.default_rng(seed).normal(size=(m, 6))


@pytest.mark.parametrize("seed", range(4))
def test_grown_by_batches_it_is_the_one_shot_hull(seed):
    pts = general_position(seed, 70)
    with H.GrowingHull(pts[:20]) as hull:
        for start in range(20, 70, 9):
            assert hull.add(pts[start:start + 9]) == len(pts[start:start + 9])
            ref = ConvexHull(hull.points).equations
            np.testing.assert_array_equal(planes(hull.facets()), planes(ref))
            assert hull.check()
        assert hull.add(pts[:30]) == 0  # points it has are not added again
        assert len(hull.points) == 70


def test_a_flat_start_grows_into_a_hull():
    pts = general_position(5, 12)
    flat = pts[:8].copy()
    flat[:, 5] = 0.0  # in a hyperplane: no 6-D hull yet
    with H.GrowingHull(flat) as hull:
        assert hull.facets() is None
        hull.add(pts[8:])
        np.testing.assert_array_equal(planes(hull.facets()), planes(ConvexHull(hull.points).equations))


def test_the_check_rejects_facets_that_do_not_support_the_points():
    pts = general_position(1, 30)
    eq = ConvexHull(pts).equations
    assert H.supports_points(eq, pts.T)
    beyond = pts.T.copy()
    beyond[:, 0] *= 1.0 + 1e-9  # a vertex moved out of the hull by 1e-9 of its norm
    assert not H.supports_points(eq, beyond)


def test_when_the_check_fails_the_hull_is_rebuilt_and_the_radius_is_unchanged(monkeypatch):
    """With the check made impossible to pass, every incremental hull is rejected and rebuilt with
    merging allowed (``QHULL_OPTIONS[1:]``): the L-infinity radius of the symmetric cylinder, where
    many facets touch the inscribed ball, is the same."""
    cs = example("cylinder_opposed").contacts
    incremental = M.eps_result(cs, 0.7, wrench_space="linf")
    monkeypatch.setattr(H, "HULL_CHECK_TOL", -1.0)
    with H.GrowingHull(general_position(2, 40)) as hull:
        assert not hull.check()  # rejected: from now on the facets are rebuilt ...
        assert hull.check()  # ... and those are checked when built
        np.testing.assert_array_equal(planes(hull.facets()), planes(ConvexHull(hull.points).equations))
    rebuilt = M.eps_result(cs, 0.7, wrench_space="linf")
    assert rebuilt.status == incremental.status == "interior" and rebuilt.accurate
    assert rebuilt.value == pytest.approx(incremental.value, rel=1e-12)


def test_deepest_cuts_rank_points_by_the_depth_of_the_facets_they_support():
    X = np.array([[1.0, 0, 0, 0, 0, 0], [0, 1.0, 0, 0, 0, 0], [1.0, 0, 0, 0, 0, 0], [0, 0, 1.0, 0, 0, 0]])
    depth = np.array([0.2, 0.5, 0.4, 0.1])  # the first point supports two facets: 0.6 in all
    np.testing.assert_array_equal(deepest_cuts(X, depth, 2), X[[0, 1]])
    np.testing.assert_array_equal(deepest_cuts(X, depth, 10), X[[0, 1, 3]])
