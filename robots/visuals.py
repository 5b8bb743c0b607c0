"""The visual geometry of a hand, where its description has meshes (the Allegro of example-robot-data).

:func:`visual_meshes` places the URDF's ``<visual>`` meshes (Pinocchio's VISUAL geometry model,
``package://`` paths resolved under the description's own ``share`` folder) at a configuration,
in the world frame of a palm pose. Hands whose descriptions carry only primitives (the project's
LEAP, RealHand and Shadow URDFs, MJCF-built hands) have none: callers draw the collision
primitives instead (:func:`collision_meshes`).
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from .kinematics import forward_kinematics_full

if TYPE_CHECKING:  # pragma: no cover
    import trimesh

    from .model import Hand

__all__ = ["visual_meshes", "collision_meshes", "has_visual_meshes", "q_full_of", "add_visual_geoms", "HAND_RGBA",
           "HIDDEN_GROUP"]

#: Colour of a hand's visual meshes in pictures (the primitives' colour, see ``to_mjspec``).
HAND_RGBA = (0.35, 0.4, 0.5, 1.0)
#: MuJoCo geom group of the primitives a picture does not draw (MuJoCo's scene shows groups 0-2).
HIDDEN_GROUP = 3


def _package_dirs(source: Path) -> list[str]:
    # package://<pkg>/... resolves under a folder holding <pkg>: every ancestor of the file
    return [str(p) for p in source.parents]


@functools.lru_cache(maxsize=8)
def _visual_model(hand: "Hand"):
    """(geometry model, meshes in their geometry frames) of the URDF's visual meshes, or None."""
    import trimesh

    source = Path(hand.source)
    if source.suffix.lower() != ".urdf" or not source.is_file() or "<mesh" not in source.read_text(errors="ignore"):
        return None
    try:
        geom = pin.buildGeomFromUrdf(hand.model, str(source), pin.GeometryType.VISUAL, package_dirs=_package_dirs(source))
    except (RuntimeError, ValueError):
        return None
    meshes = []
    for obj in geom.geometryObjects:
        if not obj.meshPath or not Path(obj.meshPath).is_file():
            meshes.append(None)
            continue
        mesh = trimesh.load(obj.meshPath, force="mesh", process=False)
        mesh.apply_scale(np.asarray(obj.meshScale, dtype=float))
        meshes.append(mesh)
    if not any(m is not None for m in meshes):
        return None
    return geom, meshes


def has_visual_meshes(hand: "Hand") -> bool:
    """Whether the hand's description has visual meshes."""
    return _visual_model(hand) is not None


def q_full_of(hand: "Hand", q) -> np.ndarray:
    """All joint coordinates from a record's ``q``: actuated (``hand.n_act``) or full (``model.nq``)."""
    q = np.asarray(q, dtype=float).reshape(-1)
    if q.size == hand.n_act:
        return np.asarray(hand.q_full(q), dtype=float)
    if q.size == hand.model.nq:
        return q
    raise ValueError(f"q must have {hand.n_act} (actuated) or {hand.model.nq} (all joints) values for hand "
                     f"{hand.name!r}, got {q.size}")


def visual_meshes(hand: "Hand", q, palm_pose=None) -> list["trimesh.Trimesh"]:
    """The hand's visual meshes placed at ``q`` (actuated or full) and ``palm_pose``; [] without any."""
    found = _visual_model(hand)
    if found is None:
        return []
    geom, meshes = found
    q_full = q_full_of(hand, q)
    data, gdata = hand.model.createData(), pin.GeometryData(geom)
    pin.forwardKinematics(hand.model, data, q_full)
    pin.updateGeometryPlacements(hand.model, data, geom, gdata)
    root = hand.root_pose(palm_pose).homogeneous
    out = []
    for mesh, oMg in zip(meshes, gdata.oMg):
        if mesh is not None:
            out.append(mesh.copy().apply_transform(root @ oMg.homogeneous))
    return out


def collision_meshes(hand: "Hand", q, palm_pose=None, detail: str = "coarse") -> list["trimesh.Trimesh"]:
    """The hand's collision primitives as meshes placed at ``q`` and ``palm_pose`` (fingertip spheres last)."""
    P = forward_kinematics_full(hand, hand.data(), q_full_of(hand, q), palm_pose)
    order = sorted(range(len(hand.collision_shapes)), key=lambda k: hand.collision_shapes[k].is_fingertip)
    out = []
    for k in order:
        mesh = hand.collision_shapes[k].shape.to_trimesh(detail)
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = P.shape_rotations[k], P.shape_positions[k]
        out.append(mesh.apply_transform(T))
    return out


def add_visual_geoms(spec, hand: "Hand", q, palm_pose=None) -> int:
    """Draw a hand's visual meshes in a MuJoCo picture spec instead of its primitives.

    Call it right after ``to_mjspec(hand, ...)``: every geom already in ``spec`` (the hand's
    primitives) moves to :data:`HIDDEN_GROUP` (kept for the kinematics, not drawn), and the visual
    meshes, placed at ``q`` and ``palm_pose``, are added to the world body (no collisions). Returns
    the number of meshes added; 0 (and ``spec`` unchanged) when the description has none.
    """
    from .mjcf import add_mesh_geom

    meshes = visual_meshes(hand, q, palm_pose)
    if not meshes:
        return 0
    for geom in spec.geoms:
        geom.group = HIDDEN_GROUP
    for k, mesh in enumerate(meshes):
        add_mesh_geom(spec, spec.worldbody, f"hand_visual_{k}", mesh.vertices, mesh.faces, contype=0, conaffinity=0,
                      rgba=list(HAND_RGBA), group=0)
    return len(meshes)
