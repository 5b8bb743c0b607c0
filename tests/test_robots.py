"""Loader, Hand model, numeric kinematics and bad input (firmopt.robots)."""

import numpy as np
import pinocchio as pin
import pytest

import firmopt.robots as robots
from firmopt.robots import Fingertip, fingertip_jacobians, forward_kinematics

HANDS = robots.available_hands()


@pytest.fixture(scope="module", params=HANDS)
def hand(request):
    return robots.load(request.param)


def test_available_hands():
    assert HANDS == ("allegro", "leap", "realhand_l6", "shadow")


def test_unknown_hand_lists_the_names():
    with pytest.raises(ValueError, match="available hands: allegro, leap, realhand_l6, shadow"):
        robots.load("allegro_left")


EXPECTED = {  # name: (n_act, n_joints, fingertips)
    "allegro": (16, 16, ("index", "middle", "ring", "thumb")),
    "leap": (16, 16, ("index", "middle", "ring", "thumb")),
    "realhand_l6": (6, 11, ("index", "middle", "ring", "little", "thumb")),
    "shadow": (20, 24, ("index", "middle", "ring", "little", "thumb")),
}


def test_sizes_and_names(hand):
    n_act, nq, tips = EXPECTED[hand.name]
    assert hand.n_act == n_act and hand.model.nq == nq == len(hand.joint_names)
    assert hand.fingertip_names == tips
    assert set(hand.actuated_joint_names) <= set(hand.joint_names)
    assert hand.lower.shape == hand.upper.shape == hand.q_open.shape == hand.q_closed.shape == (n_act,)
    assert np.all(hand.lower < hand.upper)
    for q in (hand.q_open, hand.q_closed):
        assert np.all((hand.lower <= q) & (q <= hand.upper))
    assert 0.05 < hand.max_aperture < 0.4


def test_description_arrays_are_read_only(hand):
    with pytest.raises(ValueError, match="read-only"):
        hand.q_open[0] = 1.0
    q = hand.preshape("open")
    q[0] = hand.upper[0]  # preshape() returns a copy
    assert hand.q_open[0] != q[0] or hand.q_open[0] == hand.upper[0]


def test_allegro_actuated_order_is_hardware_order():
    hand = robots.load("allegro")
    assert hand.actuated_joint_names == tuple(f"joint_{k}.0" for k in range(16))
    # Pinocchio orders the thumb after the index finger: q_full must permute accordingly.
    assert hand.joint_names[4] == "joint_12.0"
    q_act = np.arange(16) * 0.01
    q = hand.q_full(q_act)
    for k, name in enumerate(hand.actuated_joint_names):
        assert q[hand.joint_names.index(name)] == q_act[k]


def test_q_full_applies_couplings(hand):
    rng = np.random.default_rng(3)
    q_act = hand.random_q(rng)
    q = hand.q_full(q_act)
    lo, hi = hand.model.lowerPositionLimit, hand.model.upperPositionLimit
    assert np.all((lo - 1e-12 <= q) & (q <= hi + 1e-12)), "coupled joints must stay within their own limits"
    for k, name in enumerate(hand.actuated_joint_names):
        assert q[hand.joint_names.index(name)] == pytest.approx(q_act[k], abs=1e-15)


def test_palm_frame_conventions(hand):
    """z out of the palm towards the closing fingers, x towards the middle finger, thumb on -y."""
    R = hand.palm_frame.rotation
    assert np.allclose(R.T @ R, np.eye(3), atol=1e-12) and np.linalg.det(R) == pytest.approx(1.0)
    data = hand.data()
    tips_open = forward_kinematics(hand, data, hand.q_open).tips  # in the palm frame
    tips_closed = forward_kinematics(hand, data, hand.q_closed).tips
    names = hand.fingertip_names
    middle, thumb = names.index("middle"), names.index("thumb")
    fingers = [k for k, n in enumerate(names) if n != "thumb"]
    assert tips_open[middle, 0] > 0.05, "the middle fingertip lies along +x of the palm frame"
    assert abs(tips_open[middle, 1]) < 0.02
    assert np.all(tips_closed[fingers, 2] > tips_open[fingers, 2] - 1e-3), "closing moves tips out of the palm (+z)"
    assert np.all(tips_closed[fingers, 2] > 0.0)
    assert tips_open[thumb, 1] < 0.0, "right hand: the thumb is on the -y side"
    if "index" in names and "ring" in names:
        assert tips_open[names.index("index"), 1] < tips_open[names.index("ring"), 1]


