"""Signed distance to a watertight triangle mesh: the exact field and its CasADi B-spline.

Exact field (:class:`MeshDistanceField`)
    Coal's OBBRSS BVH finds the closest triangle (Coal's point-mesh distance is unsigned); the point
    is projected exactly onto it and the sign taken from the angle-weighted pseudonormal of the
    closest feature (face, edge or vertex; Baerentzen & Aanaes 2005), exact for a watertight,
    consistently oriented mesh. The gradient is the unit vector from the closest point (the
    pseudonormal on the surface).

CasADi back end (``Mesh.casadi_sdf()``, :func:`bspline_sdf`)
    Tricubic B-spline through the exact SDF sampled on a regular grid (``spacing``, default 3 mm)
    over the bounding box grown by ``margin`` (default 3 cm), built once and cached on disk (a cold
    build costs one exact query per grid node). C2 inside the grid box (exact AD gradient *and*
    Hessian, so Ipopt can use its exact Hessian), linearly extrapolated (C1) outside it. Its error
    is a small fraction of the spacing near the surface and largest within two grid cells of sharp
    rims, which the spline rounds (``tests/test_objects_mesh.py`` bounds it). The gradient is unit
    length only to that accuracy: normalize it for a contact normal. Pure CasADi, callable from SX
    and MX graphs (a ``never_inline`` call node).

Why a spline and not the exact field: inside Ipopt (``tests/benchmarks/test_bench_sdf.py``:
fingertip-sphere centres constrained to an offset surface of the mustard bottle) the B-spline
converged in every case, faster and to the exact optimum more often than the exact field as a
``casadi.Callback`` (C0 across triangle boundaries, where the normal of a faceted mesh jumps),
which is kept as an experimental alternative: :func:`firmopt.experimental.exact_mesh_sdf`.
"""

from __future__ import annotations

import dataclasses
from functools import cached_property

import casadi as ca
import numpy as np
import scipy.ndimage

from firmopt.validation import check_positive

from .base import as_points
from .cache import geometry_key, load_arrays, save_arrays

__all__ = ["MeshDistanceField", "FieldQuery", "bspline_sdf", "BACKENDS", "DEFAULT_BACKEND"]

BACKENDS = ("bspline",)
DEFAULT_BACKEND = "bspline"

_FACE, _EDGE, _VERTEX = 0, 1, 2
_BARY_TOL = 1e-9  # barycentric coordinate below which the closest point is on an edge/vertex
_MIN_CURVATURE_RADIUS = 1e-4  # m: the Hessian near an edge/vertex is capped at 1/this
_PAD = 8  # grid cells of linear continuation before the B-spline prefilter (its boundary effect decays 0.27^cell)


@dataclasses.dataclass(frozen=True)
class FieldQuery:
    """Result of :meth:`MeshDistanceField.query` (arrays over the n query points).

    Attributes
    ----------
    distance : (n,) signed distance (> 0 outside), m
    normal : (n, 3) outward unit normal = SDF gradient
    closest : (n, 3) closest surface points
    triangle : (n,) index of the closest triangle
    feature : (n,) 0 = face interior, 1 = edge, 2 = vertex of that triangle
    edge_direction : (n, 3) unit edge direction where ``feature == 1`` (else 0)
    """

    distance: np.ndarray
    normal: np.ndarray
    closest: np.ndarray
    triangle: np.ndarray
    feature: np.ndarray
    edge_direction: np.ndarray

    def hessian(self) -> np.ndarray:
        """(n, 3, 3) Hessian of the signed distance (exact for the piecewise field, capped near it)."""
        n = len(self.distance)
        d = np.where(self.distance >= 0, 1.0, -1.0) * np.maximum(np.abs(self.distance), _MIN_CURVATURE_RADIUS)
        u = self.normal
        proj = np.eye(3)[None] - u[:, :, None] * u[:, None, :]
        e = self.edge_direction
        proj = proj - e[:, :, None] * e[:, None, :]
        h = proj / d[:, None, None]
        h[self.feature == _FACE] = 0.0
        return h.reshape(n, 3, 3)


