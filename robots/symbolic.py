"""Exporter: symbolic (CasADi SX) forward kinematics of a Hand, built by walking its Pinocchio model.

The PyPI ``pin`` wheel has no ``pinocchio.casadi``; this module re-expresses Pinocchio's
``forwardKinematics`` for the joint types a :class:`~firmopt.robots.Hand` allows (revolute
and prismatic, axis-aligned or not) with the couplings ``q_full = coupling @ q_act + offset``
folded in. The expressions are smooth in ``q_act`` (products of sines and cosines, no branches),
so Ipopt gets exact derivatives.
"""

from __future__ import annotations

import re
import weakref

import casadi as ca
import numpy as np

from .frames import joint_axis
from .model import Attachments, Hand

__all__ = ["casadi_fk"]

#: One compiled function per Hand (hands are immutable; the entry goes with the hand).
_COMPILED: "weakref.WeakKeyDictionary[Hand, ca.Function]" = weakref.WeakKeyDictionary()


def _rotation(axis: np.ndarray, c: ca.SX, s: ca.SX) -> ca.SX:
    """Rodrigues rotation ``c I + s [a]x + (1 - c) a a^T``; entries that vanish for an aligned
    axis stay structural zeros so products with it are cheap."""
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    R = ca.SX(3, 3)
    for i in range(3):
        for j in range(3):
            aa = axis[i] * axis[j]
            terms = []
            if i == j:
                terms.append(1.0 if aa == 1.0 else c + aa * (1 - c) if aa else c)
            elif aa:
                terms.append(aa * (1 - c))
            if K[i, j]:
                terms.append(K[i, j] * s)
            if terms:
                R[i, j] = sum(terms[1:], terms[0])
    return R


def _dm(matrix) -> ca.DM:
    """A constant with exact zeros dropped (so SX products skip them)."""
    matrix = np.asarray(matrix, dtype=float)
    return ca.sparsify(ca.DM(matrix))


def casadi_fk(hand: Hand) -> ca.Function:
    """The hand's forward kinematics as a ``casadi.Function`` named ``fk_<hand>`` (compiled once per hand).

    Inputs
    ------
    T_palm : 4x4
        Pose of the canonical palm frame in the world/object frame (only the top 3x4 block is used).
    q_act : n_act
        Actuated joint coordinates (rad), ``hand.actuated_joint_names`` order.

    Outputs (world frame, m)
    ------------------------
    tips : 3 x n_tips
        Contact-sphere centres, ``hand.fingertips`` order.
    tip_R : 3 x (3 n_tips)
        Fingertip frame rotations side by side (``tip_R[:, 3k:3k+3]`` for fingertip k).
    shape_p : 3 x n_shapes
        Origins of the collision-shape frames, ``hand.collision_shapes`` order.
    shape_R : 3 x (3 n_shapes)
        Their rotations side by side.
    """
    if hand not in _COMPILED:
        _COMPILED[hand] = _build(hand)
    return _COMPILED[hand]


def _build(hand: Hand) -> ca.Function:
    model = hand.model
    T = ca.SX.sym("T_palm", 4, 4)
    q_act = ca.SX.sym("q_act", hand.n_act)
    q = ca.mtimes(_dm(hand.coupling), q_act) + _dm(hand.coupling_offset)

    inv_palm = hand.palm_frame.inverse()
    R_world = ca.mtimes(T[:3, :3], _dm(inv_palm.rotation))
    p_world = ca.mtimes(T[:3, :3], _dm(inv_palm.translation)) + T[:3, 3]

    rotations, positions = [R_world], [p_world]
    for j in range(1, model.njoints):
        parent = model.parents[j]
        placement = model.jointPlacements[j]
        R = ca.mtimes(rotations[parent], _dm(placement.rotation))
        p = ca.mtimes(rotations[parent], _dm(placement.translation)) + positions[parent]
        kind, axis = joint_axis(model.joints[j])
        qj = q[model.joints[j].idx_q]
        if kind == "R":
            R = ca.mtimes(R, _rotation(axis, ca.cos(qj), ca.sin(qj)))
        else:
            p = p + ca.mtimes(R, _dm(axis)) * qj
        rotations.append(R)
        positions.append(p)

    def attach(a: Attachments):  # placements rigidly attached to joint frames
        return (
            ca.horzcat(*[ca.mtimes(rotations[j], _dm(p)) + positions[j] for j, p in zip(a.joints, a.translations)]),
            ca.horzcat(*[ca.mtimes(rotations[j], _dm(R)) for j, R in zip(a.joints, a.rotations)]),
        )

    tip_p, tip_R = attach(hand.attachments.tips)
    shape_p, shape_R = attach(hand.attachments.shapes)
    name = re.sub(r"[^A-Za-z0-9]+", "_", hand.name).strip("_")
    return ca.Function(
        f"fk_{name}" if name else "fk",
        [T, q_act],
        [tip_p, tip_R, shape_p, shape_R],
        ["T_palm", "q_act"],
        ["tips", "tip_R", "shape_p", "shape_R"],
        {"cse": True},
    )
