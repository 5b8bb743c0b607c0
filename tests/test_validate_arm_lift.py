"""MuJoCo execution with the arm: the arm holds the grasp configuration, the hand closes, the arm's
joint trajectory raises the object (measured in the world, not only relative to the palm)."""

import numpy as np
import pytest

import firmopt as fo
import firmopt.robots as robots
from firmopt.problems import GraspSynthesis
from firmopt.validate.arm_lift import arm_lift
from firmopt.validate.protocol import LiftProtocol
from firmopt.validate.records import OUTCOMES, TrialRecord


@pytest.fixture(scope="module")
def setup():
    obj = fo.objects.get("cylinder")
    table = -float(obj.extents[2]) / 2
    base = np.eye(4)
    base[:3, 3] = [-0.5, 0.0, table]
    assembly = robots.load("allegro", arm="panda", base_pose=base)
    result = GraspSynthesis(assembly, obj, table_height=table).solve(seed=0)
    assert result.success, result.message
    return assembly, obj, table, result.grasp


def test_the_arm_raises_the_object(setup):
    assembly, obj, table, grasp = setup
    heights = []

    def observer(phase, model, data):
        if phase == "raise":
            heights.append(float(data.body("object").xpos[2]))

    protocol = LiftProtocol(pull_multiples=())
    record = arm_lift(grasp, obj, 0.7, assembly, table_height=table, protocol=protocol, observer=observer)
    assert record.outcome == "held", record.reason
    assert record.protocol == "arm_lift" and [p.name for p in record.phases] == ["raise"]
    assert heights[-1] == pytest.approx(protocol.raise_height, abs=0.01)  # the object left the table with the hand
    q_arm, q_raise = np.array(record.settings["q_arm"]), np.array(record.settings["q_raise"])
    np.testing.assert_allclose(q_arm, grasp.meta["arm"]["q_arm"], atol=1e-9)
    rise = assembly.flange_pose(assembly.q(q_raise, grasp.q)).translation - \
        assembly.flange_pose(assembly.q(q_arm, grasp.q)).translation
    np.testing.assert_allclose(rise, [0.0, 0.0, protocol.raise_height], atol=1e-4)


@pytest.mark.parametrize("mu", [0.7, 0.3])
def test_records_at_both_frictions(setup, mu):
    assembly, obj, table, grasp = setup
    record = arm_lift(grasp, obj, mu, assembly, table_height=table)
    assert record.outcome in OUTCOMES and record.outcome != "invalid"
    assert record.mu == mu
    assert TrialRecord.from_dict(record.to_dict()) == record


def test_invalid_inputs_are_records(setup):
    import dataclasses

    assembly, obj, table, grasp = setup
    bare = dataclasses.replace(grasp, meta={})
    record = arm_lift(bare, obj, 0.7, assembly)
    assert record.outcome == "invalid" and "q_arm" in record.reason
    with pytest.raises(ValueError, match="mu"):
        arm_lift(grasp, obj, -1.0, assembly)
