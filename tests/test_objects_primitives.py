"""Primitives and presets: analytic SDFs, normals, CasADi derivatives, mass properties, records."""

from __future__ import annotations

import math

import casadi as ca
import coal
import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st

import firmopt.objects as fo_obj
from firmopt.objects import Box, Capsule, Cylinder, Sphere


# -- independent reference formulas (plain numpy, written differently from the CasADi ones) ----
def ref_sphere(p, r):
    return np.linalg.norm(p, axis=1) - r


def ref_box(p, ext):
    h = np.asarray(ext) / 2
    q = np.abs(p) - h
    outside = np.linalg.norm(np.clip(q, 0, None), axis=1)
    inside = np.minimum(q.max(axis=1), 0)
    return outside + inside


def ref_cylinder(p, r, height):
    rho = np.hypot(p[:, 0], p[:, 1])
    dr, dz = rho - r, np.abs(p[:, 2]) - height / 2
    out = np.hypot(np.clip(dr, 0, None), np.clip(dz, 0, None))
    return np.where((dr <= 0) & (dz <= 0), np.maximum(dr, dz), out)


def ref_capsule(p, r, length):
    z = np.clip(p[:, 2], -length / 2, length / 2)
    return np.linalg.norm(p - np.c_[np.zeros((len(p), 2)), z], axis=1) - r


CASES = [
    (Sphere(0.04), lambda p: ref_sphere(p, 0.04)),
    (Box((0.05, 0.08, 0.12)), lambda p: ref_box(p, (0.05, 0.08, 0.12))),
    (Cylinder(0.03, 0.11), lambda p: ref_cylinder(p, 0.03, 0.11)),
    (Capsule(0.02, 0.07), lambda p: ref_capsule(p, 0.02, 0.07)),
]
IDS = [c[0].kind for c in CASES]


def sample_points(obj, n, rng, scale=1.6):
    """Points in a box around the object: roughly half inside, half outside."""
    return rng.uniform(-1, 1, (n, 3)) * obj.extents / 2 * scale


@pytest.mark.parametrize("obj,ref", CASES, ids=IDS)
def test_sdf_matches_closed_form_inside_and_outside(obj, ref):
    rng = np.random.default_rng(0)
    p = sample_points(obj, 2000, rng)
    d = obj.signed_distance(p)
    assert (d < 0).sum() > 200 and (d > 0).sum() > 200  # both sides covered
    np.testing.assert_allclose(d, ref(p), atol=1e-11)


@pytest.mark.parametrize("obj,ref", CASES, ids=IDS)
def test_sdf_matches_trimesh_on_the_tessellation(obj, ref):
    """trimesh's signed distance (positive inside) on the primitive's own mesh agrees to the facet error."""
    rng = np.random.default_rng(1)
    p = sample_points(obj, 300, rng)
    d_mesh = -trimesh.proximity.signed_distance(obj.mesh, p)
    facet_error = 2e-4 * obj.bounding_radius * 10  # chord error of the tessellations used
    np.testing.assert_allclose(obj.signed_distance(p), d_mesh, atol=facet_error)


@pytest.mark.parametrize("obj,ref", CASES, ids=IDS)
def test_normals_are_unit_and_match_finite_differences(obj, ref):
    rng = np.random.default_rng(2)
    p = sample_points(obj, 400, rng)
    n = obj.normal(p)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-12)
    h = 1e-7
    fd = np.stack([(ref(p + h * e) - ref(p - h * e)) / (2 * h) for e in np.eye(3)], axis=1)
    # skip the measure-zero kink sets where central differences straddle two branches
    smooth = np.linalg.norm(fd, axis=1) > 1 - 1e-5
    assert smooth.mean() > 0.95
    np.testing.assert_allclose(n[smooth], fd[smooth], atol=1e-5)


@pytest.mark.parametrize("obj,ref", CASES, ids=IDS)
def test_casadi_jacobian_matches_finite_differences(obj, ref):
    f = obj.casadi_sdf()
    p = ca.SX.sym("p", 3)
    jac = ca.Function("j", [p], [ca.jacobian(f(p), p)])
    rng = np.random.default_rng(3)
    pts = sample_points(obj, 200, rng)
    h = 1e-7
    checked = 0
    for x in pts:
        fd = np.array([(float(f(x + h * e)) - float(f(x - h * e))) / (2 * h) for e in np.eye(3)])
        if np.linalg.norm(fd) < 1 - 1e-5:  # a kink between the two probes
            continue
        np.testing.assert_allclose(np.asarray(jac(x)).ravel(), fd, atol=1e-5)
        checked += 1
    assert checked > 180


