"""Synthesis with the Panda in the loop: the palm pose follows the arm's kinematics, the arm stays
off the table (its own collision meshes, re-checked here), the gate accepts every grasp, and an
object out of reach is a status."""


import numpy as np
import pytest

from _arm_cases import mesh_lowest_z

import firmopt as fo
import firmopt.robots as robots
from firmopt.problems import GraspSynthesis
from firmopt.problems.arm_synthesis import ArmGraspSynthesis
from firmopt.problems.reach import ReachabilityGate

SEEDS = range(4)


@pytest.fixture(scope="module")
def obj():
    return fo.objects.get("cylinder")


@pytest.fixture(scope="module")
def table(obj):
    return -float(obj.extents[2]) / 2


@pytest.fixture(scope="module")
def assembly(table):
    base = np.eye(4)
    base[:3, 3] = [-0.5, 0.1, table]
    return robots.load("allegro", arm="panda", base_pose=base)


@pytest.fixture(scope="module")
def results(assembly, obj, table):
    problem = GraspSynthesis(assembly, obj, table_height=table)
    assert isinstance(problem, ArmGraspSynthesis)
    return problem, [problem.solve(seed=s) for s in SEEDS]


def test_most_seeds_are_accepted(results):
    _, runs = results
    assert sum(r.success for r in runs) >= len(SEEDS) - 1, [r.message for r in runs]


def test_palm_pose_is_the_arms_forward_kinematics(results, assembly):
    problem, runs = results
    for r in runs:
        if not r.success:
            continue
        q_arm = np.array(r.grasp.meta["arm"]["q_arm"])
        assert np.all(q_arm >= assembly.hand.lower[:7] - 1e-9) and np.all(q_arm <= assembly.hand.upper[:7] + 1e-9)
        palm = assembly.palm_pose(assembly.q(q_arm, r.grasp.q))
        np.testing.assert_allclose(palm[:3, 3], r.grasp.palm_pose[:3, 3], atol=1e-3)
        angle = np.arccos(np.clip((np.trace(palm[:3, :3].T @ r.grasp.palm_pose[:3, :3]) - 1) / 2, -1, 1))
        assert angle < 1e-2
        np.testing.assert_allclose(r.value(problem.q_arm), q_arm, atol=1e-6)


def test_the_arm_stays_above_the_table_and_is_well_conditioned(results, assembly, table):
    _, runs = results
    for r in runs:
        if r.success:
            q = assembly.q(r.grasp.meta["arm"]["q_arm"], r.grasp.q)
            assert mesh_lowest_z(assembly, q) > table
            assert assembly.manipulability(q) >= 0.01


def test_the_gate_accepts_every_arm_in_the_loop_grasp(results, assembly, obj, table):
    gate = ReachabilityGate(assembly, obj, table_height=table)
    _, runs = results
    for r in runs:
        if r.success:
            assert gate.check(r.grasp).status == "reachable"


def test_an_object_out_of_reach_is_a_status(obj, table):
    base = np.eye(4)
    base[:3, 3] = [-2.5, 0.0, table]
    far = robots.load("allegro", arm="panda", base_pose=base)
    result = GraspSynthesis(far, obj, table_height=table).solve(seed=0)
    assert result.status == "infeasible" and "beyond the arm's reach" in result.message


def test_bad_input(obj):
    with pytest.raises(TypeError, match="Assembly"):
        ArmGraspSynthesis(robots.load("allegro"), obj)
    a = robots.load("allegro", arm="panda")
    with pytest.raises(ValueError, match="arm_clearance"):
        ArmGraspSynthesis(a, obj, arm_clearance=-1.0)


def test_cli_synthesize_with_the_arm(tmp_path, capsys):
    from firmopt.cli import main

    out = tmp_path / "arm.jsonl"
    assert main(["synthesize", "--arm", "panda", "--table", "0.0", "-n", "1", "--out", str(out), "--quiet"]) == 0
    assert "1/1 seeds accepted" in capsys.readouterr().err
    (grasp,) = fo.load_grasps(out)
    arm = grasp.meta["arm"]
    assert arm["arm"] == "panda" and len(arm["q_arm"]) == 7
    base = np.array(arm["base_pose"])
    cylinder = fo.objects.get("cylinder")
    assert base[2, 3] == pytest.approx(-cylinder.extents[2] / 2)  # on the table the object stands on
    a = robots.load("allegro", arm="panda", base_pose=base)
    palm = a.palm_pose(a.q(arm["q_arm"], grasp.q))
    np.testing.assert_allclose(palm[:3, 3], grasp.palm_pose[:3, 3], atol=1e-3)
    assert main(["synthesize", "--arm", "ur5", "--quiet"]) == 1
    assert "known arms: panda" in capsys.readouterr().err
    assert main(["synthesize", "--base", "0", "0", "0", "--quiet"]) == 1
    assert "--arm" in capsys.readouterr().err


def test_pedestal_keeps_the_arm_off_it_and_the_hand_above_it(obj, table):
    """The object on the paper's 150 x 40 mm pedestal: the accepted grasp's arm proxies clear the
    pedestal cylinder and the table (Coal, here), and the hand stays above the pedestal's top."""
    import coal

    floor = table - 0.04
    base = np.eye(4)
    base[:3, 3] = [-0.5, 0.0, floor]
    a = robots.load("allegro", arm="panda", base_pose=base)
    result = GraspSynthesis(a, obj, table_height=floor, pedestal=(0.075, 0.04)).solve(seed=1)
    assert result.success, result.message
    q = a.q(result.grasp.meta["arm"]["q_arm"], result.grasp.q)
    assert mesh_lowest_z(a, q) > floor
    P = robots.forward_kinematics(a.hand, a.hand.data(), q, palm_pose=a.base_pose)
    pedestal = coal.Cylinder(0.075, 0.04)
    at = coal.Transform3s(np.eye(3), np.array([0.0, 0.0, floor + 0.02]))
    for k, s in enumerate(a.hand.collision_shapes):
        T = coal.Transform3s(P.shape_rotations[k], P.shape_positions[k])
        if k < len(a.arm.shapes) and s.frame != "panda_link0":
            assert coal.distance(s.geometry, T, pedestal, at, coal.DistanceRequest(), coal.DistanceResult()) > 0
        if k >= len(a.arm.shapes):
            assert s.shape.lowest_z(P.shape_positions[k], P.shape_rotations[k]) > table - 1e-4
    with pytest.raises(ValueError, match="pedestal"):
        ReachabilityGate(a, obj, pedestal=(0.075, 0.04))  # no table under it


@pytest.mark.parametrize("name", ["leap", "realhand_l6", "shadow"])
def test_every_hand_synthesizes_on_the_arm(name, obj, table):
    base = np.eye(4)
    base[:3, 3] = [-0.7 if name == "shadow" else -0.5, 0.0, table]  # the Shadow's forearm is 0.34 m long
    a = robots.load(name, arm="panda", base_pose=base)
    result = GraspSynthesis(a, obj, table_height=table).solve(seed=0)
    assert result.success, result.message
    palm = a.palm_pose(a.q(result.grasp.meta["arm"]["q_arm"], result.grasp.q))
    np.testing.assert_allclose(palm[:3, 3], result.grasp.palm_pose[:3, 3], atol=1e-3)
