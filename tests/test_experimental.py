"""firmopt.experimental: the CasADi callbacks (sparse Jacobians, zero second derivatives, NaN
inputs), the Coal distances through them (values, Jacobians against finite differences and the
numeric queries, sparsity, Ipopt) and the exact mesh SDF callback against the exact field."""

from __future__ import annotations

import casadi as ca
import coal
import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

import firmopt.robots as robots
from firmopt.experimental import (
    SparseJacobianCallback,
    exact_mesh_sdf,
    hand_object_distance_function,
    self_distance_function,
    triplet_sparsity,
)
from firmopt.geometry import to_fk_layout
from firmopt.objects import Box, Cylinder, HandObjectDistance, Mesh
from firmopt.robots import SelfDistance, forward_kinematics, pair_distances


# -- the callback ----------------------------------------------------------------------------------
def test_triplet_sparsity_places_values_in_triplet_order():
    sparsity, slot = triplet_sparsity(3, 4, [2, 0, 1, 0], [1, 1, 3, 0])
    nz = np.empty(4)
    nz[slot] = [10.0, 20.0, 30.0, 40.0]
    dense = np.array(ca.DM(sparsity, nz))
    expected = np.zeros((3, 4))
    expected[2, 1], expected[0, 1], expected[1, 3], expected[0, 0] = 10, 20, 30, 40
    np.testing.assert_array_equal(dense, expected)
    with pytest.raises(ValueError, match="distinct"):
        triplet_sparsity(2, 2, [0, 0], [1, 1])


def _product_callback(calls):
    """y = [x[0, 0] * x[1, 1], z[0]^2] for x 2x2 and z 1x1 (vec(x) column-major: x[1, 1] is entry 3)."""

    def values(x, z):
        calls.append("values")
        return np.array([x[0, 0] * x[1, 1], z[0, 0] ** 2])

    def jacobians(x, z):
        calls.append("jacobians")
        return np.array([x[1, 1], x[0, 0]]), np.array([2 * z[0, 0]])

    patterns = [([0, 0], [0, 3]), ([1], [0])]
    return SparseJacobianCallback("product", [(2, 2), (1, 1)], 2, patterns, values, jacobians)


def test_values_and_jacobians_through_casadi():
    calls = []
    f = _product_callback(calls)
    x, z = ca.MX.sym("x", 2, 2), ca.MX.sym("z")
    y = f(x, z)
    J = ca.Function("J", [x, z], [y, ca.jacobian(y, ca.vertcat(ca.vec(x), z))])
    xv, zv = np.array([[2.0, 5.0], [7.0, 3.0]]), 4.0
    yv, Jv = J(xv, zv)
    np.testing.assert_allclose(np.array(yv).ravel(), [6.0, 16.0])
    expected = np.zeros((2, 5))
    expected[0, 0], expected[0, 3], expected[1, 4] = 3.0, 2.0, 8.0
    np.testing.assert_allclose(np.array(Jv), expected)
    assert Jv.sparsity().nnz() == 3  # the pattern survives: no dense Jacobian
    assert calls.count("jacobians") >= 1


def test_second_derivatives_are_zero():
    f = _product_callback([])
    x, z = ca.MX.sym("x", 2, 2), ca.MX.sym("z")
    v = ca.vertcat(ca.vec(x), z)
    H = ca.Function("H", [x, z], [ca.hessian(ca.sum1(f(x, z)), v)[0]])
    np.testing.assert_array_equal(np.array(H(np.eye(2), 1.0)), np.zeros((5, 5)))


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_input_gives_nan_without_calling(bad):
    calls = []
    f = _product_callback(calls)
    x = np.array([[1.0, bad], [0.0, 1.0]])
    y = np.array(f(x, 1.0)).ravel()
    assert np.isnan(y).all()
    jac_x, jac_z = f.jacobian()(x, 1.0, y)
    entries = np.array(jac_x.nonzeros() + jac_z.nonzeros())
    assert entries.size == 3 and np.isnan(entries).all()
    assert calls == []


