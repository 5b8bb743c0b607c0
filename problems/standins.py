"""Smooth stand-ins for the collisions synthesis meets most: SX rows, no Coal query inside Ipopt.

On the four built-in hands (cylinder, box, mustard bottle), the Coal check of a first solution
without collision rows failed on three kinds of contact almost every time; each gets a cheap
separating-plane row (gaps from the shapes' support functions, :mod:`firmopt.geometry.support`), so a row that holds
rules its collision out (exactly for convex objects; the Coal check and the witness rounds of
:mod:`problems.collision` catch the rest):

:func:`tip_plane_rows`
    the shapes on a fingertip's own link stay behind the tangent plane at its contact (the
    Allegro's distal box is 27.5 mm wide behind a 12 mm sphere);
:func:`finger_gap_rows`
    neighbouring fingers stay apart along their flexion axes (they crossed in most solutions);
:func:`palm_plane_rows`
    the object stays in front of the shapes on the hand's root body (palm, wrist, forearm).

Each is a function of SX placements (the hand's ``casadi_fk`` layout) and returns the rows to keep
``>= 0`` (clearances are the caller's bounds).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin

from firmopt.geometry.support import support_points
from firmopt.robots.frames import parent_joint

__all__ = ["GAP_TAU", "adjacent_fingers", "finger_gap_rows", "finger_shapes", "palm_plane_rows", "tip_plane_rows"]

#: Temperature (m) of the soft minima/maxima in the finger-gap and palm rows (each row errs on the
#: safe side by at most ``GAP_TAU log(k)`` for k terms): on Allegro/cylinder a smaller one took
#: more Ipopt iterations, a larger one no fewer (``python -m firmopt.studies.bench_synthesis``).
GAP_TAU = 1e-3


def _joint(hand, frame: str) -> int:
    return parent_joint(hand.model, frame)


def _shape_gap(hand, k: int, P, R, axis, sign: float):
    """``axis . p_k + sign * s_k(axis)``: the far (+1) or near (-1) end of shape k along ``axis``."""
    return ca.dot(axis, P[:, k]) + sign * hand.collision_shapes[k].shape.support_width(R[:, 3 * k:3 * k + 3], axis)


def tip_plane_rows(hand, shape_p, shape_R, contact_points, outward) -> ca.SX:
    """Per shape ``k`` on fingertip ``i``'s link: ``n . (p_k - c_i) - s_k(n)``, the clearance of
    the shape behind the tangent plane at the contact ``c_i`` with outward normal ``n``.

    Parameters
    ----------
    hand : firmopt.robots.Hand
    shape_p, shape_R : casadi.SX
        Shape placements in the object frame.
    contact_points, outward : casadi.SX
        3 x n_tips contact points and outward unit normals.
    """
    rows = []
    for i, tip in enumerate(hand.fingertips):
        joint = _joint(hand, tip.frame)
        for k, s in enumerate(hand.collision_shapes):
            if not s.is_fingertip and _joint(hand, s.frame) == joint:
                n = outward[:, i]
                rows.append(_shape_gap(hand, k, shape_p, shape_R, n, -1.0) - ca.dot(n, contact_points[:, i]))
    return ca.vertcat(*rows) if rows else ca.SX(0, 1)


def finger_shapes(hand) -> list[list[int]]:
    """Per fingertip, the collision shapes on its own chain (after the joints the fingers share)."""
    model = hand.model

    def chain(frame):
        j, joints = _joint(hand, frame), set()
        while j > 0:
            joints.add(j)
            j = model.parents[j]
        return joints

    tips = [chain(t.frame) for t in hand.fingertips]
    shared = set.intersection(*tips) if tips else set()
    out = []
    for own in tips:
        out.append([k for k, s in enumerate(hand.collision_shapes)
                    if (c := chain(s.frame)) - shared and c <= own])
    return out


def adjacent_fingers(hand, fingers: list[list[int]] | None = None) -> list[tuple[int, int, np.ndarray, np.ndarray]]:
    """Neighbouring non-thumb fingers ``(f, g, axis_f, axis_g)``.

    The fingers are ordered across the palm at ``q_open``; ``axis_f`` is the axis of finger f's
    last joint in the frame of its fingertip's sphere shape, signed to point from f towards g at
    ``q_open``. Fingers whose last joint is not revolute are left out.
    """
    from firmopt.robots import forward_kinematics

    fingers = finger_shapes(hand) if fingers is None else fingers
    model, data = hand.model, hand.model.createData()
    pin.forwardKinematics(model, data, hand.q_full(hand.q_open))
    P = forward_kinematics(hand, hand.data(), hand.q_open)  # palm frame
    local, world = {}, {}
    for f, tip in enumerate(hand.fingertips):
        if tip.name == "thumb" or not fingers[f]:
            continue
        frame = model.frames[model.getFrameId(tip.frame)]
        S = np.asarray(data.joints[frame.parentJoint].S).reshape(6, -1)[:, 0]
        if np.linalg.norm(S[:3]) > 1e-12:  # prismatic
            continue
        k = hand.fingertip_shape_indices[f]  # the tip sphere rides on that joint
        local[f] = (frame.placement * hand.collision_shapes[k].placement).rotation.T @ S[3:]
        world[f] = P.shape_rotations[k] @ local[f]
    fs = list(local)
    if len(fs) < 2:
        return []
    centres = {f: P.shape_positions[fingers[f]].mean(axis=0) for f in fs}
    lateral = sum(world[f] * np.sign(world[f] @ world[fs[0]]) for f in fs)
    order = sorted(fs, key=lambda f: centres[f] @ lateral)
    out = []
    for f, g in zip(order[:-1], order[1:]):
        d = centres[g] - centres[f]
        out.append((f, g, np.sign(world[f] @ d) * local[f], np.sign(world[g] @ d) * local[g]))
    return out


def finger_gap_rows(hand, palm_shape_p, palm_shape_R, tau: float = GAP_TAU) -> ca.SX:
    """Per pair of :func:`adjacent_fingers`: the gap between the two fingers' shapes projected on
    ``a``, the normalized sum of their (signed) distal flexion axes, in the palm frame: a soft
    minimum of the far finger's near ends minus a soft maximum of the near finger's far ends."""
    fingers = finger_shapes(hand)
    rows = []
    for f, g, local_f, local_g in adjacent_fingers(hand, fingers):
        axes = []
        for finger, local in ((f, local_f), (g, local_g)):
            k = hand.fingertip_shape_indices[finger]
            axes.append(ca.mtimes(palm_shape_R[:, 3 * k:3 * k + 3], ca.DM(local)))
        a = axes[0] + axes[1]
        a = a / ca.sqrt(ca.sumsqr(a))
        near = ca.vertcat(*[_shape_gap(hand, k, palm_shape_p, palm_shape_R, a, -1.0) for k in fingers[g]])
        far = ca.vertcat(*[_shape_gap(hand, k, palm_shape_p, palm_shape_R, a, 1.0) for k in fingers[f]])
        rows.append(-tau * ca.logsumexp(-near / tau) - tau * ca.logsumexp(far / tau))
    return ca.vertcat(*rows) if rows else ca.SX(0, 1)


def palm_plane_rows(hand, obj, shape_p, shape_R, palm_z, tau: float = GAP_TAU) -> ca.SX:
    """Per shape on the hand's root body: the object's extreme points
    (:func:`support.support_points` of its convex hull) beyond the plane that bounds the shape
    along the palm normal ``palm_z`` (a soft minimum over the points)."""
    roots = [k for k, s in enumerate(hand.collision_shapes) if _joint(hand, s.frame) == 0]
    if not roots:
        return ca.SX(0, 1)
    points = ca.DM(support_points(np.asarray(obj.mesh.convex_hull.vertices)))
    front = -tau * ca.logsumexp(-ca.mtimes(points, palm_z) / tau)
    return ca.vertcat(*[front - _shape_gap(hand, k, shape_p, shape_R, palm_z, 1.0) for k in roots])
