"""firmopt.geometry: every shape method against an independent reference.

References: closed forms and brute force over points of the primitive, the shapes' own trimesh
tessellations (support functions, lowest points, volumes, inertias, bounding radii), Coal's
distances (the analytic SDFs), a compiled MuJoCo model (sizes, bounding boxes and spheres), and
numpy (the SX rows evaluated against the numeric methods).
"""

from __future__ import annotations

import casadi as ca
import coal
import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from firmopt import geometry
from firmopt.geometry import Box, Capsule, ConvexMesh, Cylinder, Sphere
from firmopt.geometry.support import SUPPORT_EPS, support_points, support_width, support_width_numeric

PRIMITIVES = [Sphere(0.02), Box((0.02, 0.03, 0.05)), Cylinder(0.015, 0.04), Capsule(0.01, 0.03)]
IDS = [s.kind for s in PRIMITIVES]


def _rotations(n, seed):
    return Rotation.random(n, random_state=seed).as_matrix()


def _unit(rng, n):
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


# -- the description notation --------------------------------------------------------------------
def test_primitive_reads_the_description_notation():
    assert geometry.primitive("sphere", [0.01]) == Sphere(0.01)
    assert geometry.primitive("box", (0.01, 0.02, 0.03)) == Box((0.01, 0.02, 0.03))
    assert geometry.primitive("cylinder", (0.01, 0.04)) == Cylinder(0.01, 0.04)
    assert geometry.primitive("capsule", (0.01, 0.04)) == Capsule(0.01, 0.04)
    for shape in PRIMITIVES:
        assert geometry.primitive(shape.kind, shape.size) == shape
    assert sorted(geometry.PRIMITIVES) == ["box", "capsule", "cylinder", "sphere"]


@pytest.mark.parametrize("kind,size,match", [
    ("cone", (0.1, 0.1), "kind must be one of"), ("box", (0.1, 0.1), "size of a box must be 3"),
    ("sphere", (-0.01,), "size of a sphere"), ("capsule", (0.01, np.nan), "size of a capsule"),
])
def test_primitive_rejects_bad_descriptions(kind, size, match):
    with pytest.raises(ValueError, match=match):
        geometry.primitive(kind, size)


