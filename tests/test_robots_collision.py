"""Collision shapes, fingertip spheres and self-collision pairs (Coal)."""

import coal
import numpy as np
import pinocchio as pin
import pytest

import firmopt.robots as robots
from firmopt import geometry
from firmopt.robots import forward_kinematics, pair_distances
from firmopt.robots.collision import geometric_parents


@pytest.fixture(scope="module", params=robots.available_hands())
def hand(request):
    return robots.load(request.param)


def _body(hand, shape):
    return hand.model.frames[hand.model.getFrameId(shape.frame)].parentJoint


@pytest.mark.parametrize("which", ["open", "closed"])
def test_no_self_collision_at_preshapes(hand, which):
    """No false self-collisions: every checked pair is apart (>= 0.5 mm) at the preshapes."""
    P = forward_kinematics(hand, hand.data(), hand.preshape(which))
    d = pair_distances(hand, P)
    worst = int(np.argmin(d))
    i, j = hand.self_collision_pairs[worst]
    assert d[worst] > 5e-4, (hand.collision_shapes[i].name, hand.collision_shapes[j].name, d[worst])


def test_self_collision_check_detects_collisions(hand):
    """The same check reports penetrations for some random configurations (it can fail)."""
    rng, data = np.random.default_rng(5), hand.data()
    worst = min(pair_distances(hand, forward_kinematics(hand, data, q)).min() for q in hand.random_q(rng, 60))
    assert worst < -1e-3


def test_pairs_exclude_same_and_adjacent_bodies(hand):
    shapes, pairs = hand.collision_shapes, hand.self_collision_pairs
    assert len(set(pairs)) == len(pairs) and all(0 <= i < j < len(shapes) for i, j in pairs)
    bodies = [_body(hand, s) for s in shapes]
    parents = geometric_parents(hand.model, set(bodies))
    for i, j in pairs:
        a, b = bodies[i], bodies[j]
        assert a != b and parents[a] != b and parents[b] != a
    # every fingertip pair of different fingers is checked (no blanket exclusions)
    tips = hand.fingertip_shape_indices
    for a in range(len(tips)):
        for b in range(a + 1, len(tips)):
            assert tuple(sorted((tips[a], tips[b]))) in pairs


def test_fingertip_spheres_are_collision_shapes(hand):
    tips = hand.fingertip_shape_indices
    assert len(tips) == hand.n_tips
    P = forward_kinematics(hand, hand.data(), hand.q_open)
    for k, index in enumerate(tips):
        shape = hand.collision_shapes[index]
        assert shape.is_fingertip and shape.fingertip_index == k and shape.kind == "sphere"
        assert shape.size == (hand.fingertips[k].radius,)
        np.testing.assert_allclose(P.shape_positions[index], P.tips[k], atol=1e-14)
    assert sum(s.is_fingertip for s in hand.collision_shapes) == hand.n_tips


def test_geometry_matches_kind_and_size(hand):
    """The Coal geometry of every shape has the description's full-length sizes."""
    for s in hand.collision_shapes:
        g = s.geometry
        assert s.shape == geometry.primitive(s.kind, s.size)
        if s.kind == "box":
            assert isinstance(g, coal.Box)
            np.testing.assert_allclose(2 * np.asarray(g.halfSide), s.size)
        elif s.kind == "sphere":
            assert isinstance(g, coal.Sphere) and g.radius == s.size[0]
        else:
            assert isinstance(g, coal.Capsule if s.kind == "capsule" else coal.Cylinder)
            assert (g.radius, 2 * g.halfLength) == pytest.approx(s.size)


def test_pair_distances_against_closed_form():
    """Two unit-offset spheres and a sphere/box pair through the same code path."""
    hand = robots.load("allegro")
    P = forward_kinematics(hand, hand.data(), hand.q_open)
    tips = hand.fingertip_shape_indices
    d = pair_distances(hand, P, [(tips[0], tips[1])])[0]
    expected = np.linalg.norm(P.tips[0] - P.tips[1]) - 2 * 0.012
    assert d == pytest.approx(expected, abs=1e-9)
    box, sphere = geometry.Box((0.02, 0.04, 0.06)).coal_geometry(), geometry.Sphere(0.01).coal_geometry()
    T = coal.Transform3s(np.eye(3), np.array([0.0, 0.0, 0.05]))
    assert coal.distance(box, coal.Transform3s(), sphere, T, coal.DistanceRequest(), coal.DistanceResult()) == \
        pytest.approx(0.05 - 0.03 - 0.01)


@pytest.mark.parametrize("kind,size", [("cone", (1, 1)), ("box", (0.1, 0.1)), ("sphere", (-0.01,))])
def test_description_shapes_reject_bad_input(kind, size):
    with pytest.raises(ValueError, match="kind|size"):
        geometry.primitive(kind, size)


def test_shape_placements_follow_their_frames(hand):
    """shape placement = frame placement * shape.placement (Pinocchio frames, random q)."""
    rng = np.random.default_rng(4)
    data = hand.data()
    q = hand.random_q(rng)
    P = forward_kinematics(hand, data, q, palm_pose=hand.palm_frame)  # world = root frame
    pin.framesForwardKinematics(hand.model, data, hand.q_full(q))
    for k, s in enumerate(hand.collision_shapes):
        M = data.oMf[hand.model.getFrameId(s.frame)] * s.placement
        np.testing.assert_allclose(P.shape_positions[k], M.translation, atol=1e-12)
