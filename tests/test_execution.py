"""Execution targets: tau = J^T f* in closed form, executed in MuJoCo; effort limits; the record schema.

The planar pinch: two one-joint fingers (revolute about y, pivots at x = -+a, links of length L
along +z, fingertip spheres of radius r) squeeze a ball of radius R = a - r centred between the
fingertips. A contact force F along the pinch line needs ``tau = +-L F`` (the lever is the link,
the force is perpendicular to it), so the squeeze target is ``q -+ L F / kp``.
"""

from __future__ import annotations

import dataclasses
import json
import warnings
from pathlib import Path

import numpy as np
import pytest

import firmopt.robots as robots
import firmopt.validate as fv
from firmopt.grasp import Grasp, load_grasps, save_grasps
from firmopt.objects import Sphere
from firmopt.robots.actuation import DEFAULT_EFFORT, MissingEffortWarning
from firmopt.targets import GRAVITY, GRIP_BUDGET, MIN_GRIP, ExecutionTargets
from firmopt.wrench import ContactSet

L, A, TIP_R = 0.1, 0.05, 0.01
BALL_R = A - TIP_R
MASS = 0.1
BALL = Sphere(BALL_R, mass=MASS)

URDF = """<robot name="pinch">
  <link name="palm"><inertial><mass value="0.2"/><inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial></link>
  {fingers}
</robot>"""
FINGER = """
  <joint name="{side}_joint" type="revolute"><parent link="palm"/><child link="{side}_link"/>
    <origin xyz="{x} 0 0"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="{effort}" velocity="5"/></joint>
  <link name="{side}_link"><inertial><origin xyz="0 0 0.05"/><mass value="0.02"/>
    <inertia ixx="2e-5" iyy="2e-5" izz="1e-6" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="{side}_tip_joint" type="fixed"><parent link="{side}_link"/><child link="{side}_tip"/>
    <origin xyz="0 0 {L}"/></joint>
  <link name="{side}_tip"/>"""


def pinch_hand(tmp_path, effort: str = "5") -> robots.Hand:
    fingers = "".join(FINGER.format(side=s, x=x, effort=effort, L=L) for s, x in (("left", -A), ("right", A)))
    path = tmp_path / "pinch.urdf"
    path.write_text(URDF.format(fingers=fingers))
    return robots.from_urdf(path, fingertips=[robots.Fingertip("left", "left_tip", radius=TIP_R),
                                              robots.Fingertip("right", "right_tip", radius=TIP_R)],
                            palm_frame=np.eye(4), collision_shapes=[], q_open=[-0.3, 0.3], q_closed=[0.3, -0.3])


def pinch_grasp() -> Grasp:
    """Fingers straight up (q = 0), the root L below the ball's centre: the tips touch the ball's -+x poles."""
    palm = np.eye(4)
    palm[2, 3] = -L
    contacts = ContactSet([[-BALL_R, 0, 0], [BALL_R, 0, 0]], [[1, 0, 0], [-1, 0, 0]])
    return Grasp(contacts, hand="pinch", q=[0.0, 0.0], palm_pose=palm, contact_names=("left", "right"))


@pytest.fixture(scope="module")
def hand(tmp_path_factory):
    return pinch_hand(tmp_path_factory.mktemp("pinch"))


def test_pinch_torques_and_targets_have_their_closed_form(hand):
    weight = MASS * GRAVITY
    t = robots.execution_targets(hand, pinch_grasp(), weight)
    F = GRIP_BUDGET * weight / 2  # balanced shares: half the squeeze each
    assert t.grip == pytest.approx(GRIP_BUDGET) and t.within_limits and t.grip_status == "balanced"
    np.testing.assert_allclose(t.forces, [[F, 0, 0], [-F, 0, 0]], atol=1e-9)
    np.testing.assert_allclose(t.tau, [L * F, -L * F], rtol=1e-9)
    kp = robots.actuation_of(hand).kp
    np.testing.assert_allclose(t.squeeze_qpos, [L * F / kp[0], -L * F / kp[1]], rtol=1e-9)
    np.testing.assert_allclose(t.pregrasp_qpos, [-0.2, 0.2], rtol=1e-9)  # opened back by PREGRASP at the larger


def test_the_pinch_executed_in_mujoco_presses_with_the_commanded_forces(hand):
    grasp = pinch_grasp()
    r = fv.hand_lift(grasp, BALL, 1.0, hand=hand, protocol=fv.LiftProtocol(pull_multiples=()))
    F = GRIP_BUDGET * MASS * GRAVITY / 2
    assert r.contacts["commanded"][:2] == pytest.approx([F, F])
    measured = np.array(r.contacts["grip"]["normal_force"][:2])
    np.testing.assert_allclose(measured, F, rtol=0.10)
    assert r.outcome == "held", r.summary()
    old = fv.hand_lift(grasp, BALL, 1.0, hand=hand, closing="preshape", protocol=fv.LiftProtocol(pull_multiples=()))
    assert old.settings["closing"] == "preshape" and "q_squeeze" not in old.settings


