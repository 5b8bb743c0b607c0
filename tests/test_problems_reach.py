"""The arm-reachability gate: poses the arm reached by construction, poses beyond its reach,
table contact re-checked on the Panda's own collision meshes, and bad base poses as statuses."""


import numpy as np
import pinocchio as pin
import pytest

from _arm_cases import mesh_lowest_z

import firmopt as fo
import firmopt.robots as robots
from firmopt.grasp import ContactSet, Grasp
from firmopt.problems.reach import REACH_STATUSES, ReachabilityGate, filter_reachable

TABLE = -0.05
#: a reachable, well-conditioned arm configuration (the neutral posture moved on every joint)
Q_ARM = np.array([0.3, 0.2, -0.2, -2.0, 0.1, 1.9, 0.4])


@pytest.fixture(scope="module")
def assembly():
    base = np.eye(4)
    base[:3, 3] = [-0.5, 0.0, TABLE]
    return robots.load("allegro", arm="panda", base_pose=base)


@pytest.fixture(scope="module")
def obj():
    return fo.objects.get("cylinder")


@pytest.fixture(scope="module")
def gate(assembly, obj):
    return ReachabilityGate(assembly, obj, table_height=TABLE)


def test_a_pose_from_a_known_arm_configuration_is_reachable(assembly, gate):
    q = assembly.q(Q_ARM, assembly.tool.q_open)
    assert assembly.manipulability(q) > gate.min_manipulability and mesh_lowest_z(assembly, q) > TABLE
    target = assembly.palm_pose(q)
    result = gate(target, assembly.tool.q_open)
    assert result.status == "reachable", result.reason
    reached = assembly.palm_pose(assembly.q(result.q_arm, assembly.tool.q_open))
    np.testing.assert_allclose(reached, target, atol=1e-4)
    assert np.all(result.q_arm >= assembly.hand.lower[:7] - 1e-9) and np.all(result.q_arm <= assembly.hand.upper[:7] + 1e-9)


def test_a_pose_behind_the_arms_reach_is_rejected(assembly, gate):
    target = np.eye(4)
    target[:3, 3] = assembly.base_pose.translation + [-1.2, 0.0, 0.4]  # 1.2 m behind the base
    result = gate(target, assembly.tool.q_open)
    assert result.status == "unreachable" and "reach" in result.reason
    # within the reach bound but inside the arm's own base: Ipopt runs and the gate still says no
    inside = np.eye(4)
    inside[:3, 3] = assembly.base_pose.translation + [0.0, 0.0, 0.1]
    result = gate(inside, assembly.tool.q_open)
    assert result.status in ("unreachable", "collision") and result.starts == gate.n_starts


def test_accepted_configurations_clear_the_table_on_the_meshes(assembly, obj):
    """Palm poses of random arm configurations (a quarter of them with links under the table): every
    accepted one keeps the Panda's collision meshes above the table plane and its proxies clear of
    it by Coal."""
    import coal

    table = TABLE
    gate = ReachabilityGate(assembly, None, table_height=table, n_starts=2)
    rng = np.random.default_rng(5)
    accepted = 0
    for k in range(16):
        q = assembly.q(rng.uniform(assembly.hand.lower[:7], assembly.hand.upper[:7]), assembly.tool.q_open)
        result = gate(assembly.palm_pose(q), assembly.tool.q_open, seed=k)
        assert result.status in REACH_STATUSES
        if not result.reachable:
            continue
        accepted += 1
        q_ok = assembly.q(result.q_arm, assembly.tool.q_open)
        assert mesh_lowest_z(assembly, q_ok) > table
        P = robots.forward_kinematics(assembly.hand, assembly.hand.data(), q_ok, palm_pose=assembly.base_pose)
        plane = coal.Halfspace(np.array([0.0, 0.0, 1.0]), table)
        for i, s in enumerate(assembly.hand.collision_shapes[:len(assembly.arm.shapes)]):
            if s.frame == "panda_link0":
                continue
            T = coal.Transform3s(P.shape_rotations[i], P.shape_positions[i])
            d = coal.distance(s.geometry, T, plane, coal.Transform3s(), coal.DistanceRequest(), coal.DistanceResult())
            assert d > 0.0
    assert accepted >= 1


def test_table_inside_the_arm_base_is_a_status(assembly, obj):
    low = assembly.with_base(pin.SE3(np.eye(3), np.array([-0.5, 0.0, TABLE - 0.1])))
    gate = ReachabilityGate(low, obj, table_height=TABLE)
    q = low.q(Q_ARM, low.tool.q_open)
    result = gate(low.palm_pose(q), low.tool.q_open)
    assert result.status == "collision" and "inside the arm base" in result.reason and result.starts == 0


def test_filter_keeps_the_reachable_grasps(assembly, gate):
    q = assembly.q(Q_ARM, assembly.tool.q_open)
    contacts = ContactSet(np.zeros((3, 3)) + np.eye(3) * 0.03, -np.eye(3) * 1.0)
    near = Grasp(contacts, hand="allegro", q=assembly.tool.q_open, palm_pose=assembly.palm_pose(q))
    far_pose = np.eye(4)
    far_pose[:3, 3] = [2.0, 0.0, 0.0]
    far = Grasp(contacts, hand="allegro", q=assembly.tool.q_open, palm_pose=far_pose)
    kept, results = filter_reachable(gate, [near, far])
    assert [r.status for r in results] == ["reachable", "unreachable"]
    assert len(kept) == 1 and kept[0].meta["reach"]["status"] == "reachable"
    assert len(kept[0].meta["reach"]["q_arm"]) == 7


def test_bad_input(assembly):
    with pytest.raises(TypeError, match="Assembly"):
        ReachabilityGate(robots.load("allegro"))
    with pytest.raises(ValueError, match="n_starts"):
        ReachabilityGate(assembly, n_starts=0)
    gate = ReachabilityGate(assembly)
    with pytest.raises(ValueError, match="q_hand"):
        gate(np.eye(4), np.zeros(3))
    with pytest.raises(ValueError, match="palm_pose"):
        gate(np.eye(3), assembly.tool.q_open)