@pytest.mark.parametrize("obj,ref", CASES, ids=IDS)
def test_derivatives_are_finite_at_degenerate_points(obj, ref):
    """Centre, axis, faces, edges: gradient and Hessian finite (no NaN from norms of zero vectors)."""
    f = obj.casadi_sdf()
    p = ca.SX.sym("p", 3)
    e = f(p)
    g = ca.Function("g", [p], [ca.gradient(e, p), ca.hessian(e, p)[0]])
    hx, hy, hz = obj.extents / 2
    for x in [(0, 0, 0), (0, 0, hz), (0, 0, 2 * hz), (hx, 0, 0), (hx, hy, hz), (2 * hx, 2 * hy, 0)]:
        grad, hess = (np.asarray(v) for v in g(np.array(x, dtype=float)))
        assert np.isfinite(grad).all() and np.isfinite(hess).all(), (obj.kind, x)


@pytest.mark.parametrize("obj,ref", CASES, ids=IDS)
def test_closest_point_is_on_the_surface_at_the_signed_distance(obj, ref):
    rng = np.random.default_rng(4)
    p = sample_points(obj, 500, rng)
    c = obj.closest_point(p)
    np.testing.assert_allclose(ref(c), 0.0, atol=1e-10)
    np.testing.assert_allclose(np.linalg.norm(p - c, axis=1), np.abs(ref(p)), atol=1e-10)


def test_penetration_signs():
    s = Sphere(0.05)
    assert s.signed_distance([0.0, 0.0, 0.049]) < 0 < s.signed_distance([0.0, 0.0, 0.051])
    b = Box((0.02, 0.04, 0.06))
    d = b.signed_distance([[0.0, 0.0, 0.0], [0.011, 0.0, 0.0], [0.009, 0.0, 0.0]])
    np.testing.assert_allclose(d, [-0.01, 0.001, -0.001], atol=1e-12)


@pytest.mark.parametrize("obj,ref", CASES, ids=IDS)
def test_mass_properties_match_trimesh(obj, ref):
    mesh = obj.mesh
    assert mesh.is_watertight and mesh.is_volume
    rel = 3e-3  # tessellation error of the meshes
    assert obj.volume == pytest.approx(mesh.volume, rel=rel)
    inertia_mesh = mesh.moment_inertia / mesh.volume * obj.mass  # trimesh: unit density
    np.testing.assert_allclose(obj.inertia, inertia_mesh, rtol=2 * rel, atol=1e-12 * obj.mass)
    np.testing.assert_allclose(mesh.center_mass, 0.0, atol=1e-9)
    np.testing.assert_allclose(obj.extents, mesh.extents, rtol=1e-9)
    assert obj.bounding_radius == pytest.approx(np.linalg.norm(mesh.vertices, axis=1).max(), rel=1e-9)


def test_mass_properties_closed_forms():
    s = Sphere(0.1, mass=2.0)
    np.testing.assert_allclose(s.inertia, np.eye(3) * 0.4 * 2.0 * 0.01)
    c = Cylinder(0.1, 0.3, density=500.0)
    assert c.mass == pytest.approx(500 * math.pi * 0.01 * 0.3)
    np.testing.assert_allclose(np.diag(c.inertia), c.mass * np.array([(0.03 + 0.09) / 12] * 2 + [0.005]))
    # capsule of zero-length limit -> sphere; long limit -> thin rod
    cap = Capsule(0.1, 1e-9, mass=1.0)
    np.testing.assert_allclose(cap.inertia, np.eye(3) * 0.4 * 0.01, rtol=1e-6)
    rod = Capsule(1e-4, 1.0, mass=1.0)
    assert rod.inertia[0, 0] == pytest.approx(1 / 12, rel=1e-3)
    assert Box((1.0, 2.0, 3.0), mass=12.0).inertia[2, 2] == pytest.approx(5.0)