def test_bad_construction():
    with pytest.raises(ValueError, match="one Jacobian pattern per input"):
        SparseJacobianCallback("f", [(1, 1)], 1, [], lambda x: x, lambda x: [x])
    with pytest.raises(ValueError, match="order"):
        SparseJacobianCallback("f", [(1, 1)], 1, [([0], [0])], lambda x: x, lambda x: [x], order=2)


# -- self-collision distances as a CasADi function ---------------------------------------------------
@pytest.fixture(scope="module", params=robots.available_hands())
def hand(request):
    return robots.load(request.param)


def _placements(hand, q, palm_pose=None):
    return forward_kinematics(hand, hand.data(), q, palm_pose=palm_pose, check_limits=False)


def _fk_layout(P):
    return to_fk_layout(P.shape_positions, P.shape_rotations)


def test_values_equal_pair_distances(hand):
    rng = np.random.default_rng(1)
    f = self_distance_function(SelfDistance(hand))
    for q in hand.random_q(rng, 5):
        P = _placements(hand, q)
        np.testing.assert_allclose(np.array(f(*_fk_layout(P))).ravel(), pair_distances(hand, P), atol=1e-9)


def _chain(hand, self_distance):
    """MX function (T_palm, q) -> (d, dd/dq, dd/dvec(T_palm)) through casadi_fk and the callback,
    and the callback (keep it alive while the function is in use)."""
    T, q = ca.MX.sym("T", 4, 4), ca.MX.sym("q", hand.n_act)
    _, _, shape_p, shape_R = robots.casadi_fk(hand)(T, q)
    f = self_distance_function(self_distance)
    d = f(shape_p, shape_R)
    return ca.Function("chain", [T, q], [d, ca.jacobian(d, q), ca.jacobian(d, ca.vec(T))]), f


@pytest.mark.parametrize("cutoff", [None, 0.02])
def test_jacobian_matches_finite_differences_where_smooth(hand, cutoff):
    """dd/dq through casadi_fk equals central differences of the numeric distances (exact ones:
    pair_distances) on every row where the left and right differences agree (the distance is C0
    where closest features jump, and at the cutoff switch)."""
    rng = np.random.default_rng(2)
    self_distance = SelfDistance(hand, cutoff=cutoff)
    numeric = SelfDistance(hand, cutoff=cutoff)  # its own scratch: the callback's memo stays intact

    def distances(q):
        P = _placements(hand, q)
        return pair_distances(hand, P) if cutoff is None else numeric(P).distance

    chain, _callback = _chain(hand, self_distance)
    h, checked, total = 1e-6, 0, 0
    for q in hand.random_q(rng, 3):
        _, J, _ = chain(np.eye(4), q)
        J = np.array(J)
        d0 = distances(q)
        left, right = np.empty_like(J), np.empty_like(J)
        for k in range(hand.n_act):
            step = np.zeros(hand.n_act)
            step[k] = h
            right[:, k] = (distances(q + step) - d0) / h
            left[:, k] = (d0 - distances(q - step)) / h
        smooth = np.all(np.abs(right - left) < 1e-5, axis=1)
        np.testing.assert_allclose(J[smooth], 0.5 * (left + right)[smooth], atol=1e-6)
        checked, total = checked + smooth.sum(), total + len(smooth)
    assert checked >= 0.8 * total  # most rows are smooth at random configurations


def test_distances_do_not_depend_on_the_palm_pose(hand):
    """A rigid motion of the whole hand changes no self distance: the position and rotation
    gradients of the two shapes of each pair cancel exactly."""
    rng = np.random.default_rng(3)
    chain, _callback = _chain(hand, SelfDistance(hand))
    angle, axis = 0.7, np.array([1.0, -2.0, 0.5]) / np.linalg.norm([1.0, -2.0, 0.5])
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    T = np.eye(4)
    T[:3, :3] = np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K
    T[:3, 3] = [0.1, -0.3, 0.2]
    q = hand.random_q(rng)
    d_moved, _, J_palm = chain(T, q)
    np.testing.assert_allclose(np.array(d_moved).ravel(), pair_distances(hand, _placements(hand, q)), atol=1e-9)
    # only rigid motions keep distances: project the Jacobian on the tangent space of SE(3) at T
    J = np.array(J_palm).reshape(-1, 4, 4, order="F")  # J[k, a, b] = dd_k / dT[a, b]
    for w in np.eye(3):
        dR = T[:3, :3] @ np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
        np.testing.assert_allclose(np.einsum("kab,ab->k", J[:, :3, :3], dR), 0.0, atol=1e-8)
        np.testing.assert_allclose(np.einsum("kab,a->k", J[:, :3, 3:], w)[:, None].ravel(), 0.0, atol=1e-8)


