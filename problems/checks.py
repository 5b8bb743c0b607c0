"""Independent feasibility checks of a synthesized grasp (not Ipopt's own verdict).

Everything is recomputed from the joint angles and the palm pose with other code than the NLP's:
Pinocchio forward kinematics (not the CasADi FK), the object's exact signed distance and
projection (not the CasADi SDF), Coal distances between every hand shape and the object and
between the self-collision pairs (not the NLP's callbacks). The contacts of the grasp record are
the projections of the fingertip sphere centres onto the object with the inward surface normals,
the true contacts a certificate needs (not the NLP's lifted contact variables).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

__all__ = ["FeasibilityReport", "check_grasp", "pad_angles", "lowest_point", "object_clearances", "object_distance", "SURFACE_TOL",
           "LIMIT_TOL", "ANGLE_TOL"]

#: How far (m) a fingertip sphere may float above the surface and still count as in contact.
SURFACE_TOL = 2e-4
#: Joint-limit tolerance (rad).
LIMIT_TOL = 1e-6
#: Slack (m) on the clearance and penetration bounds (solver round-off).
DIST_TOL = 2e-4
#: Slack (rad) on the pad-cone angle (solver round-off and the SDF's gradient error).
ANGLE_TOL = 1e-2


@dataclass(frozen=True)
class FeasibilityReport:
    """What :func:`check_grasp` measured.

    Attributes
    ----------
    contact_points, contact_normals : (n_tips, 3)
        Projections of the sphere centres onto the object and inward normals (object frame).
    tip_gaps : (n_tips,)
        Signed distance of each contact sphere to the object (m; negative = penetration).
    shape_distances : (n_shapes,)
        Coal signed distance of every non-fingertip hand shape to the object.
    self_distances : (n_pairs,)
        Coal signed distances of the self-collision pairs.
    table_clearance : float
        Lowest hand point above the table (inf without a table).
    pad_angles : (n_tips,)
        Angle (rad) of each inward contact normal from its fingertip's pad axis.
    failed : tuple of str
        The violated conditions (empty when feasible).
    placements : firmopt.robots.HandPlacements or None
        The Pinocchio placements everything was measured at (object frame).
    """

    contact_points: np.ndarray
    contact_normals: np.ndarray
    tip_gaps: np.ndarray
    shape_distances: np.ndarray
    self_distances: np.ndarray
    table_clearance: float
    pad_angles: np.ndarray = field(default_factory=lambda: np.zeros(0))
    failed: tuple[str, ...] = field(default=())
    placements: Any = None

    @property
    def feasible(self) -> bool:
        return not self.failed

    def to_dict(self) -> dict:
        return {
            "tip_gaps": self.tip_gaps.tolist(),
            "min_shape_distance": float(self.shape_distances.min(initial=np.inf)),
            "min_self_distance": float(self.self_distances.min(initial=np.inf)),
            "table_clearance": self.table_clearance,
            "pad_angles": self.pad_angles.tolist(),
            "failed": list(self.failed),
        }


def lowest_point(hand, placements) -> float:
    """Lowest world z of the hand's collision shapes at ``placements``
    (:class:`firmopt.robots.HandPlacements`)."""
    low = np.inf
    for k, s in enumerate(hand.collision_shapes):
        low = min(low, s.shape.lowest_z(placements.shape_positions[k], placements.shape_rotations[k]))
    return float(low)


def pad_angles(hand, placements, inward_normals: np.ndarray) -> np.ndarray:
    """Angle (rad) between each fingertip's pad axis (``Fingertip.pad_axis`` placed by the
    fingertip frames of ``placements``) and its contact's inward normal ((n_tips, 3))."""
    axes = np.einsum("nij,nj->ni", placements.tip_rotations, np.array([t.pad_axis for t in hand.fingertips]))
    return np.arccos(np.clip(np.einsum("ni,ni->n", axes, inward_normals), -1.0, 1.0))


def object_clearances(hand, shapes: Sequence[int], d_min: float) -> np.ndarray:
    """Required distance (m) of each of the hand's collision ``shapes`` (indices) from the object:
    0 for a shape on a fingertip's link (it may touch, not penetrate), ``d_min`` for the others."""
    from firmopt.robots.frames import parent_joint

    tip_joints = {parent_joint(hand.model, t.frame) for t in hand.fingertips}
    return np.array([0.0 if parent_joint(hand.model, hand.collision_shapes[k].frame) in tip_joints else d_min
                     for k in shapes])


def object_distance(hand, obj):
    """The exact (no cutoff) Coal distance of the hand's non-fingertip shapes to ``obj`` that
    :func:`check_grasp` measures with, or None when the hand has no such shape. Build it once to
    check many configurations of one hand and object."""
    from firmopt.objects import HandObjectDistance

    others = [s.geometry for s in hand.collision_shapes if not s.is_fingertip]
    return HandObjectDistance(others, obj, cutoff=None) if others else None