@pytest.mark.parametrize("obj,ref", CASES, ids=IDS)
def test_coal_geometry_agrees_with_the_sdf(obj, ref):
    """Coal distance from a probe sphere = sdf(centre) - probe radius (same frame and dimensions)."""
    (geom,) = obj.collision_geometries
    probe = coal.Sphere(0.005)
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    rng = np.random.default_rng(5)
    dirs = rng.normal(size=(50, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    for p in dirs * (obj.bounding_radius + 0.02):
        res.clear()
        d = coal.distance(geom, coal.Transform3s(), probe, coal.Transform3s(np.eye(3), p), req, res)
        assert d == pytest.approx(ref(p[None])[0] - 0.005, abs=1e-6)


@given(
    r=st.floats(1e-3, 0.5),
    h=st.floats(1e-3, 0.5),
    x=st.floats(-1, 1),
    y=st.floats(-1, 1),
    z=st.floats(-1, 1),
)
@settings(max_examples=200, deadline=None)
def test_cylinder_sdf_property(r, h, x, y, z):
    p = np.array([[x, y, z]])
    assert Cylinder(r, h).signed_distance(p)[0] == pytest.approx(ref_cylinder(p, r, h)[0], abs=1e-11)


# -- records and presets ------------------------------------------------------------------------
def test_presets_and_records_round_trip():
    assert fo_obj.available() == (
        "sphere", "cube", "box", "cylinder", "tennis_ball", "master_chef_can", "tomato_soup_can", "potted_meat_can",
    )  # fmt: skip
    for name in fo_obj.available():
        obj = fo_obj.get(name)
        assert obj.id == name and obj.name == name
        assert obj.stand_in == (name in {"tennis_ball", "master_chef_can", "tomato_soup_can", "potted_meat_can"})
        assert ("stand-in" in obj.note) == obj.stand_in
        record = obj.to_dict()
        assert record["stand_in"] == obj.stand_in
        assert fo_obj.from_dict(record) == obj
        assert fo_obj.from_id(obj.id) == obj
    custom = Cylinder(0.034, 0.102, mass=0.35)
    assert fo_obj.from_id(custom.id) == custom
    assert fo_obj.from_dict(custom.to_dict()) == custom
    box = Box((0.1, 0.2, 0.3), density=300.0)
    assert fo_obj.from_id(box.id) == box


@pytest.mark.parametrize(
    "preset,ycb_file",
    [
        ("tennis_ball", "056_tennis_ball/056_tennis_ball.obj"),
        ("master_chef_can", "002_master_chef_can/002_master_chef_can.obj"),
        ("tomato_soup_can", "005_tomato_soup_can/005_tomato_soup_can_clean.obj"),
        ("potted_meat_can", "010_potted_meat_can/010_potted_meat_can_clean.obj"),
    ],
)
def test_stand_in_dimensions_are_the_measured_scan_extents(shared_assets, preset, ycb_file):
    path = shared_assets / "ycb" / ycb_file
    assert path.exists(), f"reference YCB asset {path} missing"
    extents = trimesh.load(path, force="mesh").extents
    np.testing.assert_allclose(fo_obj.get(preset).extents, extents, atol=6e-4)  # m; scans are not perfect


@pytest.mark.parametrize(
    "make",
    [
        lambda: Sphere(0.0),
        lambda: Sphere(-0.1),
        lambda: Sphere(float("nan")),
        lambda: Box((0.1, 0.0, 0.1)),
        lambda: Box((0.1, 0.1)),
        lambda: Cylinder(0.1, -1.0),
        lambda: Capsule(0.1, float("inf")),
        lambda: Sphere(0.1, mass=0.0),
        lambda: Sphere(0.1, mass=-1.0),
        lambda: Sphere(0.1, density=0.0),
        lambda: Sphere("big"),
    ],
)
def test_bad_dimensions_and_mass_raise(make):
    with pytest.raises(ValueError, match=r"radius|extents|height|length|mass|density"):
        make()


def test_bad_points_and_names_raise():
    s = Sphere(0.1)
    with pytest.raises(ValueError, match="NaN"):
        s.signed_distance([[0.0, 0.0, np.nan]])
    with pytest.raises(ValueError, match="shape"):
        s.normal(np.zeros((4, 2)))
    with pytest.raises(ValueError, match="available"):
        fo_obj.get("banana")
    with pytest.raises(ValueError, match="backend"):
        s.casadi_sdf("bspline")
    with pytest.raises(ValueError, match="unknown object id"):
        fo_obj.from_id("teapot")
    with pytest.raises(ValueError, match="kind"):
        fo_obj.from_dict({"radius": 1.0})


def test_single_point_queries_keep_their_shape():
    s = Sphere(0.1)
    assert np.shape(s.signed_distance([0.2, 0.0, 0.0])) == ()
    assert s.normal([0.2, 0.0, 0.0]).shape == (3,)
    assert s.closest_point(np.zeros((0, 3))).shape == (0, 3)
