"""Full-hand lift with the Allegro model (a demo, not a friction-exact test: see firmopt/ARCHITECTURE.md, Decisions)."""

from __future__ import annotations

import numpy as np
import pytest

import firmopt.validate as fv
from _validate_cases import ALLEGRO_FINGERS, BALL, allegro_pinch
from firmopt.grasp import Grasp

FAST = fv.LiftProtocol(pull_multiples=(1.0,), pull_hold=0.5, raise_time=0.6, dwell=0.1)


@pytest.fixture(scope="module")
def pinch():
    hand, grasp, gaps = allegro_pinch()
    assert np.all(np.abs(gaps[list(ALLEGRO_FINGERS)]) < 1e-4)  # the fixture really touches the ball
    assert gaps[2] > 0.02  # the ring finger stays clear
    return hand, grasp


def test_allegro_lifts_the_ball_at_high_friction_and_reports_the_touching_fingers(pinch):
    hand, grasp = pinch
    r = fv.hand_lift(grasp, BALL, 1.0, hand=hand, protocol=FAST)
    assert r.protocol == "hand_lift" and r.outcome == "held" and r.success, r.summary()
    assert r.pull_held == 1.0
    grip = r.contacts["grip"]
    assert set(grip["touching"]) == {"index", "middle", "thumb"}
    assert grip["normal_force"][2] == 0.0 and min(grip["normal_force"][k] for k in ALLEGRO_FINGERS) > 0.1
    assert r.settings["hand"] == "allegro" and len(r.settings["q_target"]) == 16
    assert r.phases[0].min_pads == 3


def test_allegro_drops_the_ball_at_very_low_friction(pinch):
    hand, grasp = pinch
    r = fv.hand_lift(grasp, BALL, 0.05, hand=hand, protocol=FAST)
    assert r.outcome == "dropped" and not r.success and r.pull_held is None


def test_hand_is_loaded_from_the_record(pinch):
    _, grasp = pinch
    r = fv.hand_lift(grasp, BALL, 1.0, protocol=fv.LiftProtocol(pull_multiples=(), raise_time=0.4, dwell=0.0))
    assert r.outcome == "held"


def test_hand_lift_bad_input(pinch):
    hand, grasp = pinch
    no_q = Grasp(grasp.contacts, hand="allegro", palm_pose=grasp.palm_pose)
    assert "needs the grasp's joint angles q and palm_pose" in fv.hand_lift(no_q, BALL, 0.5).reason
    no_hand = Grasp(grasp.contacts, q=grasp.q, palm_pose=grasp.palm_pose)
    assert fv.hand_lift(no_hand, BALL, 0.5).outcome == "invalid"
    short_q = Grasp(grasp.contacts, hand="allegro", q=grasp.q[:6], palm_pose=grasp.palm_pose)
    assert "16 actuated joints" in fv.hand_lift(short_q, BALL, 0.5, hand=hand).reason
    with pytest.raises(ValueError, match="mu must be"):
        fv.hand_lift(grasp, BALL, 0.0, hand=hand)
    with pytest.raises(ValueError, match="close_margin"):
        fv.hand_lift(grasp, BALL, 0.5, hand=hand, close_margin=-0.1)
    with pytest.raises(ValueError, match="unknown hand"):
        fv.hand_lift(Grasp(grasp.contacts, hand="robotiq", q=grasp.q, palm_pose=grasp.palm_pose), BALL, 0.5)
