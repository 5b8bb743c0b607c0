"""Where synthesis may touch: pads that push, a table below the object, no contacts on edges.

Every check here is made with other code than synthesis': fingertip frames from Pinocchio's
``updateFramePlacements``, contact normals of the box and the cylinder in closed form, the table as
a Coal half-space, the distance to a box's edges from its half extents.
"""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest

import firmopt as fo
from firmopt.problems import DEFAULT_PAD_ANGLE, GraspSynthesis, check_grasp, sample_initial
from firmopt.robots.frames import parent_joint

PRIOR = fo.friction.ADVERSE
HANDS = ("allegro", "leap", "realhand_l6", "shadow")


@pytest.fixture(scope="module", params=HANDS)
def hand(request):
    return fo.robots.load(request.param)


@pytest.fixture(scope="module")
def box():
    return fo.objects.get("box")


def _root(hand, palm_pose) -> pin.SE3:
    return pin.SE3(palm_pose[:3, :3], palm_pose[:3, 3]) * hand.palm_frame.inverse()


def _frames(hand, q, palm_pose=np.eye(4)):
    data = hand.model.createData()
    pin.forwardKinematics(hand.model, data, hand.q_full(q))
    pin.updateFramePlacements(hand.model, data)
    root = _root(hand, palm_pose)
    return data, [root * data.oMf[hand.model.getFrameId(t.frame)] for t in hand.fingertips]


def _accepted(prob, seeds=range(3)) -> list:
    """``(seed, grasp)`` of every seed ``prob`` accepts."""
    return [(seed, r.grasp) for seed in seeds if (r := prob.solve(seed=seed)).status == "converged"]


def _tip_frames(hand, grasp):
    """Each fingertip's frame (object frame, Pinocchio) at the grasp, and its sphere centre."""
    _, frames = _frames(hand, grasp.q, grasp.palm_pose)
    return frames, np.array([M.act(t.offset) for t, M in zip(hand.fingertips, frames)])


def _box_inward_normals(half, centres):
    """Closed form: from each sphere centre (outside the box) to its closest box point."""
    closest = np.clip(centres, -half, half)
    v = closest - centres
    return v / np.linalg.norm(v, axis=1, keepdims=True), closest


# ---------------------------------------------------------------------------------------------- pads
def test_pad_axis_is_the_palmar_face_normal(hand):
    """The description's pad axis is perpendicular to the distal joint's axis and points where the
    distal joint moves the contact sphere when the finger closes (the palmar side)."""
    data, _ = _frames(hand, hand.q_open)  # data: the root frame
    closing = hand.coupling @ (hand.q_closed - hand.q_open)
    for t in hand.fingertips:
        M = data.oMf[hand.model.getFrameId(t.frame)]
        j = parent_joint(hand.model, t.frame)
        axis = data.oMi[j].rotation @ np.asarray(data.joints[j].S).reshape(6, -1)[3:, 0]
        centre = M.act(t.offset)
        motion = np.sign(closing[hand.model.joints[j].idx_q]) * np.cross(axis, centre - data.oMi[j].translation)
        pad = M.rotation @ t.pad_axis
        assert abs(pad @ axis) < 1e-4, t.name  # the references round angles to 1e-5 rad
        assert pad @ motion / np.linalg.norm(motion) > 0.9, t.name


def test_pad_cone_holds_on_every_accepted_grasp(hand, box):
    """Every accepted grasp presses with its pads: each contact's inward normal (closed form for the
    box) within ``pad_angle`` of the pad axis placed by Pinocchio's fingertip frame."""
    prob = GraspSynthesis(hand, box, prior=PRIOR)
    assert prob.pad_angle == DEFAULT_PAD_ANGLE
    accepted = _accepted(prob)
    for seed, grasp in accepted:
        frames, centres = _tip_frames(hand, grasp)
        normals, _ = _box_inward_normals(box.half_extents, centres)
        pads = np.array([M.rotation @ t.pad_axis for t, M in zip(hand.fingertips, frames)])
        angles = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", pads, normals), -1, 1)))
        assert np.all(angles <= np.degrees(DEFAULT_PAD_ANGLE) + 1.0), (seed, angles)
    assert len(accepted) >= 2


def test_check_refuses_a_contact_off_the_pad():
    """A grasp synthesized without the pad cone that touches with a fingertip's side fails the
    independent check with the cone, and passes it without."""
    allegro, cylinder = fo.robots.load("allegro"), fo.objects.get("cylinder")
    prob = GraspSynthesis(allegro, cylinder, prior=PRIOR, pad_angle=None)
    for seed in range(6):
        r = prob.solve(seed=seed)
        if r.status == "converged" and r.checks.pad_angles.max() > DEFAULT_PAD_ANGLE + 0.1:
            break
    else:
        pytest.fail("no grasp without the pad cone touched off the pad in 6 seeds")
    kw = dict(d_min=prob.d_min, d_pen=prob.d_pen)
    assert not check_grasp(allegro, cylinder, r.grasp.q, r.grasp.palm_pose, **kw).failed
    failed = check_grasp(allegro, cylinder, r.grasp.q, r.grasp.palm_pose, pad_angle=DEFAULT_PAD_ANGLE, **kw).failed
    assert any("off the pad" in f for f in failed), failed


