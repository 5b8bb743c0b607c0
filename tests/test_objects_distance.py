"""Hand-object signed distances through Coal: values, signs, Jacobians, cutoff, input checks.

(The same distances as a CasADi callback are experimental: tests/test_experimental.py.)
"""

from __future__ import annotations

import coal
import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

import firmopt.objects as fo_obj
from firmopt.objects import Box, Capsule, Cylinder, HandObjectDistance, Mesh, Sphere


@pytest.fixture(autouse=True)
def _private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("FIRMOPT_CACHE_DIR", str(tmp_path / "cache"))


def placements(positions, rotations=None):
    T = np.tile(np.eye(4), (len(positions), 1, 1))
    T[:, :3, 3] = positions
    if rotations is not None:
        T[:, :3, :3] = rotations
    return T


def tight_request():
    request = coal.DistanceRequest()
    request.gjk_tolerance = request.epa_tolerance = 1e-9
    return request


def random_rotations(n, seed):
    return Rotation.random(n, random_state=seed).as_matrix()


OBJECTS = [Sphere(0.04), Box((0.05, 0.08, 0.1)), Cylinder(0.03, 0.1), Capsule(0.02, 0.06)]


@pytest.mark.parametrize("obj", OBJECTS, ids=[o.kind for o in OBJECTS])
def test_sphere_shapes_match_the_object_sdf_inside_and_outside(obj):
    """For a convex object, sphere-shape distance = sdf(centre) - radius, penetration included."""
    radius = 0.008
    rng = np.random.default_rng(0)
    centres = rng.uniform(-1, 1, (40, 3)) * (obj.extents / 2 + 0.02)
    dist = HandObjectDistance([coal.Sphere(radius)] * len(centres), obj)
    q = dist(placements(centres))
    expected = obj.signed_distance(centres) - radius
    assert (expected < 0).sum() > 5 and (expected > 0).sum() > 5
    np.testing.assert_array_equal(np.sign(q.distance), np.sign(expected))
    # Coal's EPA can return a non-minimal depth once a sphere's centre is inside a cylinder
    # (measured: 35 mm instead of 18 mm near a cap); everything else is exact
    exact = expected > -radius if obj.kind == "cylinder" else np.ones(len(centres), bool)
    np.testing.assert_allclose(q.distance[exact], expected[exact], atol=1e-6)
    outside = expected > 1e-3
    np.testing.assert_allclose(q.normals[outside], obj.normal(centres[outside]), atol=1e-5)
    np.testing.assert_allclose(q.object_points[outside], obj.closest_point(centres[outside]), atol=1e-6)


def test_penetration_is_negative_and_separation_positive():
    dist = HandObjectDistance([coal.Box(0.02, 0.02, 0.02), coal.Capsule(0.01, 0.04)], Box((0.1, 0.1, 0.1)))
    q = dist(placements([[0.055, 0.0, 0.0], [0.0, 0.0, 0.09]]))  # box 5 mm in; capsule tip 0 gap...
    np.testing.assert_allclose(q.distance, [-0.005, 0.09 - 0.03 - 0.05], atol=1e-9)
    np.testing.assert_allclose(q.normals, [[1, 0, 0], [0, 0, 1]], atol=1e-9)


def test_mesh_object_is_the_minimum_over_its_pieces():
    ring = Mesh.from_trimesh(trimesh.creation.annulus(0.02, 0.04, 0.03, sections=32), name="ring")
    rng = np.random.default_rng(1)
    shapes = [coal.Capsule(0.006, 0.03), coal.Box(0.01, 0.02, 0.03), coal.Sphere(0.01)] * 10
    positions = rng.uniform(-0.06, 0.06, (len(shapes), 3))
    rotations = random_rotations(len(shapes), 2)
    q = HandObjectDistance(shapes, ring, cutoff=None)(placements(positions, rotations))
    request = tight_request()
    for i, shape in enumerate(shapes):
        T = coal.Transform3s(rotations[i], positions[i])
        brute = min(
            coal.distance(p, coal.Transform3s(), shape, T, request, coal.DistanceResult())
            for p in ring.collision_geometries
        )
        assert q.distance[i] == pytest.approx(brute, abs=1e-7)
    # sphere shapes far from concave spots: piece distance ~ true mesh distance (decomposition error)
    spheres = np.arange(2, len(shapes), 3)
    expected = ring.signed_distance(positions[spheres]) - 0.01
    ok = expected > 0.005
    np.testing.assert_allclose(q.distance[spheres][ok], expected[ok], atol=2e-3)


