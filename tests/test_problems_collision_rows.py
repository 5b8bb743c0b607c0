"""Collision rows of synthesis: smooth stand-ins, Coal-linearized slots.

Every claim is checked against Coal's own distances (``coal.distance`` on the shapes): stand-in
rows that hold against Coal distances that must then be >= 0, slots against the Coal distance at
the point of linearization and the separating-axis bound near it. (The support functions the rows
are built from: tests/test_geometry.py.)
"""

from __future__ import annotations

import casadi as ca
import coal
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import firmopt as fo
from firmopt.problems.collision import WitnessSlots
from firmopt.problems.standins import adjacent_fingers, finger_gap_rows, finger_shapes, palm_plane_rows, tip_plane_rows
from firmopt.robots import forward_kinematics

REQUEST = coal.DistanceRequest()
REQUEST.enable_signed_distance = True


@pytest.fixture(scope="module")
def allegro():
    return fo.robots.load("allegro")


def _coal_distance(geometry_a, Ra, pa, geometry_b, Rb, pb):
    return coal.distance(geometry_a, coal.Transform3s(Ra, pa), geometry_b, coal.Transform3s(Rb, pb), REQUEST,
                         coal.DistanceResult())


def _random_q(hand, rng, n):
    """Preshape blends with noise, clipped to the limits (n, n_act)."""
    q = hand.q_open + rng.uniform(0, 1, size=(n, 1)) * (hand.q_closed - hand.q_open) + rng.normal(0, 0.15, (n, hand.n_act))
    return np.clip(q, hand.lower, hand.upper)


def test_allegro_neighbours_are_index_middle_and_middle_ring(allegro):
    names = [(allegro.fingertips[f].name, allegro.fingertips[g].name) for f, g, _, _ in adjacent_fingers(allegro)]
    assert sorted(names) == [("index", "middle"), ("middle", "ring")] or sorted(names) == [("middle", "index"), ("ring", "middle")]
    fingers = finger_shapes(allegro)
    assert all(allegro.collision_shapes[k].name != "palm_link" for f in fingers for k in f)
    assert all(any(allegro.collision_shapes[k].is_fingertip for k in f) for f in fingers)


def test_a_finger_gap_that_holds_keeps_the_fingers_apart(allegro):
    """Random palm-frame configurations: wherever a finger-gap row is >= 0, Coal finds every pair of
    shapes of those two fingers >= 0 apart; and the rows do go negative where fingers collide."""
    q = ca.SX.sym("q", allegro.n_act)
    _, _, P, R = fo.robots.casadi_fk(allegro)(ca.DM.eye(4), q)
    rows = ca.Function("gap", [q], [finger_gap_rows(allegro, P, R)])
    fingers, pairs = finger_shapes(allegro), adjacent_fingers(allegro)
    rng = np.random.default_rng(1)
    held = negative = 0
    for qk in _random_q(allegro, rng, 300):
        values = np.asarray(rows(qk)).ravel()
        placed = forward_kinematics(allegro, allegro.data(), qk)
        for value, (f, g, _, _) in zip(values, pairs):
            d = min(_coal_distance(allegro.collision_shapes[i].geometry, placed.shape_rotations[i], placed.shape_positions[i],
                                   allegro.collision_shapes[j].geometry, placed.shape_rotations[j], placed.shape_positions[j])
                    for i in fingers[f] for j in fingers[g])
            if value >= 0:
                held += 1
                assert d >= value - 1e-9  # a separating-axis gap never exceeds the distance
            negative += d < 0 and value < 0
    assert held > 100 and negative > 0


def test_a_tip_plane_row_that_holds_keeps_the_distal_link_off_a_convex_object(allegro):
    """The distal shapes stay behind the tangent plane at the contact: on a box (convex), wherever
    the row is >= 0 the Coal distance of that shape to the box is >= 0."""
    box = fo.objects.get("box")
    T, q = ca.SX.sym("T", 4, 4), ca.SX.sym("q", allegro.n_act)
    tips, _, P, R = fo.robots.casadi_fk(allegro)(T, q)
    sdf = box.casadi_sdf()
    c = ca.SX.sym("c", 3)
    project = ca.Function("project", [c], [c - sdf(c) * ca.gradient(sdf(c), c), ca.gradient(sdf(c), c)])
    points, outward = [], []
    for i in range(allegro.n_tips):
        p, n = project(tips[:, i])
        points.append(p)
        outward.append(n)
    rows = ca.Function("tip", [T, q], [tip_plane_rows(allegro, P, R, ca.horzcat(*points), ca.horzcat(*outward))])
    owners = [k for i, tip in enumerate(allegro.fingertips) for k, s in enumerate(allegro.collision_shapes)
              if not s.is_fingertip and allegro.model.frames[allegro.model.getFrameId(s.frame)].parentJoint
              == allegro.model.frames[allegro.model.getFrameId(tip.frame)].parentJoint]
    geometry = box.collision_geometries[0]
    rng = np.random.default_rng(2)
    held = 0
    for _ in range(150):
        pose = np.eye(4)
        pose[:3, :3] = Rotation.random(random_state=rng).as_matrix()
        pose[:3, 3] = rng.normal(0, 0.06, 3)
        qk = _random_q(allegro, rng, 1)[0]
        values = np.asarray(rows(pose, qk)).ravel()
        placed = forward_kinematics(allegro, allegro.data(), qk, palm_pose=pose)
        for value, k in zip(values, owners):
            if value >= 0:
                held += 1
                d = _coal_distance(allegro.collision_shapes[k].geometry, placed.shape_rotations[k],
                                   placed.shape_positions[k], geometry, np.eye(3), np.zeros(3))
                assert d >= -1e-9
    assert held > 50


