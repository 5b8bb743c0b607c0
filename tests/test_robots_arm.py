"""A hand on the Panda arm: the assembly against an independently composed Pinocchio model, the
Panda's closed-form flange pose, CasADi FK, the MuJoCo export, the capsule proxies and the mounts."""

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import firmopt.robots as robots
from firmopt.robots.arm import MOUNTS, arm_description, capsule_cover
from firmopt.robots.description import package_file

PANDA_URDF = "robots/panda_description/urdf/panda.urdf"


@pytest.fixture(scope="module", params=["allegro", "shadow"])  # shadow: couplings (mimic joints)
def assembly(request):
    return robots.load(request.param, arm="panda", base_pose=pin.SE3.Random().homogeneous)


def _reference(tool):
    """The Panda URDF with its gripper's finger joints locked (Pinocchio's buildReducedModel) and
    the hand's own URDF appended at ``panda_link8`` through the documented mount (pin.appendModel)."""
    full = pin.buildModelFromUrdf(str(package_file("example-robot-data", PANDA_URDF)))
    fingers = [full.getJointId(n) for n in full.names if "finger" in n]
    arm = pin.buildReducedModel(full, fingers, pin.neutral(full))
    hand_model = pin.buildModelFromUrdf(tool.source)
    xyz, rpy = MOUNTS[tool.name]
    mount = pin.SE3(pin.rpy.rpyToMatrix(*rpy), np.array(xyz))
    return pin.appendModel(arm, hand_model, arm.getFrameId("panda_link8"), mount)


def _q_by_name(reference, assembly, q_act):
    q_full = assembly.hand.q_full(q_act)
    q = np.zeros(reference.nq)
    for name, value in zip(assembly.hand.joint_names, q_full):
        q[reference.joints[reference.getJointId(name)].idx_q] = value
    return q, q_full


def test_fk_and_jacobians_match_an_independent_composition(assembly):
    ref = _reference(assembly.tool)
    data = ref.createData()
    hand, rng = assembly.hand, np.random.default_rng(3)
    # d q_ref / d q_act: the coupling matrix, with the rows permuted to the reference's v order
    P = np.zeros((ref.nv, hand.model.nv))
    for k, name in enumerate(hand.joint_names):
        P[ref.joints[ref.getJointId(name)].idx_v, k] = 1.0
    for _ in range(10):
        q_act = hand.random_q(rng)
        q, _ = _q_by_name(ref, assembly, q_act)
        pin.computeJointJacobians(ref, data, q)
        pin.updateFramePlacements(ref, data)
        placements = robots.forward_kinematics(hand, hand.data(), q_act, palm_pose=assembly.base_pose)
        J = robots.fingertip_jacobians(hand, hand.data(), q_act, palm_pose=assembly.base_pose)
        R = assembly.base_pose.rotation
        for i, tip in enumerate(hand.fingertips):
            fid = ref.getFrameId(tip.frame)
            world = assembly.base_pose * data.oMf[fid] * pin.SE3(np.eye(3), tip.offset)
            np.testing.assert_allclose(placements.tips[i], world.translation, atol=1e-10)
            np.testing.assert_allclose(placements.tip_rotations[i], world.rotation, atol=1e-10)
            Jf = pin.getFrameJacobian(ref, data, fid, pin.LOCAL_WORLD_ALIGNED)
            r = data.oMf[fid].rotation @ tip.offset
            J_ref = np.vstack([R @ (Jf[:3] - pin.skew(r) @ Jf[3:]), R @ Jf[3:]]) @ P @ hand.coupling
            np.testing.assert_allclose(J[i], J_ref, atol=1e-10)
        flange = assembly.base_pose * data.oMf[ref.getFrameId("panda_link8")]
        np.testing.assert_allclose(assembly.flange_pose(q_act).homogeneous, flange.homogeneous, atol=1e-10)


def test_the_gripper_is_gone(assembly):
    names = {f.name for f in assembly.hand.model.frames}
    assert not names & {"panda_hand", "panda_leftfinger", "panda_rightfinger", "panda_finger_joint1"}
    arm = arm_description("panda")
    # the arm's mass is the URDF's links 0-7 (Pinocchio merges the fixed panda_hand into link 7)
    import xml.etree.ElementTree as ET

    root = ET.parse(package_file("example-robot-data", PANDA_URDF)).getroot()
    mass = {link.get("name"): float(link.find("inertial/mass").get("value"))
            for link in root.iter("link") if link.find("inertial") is not None}
    links = sum(mass[f"panda_link{k}"] for k in range(8))
    assert sum(i.mass for i in arm.model.inertias) == pytest.approx(links, abs=1e-12)


