"""Coal collision primitives of a hand, the self-collision pairs to check and their distances."""

from __future__ import annotations

from typing import TYPE_CHECKING, Sequence

import coal
import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from .hand import CollisionShape, Hand, HandPlacements

PRIMITIVE_SIZES = {"sphere": 1, "capsule": 2, "cylinder": 2, "box": 3}
"""Number of ``size`` entries per primitive kind (see :func:`make_geometry`)."""


def make_geometry(kind: str, size: Sequence[float]) -> coal.CollisionGeometry:
    """Coal geometry of a primitive.

    Parameters
    ----------
    kind : {"sphere", "capsule", "cylinder", "box"}
    size : sequence of float, metres
        sphere ``(radius,)``; capsule and cylinder ``(radius, length)`` with ``length`` the length of
        the cylindrical part along the shape's local z axis (a capsule adds two hemispherical caps);
        box ``(lx, ly, lz)`` full side lengths. All entries must be positive.
    """
    if kind not in PRIMITIVE_SIZES:
        raise ValueError(f"kind must be one of {sorted(PRIMITIVE_SIZES)}, got {kind!r}")
    size = tuple(float(s) for s in size)
    if len(size) != PRIMITIVE_SIZES[kind] or not all(s > 0 for s in size):
        raise ValueError(
            f"size of a {kind} must be {PRIMITIVE_SIZES[kind]} positive numbers (metres), got {size}"
        )
    if kind == "sphere":
        return coal.Sphere(size[0])
    if kind == "capsule":
        return coal.Capsule(size[0], size[1])
    if kind == "cylinder":
        return coal.Cylinder(size[0], size[1])
    return coal.Box(*size)


def geometric_parents(model, bodies: set[int]) -> dict[int, int]:
    """Nearest ancestor joint that carries collision geometry, for each joint in ``bodies``.

    Joints without geometry (e.g. the zero-length knuckle of a universal joint) are skipped, so a
    phalanx hanging from the palm through a bare knuckle counts as adjacent to the palm. Joint 0
    (the root body) is its own parent.
    """
    parents = {}
    for joint in bodies:
        parent = model.parents[joint] if joint > 0 else 0
        while parent > 0 and parent not in bodies:
            parent = model.parents[parent]
        parents[joint] = parent
    return parents


def self_collision_pairs(
    model, shapes: Sequence["CollisionShape"], exclude_links: Sequence[tuple[str, str]] = ()
) -> tuple[tuple[int, int], ...]:
    """Pairs of shape indices to check for self-collision.

    Excluded: shapes on the same rigid body (same Pinocchio joint), shapes on adjacent bodies
    (a body and its nearest geometric ancestor, see :func:`geometric_parents`), and pairs of
    bodies listed in ``exclude_links`` (link or frame names, either order).
    """
    joints = [model.frames[model.getFrameId(s.frame)].parentJoint for s in shapes]
    parents = geometric_parents(model, set(joints))
    excluded = set()
    for a, b in exclude_links:
        ja, jb = (model.frames[model.getFrameId(n)].parentJoint for n in (a, b))
        excluded |= {(ja, jb), (jb, ja)}
    pairs = []
    for i in range(len(shapes)):
        for j in range(i + 1, len(shapes)):
            ji, jj = joints[i], joints[j]
            if ji == jj or parents[ji] == jj or parents[jj] == ji or (ji, jj) in excluded:
                continue
            pairs.append((i, j))
    return tuple(pairs)


def shape_transform(placements: "HandPlacements", index: int) -> coal.Transform3s:
    """Coal transform of shape ``index`` (world frame) from a :class:`HandPlacements`."""
    return coal.Transform3s(placements.shape_rotations[index], placements.shape_positions[index])


def pair_distances(
    hand: "Hand", placements: "HandPlacements", pairs: Sequence[tuple[int, int]] | None = None
) -> np.ndarray:
    """Signed distances (m; negative = penetration depth) between pairs of collision shapes.

    Parameters
    ----------
    hand : Hand
    placements : HandPlacements
        From :func:`firmopt.robots.forward_kinematics`.
    pairs : sequence of (i, j), optional
        Shape index pairs; default ``hand.self_collision_pairs``.
    """
    pairs = hand.self_collision_pairs if pairs is None else pairs
    request, out = coal.DistanceRequest(), np.empty(len(pairs))
    request.enable_signed_distance = True
    transforms = [shape_transform(placements, i) for i in range(len(hand.collision_shapes))]
    for k, (i, j) in enumerate(pairs):
        result = coal.DistanceResult()
        out[k] = coal.distance(
            hand.collision_shapes[i].geometry, transforms[i],
            hand.collision_shapes[j].geometry, transforms[j], request, result,
        )
    return out