def test_forward_kinematics_matches_pinocchio_frames(hand):
    """Against Pinocchio's own frame placements (oMf) and an explicit palm pose."""
    rng = np.random.default_rng(0)
    data, ref = hand.data(), hand.data()
    for _ in range(10):
        q_act, palm = hand.random_q(rng), pin.SE3.Random()
        P = forward_kinematics(hand, data, q_act, palm_pose=palm.homogeneous)
        pin.framesForwardKinematics(hand.model, ref, hand.q_full(q_act))
        root = palm * hand.palm_frame.inverse()
        for k, tip in enumerate(hand.fingertips):
            oMf = root * ref.oMf[hand.model.getFrameId(tip.frame)]
            np.testing.assert_allclose(P.tips[k], oMf.act(tip.offset), atol=1e-12)
            np.testing.assert_allclose(P.tip_rotations[k], oMf.rotation, atol=1e-12)
        for k, shape in enumerate(hand.collision_shapes):
            oMs = root * ref.oMf[hand.model.getFrameId(shape.frame)] * shape.placement
            np.testing.assert_allclose(P.shape_positions[k], oMs.translation, atol=1e-12)
            np.testing.assert_allclose(P.shape_rotations[k], oMs.rotation, atol=1e-12)


def test_fingertip_jacobians_match_finite_differences(hand):
    rng = np.random.default_rng(1)
    data, h = hand.data(), 1e-6
    for _ in range(3):
        palm = pin.SE3.Random().homogeneous
        q = np.clip(hand.random_q(rng), hand.lower + 2 * h, hand.upper - 2 * h)
        J = fingertip_jacobians(hand, data, q, palm_pose=palm)
        for k in range(hand.n_act):
            dq = np.zeros(hand.n_act)
            dq[k] = h
            Pp = forward_kinematics(hand, data, q + dq, palm)
            Pm = forward_kinematics(hand, data, q - dq, palm)
            np.testing.assert_allclose(J[:, :3, k], (Pp.tips - Pm.tips) / (2 * h), atol=1e-8)
            P0 = forward_kinematics(hand, data, q, palm)
            dR = (Pp.tip_rotations - Pm.tip_rotations) / (2 * h)  # = [w]x R
            omega = np.einsum("nij,nkj->nik", dR, P0.tip_rotations)
            np.testing.assert_allclose(omega, -np.transpose(omega, (0, 2, 1)), atol=1e-8)
            np.testing.assert_allclose(J[:, 3:, k], omega[:, [2, 0, 1], [1, 2, 0]], atol=1e-8)


def test_closed_form_two_link_finger_with_mimic(tmp_path):
    """A planar 2-link finger whose distal joint mimics the proximal one (ratio 0.5, offset 0.1)."""
    urdf = tmp_path / "finger.urdf"
    urdf.write_text(
        """<robot name="finger">
  <link name="base"/><link name="l1"/><link name="l2"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.05 0 0"/><axis xyz="0 0 1"/><limit lower="-0.5" upper="0.4" effort="1" velocity="1"/>
    <mimic joint="j1" multiplier="0.5" offset="0.1"/></joint>
  <link name="tip"/><joint name="tipj" type="fixed"><parent link="l2"/><child link="tip"/>
    <origin xyz="0.03 0 0"/></joint>
</robot>"""
    )
    hand = robots.from_urdf(
        urdf, fingertips=[{"name": "thumb", "frame": "tip", "offset": [0.01, 0, 0], "radius": 0.005},
                          {"name": "index", "frame": "base", "radius": 0.005}],
        palm_frame=np.eye(4),
    )
    assert hand.actuated_joint_names == ("j1",)
    # j2 = 0.5 j1 + 0.1 in [-0.5, 0.4]  =>  j1 <= 0.6: the actuated range is narrowed
    assert hand.lower[0] == -1.0 and hand.upper[0] == pytest.approx(0.6)
    for a in (-0.7, 0.0, 0.55):
        b = 0.5 * a + 0.1
        tip = forward_kinematics(hand, hand.data(), [a]).tips[0]
        expected = [0.05 * np.cos(a) + 0.04 * np.cos(a + b), 0.05 * np.sin(a) + 0.04 * np.sin(a + b), 0]
        np.testing.assert_allclose(tip, expected, atol=1e-14)
    assert hand.max_aperture == pytest.approx(0.09 - 0.01, abs=1e-3)


@pytest.fixture(scope="module")
def allegro():
    return robots.load("allegro")


@pytest.mark.parametrize("bad", [np.zeros(15), np.zeros((2, 16)), [np.nan] * 16])
def test_bad_q_shape_or_value(allegro, bad):
    with pytest.raises(ValueError, match="q_act"):
        forward_kinematics(allegro, allegro.data(), bad)
    with pytest.raises(ValueError, match="q_act"):
        allegro.q_full(bad)