@pytest.mark.parametrize("bad", [0.0, -0.1, 3.5, "wide", float("nan")])
def test_pad_angle_bad_input(bad):
    with pytest.raises(ValueError, match="pad_angle"):
        GraspSynthesis("allegro", "cylinder", pad_angle=bad)


def test_pad_axis_bad_input():
    with pytest.raises(ValueError, match="pad_axis"):
        fo.robots.Fingertip("index", "tip", pad_axis=[0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="pad_axis"):
        fo.robots.Fingertip("index", "tip", pad_axis=[1.0, 0.0])
    np.testing.assert_allclose(fo.robots.Fingertip("index", "tip", pad_axis=[2.0, 0.0, 0.0]).pad_axis, [1, 0, 0])


# --------------------------------------------------------------------------------------------- table
def _below_table(hand, q, palm_pose, table) -> float:
    """The deepest Coal signed distance of a hand shape to the half-space ``z <= table``."""
    data = hand.model.createData()
    pin.forwardKinematics(hand.model, data, hand.q_full(q))
    pin.updateFramePlacements(hand.model, data)
    root = _root(hand, palm_pose)
    request = coal.DistanceRequest()
    request.enable_signed_distance = True
    floor = coal.Halfspace(np.array([0.0, 0.0, 1.0]), table)
    worst = np.inf
    for s in hand.collision_shapes:
        M = root * data.oMf[hand.model.getFrameId(s.frame)] * s.placement
        d = coal.distance(s.geometry, coal.Transform3s(M.rotation, M.translation), floor, coal.Transform3s(),
                          request, coal.DistanceResult())
        worst = min(worst, d)
    return worst


def test_table_under_the_object_is_honoured(hand, box):
    """A tabletop at the box's bottom face: no accepted grasp of any hand has geometry below it, and
    the sampler starts every attempt above it (Coal against a half-space)."""
    table = float(-box.half_extents[2])
    prob = GraspSynthesis(hand, box, prior=PRIOR, table_height=table)
    for k in range(8):
        guess = sample_initial(hand, box, np.random.default_rng([5, k]), prob.sampler, prob.approach_axes, table)
        assert _below_table(hand, guess.q, guess.palm_pose, table) >= -1e-9, k
    accepted = _accepted(prob)
    for seed, grasp in accepted:
        assert _below_table(hand, grasp.q, grasp.palm_pose, table) >= -2e-4, seed
    assert len(accepted) >= 2


# --------------------------------------------------------------------------------------------- edges
def _box_edge_distance(half, points, normals) -> np.ndarray:
    """Closed form: each contact's distance to the nearest edge of its face (the face: the axis
    of the largest normal component)."""
    face = np.argmax(np.abs(normals), axis=1)
    return np.array([min(half[j] - abs(p[j]) for j in range(3) if j != k) for p, k in zip(points, face)])


def test_box_contacts_keep_the_edge_margin(hand, box):
    """With edges disallowed (``edge_margin`` 5 mm) every accepted box grasp's contacts lie on a face,
    at least 5 mm from its edges (closed form), and most seeds are accepted (with the independent
    check as the only filter, a quarter of the seeds were, within 10 attempts)."""
    margin = 0.005
    prob = GraspSynthesis(hand, box, prior=PRIOR, edge_margin=margin)
    assert prob.edge_rows is not None and prob.edge_rows.shape[0] == 3 * hand.n_tips
    accepted = _accepted(prob)
    for seed, grasp in accepted:
        _, centres = _tip_frames(hand, grasp)
        normals, points = _box_inward_normals(box.half_extents, centres)
        assert np.all(np.abs(normals).max(axis=1) > 1 - 1e-6), (seed, normals)  # on a face, not an edge
        assert np.all(_box_edge_distance(box.half_extents, points, normals) >= margin - 2e-4), seed
    assert len(accepted) >= 2


def test_cylinder_contacts_keep_off_the_rims():
    """A cylinder with its rims disallowed: side contacts at least the margin from the caps, cap
    contacts at least the margin inside the rim (closed form)."""
    allegro, cylinder, margin = fo.robots.load("allegro"), fo.objects.get("cylinder"), 0.006
    prob = GraspSynthesis(allegro, cylinder, prior=PRIOR, edge_margin=margin)
    accepted = _accepted(prob)
    for _, grasp in accepted:
        for p in grasp.contacts.points:
            rho, z = np.hypot(p[0], p[1]), abs(p[2])
            on_side = abs(rho - cylinder.radius) < 2e-4
            assert on_side or abs(z - cylinder.height / 2) < 2e-4, p
            assert (cylinder.height / 2 - z if on_side else cylinder.radius - rho) >= margin - 2e-4, p
    assert len(accepted) >= 2


def test_edge_margin_bad_input(box):
    with pytest.raises(ValueError, match="edge_margin"):
        GraspSynthesis("allegro", box, edge_margin=0.03)  # the box is 40 mm thick
    with pytest.raises(ValueError, match="edge_margin"):
        GraspSynthesis("allegro", box, edge_margin=-0.001)
