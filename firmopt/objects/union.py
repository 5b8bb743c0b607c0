"""The solid of a convex decomposition: the union of its pieces, grown to close the cracks between them.

Importers of external datasets (DexGraspNet's CoACD decompositions) project points onto it; see
:class:`ConvexUnion`.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from firmopt.validation import check_nonnegative

from .mesh import MeshError

__all__ = ["ConvexUnion"]


def _finest(solid):
    """``solid`` at the finest relative precision manifold3d offers.

    manifold3d 4 gives a hull of points float precision, and a union then merges triangles that are
    coplanar within it: triangles spanning the creases between pieces, whose interior bulges out of
    the solid by up to that precision times its size, so points projected onto them lie outside
    every piece (``tests/test_datasets_dexgraspnet.py`` checks the contacts against the pieces). At
    the finest precision the union keeps every piece's own faces. Releases without
    ``with_precision`` are used as they compute.
    """
    import manifold3d

    finest = getattr(manifold3d, "MIN_RELATIVE_PRECISION", None)
    return solid if finest is None or not hasattr(solid, "with_precision") else solid.with_precision(finest)


@dataclass(frozen=True)
class ConvexUnion:
    """The solid of a convex decomposition: the union of its convex pieces, cracks closed (file units).

    The pieces of a decomposition (CoACD's ``decomposed.obj``: one connected component per piece)
    touch along faces or leave hairline cracks between them; their plain union keeps those as
    zero-width double walls inside the object, and a point inside would be projected onto such a
    wall. So every piece is first **grown** by ``growth * extent`` (its faces pushed out, a convex
    piece again; ``extent`` = the mesh's largest bounding-box side), which closes cracks up to twice
    that width; the union of the grown pieces (manifold3d) is the object: its surface is what
    points are projected on, its volume and centre of mass (uniform density) are the object's.

    :meth:`ranking_distance` (Coal BVH: fast, to the GJK tolerance) ranks many candidate points;
    :meth:`project` is exact (trimesh). Inside/outside comes from the grown pieces' half-spaces
    (inside the union iff inside a piece), which is exact whatever the quality of the union's
    triangles. (Not a :class:`firmopt.objects.Mesh`: its constructor re-merges vertices closer than
    1e-8, which opens the union's sub-nanometre edges, and its distance field divides by zero on
    the union's needle triangles.)

    Attributes
    ----------
    path : Path
        The decomposition file.
    mesh : trimesh.Trimesh
        The surface of the solid.
    com : (3,) ndarray
        Its centre of mass at uniform density.
    grow : float
        How far each piece was grown (file units).
    halfspaces : tuple of (f, 4) ndarray
        Per grown piece ``[A | b]``, ``A x + b <= 0`` inside.
    boxes : tuple of (2, 3) ndarray
        Per grown piece its axis-aligned bounds (min, then max).
    bvh : coal.BVHModelOBBRSS
        Of ``mesh``.
    """

    path: Path
    mesh: Any
    com: np.ndarray
    grow: float
    halfspaces: tuple[np.ndarray, ...]
    boxes: tuple[np.ndarray, ...]
    bvh: Any

    @classmethod
    def load(cls, path: str | os.PathLike, growth: float) -> "ConvexUnion":
        """The union of the convex pieces (connected components) of a mesh file, each grown by
        ``growth`` times the mesh's largest extent.

        Raises
        ------
        MeshError
            An unreadable or empty file, a flat piece, or a union that is not a closed positive volume
            (the message starts with the path).
        """
        import coal
        import manifold3d
        import trimesh
        from scipy.spatial import ConvexHull, HalfspaceIntersection, QhullError

        path = Path(path)
        growth = check_nonnegative(growth, "growth")
        try:
            raw = trimesh.load(path, force="mesh", process=False)
        except Exception as exc:  # trimesh raises many types for unreadable files
            raise MeshError(f"{path}: cannot read the mesh ({exc})") from None
        if len(getattr(raw, "faces", ())) == 0:
            raise MeshError(f"{path}: the mesh has no faces")
        grow = growth * float(np.ptp(raw.vertices, axis=0).max())
        halfspaces, solids = [], []
        for k, piece in enumerate(raw.split(only_watertight=False)):
            try:
                H = ConvexHull(piece.vertices).equations.copy()
                H[:, 3] -= grow
                corners = HalfspaceIntersection(H, piece.vertices.mean(axis=0)).intersections
            except QhullError as exc:
                raise MeshError(f"{path}: convex piece {k} is flat ({str(exc).splitlines()[0]})") from None
            halfspaces.append(H)
            solids.append(_finest(manifold3d.Manifold.hull_points(corners)))
        out = manifold3d.Manifold.batch_boolean(solids, manifold3d.OpType.Add).to_mesh64()
        mesh = trimesh.Trimesh(np.asarray(out.vert_properties)[:, :3], np.asarray(out.tri_verts), process=False)
        if not mesh.is_watertight or mesh.volume <= 0:
            raise MeshError(f"{path}: the union of the convex pieces is not a closed positive volume")
        bvh = coal.BVHModelOBBRSS()
        bvh.beginModel(len(mesh.faces), len(mesh.vertices))
        bvh.addVertices(np.asarray(mesh.vertices, dtype=float))
        bvh.addTriangles(np.asarray(mesh.faces, dtype=np.int64))
        bvh.endModel()
        com = np.array(mesh.center_mass, dtype=float)
        com.setflags(write=False)
        boxes = tuple(np.reshape(s.bounding_box(), (2, 3)) for s in solids)  # (x, y, z) min, then max
        return cls(path=path, mesh=mesh, com=com, grow=grow, halfspaces=tuple(halfspaces),
                   boxes=boxes, bvh=bvh)

    def inside(self, points: np.ndarray) -> np.ndarray:
        """Boolean mask: strictly inside some convex piece."""
        inside = np.zeros(len(points), dtype=bool)
        for H, (lo, hi) in zip(self.halfspaces, self.boxes):
            idx = np.flatnonzero(~inside & np.all((points > lo) & (points < hi), axis=1))
            inside[idx] = (points[idx] @ H[:, :3].T + H[:, 3]).max(axis=1) < 0.0
        return inside

    def ranking_distance(self, points: np.ndarray) -> np.ndarray:
        """Signed distance (> 0 outside) for ranking candidate points (Coal BVH, to its GJK tolerance)."""
        import coal

        req = coal.DistanceRequest()
        point = coal.Sphere(0.0)
        origin = coal.Transform3s()
        eye = np.eye(3)
        d = np.empty(len(points))
        for i, x in enumerate(points):
            d[i] = coal.distance(self.bvh, origin, point, coal.Transform3s(eye, x), req, coal.DistanceResult())
        return np.where(self.inside(points), -np.abs(d), np.abs(d))

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Exact closest surface points (n, 3), signed distances (n,) and outward normals (n, 3)."""
        import trimesh

        closest, dist, tri = trimesh.proximity.closest_point(self.mesh, points)
        sign = np.where(self.inside(points), -1.0, 1.0)
        offset = points - closest
        scale = float(np.ptp(self.mesh.vertices, axis=0).max())
        on = dist <= 1e-12 * scale  # on the surface: the gradient is the face normal
        normal = np.array(self.mesh.face_normals[tri], dtype=float)
        normal[~on] = sign[~on, None] * offset[~on] / dist[~on, None]
        return closest, sign * dist, normal