def test_jacobian_sparsity_two_shapes_per_row():
    hand = robots.load("allegro")
    f = self_distance_function(SelfDistance(hand))
    p, R = ca.MX.sym("p", 3, len(hand.collision_shapes)), ca.MX.sym("R", 3, 3 * len(hand.collision_shapes))
    sp = ca.jacobian(f(p, R), p).sparsity()
    sR = ca.jacobian(f(p, R), R).sparsity()
    for k, (i, j) in enumerate(hand.self_collision_pairs):
        cols_p = sorted(c for r, c in zip(*sp.get_triplet()) if r == k)
        cols_R = sorted(c for r, c in zip(*sR.get_triplet()) if r == k)
        assert cols_p == sorted([*range(3 * i, 3 * i + 3), *range(3 * j, 3 * j + 3)])
        assert cols_R == sorted([*range(9 * i, 9 * i + 9), *range(9 * j, 9 * j + 9)])


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_input_gives_nan_not_an_exception(bad):
    hand = robots.load("allegro")
    f = self_distance_function(SelfDistance(hand))
    p, R = _fk_layout(_placements(hand, hand.q_open))
    p = p.copy()
    p[1, 3] = bad
    d = np.array(f(p, R)).ravel()
    assert d.shape == (len(hand.self_collision_pairs),) and np.isnan(d).all()
    jac_p, jac_R = f.jacobian()(p, R, d)
    assert np.isnan(jac_p.nonzeros()).all() and np.isnan(jac_R.nonzeros()).all()
    # a finite point afterwards is computed again (the NaN call left nothing behind)
    np.testing.assert_allclose(np.array(f(*_fk_layout(_placements(hand, hand.q_open)))).ravel(),
                               pair_distances(hand, _placements(hand, hand.q_open)), atol=1e-9)


@pytest.mark.parametrize("cutoff", [None, 0.02])
def test_ipopt_resolves_a_self_collision(cutoff):
    """Nearest collision-free configuration to a colliding one: Ipopt with the callback (exact
    Jacobians, zero second derivatives) ends with every exact distance >= 0."""
    hand = robots.load("allegro")
    rng = np.random.default_rng(5)
    target = next(q for q in hand.random_q(rng, 200) if pair_distances(hand, _placements(hand, q)).min() < -3e-3)
    self_distance = SelfDistance(hand, cutoff=cutoff)
    q = ca.MX.sym("q", hand.n_act)
    _, _, shape_p, shape_R = robots.casadi_fk(hand)(ca.DM(np.eye(4)), q)
    f = self_distance_function(self_distance)
    nlp = {"x": q, "f": ca.sumsqr(q - target), "g": f(shape_p, shape_R)}
    solver = ca.nlpsol("s", "ipopt", nlp, {"ipopt.print_level": 0, "print_time": False, "ipopt.tol": 1e-9})
    sol = solver(x0=target, lbx=hand.lower, ubx=hand.upper, lbg=0.0, ubg=np.inf)
    assert solver.stats()["success"], solver.stats()["return_status"]
    q_opt = np.array(sol["x"]).ravel()
    assert pair_distances(hand, _placements(hand, q_opt)).min() > -1e-6
    assert 0 < np.linalg.norm(q_opt - target) < 1.0


# -- hand-object distances as a CasADi function -------------------------------------------------------
def random_rotations(n, seed):
    return Rotation.random(n, random_state=seed).as_matrix()


