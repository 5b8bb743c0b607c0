"""Signed distances between hand collision shapes and an object, via Coal.

Each hand shape (a ``coal.CollisionGeometry``: sphere, capsule, box, cylinder...) is placed by a
rigid transform in the object frame; its signed distance to the object is the minimum over the
object's convex pieces (``obj.collision_geometries``: the exact Coal primitive for primitive
objects, the convex decomposition for meshes) of Coal's GJK distance, or minus the EPA
penetration depth when they overlap. A bounding-sphere lower bound per (shape, piece) pair,
computed for all pairs at once, skips pieces that cannot be the closest.

Coal's EPA can return a non-minimal penetration depth for deep overlaps with curved primitives
(a sphere whose centre is deep inside a cylinder's cap can report about twice the true depth);
the sign is always right, shallow overlaps (depth below the shape's own size) are exact.

Derivatives
-----------
With ``n`` the unit normal from the object to the shape at the witness points and ``a`` the
shape's witness point in the shape frame, moving the shape rigidly changes the distance to first
order by ``n . delta(witness)`` (exact for convex pairs wherever the witness/normal is unique), so

    d d / d t = n,        d d / d R[a, b] = n[a] * a_local[b]

for the placement ``x = R a + t`` (:meth:`DistanceQuery.jacobians`). The distance is only C0 where
the closest piece changes or the closest features jump (flat faces parallel to each other): keep
constraints built on it as inequalities. Synthesis linearizes it between solves
(:mod:`firmopt.problems.collision`); a CasADi callback on it is experimental
(:func:`firmopt.experimental.hand_object_distance_function`).
"""

from __future__ import annotations

import dataclasses
from typing import Sequence

import numpy as np
import trimesh

from firmopt.geometry import ConvexMesh, bounding_sphere, distance_request, placement_gradients, positions_rotations

from .base import Object

__all__ = ["HandObjectDistance", "DistanceQuery"]


@dataclasses.dataclass(frozen=True)
class DistanceQuery:
    """Result of :meth:`HandObjectDistance.__call__` for k shapes (object frame, SI units).

    Attributes
    ----------
    distance : (k,) signed distance, negative = penetration depth
    shape_points, object_points : (k, 3) witness points on the shapes and on the object
    normals : (k, 3) unit normal from the object towards each shape (d grows along it)
    piece : (k,) index of the closest object piece (-1: the convex hull, beyond the cutoff)
    """

    distance: np.ndarray
    shape_points: np.ndarray
    object_points: np.ndarray
    normals: np.ndarray
    piece: np.ndarray

    def jacobians(self, positions: np.ndarray, rotations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per-shape gradients: w.r.t. the position (k, 3) and the rotation entries (k, 3, 3)."""
        return placement_gradients(self.normals.copy(), self.shape_points, positions, rotations)


class HandObjectDistance:
    """Batched signed distances between hand collision shapes and one object (Coal GJK/EPA).

    Parameters
    ----------
    shapes : sequence of coal.CollisionGeometry
        The hand's collision primitives in their own frames (``hand.collision_shapes[i].geometry``;
        objects with a ``geometry`` attribute are accepted as they are).
    obj : firmopt.objects.Object
        The object, in its frame (origin at the centre of mass).
    cutoff : float or None
        m. For an object of several pieces, a shape whose distance to the object's convex hull
        exceeds ``cutoff`` gets that hull distance (a lower bound of the true one, exact where the
        object is locally convex) without visiting the pieces; None = exact everywhere. Keep it
        above the clearance the NLP asks for (``d_min``): only inactive constraints see the bound.

    Examples
    --------
    >>> dist = HandObjectDistance([s.geometry for s in hand.collision_shapes], obj)
    >>> q = dist(placements)                    # (k, 4, 4) shape poses in the object frame
    """

    def __init__(self, shapes: Sequence, obj: Object, cutoff: float | None = 0.02):
        geometries = [getattr(s, "geometry", s) for s in shapes]
        if not geometries:
            raise ValueError("shapes must contain at least one collision geometry")
        import coal

        for i, g in enumerate(geometries):
            if not isinstance(g, coal.CollisionGeometry):
                raise ValueError(f"shapes[{i}] is a {type(g).__name__}, not a coal.CollisionGeometry")
        self.shapes = tuple(geometries)
        self.object = obj
        self.pieces = tuple(obj.collision_geometries)
        self.cutoff = None if cutoff is None else float(cutoff)
        self._hull = None
        if len(self.pieces) > 1 and self.cutoff is not None:
            hull = trimesh.util.concatenate(obj.collision_meshes).convex_hull
            self._hull = ConvexMesh.from_trimesh(hull).coal_geometry()
        shape_spheres = [bounding_sphere(g) for g in self.shapes]
        piece_spheres = [bounding_sphere(g) for g in self.pieces]
        self._shape_centres = np.array([c for c, _ in shape_spheres])
        self._shape_radii = np.array([r for _, r in shape_spheres])
        self._piece_centres = np.array([c for c, _ in piece_spheres])
        self._piece_radii = np.array([r for _, r in piece_spheres])
        # Coal functors per (piece, shape) pair and scratch placements, built once
        self._identity = coal.Transform3s()
        self._placements = [coal.Transform3s() for _ in self.shapes]
        self._piece_distance = [[coal.ComputeDistance(p, g) for p in self.pieces] for g in self.shapes]
        self._hull_distance = None if self._hull is None else [coal.ComputeDistance(self._hull, g) for g in self.shapes]
        self._request = distance_request()

    @property
    def n_shapes(self) -> int:
        return len(self.shapes)

    def __call__(self, placements=None, *, positions=None, rotations=None) -> DistanceQuery:
        """Signed distances of all shapes at the given placements in the object frame.

        Pass ``placements`` (k, 4, 4), or ``positions`` and ``rotations`` as (k, 3)/(k, 3, 3) or in
        the hand FK layout (3, k)/(3, 3k).
        """
        import coal

        t, R = positions_rotations(placements, positions, rotations)
        k = len(t)
        if k != self.n_shapes:
            raise ValueError(f"expected {self.n_shapes} shape placements, got {k}")
        centres = t + np.einsum("kab,kb->ka", R, self._shape_centres)
        gap = np.linalg.norm(centres[:, None, :] - self._piece_centres[None], axis=2)
        lower = gap - self._shape_radii[:, None] - self._piece_radii[None, :]  # (k, pieces)
        order = np.argsort(lower, axis=1).tolist()
        lower = lower.tolist()
        identity, request, placements_ = self._identity, self._request, self._placements
        out, piece, results = [0.0] * k, [0] * k, [None] * k
        for i in range(k):
            placement = placements_[i]
            placement.setRotation(R[i])
            placement.setTranslation(t[i])
            if self._hull_distance is not None:
                result = coal.DistanceResult()
                d = self._hull_distance[i](identity, placement, request, result)
                if d > self.cutoff:
                    out[i], piece[i], results[i] = d, -1, result
                    continue
            best, functors, bounds = np.inf, self._piece_distance[i], lower[i]
            for j in order[i]:
                if bounds[j] >= best:
                    break
                result = coal.DistanceResult()
                d = functors[j](identity, placement, request, result)
                if d < best:
                    best, piece[i], results[i] = d, j, result
            out[i] = best
        object_points = np.array([r.getNearestPoint1() for r in results])
        shape_points = np.array([r.getNearestPoint2() for r in results])
        normals = np.array([r.normal for r in results])
        out, piece = np.array(out), np.array(piece)
        return DistanceQuery(out, shape_points, object_points, normals, piece)
