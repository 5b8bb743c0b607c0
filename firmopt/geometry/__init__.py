"""The geometry substrate every layer builds on (rotations; shapes and placements follow)."""

from .rotations import quat_to_rot, quat_to_rot_numeric, rot_to_quat

__all__ = ["quat_to_rot", "quat_to_rot_numeric", "rot_to_quat"]
