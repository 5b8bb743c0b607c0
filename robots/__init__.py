"""Hand models (Pinocchio + Coal + CasADi + MuJoCo), laid out like Pinocchio.

>>> import firmopt.robots as robots
>>> hand = robots.load("allegro")            # or "leap", "realhand_l6", "shadow"
>>> P = robots.forward_kinematics(hand, hand.data(), hand.q_open)
>>> fk = robots.casadi_fk(hand)              # casadi.Function (T_palm, q_act) -> tips, tip_R, shape_p, shape_R

- model data: :class:`Hand` (with its :class:`AttachmentTable`), :class:`Fingertip`,
  :class:`CollisionShape` (:mod:`.model`); the joints/frames kernel (:mod:`.frames`);
- kinematics as free functions over a hand and a scratch ``hand.data()`` (:mod:`.kinematics`);
- builders: :func:`from_urdf`, :func:`from_mjcf`, the ``hand.toml`` reader behind :func:`load`,
  all through the validating assembler (:mod:`.assemble`);
- exporters that only read the model: :func:`casadi_fk` (:mod:`.symbolic`), :func:`to_mjspec`
  and :func:`mj_names` (:mod:`.mjcf`);
- arms and assemblies: :func:`load` ``(hand, arm="panda", base_pose=T)`` returns an
  :class:`Assembly` (the hand on the arm's flange as one :class:`Hand`, :mod:`.assembly`; the arm
  from ``example-robot-data``, :mod:`.arm`);
- self-collision: :func:`pair_distances`, :class:`SelfDistance` (:mod:`.collision`);
- actuation (effort limits, servo gains: :func:`actuation_of`, :mod:`.actuation`) and the
  execution targets of a grasp (:func:`execution_targets`, :func:`contact_jacobians`,
  :func:`joint_torques`: :mod:`.execution`).

The project's own descriptions live in ``robots/<name>/`` (URDF kinematics + ``hand.toml`` with
fingertips, palm frame, preshapes and primitive collision shapes); the Allegro URDF comes from the
``example-robot-data`` package at run time.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from .actuation import Actuation, actuation_of
from .arm import ARMS, ArmDescription, arm_description, check_arm
from .assembly import Assembly, assemble
from .collision import PairQuery, SelfDistance, pair_distances
from .execution import contact_jacobians, execution_targets, joint_torques
from .kinematics import HandPlacements, fingertip_jacobians, forward_kinematics, forward_kinematics_full
from .mjcf_builder import from_mjcf
from .model import Attachments, AttachmentTable, CollisionShape, Fingertip, Hand
from .symbolic import casadi_fk
from .urdf import from_urdf

__all__ = [
    "Actuation",
    "ArmDescription",
    "Assembly",
    "AttachmentTable",
    "Attachments",
    "CollisionShape",
    "Fingertip",
    "Hand",
    "HandPlacements",
    "PairQuery",
    "SelfDistance",
    "actuation_of",
    "arm_description",
    "assemble",
    "available_arms",
    "available_hands",
    "casadi_fk",
    "contact_jacobians",
    "execution_targets",
    "fingertip_jacobians",
    "forward_kinematics",
    "forward_kinematics_full",
    "from_mjcf",
    "from_urdf",
    "joint_torques",
    "load",
    "mj_names",
    "pair_distances",
    "to_mjspec",
]

_HANDS = ("allegro", "leap", "realhand_l6", "shadow")

#: Loaded on first access: importing mujoco fixes its GL backend, which ``firmopt.validate`` chooses
#: first (``MUJOCO_GL``), so importing this package does not import mujoco.
_FROM_MJCF = ("mj_names", "to_mjspec")


def __getattr__(name: str):
    if name in _FROM_MJCF:
        from . import mjcf

        return getattr(mjcf, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def available_hands() -> tuple[str, ...]:
    """Names accepted by :func:`load`."""
    return _HANDS


def description_path(name: str) -> Path:
    """The ``hand.toml`` of a built-in hand."""
    if name not in _HANDS:
        raise ValueError(f"unknown hand {name!r}; available hands: {', '.join(_HANDS)}")
    return Path(str(resources.files(__name__).joinpath(name, "hand.toml")))


def load(name: str, arm: str | None = None, base_pose=None) -> Hand | Assembly:
    """Load a built-in hand by name (``available_hands()``); a new Hand on each call.

    With ``arm`` (``available_arms()``: ``"panda"``) the hand mounted on that arm, an
    :class:`Assembly` whose arm base sits at ``base_pose`` (4x4 or SE3 in the world; identity if
    omitted); ``base_pose`` without ``arm`` is an error.
    """
    from .description import load_description

    hand = load_description(description_path(name))
    if arm is None:
        if base_pose is not None:
            raise ValueError("base_pose is the pose of an arm's base: pass arm= as well (known arms: "
                             f"{', '.join(available_arms())})")
        return hand
    check_arm(arm)
    return assemble(hand, arm, base_pose=base_pose)


def available_arms() -> tuple[str, ...]:
    """Arm names accepted by :func:`load` (``arm=``)."""
    return ARMS
