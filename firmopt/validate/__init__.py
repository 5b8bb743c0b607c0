"""MuJoCo validation of grasp records: contact-pad lift and shake, full-hand lift, friction sweeps, pictures.

>>> import firmopt as fo
>>> obj = fo.objects.get("cylinder")
>>> trial = fo.validate.lift(grasp, obj, mu=0.3)        # TrialRecord: outcome, pull_held, ...
>>> trial = fo.validate.shake(grasp, obj, mu=0.3)       # directions_held out of 6
>>> trial = fo.validate.hand_lift(grasp, obj, mu=0.7)   # the real hand executing the grasp's targets
>>> trial = fo.validate.hand_shake(grasp, obj, mu=0.6)  # gravity off, 10 m N along +-x, +-y, +-z
>>> trial = fo.validate.arm_lift(grasp, obj, 0.3, assembly)  # the hand on its arm; the arm lifts
>>> trials = fo.validate.sweep(grasps, obj, mus=(0.2, 0.3, 0.4, 0.7), out="trials.jsonl", workers=2)
>>> picture = fo.validate.render_grasp(grasp, obj, "grasp.png")  # hand, object, contact arrows

The simulator settings that make Coulomb friction faithful live in :mod:`firmopt.validate.physics`;
the OpenGL backend of the pictures is chosen when the first picture is drawn
(:mod:`firmopt.validate.render`), not on import.
"""

from ..grip import Grip, internal_grip
from .arm_lift import arm_lift
from .hand_lift import hand_lift
from .hand_shake import HAND_SHAKE, hand_shake
from .pads import lift, shake
from .physics import DEFAULT_PHYSICS, Physics
from .protocol import STANDARD, STRICT, LiftProtocol, ShakeProtocol, Tolerance
from .records import PhaseResult, TrialRecord
from .render import render_grasp, render_trial
from .scene import SimObject, sim_object
from .sweep import sweep

__all__ = [
    "lift",
    "shake",
    "hand_lift",
    "arm_lift",
    "hand_shake",
    "HAND_SHAKE",
    "sweep",
    "render_trial",
    "render_grasp",
    "Physics",
    "DEFAULT_PHYSICS",
    "LiftProtocol",
    "ShakeProtocol",
    "Tolerance",
    "STANDARD",
    "STRICT",
    "TrialRecord",
    "PhaseResult",
    "Grip",
    "internal_grip",
    "SimObject",
    "sim_object",
]
