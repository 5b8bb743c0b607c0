"""SelfDistance: exact Coal self-collision distances, witness points and their placement gradients.

(The same distances as a CasADi callback are experimental: tests/test_experimental.py.)
"""

import numpy as np
import pytest

import firmopt.robots as robots
from firmopt.robots import SelfDistance, forward_kinematics, pair_distances
from firmopt.robots.collision import pair_gradients


@pytest.fixture(scope="module", params=robots.available_hands())
def hand(request):
    return robots.load(request.param)


def _placements(hand, q, palm_pose=None):
    return forward_kinematics(hand, hand.data(), q, palm_pose=palm_pose, check_limits=False)


def test_values_equal_pair_distances(hand):
    rng = np.random.default_rng(1)
    self_distance = SelfDistance(hand)
    for q in hand.random_q(rng, 5):
        P = _placements(hand, q)
        expected = pair_distances(hand, P)
        query = self_distance(P)
        np.testing.assert_allclose(query.distance, expected, atol=1e-9)
        # witness points: d n joins them, and they are |d| apart
        np.testing.assert_allclose(query.points_j - query.points_i, query.distance[:, None] * query.normals, atol=1e-9)
        np.testing.assert_allclose(np.linalg.norm(query.normals, axis=1), 1.0, atol=1e-9)


def _skew(w):
    return np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])


def test_pair_gradients_match_finite_differences_of_the_distances(hand):
    """Moving every shape a little (a random translation and rotation each) changes every pair
    distance as pair_gradients predicts for its two shapes, on the rows where the distance is
    smooth there (left and right differences agree; near-parallel faces, whose witness points are
    not unique, agree to a looser tolerance than the rest)."""
    rng = np.random.default_rng(8)
    self_distance = SelfDistance(hand)
    pairs = self_distance.pairs
    P = _placements(hand, hand.random_q(rng))
    t, R = P.shape_positions, P.shape_rotations
    grad_t, grad_R = pair_gradients(self_distance(P), pairs, t, R)
    d0, h, checked = self_distance(P).distance, 1e-6, 0
    for _ in range(6):
        v, w = rng.normal(size=t.shape), rng.normal(size=t.shape)  # per shape: velocity, angular velocity
        dR = np.array([_skew(wk) @ Rk for wk, Rk in zip(w, R)])
        predicted = sum(np.einsum("ka,ka->k", grad_t[:, side], v[pairs[:, side]])
                        + np.einsum("kab,kab->k", grad_R[:, side], dR[pairs[:, side]]) for side in (0, 1))
        right = (self_distance(positions=t + h * v, rotations=R + h * dR).distance - d0) / h
        left = (d0 - self_distance(positions=t - h * v, rotations=R - h * dR).distance) / h
        smooth = np.abs(right - left) < 2e-4  # curvature only, no jump of the closest features
        np.testing.assert_allclose(predicted[smooth], 0.5 * (left + right)[smooth], atol=1e-4)
        assert np.median(np.abs(predicted - 0.5 * (left + right))[smooth]) < 1e-7
        checked += smooth.sum()
    assert checked >= 0.75 * 6 * len(pairs)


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