def test_hull_cutoff_is_a_lower_bound_and_exact_when_close():
    ring = Mesh.from_trimesh(trimesh.creation.annulus(0.02, 0.04, 0.03, sections=32), name="ring")
    rng = np.random.default_rng(3)
    positions = rng.uniform(-0.1, 0.1, (60, 3))
    shapes = [coal.Sphere(0.005)] * 60
    exact = HandObjectDistance(shapes, ring, cutoff=None)(placements(positions)).distance
    fast = HandObjectDistance(shapes, ring, cutoff=0.02)(placements(positions))
    assert np.all(fast.distance <= exact + 1e-9)
    near = fast.piece >= 0
    np.testing.assert_allclose(fast.distance[near], exact[near], atol=1e-12)
    assert np.all(fast.distance[~near] > 0.02) and (~near).sum() > 10


def _grad_fd(dist, positions, rotations, h=1e-4):
    """Central differences: translations per axis; rotations by left-multiplied small rotations."""
    k = len(positions)
    gt, gw = np.zeros((k, 3)), np.zeros((k, 3))
    for a in range(3):
        e = np.zeros(3)
        e[a] = h
        plus = dist(placements(positions + e, rotations)).distance
        gt[:, a] = (plus - dist(placements(positions - e, rotations)).distance) / (2 * h)
        Rp = Rotation.from_rotvec(e).as_matrix() @ rotations
        Rm = Rotation.from_rotvec(-e).as_matrix() @ rotations
        gw[:, a] = (dist(placements(positions, Rp)).distance - dist(placements(positions, Rm)).distance) / (2 * h)
    return gt, gw


@pytest.mark.parametrize(
    "obj", [Box((0.05, 0.08, 0.1)), Cylinder(0.03, 0.1), Sphere(0.04)], ids=["box", "cylinder", "sphere"]
)
def test_jacobians_match_finite_differences(obj):
    rng = np.random.default_rng(4)
    shapes = [coal.Capsule(0.008, 0.03), coal.Sphere(0.01), coal.Cylinder(0.01, 0.02)] * 6
    directions = rng.normal(size=(len(shapes), 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    positions = directions * (obj.bounding_radius + 0.03)
    rotations = random_rotations(len(shapes), 5)
    dist = HandObjectDistance(shapes, obj)
    q = dist(placements(positions, rotations))
    grad_t, grad_R = q.jacobians(positions, rotations)
    fd_t, fd_w = _grad_fd(dist, positions, rotations)
    np.testing.assert_allclose(grad_t, fd_t, atol=2e-4)  # GJK witness/normal tolerance
    # d/d omega of d(exp([w]x) R) = sum_ab G_ab ([e_c]x R)_ab
    skew = np.array([np.cross(np.eye(3)[c], np.eye(3)) for c in range(3)])  # [e_c]x rows
    tangents = [np.einsum("ab,kbc->kac", -skew[c], rotations) for c in range(3)]
    pred_w = np.stack([np.einsum("kab,kab->k", grad_R, t) for t in tangents], 1)
    np.testing.assert_allclose(pred_w, fd_w, atol=2e-4 * 0.05)  # lever arms are a few cm


def test_accepts_hand_collision_shapes_and_checks_input():
    class Shape:  # what hand.collision_shapes holds: an object with .geometry
        geometry = coal.Sphere(0.01)

    dist = HandObjectDistance([Shape(), coal.Sphere(0.02)], Sphere(0.05))
    q = dist(positions=np.array([[0.1, 0.0, 0.0], [0.0, 0.1, 0.0]]), rotations=np.stack([np.eye(3)] * 2))
    np.testing.assert_allclose(q.distance, [0.04, 0.03], atol=1e-9)
    with pytest.raises(ValueError, match="expected 2 shape placements"):
        dist(placements([[0.1, 0, 0]]))
    with pytest.raises(ValueError, match="NaN"):
        dist(placements([[np.nan, 0, 0], [0.1, 0, 0]]))
    with pytest.raises(ValueError, match="shape"):
        dist(np.zeros((2, 3, 3)))
    with pytest.raises(ValueError, match="coal.CollisionGeometry"):
        HandObjectDistance(["capsule"], Sphere(0.05))
    with pytest.raises(ValueError, match="at least one"):
        HandObjectDistance([], Sphere(0.05))


def test_allegro_collision_shapes_against_a_ycb_stand_in():
    robots = pytest.importorskip("firmopt.robots")
    hand = robots.load("allegro")
    fk = robots.casadi_fk(hand)
    T = np.eye(4)
    T[:3, 3] = [0.0, -0.1, 0.0]
    _, _, shape_p, shape_R = (np.asarray(v) for v in fk(T, (hand.lower + hand.upper) / 2))
    obj = fo_obj.get("tomato_soup_can")
    dist = HandObjectDistance([s.geometry for s in hand.collision_shapes], obj)
    q = dist(positions=shape_p, rotations=shape_R)
    request = tight_request()
    for i, s in enumerate(hand.collision_shapes):
        Ti = coal.Transform3s(shape_R[:, 3 * i : 3 * i + 3], shape_p[:, i])
        (piece,) = obj.collision_geometries
        ref = coal.distance(piece, coal.Transform3s(), s.geometry, Ti, request, coal.DistanceResult())
        assert q.distance[i] == pytest.approx(ref, abs=1e-7)