@pytest.mark.parametrize("make,match", [
    (lambda: Sphere(0.0), "Sphere.radius"), (lambda: Box((0.1, 0.1)), "Box.extents"),
    (lambda: Box((0.1, -0.1, 0.1)), "Box.extents"), (lambda: Cylinder(0.01, "1"), "Cylinder.length"),
    (lambda: Capsule(np.inf, 0.1), "Capsule.radius"),
    (lambda: ConvexMesh(np.zeros((3, 3)), [[0, 1, 2]] * 4), "vertices"),
    (lambda: ConvexMesh(np.eye(4, 3), [[0, 1, 4]] * 4), "faces"),
])
def test_shapes_validate_their_sizes(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_shapes_are_frozen_values():
    assert Box([0.01, 0.02, 0.03]) == Box((0.01, 0.02, 0.03)) and hash(Box([0.01, 0.02, 0.03])) == hash(Box((0.01, 0.02, 0.03)))
    with pytest.raises(AttributeError):
        Sphere(0.01).radius = 0.02
    piece = ConvexMesh.from_trimesh(trimesh.creation.box(extents=(1, 2, 3)))
    with pytest.raises(ValueError, match="read-only"):
        piece.vertices[0, 0] = 5.0


# -- sizes in other libraries ---------------------------------------------------------------------
@pytest.mark.parametrize("shape", PRIMITIVES, ids=IDS)
def test_coal_geometry_has_the_full_length_sizes(shape):
    g = shape.coal_geometry()
    if isinstance(shape, Sphere):
        assert isinstance(g, coal.Sphere) and g.radius == shape.radius
    elif isinstance(shape, Box):
        assert isinstance(g, coal.Box)
        np.testing.assert_allclose(2 * np.asarray(g.halfSide), shape.extents)
    else:
        assert isinstance(g, coal.Capsule if isinstance(shape, Capsule) else coal.Cylinder)
        assert (g.radius, 2 * g.halfLength) == pytest.approx(shape.size)


def test_mujoco_sizes_round_trip_through_a_compiled_model():
    """The half sizes MuJoCo gets give back the shape: its compiled bounding box (half extents)
    and bounding sphere equal the shape's extents / 2 and bounding radius."""
    import mujoco  # here, not at collection: firmopt.validate chooses the GL backend before mujoco loads

    spec = mujoco.MjSpec()
    body = spec.worldbody.add_body(name="b")
    for k, shape in enumerate(PRIMITIVES):
        body.add_geom(name=f"g{k}", type=shape.mj_type, size=shape.mj_size)
    model = spec.compile()
    for k, shape in enumerate(PRIMITIVES):
        g = model.geom(f"g{k}")
        assert g.type[0] == shape.mj_type
        np.testing.assert_allclose(g.size, shape.mj_size, atol=0)
        np.testing.assert_allclose(model.geom_aabb[g.id, 3:], np.asarray(shape.extents) / 2, rtol=1e-12)
        assert model.geom_rbound[g.id] == pytest.approx(shape.bounding_radius, rel=1e-12)


def test_convex_mesh_in_mujoco_and_coal():
    """A convex piece: MuJoCo's compiled mesh keeps its bounding box; Coal's distances from outside
    points equal trimesh's exact point-mesh distances."""
    import mujoco

    piece = ConvexMesh.from_trimesh(trimesh.creation.icosphere(subdivisions=1, radius=0.03).apply_scale([1, 2, 0.5]))
    spec = mujoco.MjSpec()
    mesh = spec.add_mesh(name="m")
    mesh.uservert = piece.vertices.ravel().tolist()
    mesh.userface = piece.faces.ravel().tolist()
    spec.worldbody.add_body(name="b").add_geom(name="g", type=piece.mj_type, meshname="m")
    model = spec.compile()
    # MuJoCo moves a mesh to its principal axes (here the shape's, in some order)
    np.testing.assert_allclose(np.sort(2 * model.geom_aabb[0, 3:]), np.sort(piece.extents), rtol=1e-7)  # float32
    rng = np.random.default_rng(0)
    points = _unit(rng, 40) * 0.1
    request = coal.DistanceRequest()
    g = piece.coal_geometry()
    d = [coal.distance(g, coal.Transform3s(), coal.Sphere(1e-9), coal.Transform3s(np.eye(3), p), request,
                       coal.DistanceResult()) for p in points]
    _, expected, _ = trimesh.proximity.closest_point(piece.to_trimesh(), points)
    np.testing.assert_allclose(d, expected, atol=1e-7)
    assert piece.bounding_radius == pytest.approx(np.linalg.norm(piece.vertices, axis=1).max())


# -- the analytic SDFs -----------------------------------------------------------------------------
@pytest.mark.parametrize("shape", PRIMITIVES, ids=IDS)
def test_sdf_outside_equals_coal_distance_to_a_point(shape):
    rng = np.random.default_rng(1)
    points = _unit(rng, 60) * rng.uniform(1.05, 3.0, (60, 1)) * shape.bounding_radius
    p = ca.SX.sym("p", 3)
    f = ca.Function("sdf", [p], [shape.sdf(p)])
    g, request = shape.coal_geometry(), coal.DistanceRequest()
    for x in points:
        expected = coal.distance(g, coal.Transform3s(), coal.Sphere(1e-12), coal.Transform3s(np.eye(3), x), request,
                                 coal.DistanceResult())
        assert float(f(x)) == pytest.approx(expected, abs=1e-9)


@pytest.mark.parametrize("shape", PRIMITIVES, ids=IDS)
def test_sdf_is_zero_on_the_surface_and_negative_inside(shape):
    surface = shape.to_trimesh("fine")
    p = ca.SX.sym("p", 3)
    f = ca.Function("sdf", [p], [shape.sdf(p)]).map(len(surface.vertices))
    np.testing.assert_allclose(np.asarray(f(surface.vertices.T)).ravel(), 0.0, atol=1e-12)
    assert float(ca.Function("c", [p], [shape.sdf(p)])(np.zeros(3))) < 0


# -- tessellations, volumes, inertias, bounding radii ---------------------------------------------
@pytest.mark.parametrize("shape", PRIMITIVES, ids=IDS)
def test_tessellations_volume_inertia_and_bounding_radius(shape):
    fine, coarse = shape.to_trimesh("fine"), shape.to_trimesh("coarse")
    assert len(coarse.faces) <= len(fine.faces)
    closed = fine.convex_hull  # the primitives are convex (and trimesh's fine capsule has open seams)
    assert shape.volume * (1 - 5e-3) <= closed.volume <= shape.volume  # an inscribed polyhedron: a little smaller
    np.testing.assert_allclose(np.sort(np.linalg.eigvalsh(closed.moment_inertia / closed.volume)),
                               np.sort(shape.inertia_per_mass()), rtol=5e-3)
    radius = np.linalg.norm(fine.vertices, axis=1).max()
    assert radius <= shape.bounding_radius + 1e-12 and radius == pytest.approx(shape.bounding_radius, rel=1e-3)
    np.testing.assert_allclose(fine.extents, shape.extents, rtol=1e-3)
    with pytest.raises(ValueError, match="detail"):
        shape.to_trimesh("medium")


# -- support functions -----------------------------------------------------------------------------
def _brute_support(shape, R, axis):
    """Largest ``axis . (R x)`` over points x of the primitive (closed forms of its extreme points)."""
    if isinstance(shape, Box):
        corners = np.array(np.meshgrid(*[[-s / 2, s / 2] for s in shape.extents])).reshape(3, -1).T
        return float(np.max(corners @ R.T @ axis))
    r = shape.radius
    ends = [np.zeros(3)] if isinstance(shape, Sphere) else [np.array([0, 0, -shape.length / 2]),
                                                             np.array([0, 0, shape.length / 2])]
    return max(float(e @ R.T @ axis) for e in ends) + r


@settings(max_examples=60, deadline=None)
@given(kind=st.sampled_from(["box", "sphere", "capsule"]), seed=st.integers(0, 2**31 - 1))
def test_support_width_is_the_extreme_point_of_the_primitive(kind, seed):
    rng = np.random.default_rng(seed)
    size = {"box": rng.uniform(0.005, 0.05, 3), "sphere": rng.uniform(0.005, 0.03, 1),
            "capsule": rng.uniform(0.005, 0.04, 2)}[kind]
    shape = geometry.primitive(kind, size)
    R = Rotation.random(random_state=rng).as_matrix()
    axis = _unit(rng, 1)[0]
    exact = shape.support_width_numeric(R, axis, smooth=False)
    assert exact == pytest.approx(_brute_support(shape, R, axis), abs=1e-12)
    smooth = shape.support_width_numeric(R, axis)
    h, _ = shape.rounded_box()
    assert exact <= smooth <= exact + SUPPORT_EPS * h.sum() + 1e-15  # never below: the gaps stay bounds
    sx = ca.Function("s", [], [shape.support_width(ca.DM(R), ca.DM(axis))])()["o0"]
    assert float(sx) == pytest.approx(smooth, rel=1e-12)
    h, r = shape.rounded_box()
    assert support_width_numeric(R, axis, h, r) == smooth
    assert float(ca.Function("s", [], [support_width(ca.DM(R), ca.DM(axis), h, r)])()["o0"]) == float(sx)


@pytest.mark.parametrize("shape", PRIMITIVES, ids=IDS)
def test_support_width_against_the_tessellation(shape):
    """Against brute force over the vertices of the shape's own fine mesh: exact for a box, within
    the tessellation error for round shapes, and a cylinder (its circumscribed box) over-estimates
    by at most (sqrt 2 - 1) r."""
    vertices = shape.to_trimesh("fine").vertices
    rng = np.random.default_rng(2)
    slack = (np.sqrt(2) - 1) * shape.radius if isinstance(shape, Cylinder) else 0.0
    for R, axis in zip(_rotations(30, 3), _unit(rng, 30)):
        brute = float(np.max(vertices @ R.T @ axis))
        exact = shape.support_width_numeric(R, axis, smooth=False)
        assert brute <= exact + 1e-12
        assert exact <= brute + slack + 2e-3 * shape.bounding_radius
    h, r = Cylinder(0.01, 0.04).rounded_box()
    np.testing.assert_allclose(h, [0.01, 0.01, 0.02])
    assert r == 0


def test_support_points_keep_the_support_function_of_a_sphere_within_the_spacing():
    vertices = np.asarray(Sphere(0.035).to_trimesh().vertices)
    points = support_points(vertices, 256)
    assert len(points) <= 256 and {tuple(p) for p in points} <= {tuple(v) for v in vertices}
    rng = np.random.default_rng(0)
    axes = _unit(rng, 500)
    full, few = (vertices @ axes.T).max(axis=0), (points @ axes.T).max(axis=0)
    assert np.all(few <= full + 1e-15)
    assert np.max(full - few) < 1e-3  # 35 mm sphere, ~13 degrees between directions: < 1 mm
    with pytest.raises(ValueError, match="vertices"):
        support_points(np.zeros((0, 3)))
    with pytest.raises(ValueError, match="n_directions"):
        support_points(vertices, 0)


# -- lowest points ---------------------------------------------------------------------------------
@pytest.mark.parametrize("shape", PRIMITIVES + [ConvexMesh.from_trimesh(trimesh.creation.box(extents=(1, 2, 3)))],
                         ids=IDS + ["mesh"])
def test_lowest_z_against_the_tessellation(shape):
    """The lowest world z of the placed shape against the placed fine mesh's lowest vertex: equal
    for boxes and meshes, within the tessellation for spheres and capsules, a lower bound for a
    cylinder (the lowest point of the capsule around it)."""
    mesh = shape.to_trimesh("fine")
    rng = np.random.default_rng(4)
    for R, t in zip(_rotations(20, 5), rng.normal(size=(20, 3))):
        lowest = shape.lowest_z(t, R)
        brute = float((mesh.vertices @ R.T + t)[:, 2].min())
        assert lowest <= brute + 1e-12
        if isinstance(shape, Cylinder):
            exact = t[2] - 0.5 * shape.length * abs(R[2, 2]) - shape.radius * np.sqrt(1 - R[2, 2] ** 2)
            assert lowest <= exact + 1e-12 and exact == pytest.approx(brute, abs=2e-3 * shape.radius)
        else:
            assert lowest == pytest.approx(brute, abs=1e-3 * shape.bounding_radius)


@pytest.mark.parametrize("shape", PRIMITIVES, ids=IDS)
def test_lowest_z_rows_are_the_numeric_lowest_point(shape):
    """The SX rows (one per sphere and box, two for a capsule or cylinder) at numeric placements:
    their minimum is :meth:`lowest_z` to the last bits."""
    p, R = ca.SX.sym("p", 3), ca.SX.sym("R", 3, 3)
    rows = shape.lowest_z_rows(p, R)
    assert rows.shape == ((2, 1) if isinstance(shape, (Capsule, Cylinder)) else (1, 1))
    f = ca.Function("rows", [p, R], [rows])
    rng = np.random.default_rng(6)
    for Rv, t in zip(_rotations(10, 7), rng.normal(size=(10, 3))):
        assert float(np.min(np.asarray(f(t, Rv)))) == pytest.approx(shape.lowest_z(t, Rv), abs=1e-15)


# -- placements ------------------------------------------------------------------------------------
def test_placement_layouts_convert_into_each_other():
    rng = np.random.default_rng(8)
    t, R = rng.normal(size=(5, 3)), _rotations(5, 9)
    p_fk, R_fk = geometry.to_fk_layout(t, R)
    assert p_fk.shape == (3, 5) and R_fk.shape == (3, 15)
    np.testing.assert_array_equal(R_fk[:, 3:6], R[1])
    back = geometry.from_fk_layout(p_fk, R_fk)
    np.testing.assert_array_equal(back[0], t)
    np.testing.assert_array_equal(back[1], R)
    T = np.tile(np.eye(4), (5, 1, 1))
    T[:, :3, :3], T[:, :3, 3] = R, t
    for args in ({"placements": T}, {"positions": t, "rotations": R}, {"positions": p_fk, "rotations": R_fk}):
        pt, pR = geometry.positions_rotations(**args)
        np.testing.assert_array_equal(pt, t)
        np.testing.assert_array_equal(pR, R)
    with pytest.raises(ValueError, match=r"\(k, 4, 4\)"):
        geometry.positions_rotations(np.zeros((5, 3, 3)))
    with pytest.raises(ValueError, match="FK layout"):
        geometry.positions_rotations(positions=t, rotations=R[:4])
    with pytest.raises(ValueError, match="NaN"):
        geometry.positions_rotations(positions=np.full((5, 3), np.nan), rotations=R)
    M = geometry.coal_transform(t[0], R[0])
    np.testing.assert_array_equal(M.getRotation(), R[0])
    np.testing.assert_array_equal(M.getTranslation(), t[0])


def test_placement_gradients_are_the_change_of_a_witness_point():
    """n . x for a point x = R a + t carried by the placement: the gradients against finite differences."""
    rng = np.random.default_rng(10)
    n, a = _unit(rng, 4), rng.normal(size=(4, 3))
    t, R = rng.normal(size=(4, 3)), _rotations(4, 11)
    x = np.einsum("kab,kb->ka", R, a) + t
    grad_t, grad_R = geometry.placement_gradients(n, x, t, R)
    np.testing.assert_array_equal(grad_t, n)
    dR = rng.normal(size=(4, 3, 3))
    h = 1e-7
    moved = np.einsum("kab,kb->ka", R + h * dR, a) + t
    np.testing.assert_allclose(np.einsum("kab,kab->k", grad_R, dR), np.einsum("ka,ka->k", n, moved - x) / h, atol=1e-6)


def test_distance_request_is_signed_with_the_documented_tolerances():
    request = geometry.distance_request()
    assert request.enable_signed_distance
    assert request.gjk_tolerance == geometry.distance.GJK_TOLERANCE
    assert request.epa_tolerance == geometry.distance.EPA_TOLERANCE
    box, sphere = Box((0.02, 0.02, 0.02)).coal_geometry(), Sphere(0.01).coal_geometry()
    d = coal.distance(box, coal.Transform3s(), sphere, coal.Transform3s(np.eye(3), np.array([0.0, 0.0, 0.015])),
                      request, coal.DistanceResult())
    assert d == pytest.approx(-0.005, abs=1e-6)  # signed: penetration depth
    centre, radius = geometry.bounding_sphere(box)
    np.testing.assert_allclose(centre, 0.0, atol=1e-15)
    assert radius >= Box((0.02, 0.02, 0.02)).bounding_radius - 1e-15