def test_q_outside_limits(allegro):
    q = allegro.q_open.copy()
    q[13] = allegro.upper[13] + 0.1
    with pytest.raises(ValueError, match=r"q_act\[13\] \(joint_13.0\).*outside its limits"):
        forward_kinematics(allegro, allegro.data(), q)
    forward_kinematics(allegro, allegro.data(), q, check_limits=False)  # explicit opt-out
    assert allegro.clip(q)[13] == allegro.upper[13]


def test_bad_palm_pose(allegro):
    with pytest.raises(ValueError, match="palm_pose"):
        forward_kinematics(allegro, allegro.data(), allegro.q_open, palm_pose=np.eye(3))
    with pytest.raises(ValueError, match="rotation"):
        forward_kinematics(allegro, allegro.data(), allegro.q_open, palm_pose=2 * np.eye(4))


def test_from_urdf_missing_frame_is_named(allegro):
    path = allegro.source
    with pytest.raises(ValueError, match="'link_3.0_tipp' is not in the model"):
        robots.from_urdf(path, fingertips=[Fingertip("index", "link_3.0_tipp")], palm_frame="palm_link")
    with pytest.raises(ValueError, match="palm_frame: frame 'palm'"):
        robots.from_urdf(path, fingertips=[Fingertip("index", "link_3.0_tip")], palm_frame="palm")
    with pytest.raises(ValueError, match="actuated"):
        robots.from_urdf(path, fingertips=[Fingertip("index", "link_3.0_tip")], palm_frame="palm_link",
                       actuated=["joint_0.0"])
    with pytest.raises(ValueError, match="not found"):
        robots.from_urdf("/nonexistent/hand.urdf", fingertips=[], palm_frame=np.eye(4))


def test_from_mjcf_two_link_finger_closed_form(tmp_path):
    """An MJCF planar finger (hinges about z, ranges in rad): every joint actuated, the root frame is
    the palm frame, and the fingertip follows the closed form."""
    mjcf = tmp_path / "finger.xml"
    mjcf.write_text(
        """<mujoco model="finger"><compiler angle="radian"/><worldbody>
  <body name="base">
    <body name="l1"><joint name="j1" type="hinge" axis="0 0 1" range="-1 1"/>
      <body name="l2" pos="0.05 0 0"><joint name="j2" type="hinge" axis="0 0 1" range="-0.5 1.2"/>
        <body name="tip" pos="0.03 0 0"/></body></body></body>
</worldbody></mujoco>"""
    )
    hand = robots.from_mjcf(mjcf, [Fingertip("index", "tip", radius=0.004), Fingertip("thumb", "base", radius=0.004)])
    assert hand.actuated_joint_names == ("j1", "j2") and hand.name == "finger"
    np.testing.assert_array_equal(hand.coupling, np.eye(2))
    np.testing.assert_allclose([hand.lower, hand.upper], [[-1, -0.5], [1, 1.2]])
    np.testing.assert_allclose(hand.palm_frame.homogeneous, np.eye(4))
    for a, b in [(0.0, 0.0), (0.4, -0.3), (-0.9, 1.1)]:
        tip = robots.forward_kinematics_full(hand, hand.data(), [a, b]).tips[0]
        np.testing.assert_allclose(tip, [0.05 * np.cos(a) + 0.03 * np.cos(a + b), 0.05 * np.sin(a) + 0.03 * np.sin(a + b), 0],
                                   atol=1e-12)
    with pytest.raises(ValueError, match="mjcf file not found"):
        robots.from_mjcf(tmp_path / "missing.xml", [Fingertip("index", "tip")])
    with pytest.raises(ValueError, match="'tipp' is not in the model"):
        robots.from_mjcf(mjcf, [Fingertip("index", "tipp")])


def test_from_urdf_user_hand_defaults(allegro):
    """A user's URDF: default actuated order (Pinocchio), URDF primitives, spheres deduplicated."""
    hand = robots.from_urdf(
        allegro.source,
        fingertips=[Fingertip("index", "link_3.0_tip", radius=0.012), Fingertip("thumb", "link_15.0_tip", radius=0.01)],
        palm_frame="palm_link",
    )
    assert hand.actuated_joint_names == hand.joint_names
    tips = [s for s in hand.collision_shapes if s.is_fingertip]
    assert [s.fingertip_index for s in tips] == [0, 1]
    # the URDF's 12 mm sphere on link_3.0_tip is the index contact sphere; the 10 mm thumb sphere is new
    assert tips[0].name == "link_3.0_tip" and tips[1].name == "thumb_tip"
    assert len(hand.collision_shapes) == len(allegro.collision_shapes) + 1
    assert hand.palm_frame == pin.SE3.Identity()


