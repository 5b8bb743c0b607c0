"""A grasp from ``firmopt.problems.GraspSynthesis`` through validation: pad lift, full-hand lift, picture."""

from __future__ import annotations

import json

import numpy as np
import pytest

import firmopt as fo
import firmopt.validate as fv
from firmopt.problems import GraspSynthesis
from firmopt.records import to_jsonable
from firmopt.validate.render import render_grasp

OBJECT = fo.objects.get("cylinder")


@pytest.fixture(scope="module")
def synthesized():
    """Allegro on the cylinder under the adverse prior, seed 0 (about 1-3 s)."""
    prob = GraspSynthesis("allegro", OBJECT, prior=fo.friction.ADVERSE,
                          ipopt_options={"hessian_approximation": "limited-memory"})
    result = prob.solve(seed=0)
    assert result.success, result.message
    assert result.certificate.certified and result.certificate.eps_beta > 0
    return prob, result.grasp


def test_a_certified_synthesized_grasp_lifts_at_the_nominal_friction(synthesized):
    _, grasp = synthesized
    r = fv.lift(grasp, OBJECT, 0.7)
    assert r.outcome == "held" and r.success and r.success_strict, r.summary()
    assert r.contacts["grip"]["pads_in_contact"] == grasp.contacts.n
    assert r.grip["status"] in ("balanced", "friction")


def test_hand_lift_of_a_synthesized_grasp_runs_and_records_its_contacts(synthesized):
    """No outcome is asserted (the full-hand lift is not friction-exact); it must run, be recorded, and
    its hand must start where the synthesis put it: every fingertip the grasp uses touches the
    object in MuJoCo within the synthesis' allowed penetration."""
    prob, grasp = synthesized
    hand = prob.hand
    r = fv.hand_lift(grasp, OBJECT, 0.7, hand=hand)
    assert r.protocol == "hand_lift" and r.outcome in ("held", "dropped", "no_grip"), r.summary()
    start = r.contacts["start"]
    assert len(start["gap"]) == hand.n_tips + 1 and len(start["tip_gap"]) == hand.n_tips
    used = [hand.fingertip_names.index(name) for name in grasp.contact_names]
    tip_gap = np.array(start["tip_gap"])[used]
    assert np.all(tip_gap > -prob.d_pen - 5e-4) and np.all(tip_gap < 5e-4), tip_gap
    assert start["gap"][-1] > 0.0  # the palm clears the object
    grip = r.contacts["grip"]
    assert grip["pads_in_contact"] == len(grip["touching"]) >= 1
    assert set(grip["touching"]) <= {*hand.fingertip_names, "palm"}
    back = fv.TrialRecord.from_dict(json.loads(json.dumps(to_jsonable(r.to_dict()))))
    assert back.contacts == to_jsonable(r.contacts) and back.outcome == r.outcome


def test_a_synthesized_grasp_has_a_picture(synthesized, tmp_path):
    _, grasp = synthesized
    picture = render_grasp(grasp, OBJECT, tmp_path / "grasp.png", width=160, height=120, backend="matplotlib")
    assert picture.path.is_file() and picture.backend == "matplotlib" and picture.note == ""


def test_a_certified_allegro_grasp_carries_targets_and_holds_with_its_squeeze(synthesized):
    """The record's execution targets (tau within the effort limits) lift the object at mu = 0.7,
    and the fingertips press with the commanded normal forces (within 25%: the hand's links and
    compliance share the load)."""
    prob, grasp = synthesized
    t = grasp.targets
    assert t is not None and t.within_limits and np.all(np.abs(t.tau) <= t.effort + 1e-12)
    r = fv.hand_lift(grasp, OBJECT, 0.7, hand=prob.hand)
    assert r.settings["closing"] == "targets" and r.outcome == "held" and r.success, r.summary()
    np.testing.assert_allclose(r.settings["q_squeeze"], t.squeeze_qpos)
    commanded = np.array(r.contacts["commanded"][:-1])
    measured = np.array(r.contacts["grip"]["normal_force"][:-1])
    np.testing.assert_allclose(measured, commanded, rtol=0.25)


def test_synthesis_refuses_grasps_the_actuators_cannot_squeeze():
    """With effort limits far below what holding the object needs, every attempt fails the
    effort check; without the check the grasp is accepted and its targets say it is over the limits."""
    import dataclasses

    hand = fo.robots.load("allegro")
    act = hand.actuation
    weak = dataclasses.replace(hand, actuation=fo.robots.Actuation(act.effort * 1e-3, act.kp, act.kv))
    prob = GraspSynthesis(weak, fo.objects.get("sphere"), prior=fo.friction.ADVERSE)
    result = prob.solve(seed=0, max_attempts=2)
    assert result.status == "infeasible" and "joint torque over the effort limit" in result.message
    assert all(any(f.startswith("joint torque over") for f in a.failed_checks) for a in result.log
               if not any(f.startswith(("fingertip", "hand-object", "self-collision")) for f in a.failed_checks))
    lax = GraspSynthesis(weak, fo.objects.get("sphere"), prior=fo.friction.ADVERSE, effort_check=False)
    accepted = lax.solve(seed=0, max_attempts=2)
    assert accepted.success and not accepted.grasp.targets.within_limits