class MeshDistanceField:
    """Exact signed distance to a watertight, outward-oriented triangle mesh (immutable).

    Parameters
    ----------
    vertices : (V, 3) array
    faces : (F, 3) int array
        Non-degenerate triangles, consistently oriented with outward normals.
    """

    def __init__(self, vertices, faces):
        self.vertices = np.ascontiguousarray(vertices, dtype=np.float64)
        faces = np.asarray(faces, dtype=np.int64)
        tri = self.vertices[faces]
        cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        area2 = np.linalg.norm(cross, axis=1)
        # zero-area slivers cover only edges of their neighbours: drop them from the search
        keep = area2 > 1e-12 * np.ptp(self.vertices, axis=0).max() ** 2
        self.faces = np.ascontiguousarray(faces[keep])
        tri, cross = tri[keep], cross[keep]
        self.face_normals = cross / area2[keep][:, None]
        self.vertex_normals = _vertex_pseudonormals(tri, self.faces, self.face_normals, len(self.vertices))
        self.edge_normals = _edge_pseudonormals(self.faces, self.face_normals)

    @cached_property
    def _bvh(self):
        import coal

        bvh = coal.BVHModelOBBRSS()
        bvh.beginModel(len(self.faces), len(self.vertices))
        bvh.addVertices(self.vertices)
        bvh.addTriangles(self.faces)
        bvh.endModel()
        return bvh

    def _closest_triangles(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Closest triangle index (n,) (Coal BVH) and exact closest point (n, 3) for each point."""
        import coal

        bvh, probe, identity, placement = self._bvh, coal.Sphere(0.0), coal.Transform3s(), coal.Transform3s()
        request = coal.DistanceRequest()
        tri = np.empty(len(points), dtype=np.int64)
        for i, p in enumerate(points):
            result = coal.DistanceResult()  # cheaper than result.clear()
            placement.setTranslation(p)
            coal.distance(bvh, identity, probe, placement, request, result)
            tri[i] = result.b1
        # exact projection onto the triangle Coal found (its witness point carries GJK tolerance)
        return tri, _project_onto_triangles(points, self.vertices[self.faces[tri]])

    def query(self, points) -> FieldQuery:
        """Exact signed distance, normal, closest point and closest feature at points (n, 3)."""
        p = as_points(points)
        if len(p) == 0:
            z = np.zeros((0, 3))
            return FieldQuery(np.zeros(0), z, z, np.zeros(0, np.int64), np.zeros(0, np.int64), z)
        tri, closest = self._closest_triangles(p)
        corners = self.vertices[self.faces[tri]]
        bary = _barycentric(closest, corners)
        on_edge = bary < _BARY_TOL
        zeros = on_edge.sum(axis=1)
        feature = np.minimum(zeros, 2)
        pseudo = self.face_normals[tri].copy()
        edge_direction = np.zeros_like(p)
        # edge: the zero coordinate k names the opposite edge (k+1, k+2) = local edge (k+1) % 3
        e_rows = np.flatnonzero(feature == _EDGE)
        if len(e_rows):
            k = np.argmax(on_edge[e_rows], axis=1)
            local = (k + 1) % 3
            pseudo[e_rows] = self.edge_normals[tri[e_rows], local]
            a = corners[e_rows, local]
            b = corners[e_rows, (local + 1) % 3]
            length = np.linalg.norm(b - a, axis=1, keepdims=True)
            edge_direction[e_rows] = (b - a) / np.where(length > 0, length, 1.0)
        v_rows = np.flatnonzero(feature == _VERTEX)
        if len(v_rows):
            corner = np.argmax(bary[v_rows], axis=1)
            pseudo[v_rows] = self.vertex_normals[self.faces[tri[v_rows], corner]]
        degenerate = np.linalg.norm(pseudo, axis=1) < 1e-12  # a zero-thickness fold: use the face
        pseudo[degenerate] = self.face_normals[tri[degenerate]]
        offset = p - closest
        length = np.linalg.norm(offset, axis=1)
        sign = np.where(dot(offset, pseudo) < 0, -1.0, 1.0)
        on_surface = length < 1e-12
        normal = np.where(
            on_surface[:, None], pseudo, sign[:, None] * offset / np.where(on_surface, 1.0, length)[:, None]
        )
        normal /= np.linalg.norm(normal, axis=1, keepdims=True)
        return FieldQuery(sign * length, normal, closest, tri, feature, edge_direction)


def _vertex_pseudonormals(tri, faces, face_normals, n_vertices):
    normals = np.zeros((n_vertices, 3))
    for k in range(3):
        u = tri[:, (k + 1) % 3] - tri[:, k]
        v = tri[:, (k + 2) % 3] - tri[:, k]
        cos = dot(u, v) / (np.linalg.norm(u, axis=1) * np.linalg.norm(v, axis=1))
        angle = np.arccos(np.clip(cos, -1.0, 1.0))
        np.add.at(normals, faces[:, k], angle[:, None] * face_normals)
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    return normals / np.where(length > 0, length, 1.0)  # unreferenced vertices keep a zero normal


def _edge_pseudonormals(faces, face_normals):
    """(F, 3, 3): for each face and local edge j = (v_j, v_{j+1}), the sum of the adjacent face normals."""
    edges = np.sort(np.stack([faces, np.roll(faces, -1, axis=1)], axis=2).reshape(-1, 2), axis=1)
    _, inverse = np.unique(edges, axis=0, return_inverse=True)
    sums = np.zeros((inverse.max() + 1, 3))
    np.add.at(sums, inverse, np.repeat(face_normals, 3, axis=0))
    return sums[inverse].reshape(len(faces), 3, 3)


def dot(x, y):
    """Row-wise dot products of (n, 3) arrays."""
    return (x * y).sum(axis=1)


def _barycentric(points, corners):
    a, b, c = corners[:, 0], corners[:, 1], corners[:, 2]
    v0, v1, v2 = b - a, c - a, points - a
    d00, d01, d11 = dot(v0, v0), dot(v0, v1), dot(v1, v1)
    d20, d21 = dot(v2, v0), dot(v2, v1)
    denom = d00 * d11 - d01 * d01
    needle = denom <= 1e-12 * d00 * d11  # (near-)collinear corners: classify by the nearest corner
    safe = np.where(needle, 1.0, denom)
    bary = np.stack([1.0 - (d11 * d20 - d01 * d21) / safe - (d00 * d21 - d01 * d20) / safe,
                     (d11 * d20 - d01 * d21) / safe, (d00 * d21 - d01 * d20) / safe], axis=1)  # fmt: skip
    if needle.any():
        nearest = np.linalg.norm(points[needle, None, :] - corners[needle], axis=2).argmin(axis=1)
        bary[needle] = np.eye(3)[nearest]
    return bary


def _project_onto_triangles(points, corners):
    """Closest points on triangles (n, 3, 3) to points (n, 3) (Ericson, Real-Time Collision Detection 5.1.5)."""
    a, b, c = corners[:, 0], corners[:, 1], corners[:, 2]
    ab, ac, ap = b - a, c - a, points - a
    d1, d2 = dot(ab, ap), dot(ac, ap)
    bp, cp = points - b, points - c
    d3, d4 = dot(ab, bp), dot(ac, bp)
    d5, d6 = dot(ab, cp), dot(ac, cp)
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = 1.0 / (va + vb + vc)
        out = a + ab * (vb * denom)[:, None] + ac * (vc * denom)[:, None]  # face region
        t_ab = d1 / (d1 - d3)
        t_ac = d2 / (d2 - d6)
        t_bc = (d4 - d3) / ((d4 - d3) + (d5 - d6))
    regions = [  # (mask, closest point), later entries override earlier ones in this order
        ((va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0), b + (c - b) * t_bc[:, None]),
        ((vb <= 0) & (d2 >= 0) & (d6 <= 0), a + ac * t_ac[:, None]),
        ((vc <= 0) & (d1 >= 0) & (d3 <= 0), a + ab * t_ab[:, None]),
        ((d6 >= 0) & (d5 <= d6), c),
        ((d3 >= 0) & (d4 <= d3), b),
        ((d1 <= 0) & (d2 <= 0), a),
    ]
    for mask, value in regions:
        out = np.where(mask[:, None], value, out)
    return out


# -- the B-spline grid back end --------------------------------------------------------------------
def _grid_coefficients(field: MeshDistanceField, spacing: float, margin: float, progress: bool):
    lo = field.vertices.min(axis=0) - margin - 2 * spacing
    hi = field.vertices.max(axis=0) + margin + 2 * spacing
    shape = np.ceil((hi - lo) / spacing).astype(int) + 1
    key = geometry_key(field.vertices, field.faces, kind="bspline-sdf", v=2, spacing=spacing, margin=margin)
    cached = load_arrays("sdf", key)
    if cached is not None:
        return cached["lo"], float(cached["spacing"]), cached["coefficients"]
    axes = [lo[i] + spacing * np.arange(shape[i]) for i in range(3)]
    nodes = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    values = np.empty(len(nodes))
    chunks = range(0, len(nodes), 20000)
    if progress:
        from tqdm import tqdm

        chunks = tqdm(chunks, desc=f"SDF grid {tuple(shape)}", unit="chunk", leave=False)
    for start in chunks:
        values[start : start + 20000] = field.query(nodes[start : start + 20000]).distance
    # interpolating prefilter; an odd (point) reflection beyond the box continues the samples
    # linearly, so the spline keeps the SDF's slope up to the box face (where it is extrapolated)
    padded = np.pad(values.reshape(shape), _PAD, mode="reflect", reflect_type="odd")
    coefficients = scipy.ndimage.spline_filter(padded, order=3, mode="mirror")[(slice(_PAD, -_PAD),) * 3]
    save_arrays("sdf", key, lo=lo, spacing=np.array(spacing), coefficients=coefficients)
    return lo, spacing, coefficients


def bspline_sdf(
    field: MeshDistanceField, spacing: float = 0.003, margin: float = 0.03, name: str = "sdf", progress: bool = True
) -> ca.Function:
    """Tricubic B-spline SDF ``name(p[3]) -> sdf`` (see the module docstring; cached on disk).

    Parameters
    ----------
    field : MeshDistanceField
        Exact field sampled at the grid nodes.
    spacing : float
        Grid spacing, m (cost of a cold build ~ (extent / spacing)^3 exact queries).
    margin : float
        Distance, m, by which the grid box exceeds the mesh bounds; beyond it the value is the
        first-order extrapolation from the box boundary.
    """
    spacing, margin = check_positive(spacing, "spacing", "m"), check_positive(margin, "margin", "m")
    lo, h, coef = _grid_coefficients(field, spacing, margin, progress)
    shape = coef.shape
    knots = [list(lo[i] + h * (np.arange(shape[i] + 4) - 2)) for i in range(3)]
    inner_lo = lo + h  # the cubic B-spline sums to one on [x_1, x_{n-2}]
    inner_hi = lo + h * (np.asarray(shape) - 2)
    x = ca.MX.sym("x", 3)
    spline = ca.bspline(x, ca.DM(coef.ravel(order="F")), knots, [3, 3, 3], 1, {})
    value = ca.Function(f"{name}_grid", [x], [spline])
    value_and_gradient = ca.Function(f"{name}_grid_grad", [x], [spline, ca.gradient(spline, x)])
    p = ca.MX.sym("p", 3)
    q = ca.fmin(ca.fmax(p, ca.DM(inner_lo)), ca.DM(inner_hi))
    boundary_value, boundary_gradient = value_and_gradient(q)
    extrapolated = boundary_value + ca.dot(boundary_gradient, p - q)
    # short-circuit branch: inside the box neither the value nor its derivatives pay for the
    # extrapolation's extra derivative level (a cheaper gradient and Hessian); C1 at the face
    inside = ca.sumsqr(p - q) == 0
    sdf = ca.if_else(inside, value(p), extrapolated, True)
    return ca.Function(name, [p], [sdf], ["p"], ["sdf"], {"never_inline": True})