def test_bad_preshape_and_fingertip(allegro):
    with pytest.raises(ValueError, match="q_open: joint_1.0 = 5.0 is outside"):
        robots.from_urdf(allegro.source, fingertips=[Fingertip("index", "link_3.0_tip")],
                       palm_frame="palm_link", q_open={"joint_1.0": 5.0})
    with pytest.raises(ValueError, match="radius"):
        Fingertip("index", "link_3.0_tip", radius=-1.0)
    with pytest.raises(ValueError, match="q_closed: unknown"):
        robots.from_urdf(allegro.source, fingertips=[Fingertip("index", "link_3.0_tip")],
                       palm_frame="palm_link", q_closed={"joint_99": 0.0})


def test_full_configurations_by_name():
    """q_full_from_names + forward_kinematics_full (coupled joints set independently)."""
    hand = robots.load("shadow")
    rng = np.random.default_rng(12)
    q_act = hand.random_q(rng)
    q = hand.q_full(q_act)
    values = {"robot0:" + n: v for n, v in zip(hand.joint_names, q)}
    np.testing.assert_array_equal(hand.q_full_from_names(values, prefix="robot0:"), q)
    P, Pf = (forward_kinematics(hand, hand.data(), q_act),
             robots.forward_kinematics_full(hand, hand.data(), hand.q_full_from_names(values, "robot0:")))
    np.testing.assert_allclose(Pf.tips, P.tips, atol=1e-15)
    # an independent distal joint moves only that fingertip
    q2 = q.copy()
    q2[hand.joint_names.index("FFJ0")] += 0.1
    P2 = robots.forward_kinematics_full(hand, hand.data(), q2)
    moved = np.linalg.norm(P2.tips - P.tips, axis=1) > 1e-6
    assert moved.tolist() == [True, False, False, False, False]
    del values["robot0:WRJ1"]
    with pytest.raises(ValueError, match="'robot0:WRJ1' of hand 'shadow' is missing"):
        hand.q_full_from_names(values, prefix="robot0:")
    assert hand.q_full_from_names(values, prefix="robot0:", default=0.0)[hand.joint_names.index("WRJ1")] == 0.0
    values["robot0:THJ1"] = 0.6
    with pytest.raises(ValueError, match="THJ1 = 0.6 is outside"):
        hand.q_full_from_names(values, prefix="robot0:", default=0.0)
    hand.q_full_from_names(values, prefix="robot0:", default=0.0, check_limits=False)
    with pytest.raises(ValueError, match="q_full must be 24"):
        robots.forward_kinematics_full(hand, hand.data(), q[:-1])


def test_unsupported_joint_and_mesh_collisions(tmp_path):
    urdf = tmp_path / "spin.urdf"
    urdf.write_text(
        """<robot name="spin">
  <link name="base"><collision><geometry><mesh filename="base.stl"/></geometry></collision></link>
  <link name="l1"/>
  <joint name="wheel" type="continuous"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/></joint>
</robot>"""
    )
    with pytest.warns(UserWarning, match="mesh collision geometry of links base"), \
            pytest.raises(ValueError, match="joint 'wheel' has unsupported type"):
        robots.from_urdf(urdf, fingertips=[Fingertip("index", "l1")], palm_frame=np.eye(4))


def test_package_ships_the_descriptions():
    """Everything the four hands need is package data (no reads outside the package at run time)."""
    from importlib import resources

    root = resources.files("firmopt.robots")
    for name in HANDS:
        assert root.joinpath(name, "hand.toml").is_file()
    for path in ("leap/leap_right.urdf", "realhand_l6/realhand_l6_right.urdf", "shadow/shadow_right.urdf"):
        text = root.joinpath(path).read_text()
        assert "<mesh" not in text and "shared" not in text
    for name in HANDS:
        assert "/shared/" not in robots.load(name).source


def test_hand_pickles_for_worker_processes():
    import pickle

    hand = robots.load("realhand_l6")
    robots.casadi_fk(hand)
    copy = pickle.loads(pickle.dumps(hand))
    q = hand.random_q(np.random.default_rng(0))
    np.testing.assert_array_equal(forward_kinematics(copy, copy.data(), q).tips,
                                  forward_kinematics(hand, hand.data(), q).tips)
    np.testing.assert_array_equal(np.asarray(robots.casadi_fk(copy)(np.eye(4), q)[0]),
                                  np.asarray(robots.casadi_fk(hand)(np.eye(4), q)[0]))