def test_casadi_callback_values_jacobians_and_layout():
    obj = Cylinder(0.03, 0.1)
    shapes = [coal.Sphere(0.01), coal.Capsule(0.008, 0.03), coal.Box(0.01, 0.02, 0.03)]
    dist = HandObjectDistance(shapes, obj)
    rng = np.random.default_rng(6)
    positions = rng.normal(size=(3, 3)) * 0.03 + [[0.06, 0, 0], [0, 0.06, 0], [0, 0, 0.09]]
    rotations = random_rotations(3, 7)
    shape_p = positions.T  # the hand FK layout: (3, k) and (3, 3k)
    shape_R = np.hstack(list(rotations))
    f = hand_object_distance_function(dist)
    P, R = ca.MX.sym("P", 3, 3), ca.MX.sym("R", 3, 9)
    d = f(P, R)
    J = ca.Function("J", [P, R], [d, ca.jacobian(d, P), ca.jacobian(d, R), ca.hessian(ca.sum1(d), P)[0]])
    value, jp, jr, hess = (np.asarray(ca.densify(v)) for v in J(shape_p, shape_R))
    q = dist(positions=positions, rotations=rotations)
    np.testing.assert_allclose(value.ravel(), q.distance)
    grad_t, grad_R = q.jacobians(positions, rotations)
    for i in range(3):
        np.testing.assert_allclose(jp[i].reshape(3, 3, order="F")[:, i], grad_t[i])  # vec of (3, k)
        np.testing.assert_allclose(jr[i].reshape(3, 9, order="F")[:, 3 * i : 3 * i + 3], grad_R[i])
    mask = np.kron(np.eye(3), np.ones((1, 3))) > 0  # block-diagonal structure
    assert np.all(jp[~mask] == 0)
    assert np.all(hess == 0)
    assert J.sparsity_out(1).nnz() == 9 and J.sparsity_out(2).nnz() == 27


def test_inside_ipopt_pushes_a_sphere_to_the_clearance():
    """min |t - t0|^2 s.t. d(shape, box) >= 5 mm from a start inside the box: lands on the offset face."""
    obj = Box((0.06, 0.06, 0.06))
    dist = HandObjectDistance([coal.Sphere(0.01)], obj)
    f = hand_object_distance_function(dist)
    t = ca.MX.sym("t", 3)
    target = np.array([0.02, 0.005, -0.004])
    nlp = {"x": t, "f": ca.sumsqr(t - target), "g": f(t, ca.DM.eye(3))}
    solver = ca.nlpsol("s", "ipopt", nlp, {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes"})
    sol = solver(x0=[0.08, 0.0, 0.0], lbg=0.005, ubg=np.inf)
    assert solver.stats()["success"]
    np.testing.assert_allclose(np.asarray(sol["x"]).ravel(), [0.03 + 0.015, 0.005, -0.004], atol=1e-6)


# -- the exact mesh SDF --------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def ring_object(tmp_path_factory):
    """A thick ring: concave (its hole), with sharp rims — exercises edge and vertex signs."""
    path = tmp_path_factory.mktemp("ring") / "ring.obj"
    trimesh.creation.annulus(r_min=0.02, r_max=0.04, height=0.03, sections=48).export(path)
    return Mesh.load(path, collision="hull")


def band_points(obj, n, seed, low=0.0, high=0.02):
    samples, _ = trimesh.sample.sample_surface(obj.mesh, n, seed=seed)
    rng = np.random.default_rng(seed)
    return samples + obj.normal(samples) * rng.uniform(low, high, (n, 1))


def test_exact_mesh_sdf_is_the_exact_field(ring_object):
    f = exact_mesh_sdf(ring_object)
    p = ca.MX.sym("p", 3)
    jac = ca.Function("j", [p], [ca.jacobian(f(p), p), ca.hessian(f(p), p)[0]])
    pts = band_points(ring_object, 30, 5, -0.005, 0.02)
    q = ring_object.field.query(pts)
    for i, x in enumerate(pts):
        assert float(f(x)) == pytest.approx(q.distance[i], abs=1e-15)
        j, h = (np.asarray(v) for v in jac(x))
        np.testing.assert_allclose(j.ravel(), q.normal[i], atol=1e-15)
        np.testing.assert_allclose(h, q.hessian()[i], atol=1e-12)