def test_panda_flange_pose_closed_form():
    """At q = 0 the Panda's DH parameters put the flange at (a7, 0, d1 + d3 + d5 - d_F) =
    (0.088, 0, 0.333 + 0.316 + 0.384 - 0.107) pointing down (x kept, y and z flipped)."""
    a = robots.load("allegro", arm="panda")
    q = np.concatenate([np.zeros(7), a.tool.q_open])
    M = a.flange_pose(q)
    np.testing.assert_allclose(M.translation, [0.088, 0.0, 0.926], atol=1e-12)
    np.testing.assert_allclose(M.rotation, np.diag([1.0, -1.0, -1.0]), atol=1e-12)


def test_palm_pose_follows_the_flange(assembly):
    rng = np.random.default_rng(0)
    q = assembly.hand.random_q(rng)
    palm = assembly.palm_pose(q)
    _, q_hand = assembly.split(q)
    floating = robots.forward_kinematics(assembly.tool, assembly.tool.data(), q_hand, palm_pose=palm)
    mounted = robots.forward_kinematics(assembly.hand, assembly.hand.data(), q, palm_pose=assembly.base_pose)
    np.testing.assert_allclose(mounted.tips, floating.tips, atol=1e-10)
    n_arm_shapes = len(assembly.arm.shapes)
    np.testing.assert_allclose(mounted.shape_positions[n_arm_shapes:], floating.shape_positions, atol=1e-10)


def test_casadi_fk_matches_numeric(assembly):
    f, hand, rng = robots.casadi_fk(assembly.hand), assembly.hand, np.random.default_rng(1)
    for _ in range(10):
        q = hand.random_q(rng)
        P = robots.forward_kinematics(hand, hand.data(), q, palm_pose=assembly.base_pose)
        tips, _, shape_p, shape_R = (np.asarray(v) for v in f(assembly.base_pose.homogeneous, q))
        np.testing.assert_allclose(tips.T, P.tips, atol=1e-10)
        np.testing.assert_allclose(shape_p.T, P.shape_positions, atol=1e-10)
        np.testing.assert_allclose(shape_R.reshape(3, -1, 3).transpose(1, 0, 2), P.shape_rotations, atol=1e-10)


def test_mujoco_export_body_poses_match(assembly):
    import mujoco

    hand = assembly.hand
    spec = robots.to_mjspec(hand, base="fixed", palm_pose=assembly.base_pose)
    model = spec.compile()
    data = mujoco.MjData(model)
    names = robots.mj_names(hand, base="fixed")
    rng = np.random.default_rng(2)
    q_act = hand.random_q(rng)
    q_full = hand.q_full(q_act)
    for joint, value in zip(names.joints, q_full):
        data.qpos[model.joint(joint).qposadr[0]] = value
    mujoco.mj_kinematics(model, data)
    P = robots.forward_kinematics(hand, hand.data(), q_act, palm_pose=assembly.base_pose)
    for k, site in enumerate(names.fingertip_sites):
        np.testing.assert_allclose(data.site(site).xpos, P.tips[k], atol=1e-9)
    pdata = hand.data()
    pin.forwardKinematics(hand.model, pdata, q_full)
    for j, body in enumerate(names.bodies):
        world = assembly.base_pose * pdata.oMi[j]
        np.testing.assert_allclose(data.body(body).xpos, world.translation, atol=1e-9)
        np.testing.assert_allclose(data.body(body).xmat.reshape(3, 3), world.rotation, atol=1e-9)
    assert model.nu == hand.n_act
    # the arm's servos carry the arm's effort limits
    assert model.actuator(names.actuators[0]).forcerange[1] == pytest.approx(87.0)


def test_capsule_proxies_contain_every_mesh_vertex():
    import trimesh

    arm = arm_description("panda")
    share = Path(package_file("example-robot-data", PANDA_URDF)).parents[1] / "meshes" / "collision"
    for link in range(8):
        vertices = np.asarray(trimesh.load(share / f"link{link}.stl", force="mesh").vertices)
        shapes = [s for s in arm.shapes if s.frame == f"panda_link{link}"]
        assert len(shapes) == 2
        inside = np.zeros(len(vertices), dtype=bool)
        for s in shapes:  # distance to the capsule's segment, in its own frame
            local = (vertices - s.placement.translation) @ s.placement.rotation
            z = np.clip(local[:, 2], -s.shape.length / 2, s.shape.length / 2)
            inside |= np.linalg.norm(local - np.c_[0 * z, 0 * z, z], axis=1) <= s.shape.radius + 1e-9
        assert inside.all(), f"panda_link{link}: {np.count_nonzero(~inside)} vertices outside its proxies"


