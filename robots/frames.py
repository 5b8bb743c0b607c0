"""The joints/frames kernel: what every builder, kinematics function and exporter asks a Pinocchio model.

Pure functions over a ``pinocchio.Model`` (frame lookup with its error message, the joint a frame
rides on, the axis and kind of a one-coordinate joint, the body names), plus :func:`as_se3`.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

__all__ = ["JOINT_KINDS", "as_se3", "attach", "body_names", "frame_id", "joint_axis", "parent_joint"]

#: Pinocchio joint models a Hand supports: one coordinate each, revolute or prismatic.
JOINT_KINDS = frozenset({
    "JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned",
    "JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned",
})

_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


def as_se3(value, name: str = "pose") -> pin.SE3:
    """A ``pinocchio.SE3`` from an SE3 or a 4x4 homogeneous matrix (rotation must be orthonormal)."""
    if isinstance(value, pin.SE3):
        return value
    matrix = np.asarray(value, dtype=float)
    if matrix.shape != (4, 4):
        raise ValueError(f"{name} must be a pinocchio.SE3 or a 4x4 matrix, got shape {matrix.shape}")
    rotation = matrix[:3, :3]
    if not np.allclose(rotation.T @ rotation, np.eye(3), atol=1e-8) or np.linalg.det(rotation) < 0:
        raise ValueError(f"{name}: the upper-left 3x3 block must be a rotation matrix")
    return pin.SE3(rotation, matrix[:3, 3].copy())


def frame_id(model: pin.Model, frame: str, what: str) -> int:
    """Id of ``frame`` in ``model``; a ValueError naming ``what`` asked and the frames there are otherwise."""
    if not isinstance(frame, str) or not model.existFrame(frame):
        names = [f.name for f in model.frames]
        raise ValueError(
            f"{what}: frame {frame!r} is not in the model (frames: {', '.join(names[:12])}"
            f"{', ...' if len(names) > 12 else ''})"
        )
    return model.getFrameId(frame)


def parent_joint(model: pin.Model, frame: str) -> int:
    """The joint (index into ``model.joints``; 0 = the root body) that ``frame`` rides on."""
    return model.frames[model.getFrameId(frame)].parentJoint


def attach(model: pin.Model, frame: str, placement: pin.SE3) -> tuple[int, pin.SE3]:
    """A placement given in ``frame`` as ``(joint, placement in that joint's frame)``."""
    f = model.frames[model.getFrameId(frame)]
    return f.parentJoint, f.placement * placement


def joint_axis(joint) -> tuple[str, np.ndarray]:
    """``("R" or "P", unit axis in the joint frame)`` of a revolute/prismatic ``pinocchio.JointModel``."""
    kind = joint.shortname()
    if kind.endswith("Unaligned"):
        axis = np.asarray(joint.extract().axis, dtype=float)
        return ("R" if "Revolute" in kind else "P"), axis / np.linalg.norm(axis)
    return kind[-2], np.array(_AXES[kind[-1]])


def body_names(model: pin.Model) -> list[str]:
    """Per joint (0 = the root), the name of the link it moves (the joint's name when it has no body frame)."""
    names = []
    for j in range(model.njoints):
        link = next((f.name for f in model.frames if f.type == pin.FrameType.BODY and f.parentJoint == j), None)
        names.append(link or model.names[j])
    return names