def test_hand_shake_holds_the_pinch_with_friction_and_loses_it_without(hand):
    grasp = pinch_grasp()
    held = fv.hand_shake(grasp, BALL, 1.0, hand=hand)
    assert held.protocol == "hand_shake" and held.outcome == "held" and held.directions_held == 6, held.summary()
    # 10 m N across the pinch line against at most 0.05 * 2 F of friction: those directions slip
    slipped = fv.hand_shake(grasp, BALL, 0.05, hand=hand)
    assert slipped.directions_held <= 2 and not slipped.success


def test_the_squeeze_is_cut_to_the_effort_limits_and_refused_below_the_weight(tmp_path):
    weight = MASS * GRAVITY
    F_min = MIN_GRIP * weight / 2
    between = pinch_hand(tmp_path, effort=f"{1.5 * L * F_min:.6f}")  # allows 1.5 x the least squeeze
    t = robots.execution_targets(between, pinch_grasp(), weight)
    assert t.within_limits and t.grip == pytest.approx(1.5 * MIN_GRIP, rel=1e-5)
    np.testing.assert_allclose(np.abs(t.tau), t.effort, rtol=1e-5)
    weak = pinch_hand(tmp_path, effort=f"{0.5 * L * F_min:.6f}")
    t = robots.execution_targets(weak, pinch_grasp(), weight)
    assert not t.within_limits and t.grip == pytest.approx(MIN_GRIP)
    np.testing.assert_allclose(t.torque_ratio, 2.0, rtol=1e-5)


def test_a_description_without_effort_limits_warns_and_uses_the_default(tmp_path):
    hand = pinch_hand(tmp_path, effort="0")
    with pytest.warns(MissingEffortWarning, match="left_joint, right_joint"):
        act = robots.actuation_of(hand)
    np.testing.assert_array_equal(act.effort, DEFAULT_EFFORT)
    assert act.defaulted == ("left_joint", "right_joint")


def test_every_builtin_hand_has_positive_limits_and_gains_without_warning():
    with warnings.catch_warnings():
        warnings.simplefilter("error", MissingEffortWarning)
        for name in robots.available_hands():
            act = robots.load(name).actuation
            assert act is not None and not act.defaulted
            assert np.all(act.effort > 0) and np.all(act.effort < 10) and np.all(act.kp > 0)
    assert np.all(robots.load("allegro").actuation.effort == 0.7)  # not the URDF's placeholder 15 N m


def test_contact_jacobians_match_finite_differences_through_the_couplings():
    """An independent check: points fixed on the Shadow's fingertips moved by finite joint steps
    (the little and ring fingers' J0 follow J1 through the coupling)."""
    hand = robots.load("shadow")
    q = hand.random_q(np.random.default_rng(1))
    T = np.eye(4)
    T[:3, 3] = [0.01, -0.02, 0.03]
    P = robots.forward_kinematics(hand, hand.data(), q, palm_pose=T)
    points = P.tips + 0.8 * P.tip_rotations[:, :, 0] * np.array([t.radius for t in hand.fingertips])[:, None]
    local = np.einsum("nji,nj->ni", P.tip_rotations, points - P.tips)
    J = robots.contact_jacobians(hand, hand.data(), q, T, points)
    h = 1e-6
    for k in range(hand.n_act):
        dq = np.zeros(hand.n_act)
        dq[k] = h
        P2 = robots.forward_kinematics(hand, hand.data(), q + dq, palm_pose=T, check_limits=False)
        moved = P2.tips + np.einsum("nij,nj->ni", P2.tip_rotations, local)
        np.testing.assert_allclose(J[:, :, k], (moved - points) / h, atol=1e-5)


def test_targets_round_trip_and_old_records_load(tmp_path, hand):
    grasp = pinch_grasp()
    with_t = dataclasses.replace(grasp, targets=robots.execution_targets(hand, grasp, MASS * GRAVITY))
    for suffix in (".jsonl", ".npz", ".json"):
        (back,) = load_grasps(save_grasps(tmp_path / f"g{suffix}", [with_t]))
        assert back == with_t
        np.testing.assert_array_equal(back.targets.squeeze_qpos, with_t.targets.squeeze_qpos)
    old = {k: v for k, v in grasp.to_dict().items() if k != "targets"}
    old["schema"] = "firmopt.grasp/1"
    (tmp_path / "old.jsonl").write_text(json.dumps(old) + "\n")
    (back,) = load_grasps(tmp_path / "old.jsonl")
    assert back.targets is None and back.q is not None
    # executing an old record computes its targets from q, the palm pose and the object's weight
    r = fv.hand_lift(back, BALL, 1.0, hand=hand, protocol=fv.LiftProtocol(pull_multiples=()))
    np.testing.assert_allclose(r.settings["q_squeeze"], with_t.targets.squeeze_qpos)


