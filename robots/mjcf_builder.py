"""Builder: a :class:`~firmopt.robots.Hand` from an MJCF file that Pinocchio's MJCF parser reads.

For external hand models (DexGraspNet's Shadow Hand): Pinocchio builds the kinematic model with
its joint ranges; MJCF couplings (equalities, tendons) are not read, so every joint is actuated
(``q_act`` is the full configuration, in Pinocchio's order unless ``actuated`` says otherwise).
MJCF geoms are not read either: the collision shapes are those passed (and one sphere per
fingertip, which the assembler adds). Pinocchio rejects ``<include>`` d files, which is why the
built-in hands are URDF.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import pinocchio as pin

from .assemble import build_hand, pinocchio_model
from .model import CollisionShape, Fingertip, Hand

__all__ = ["from_mjcf"]


def from_mjcf(
    path: str | Path,
    fingertips: Sequence[Fingertip | dict],
    palm_frame=None,
    *,
    name: str | None = None,
    actuated: Sequence[str] | None = None,
    q_open=None,
    q_closed=None,
    collision_shapes: Sequence[CollisionShape | dict] = (),
    exclude_pairs: Sequence[tuple[str, str]] = (),
) -> Hand:
    """A Hand from an MJCF file (see the module docstring for what is read).

    Parameters
    ----------
    path : str or Path
        MJCF whose bodies form a tree of revolute/prismatic joints with ranges under one root body.
    fingertips : sequence of Fingertip or dict(name, frame, offset, radius)
    palm_frame : pinocchio.SE3, 4x4 array or str, optional
        Canonical palm frame in the root frame (a frame name: its placement at q = 0); default
        the root frame itself.
    name : str, optional
        Default: the model's name.
    actuated, q_open, q_closed, collision_shapes, exclude_pairs
        As in :func:`firmopt.robots.from_urdf` (no collision shapes by default).
    """
    path = Path(path)
    model = pinocchio_model(path, pin.buildModelFromMJCF, "mjcf")
    return build_hand(
        model,
        name=name or model.name,
        mimics=(),
        fingertips=fingertips,
        palm_frame=pin.SE3.Identity() if palm_frame is None else palm_frame,
        actuated=actuated,
        q_open=q_open,
        q_closed=q_closed,
        collision_shapes=collision_shapes,
        exclude_pairs=exclude_pairs,
        source=str(path),
    )