def test_a_palm_plane_row_that_holds_keeps_the_palm_off_the_object(allegro):
    cylinder = fo.objects.get("cylinder")
    T, q = ca.SX.sym("T", 4, 4), ca.SX.sym("q", allegro.n_act)
    _, _, P, R = fo.robots.casadi_fk(allegro)(T, q)
    rows = ca.Function("palm", [T, q], [palm_plane_rows(allegro, cylinder, P, R, T[:3, 2])])
    palm = [k for k, s in enumerate(allegro.collision_shapes) if s.name == "palm_link"]
    geometry = cylinder.collision_geometries[0]
    rng = np.random.default_rng(3)
    held = violated = 0
    for _ in range(300):
        pose = np.eye(4)
        pose[:3, :3] = Rotation.random(random_state=rng).as_matrix()
        pose[:3, 3] = rng.normal(0, 0.07, 3)
        value = float(rows(pose, allegro.q_open)[0])
        placed = forward_kinematics(allegro, allegro.data(), allegro.q_open, palm_pose=pose)
        d = _coal_distance(allegro.collision_shapes[palm[0]].geometry, placed.shape_rotations[palm[0]],
                           placed.shape_positions[palm[0]], geometry, np.eye(3), np.zeros(3))
        if value >= 0:
            held += 1
            assert d >= -1e-9
        violated += d < 0
    assert held > 30 and violated > 30


@pytest.fixture(scope="module")
def slots_setup(allegro):
    cylinder = fo.objects.get("cylinder")
    T, q = ca.SX.sym("T", 4, 4), ca.SX.sym("q", allegro.n_act)
    _, _, P, R = fo.robots.casadi_fk(allegro)(T, q)
    _, _, P0, R0 = fo.robots.casadi_fk(allegro)(ca.DM.eye(4), q)
    others = [k for k, s in enumerate(allegro.collision_shapes) if not s.is_fingertip]
    clearance = np.full(len(others), 0.002)
    slots = WitnessSlots(allegro, cylinder, P, R, P0, R0, 4, 4, clearance, 0.001, cutoff=0.03)
    rows = ca.Function("rows", [T, q, slots.params], [slots.rows])
    return cylinder, slots, rows, others, clearance


def _colliding_configuration(allegro, cylinder, rng):
    """A palm pose and q where some hand shape penetrates the cylinder and some fingers touch."""
    while True:
        pose = np.eye(4)
        pose[:3, :3] = Rotation.random(random_state=rng).as_matrix()
        pose[:3, 3] = rng.normal(0, 0.05, 3)
        qk = _random_q(allegro, rng, 1)[0]
        placed = forward_kinematics(allegro, allegro.data(), qk, palm_pose=pose)
        from firmopt.robots import pair_distances

        d_self = pair_distances(allegro, placed)
        if np.any(d_self < 0.001):
            return pose, qk, placed


def test_empty_slots_read_one_metre(allegro, slots_setup):
    _, slots, rows, _, _ = slots_setup
    values = np.asarray(rows(np.eye(4), allegro.q_open, slots.empty().values)).ravel()
    np.testing.assert_array_equal(values, np.ones(slots.n_slots))


def test_slots_match_coal_at_the_point_of_linearization_and_bound_it_nearby(allegro, slots_setup):
    cylinder, slots, rows, others, clearance = slots_setup
    rng = np.random.default_rng(4)
    checked = 0
    for _ in range(6):
        pose, qk, placed = _colliding_configuration(allegro, cylinder, rng)
        a = slots.assign(placed, pose[:3, :3], activation=0.01)
        values = np.asarray(rows(pose, qk, a.values)).ravel()
        d_obj = [_coal_distance(allegro.collision_shapes[others[r]].geometry, placed.shape_rotations[others[r]],
                                placed.shape_positions[others[r]], cylinder.collision_geometries[0], np.eye(3), np.zeros(3))
                 for r in a.objects]
        np.testing.assert_allclose(values[:len(a.objects)], np.array(d_obj) - clearance[list(a.objects)], atol=1e-6)
        start = slots.n_object_slots
        for slot, r in enumerate(a.pairs):
            i, j = slots.pairs[r]
            d = _coal_distance(allegro.collision_shapes[i].geometry, placed.shape_rotations[i], placed.shape_positions[i],
                               allegro.collision_shapes[j].geometry, placed.shape_rotations[j], placed.shape_positions[j])
            assert values[start + slot] == pytest.approx(d - 0.001, abs=1e-6)
            # a nearby configuration: the row (smoothed, offset-corrected) still tracks Coal to first order
            q2 = allegro.clip(qk + rng.normal(0, 0.02, allegro.n_act))
            placed2 = forward_kinematics(allegro, allegro.data(), q2, palm_pose=pose)
            d2 = _coal_distance(allegro.collision_shapes[i].geometry, placed2.shape_rotations[i], placed2.shape_positions[i],
                                allegro.collision_shapes[j].geometry, placed2.shape_rotations[j], placed2.shape_positions[j])
            v2 = float(rows(pose, q2, a.values)[start + slot]) + 0.001
            assert abs(v2 - d2) < 5e-3
            checked += 1
        assert len(a.pairs) <= slots.n_pair_slots and len(a.objects) <= slots.n_object_slots
    assert checked >= 6