def check_grasp(
    hand,
    obj,
    q: np.ndarray,
    palm_pose: np.ndarray,
    d_min: float = 0.002,
    d_pen: float = 0.002,
    self_margin: float = 0.0,
    table_height: float | None = None,
    edge_margin: float = 0.0,
    distance: Any = None,
    pad_angle: float | None = None,
) -> FeasibilityReport:
    """Check a hand configuration against the synthesis constraints with independent code.

    Conditions: joint limits; every contact sphere touches the object (gap in
    ``[-d_pen, SURFACE_TOL]``); hand shapes not on a fingertip link at least ``d_min`` from the
    object, shapes on a fingertip link not penetrating; self-collision pairs at least
    ``self_margin`` apart; everything above the table; contacts at least ``edge_margin`` from edges
    (the point ``edge_margin`` under the contact is ``edge_margin`` deep); with ``pad_angle`` (rad),
    every inward contact normal within that angle of its fingertip's pad axis (:func:`pad_angles`,
    slack ``ANGLE_TOL``). Distances get a slack of ``DIST_TOL``. ``distance`` is :func:`object_distance` of the hand and the object (built here
    when not given).
    """
    from firmopt.robots import forward_kinematics, pair_distances

    failed = []
    q = np.asarray(q, dtype=float)
    bad = np.flatnonzero((q < hand.lower - LIMIT_TOL) | (q > hand.upper + LIMIT_TOL))
    if bad.size:
        failed.append(f"joint limits ({', '.join(hand.actuated_joint_names[k] for k in bad)})")
    P = forward_kinematics(hand, hand.data(), np.clip(q, hand.lower, hand.upper), palm_pose=palm_pose, check_limits=False)
    radii = np.array([t.radius for t in hand.fingertips])
    centre_sdf = obj.signed_distance(P.tips)
    gaps = centre_sdf - radii
    outward = obj.normal(P.tips)
    points = P.tips - centre_sdf[:, None] * outward
    if np.any(gaps > SURFACE_TOL):
        names = [hand.fingertips[k].name for k in np.flatnonzero(gaps > SURFACE_TOL)]
        failed.append(f"fingertip off the surface ({', '.join(names)}: {1000 * gaps.max():.2f} mm)")
    if np.any(gaps < -d_pen - DIST_TOL):
        failed.append(f"fingertip penetration ({-1000 * gaps.min():.2f} mm > {1000 * d_pen:.2f} mm)")
    angles = pad_angles(hand, P, -outward)
    if pad_angle is not None and np.any(angles > pad_angle + ANGLE_TOL):
        names = [hand.fingertips[k].name for k in np.flatnonzero(angles > pad_angle + ANGLE_TOL)]
        failed.append(f"contact off the pad ({', '.join(names)}: {np.degrees(angles.max()):.1f} deg > "
                      f"{np.degrees(pad_angle):.1f} deg)")
    if edge_margin > 0:
        depth = -obj.signed_distance(points - edge_margin * outward)
        shallow = depth < edge_margin - DIST_TOL
        if np.any(shallow):
            names = [hand.fingertips[k].name for k in np.flatnonzero(shallow)]
            failed.append(f"contact on an edge ({', '.join(names)}: {1000 * depth.min():.2f} mm deep at "
                          f"{1000 * edge_margin:.1f} mm)")

    others = [k for k, s in enumerate(hand.collision_shapes) if not s.is_fingertip]
    shape_d = np.zeros(0)
    if others:
        distance = object_distance(hand, obj) if distance is None else distance
        shape_d = distance(positions=P.shape_positions[others], rotations=P.shape_rotations[others]).distance
        shape_d = np.maximum(shape_d, -1.0)  # Coal reports -DBL_MAX when EPA fails on a deep overlap
        need = object_clearances(hand, others, d_min) - DIST_TOL
        if np.any(shape_d < need):
            worst = int(np.argmin(shape_d - need))
            failed.append(f"hand-object collision ({hand.collision_shapes[others[worst]].name}: {1000 * shape_d[worst]:.2f} mm)")
    self_d = pair_distances(hand, P) if hand.self_collision_pairs else np.zeros(0)
    if self_d.size and np.any(self_d < self_margin - DIST_TOL):
        i, j = hand.self_collision_pairs[int(np.argmin(self_d))]
        failed.append(f"self-collision ({hand.collision_shapes[i].name}/{hand.collision_shapes[j].name}: "
                      f"{1000 * self_d.min():.2f} mm)")
    clearance = np.inf
    if table_height is not None:
        clearance = lowest_point(hand, P) - table_height
        if clearance < -DIST_TOL:
            failed.append(f"below the table ({1000 * clearance:.2f} mm)")
    return FeasibilityReport(points, -outward, gaps, shape_d, self_d, float(clearance), angles, tuple(failed), P)