def test_capsule_cover_of_a_segment_is_that_segment():
    """Points on a 0.3 m segment along (1, 1, 0) plus a ring of radius 0.02 around its middle: the
    one-capsule cover is the segment swept by 0.02."""
    a = np.array([1.0, 1.0, 0.0]) / np.sqrt(2)
    t = np.linspace(-0.15, 0.15, 31)
    u, w = np.array([0, 0, 1.0]), np.cross(a, [0, 0, 1.0])
    ring = [0.02 * (np.cos(s) * u + np.sin(s) * w) + c * a for s in np.linspace(0, 2 * np.pi, 24)
            for c in (-0.13, 0.0, 0.13)]
    ((capsule, placement),) = capsule_cover(np.vstack([np.outer(t, a), ring]), 1)
    assert capsule.radius == pytest.approx(0.02, abs=1e-4)
    assert capsule.length + 2 * capsule.radius == pytest.approx(0.3, abs=1e-3)
    assert abs(placement.rotation[:, 2] @ a) == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize("name", robots.available_hands())
def test_mount_keeps_every_finger_off_the_arm(name):
    """At the neutral arm, over the preshapes and random hand configurations, no arm-hand pair
    touches (the yaw of each mount was chosen for this)."""
    a = robots.load(name, arm="panda")
    hand, n_arm = a.hand, len(a.arm.shapes)
    pairs = [(i, j) for i, j in hand.self_collision_pairs if (i < n_arm) != (j < n_arm)]
    assert pairs
    rng = np.random.default_rng(0)
    for q_hand in [a.tool.q_open, a.tool.q_closed, *a.tool.random_q(rng, 30)]:
        q = a.q(a.arm.q_neutral, q_hand)
        d = robots.pair_distances(hand, robots.forward_kinematics(hand, hand.data(), q), pairs)
        assert d.min() > 0.0


def test_self_collision_pairs_exclude_adjacent_and_srdf_pairs():
    a = robots.load("allegro", arm="panda")
    hand = a.hand
    frames = [s.frame for s in hand.collision_shapes]
    checked = {frozenset((frames[i], frames[j])) for i, j in hand.self_collision_pairs}
    assert frozenset(("panda_link6", "panda_link7")) not in checked  # adjacent
    assert frozenset(("panda_link0", "panda_link3")) not in checked  # the SRDF's "Never"
    assert frozenset(("panda_link6", "palm_link")) not in checked  # the palm is bolted to link 7
    assert frozenset(("panda_link5", "link_15.0_tip")) in checked  # arm-hand
    assert frozenset(("palm_link", "link_13.0")) not in checked  # allegro's own exclusion


def test_bad_input():
    with pytest.raises(ValueError, match="known arms: panda"):
        robots.load("allegro", arm="ur5")
    with pytest.raises(ValueError, match="arm="):
        robots.load("allegro", base_pose=np.eye(4))
    with pytest.raises(ValueError, match="base_pose"):
        robots.load("allegro", arm="panda", base_pose=np.ones((4, 4)))
    a = robots.load("allegro", arm="panda")
    with pytest.raises(ValueError, match="q_act must have length 23"):
        a.palm_pose(np.zeros(7))


def test_casadi_palm_matches_numeric(assembly):
    f, rng = assembly.casadi_palm(), np.random.default_rng(4)
    for _ in range(5):
        q = assembly.hand.random_q(rng)
        p, R = (np.asarray(v) for v in f(assembly.base_pose.homogeneous, q))
        T = assembly.palm_pose(q)
        np.testing.assert_allclose(p.ravel(), T[:3, 3], atol=1e-10)
        np.testing.assert_allclose(R, T[:3, :3], atol=1e-10)


def test_manipulability_closed_form_and_singularity():
    """Yoshikawa's measure equals the product of the Jacobian's singular values, and vanishes at
    q = 0 (joints 1, 3 and 5 coaxial: three identical Jacobian columns)."""
    a = robots.load("allegro", arm="panda")
    q = a.q(a.arm.q_neutral, a.tool.q_open)
    J = a.flange_jacobian(q)
    assert J.shape == (6, 7)
    assert a.manipulability(q) == pytest.approx(np.prod(np.linalg.svd(J, compute_uv=False)), rel=1e-9)
    stretched = a.q(np.zeros(7), a.tool.q_open)
    assert a.manipulability(stretched) < 1e-9


def test_translated_moves_the_flange_only():
    a = robots.load("allegro", arm="panda")
    q = a.q(np.array([0.3, 0.2, -0.2, -2.0, 0.1, 1.9, 0.4]), a.tool.q_open)
    raised = a.translated(q, [0.0, 0.0, 0.1])
    before, after = a.flange_pose(q), a.flange_pose(raised)
    np.testing.assert_allclose(after.translation - before.translation, [0, 0, 0.1], atol=1e-6)
    np.testing.assert_allclose(after.rotation, before.rotation, atol=1e-6)
    np.testing.assert_array_equal(raised[7:], q[7:])
    with pytest.raises(ValueError, match="cannot move"):
        a.translated(q, [3.0, 0.0, 0.0])