def test_bad_input_names_what_is_missing(hand):
    grasp = pinch_grasp()
    no_pose = dataclasses.replace(grasp, palm_pose=None)
    with pytest.raises(ValueError, match="no palm_pose"):
        robots.execution_targets(hand, no_pose, 1.0)
    r = fv.hand_lift(dataclasses.replace(grasp, q=None), BALL, 1.0, hand=hand)
    assert r.outcome == "invalid" and "has no q" in r.reason
    r = fv.hand_shake(no_pose, BALL, 1.0, hand=hand)
    assert r.outcome == "invalid" and "no palm_pose" in r.reason
    with pytest.raises(ValueError, match="weight"):
        robots.execution_targets(hand, grasp, 0.0)
    with pytest.raises(ValueError, match="closing"):
        fv.hand_lift(grasp, BALL, 1.0, hand=hand, closing="squeeze")
    with pytest.raises(ValueError, match="not fingertips"):
        robots.execution_targets(hand, dataclasses.replace(grasp, contact_names=("left", "thumb")), 1.0)
    with pytest.raises(ValueError, match="grasp_qpos"):
        ExecutionTargets.from_dict({"tau": [0.0]})


def test_dexgraspbench_export_writes_the_three_stages_root_pose_first(tmp_path, hand):
    from firmopt.cli import main
    from firmopt.datasets.export import dexgraspbench_entry

    grasp = pinch_grasp()
    entry = dexgraspbench_entry(grasp, hand, BALL)
    t = robots.execution_targets(hand, grasp, MASS * GRAVITY)
    for stage, q in (("pregrasp_qpos", t.pregrasp_qpos), ("grasp_qpos", t.grasp_qpos), ("squeeze_qpos", t.squeeze_qpos)):
        np.testing.assert_allclose(entry[stage][:7], [0, 0, -L, 1, 0, 0, 0], atol=1e-12)  # root pose, quaternion w x y z
        np.testing.assert_allclose(entry[stage][7:], hand.q_full(q))
    # the CLI: a pool of the allegro fixture record without a palm pose is refused, naming it
    pool = tmp_path / "pool.jsonl"
    save_grasps(pool, [dataclasses.replace(grasp, hand="allegro", q=np.zeros(16), palm_pose=None, object="sphere")])
    assert main(["export", str(pool), "--out", str(tmp_path / "out")]) == 2
    assert not (tmp_path / "out").exists()


def test_the_export_cli_replays_an_allegro_record(tmp_path):
    from _validate_cases import BALL as ALLEGRO_BALL
    from _validate_cases import allegro_pinch

    from firmopt.cli import main

    allegro, grasp, _ = allegro_pinch()
    pool = tmp_path / "pool.jsonl"
    save_grasps(pool, [dataclasses.replace(grasp, object=ALLEGRO_BALL.id)])
    assert main(["export", str(pool), "--format", "dexgraspbench", "--out", str(tmp_path / "out")]) == 0
    (path,) = sorted((tmp_path / "out" / "allegro").rglob("*.npy"))
    entry = np.load(path, allow_pickle=True).item()
    assert entry["squeeze_qpos"].shape == (7 + allegro.model.nq,) and list(entry["joint_names"]) == list(allegro.joint_names)
    t = robots.execution_targets(allegro, grasp, ALLEGRO_BALL.mass * GRAVITY)
    np.testing.assert_allclose(entry["firmopt_tau"], t.tau)
    # obj_path names the object's mesh, written once, in the object frame: the contacts lie on it
    import trimesh

    assert entry["firmopt_object_id"] == ALLEGRO_BALL.id and not Path(entry["obj_path"]).is_absolute()
    mesh = trimesh.load(tmp_path / "out" / entry["obj_path"], force="mesh")
    np.testing.assert_allclose(mesh.bounds, [[-ALLEGRO_BALL.radius] * 3, [ALLEGRO_BALL.radius] * 3], atol=1e-3)
    _, gap, _ = trimesh.proximity.closest_point(mesh, grasp.contacts.points)
    assert np.all(gap < 1e-3)


def test_validate_cli_runs_hand_shake(tmp_path):
    from _validate_cases import BALL as ALLEGRO_BALL
    from _validate_cases import allegro_pinch

    from firmopt.cli import main

    _, grasp, _ = allegro_pinch()
    pool = tmp_path / "pool.jsonl"
    save_grasps(pool, [dataclasses.replace(grasp, object=ALLEGRO_BALL.id)])
    out = tmp_path / "val"
    assert main(["validate", str(pool), "--protocol", "hand_shake", "--mus", "1.0", "--out", str(out), "--quiet"]) == 0
    (trial,) = [json.loads(line) for line in (out / "trials.jsonl").read_text().splitlines()]
    assert trial["protocol"] == "hand_shake" and trial["settings"]["closing"] == "targets"
    assert trial["directions_held"] is not None and "mean_directions_held" in (out / "summary.md").read_text()


def test_the_mujoco_export_servos_have_the_hands_gains_and_effort_limits():
    for name in ("allegro", "shadow"):
        hand = robots.load(name)
        model = robots.to_mjspec(hand, base="fixed").compile()
        act = hand.actuation
        np.testing.assert_allclose(model.actuator_gainprm[:, 0], act.kp)
        np.testing.assert_allclose(model.actuator_forcerange, np.column_stack([-act.effort, act.effort]))
        assert np.all(model.actuator_forcelimited == 1)
