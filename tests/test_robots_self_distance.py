"""SelfDistance: exact Coal self-collision distances and their CasADi callback."""

import casadi as ca
import numpy as np
import pytest

import firmopt.robots as robots
from firmopt.robots import SelfDistance, forward_kinematics, pair_distances


@pytest.fixture(scope="module", params=robots.available_hands())
def hand(request):
    return robots.load(request.param)


def _fk_layout(P):
    """HandPlacements -> (shape_p 3 x n, shape_R 3 x 3n), the casadi_fk output layout."""
    return P.shape_positions.T, P.shape_rotations.transpose(1, 0, 2).reshape(3, -1)


def _placements(hand, q, palm_pose=None):
    return forward_kinematics(hand, hand.data(), q, palm_pose=palm_pose, check_limits=False)


def _chain(hand, self_distance):
    """MX function (T_palm, q) -> (d, dd/dq, dd/dvec(T_palm)) through casadi_fk and the callback."""
    T, q = ca.MX.sym("T", 4, 4), ca.MX.sym("q", hand.n_act)
    _, _, shape_p, shape_R = hand.casadi_fk()(T, q)
    d = self_distance.casadi_function()(shape_p, shape_R)
    return ca.Function("chain", [T, q], [d, ca.jacobian(d, q), ca.jacobian(d, ca.vec(T))])


def test_values_equal_pair_distances(hand):
    rng = np.random.default_rng(1)
    self_distance = SelfDistance(hand)
    f = self_distance.casadi_function()
    for q in hand.random_q(rng, 5):
        P = _placements(hand, q)
        expected = pair_distances(hand, P)
        query = self_distance(P)
        np.testing.assert_allclose(query.distance, expected, atol=1e-9)
        np.testing.assert_allclose(np.array(f(*_fk_layout(P))).ravel(), expected, atol=1e-9)
        # witness points: d n joins them, and they are |d| apart
        np.testing.assert_allclose(query.points_j - query.points_i, query.distance[:, None] * query.normals, atol=1e-9)
        np.testing.assert_allclose(np.linalg.norm(query.normals, axis=1), 1.0, atol=1e-9)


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

    chain = _chain(hand, self_distance)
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


def test_cutoff_gives_a_lower_bound_beyond_it(hand):
    rng = np.random.default_rng(4)
    self_distance = SelfDistance(hand, cutoff=0.02)
    skipped = 0
    for q in hand.random_q(rng, 5):
        P = _placements(hand, q)
        exact, query = pair_distances(hand, P), self_distance(P)
        np.testing.assert_allclose(query.distance[query.exact], exact[query.exact], atol=1e-9)
        far = ~query.exact
        assert np.all(query.distance[far] > 0.02) and np.all(query.distance[far] <= exact[far] + 1e-12)
        np.testing.assert_allclose(query.points_j - query.points_i, query.distance[:, None] * query.normals, atol=1e-9)
        skipped += far.sum()
    assert skipped > 0.3 * 5 * len(hand.self_collision_pairs)


def test_distances_do_not_depend_on_the_palm_pose(hand):
    """A rigid motion of the whole hand changes no self distance: the position and rotation
    gradients of the two shapes of each pair cancel exactly."""
    rng = np.random.default_rng(3)
    chain = _chain(hand, SelfDistance(hand))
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
    self_distance = SelfDistance(hand)
    f = self_distance.casadi_function()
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
    f = SelfDistance(hand).casadi_function()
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
    _, _, shape_p, shape_R = hand.casadi_fk()(ca.DM(np.eye(4)), q)
    nlp = {"x": q, "f": ca.sumsqr(q - target), "g": self_distance.casadi_function()(shape_p, shape_R)}
    solver = ca.nlpsol("s", "ipopt", nlp, {"ipopt.print_level": 0, "print_time": False, "ipopt.tol": 1e-9})
    sol = solver(x0=target, lbx=hand.lower, ubx=hand.upper, lbg=0.0, ubg=np.inf)
    assert solver.stats()["success"], solver.stats()["return_status"]
    q_opt = np.array(sol["x"]).ravel()
    assert pair_distances(hand, _placements(hand, q_opt)).min() > -1e-6
    assert 0 < np.linalg.norm(q_opt - target) < 1.0


def test_custom_pairs_and_bad_input():
    hand = robots.load("allegro")
    tips = hand.fingertip_shape_indices
    self_distance = SelfDistance(hand, pairs=[(tips[0], tips[3]), (0, tips[1])])
    P = _placements(hand, hand.q_open)
    np.testing.assert_allclose(self_distance(P).distance,
                               pair_distances(hand, P, [(tips[0], tips[3]), (0, tips[1])]), atol=1e-9)
    n = len(hand.collision_shapes)
    for pairs in ([(0, n)], [(2, 2)], [(-1, 3)]):
        with pytest.raises(ValueError, match="pairs must be pairs"):
            SelfDistance(hand, pairs=pairs)
    with pytest.raises(ValueError, match="positions/rotations must have shapes"):
        self_distance(positions=np.zeros((n - 1, 3)), rotations=np.zeros((n - 1, 3, 3)))
    with pytest.raises(ValueError, match="finite"):
        self_distance(positions=np.full((n, 3), np.nan), rotations=np.tile(np.eye(3), (n, 1, 1)))
    for cutoff in (-0.01, np.nan, np.inf):
        with pytest.raises(ValueError, match="cutoff must be None or a finite distance"):
            SelfDistance(hand, cutoff=cutoff)
