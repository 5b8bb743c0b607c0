"""Numeric kinematics of a :class:`~firmopt.robots.Hand` (Pinocchio): free functions over the model and a scratch data.

>>> P = forward_kinematics(hand, hand.data(), q_act, palm_pose=T)      # HandPlacements, world frame
>>> J = fingertip_jacobians(hand, hand.data(), q_act, palm_pose=T)     # (n_tips, 6, n_act)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .model import Hand

__all__ = ["HandPlacements", "fingertip_jacobians", "forward_kinematics", "forward_kinematics_full", "placements_in_root"]


@dataclass(frozen=True)
class HandPlacements:
    """World-frame placements from :func:`forward_kinematics` (m; rotation matrices columns = axes).

    Attributes
    ----------
    tips : (n_tips, 3) ndarray
        Contact-sphere centres.
    tip_rotations : (n_tips, 3, 3) ndarray
        Fingertip frame orientations.
    shape_positions : (n_shapes, 3) ndarray
        Origins of the collision-shape frames.
    shape_rotations : (n_shapes, 3, 3) ndarray
    """

    tips: np.ndarray
    tip_rotations: np.ndarray
    shape_positions: np.ndarray
    shape_rotations: np.ndarray


def placements_in_root(hand: Hand, data: pin.Data, q_full: np.ndarray):
    """Fingertip centres (n, 3), fingertip rotations (n, 3, 3), shape rotations and positions in the
    root frame, from one ``pinocchio.forwardKinematics`` pass (``q_full`` unchecked)."""
    pin.forwardKinematics(hand.model, data, q_full)
    placements = np.array([M.homogeneous for M in data.oMi])  # one binding call per joint
    R, p = placements[:, :3, :3], placements[:, :3, 3]
    tips, shapes = hand.attachments.tips, hand.attachments.shapes
    tj, sj = tips.joints, shapes.joints
    tip_p = np.einsum("nij,nj->ni", R[tj], tips.translations) + p[tj]
    shape_p = np.einsum("nij,nj->ni", R[sj], shapes.translations) + p[sj]
    return tip_p, R[tj] @ tips.rotations, R[sj] @ shapes.rotations, shape_p


def forward_kinematics(
    hand: Hand, data: pin.Data, q_act, palm_pose=None, check_limits: bool = True
) -> HandPlacements:
    """Fingertip centres, fingertip frames and collision-shape placements in the world frame.

    Parameters
    ----------
    hand : Hand
    data : pinocchio.Data
        Workspace from ``hand.data()`` (overwritten).
    q_act : (n_act,) array_like
        Actuated joint coordinates (rad), in ``hand.actuated_joint_names`` order.
    palm_pose : (4, 4) array or pinocchio.SE3, optional
        Pose of the canonical palm frame in the world; identity if omitted.
    check_limits : bool
        Raise ValueError if ``q_act`` is outside the limits (tolerance 1e-6 rad).
    """
    q = hand.check_limits(q_act) if check_limits else hand.as_q_act(q_act)
    return forward_kinematics_full(hand, data, hand.q_full(q), palm_pose)


def forward_kinematics_full(hand: Hand, data: pin.Data, q_full, palm_pose=None) -> HandPlacements:
    """:func:`forward_kinematics` from all joint coordinates (Pinocchio q order, couplings *not*
    applied), for records whose coupled joints were set independently (e.g. DexGraspNet's Shadow
    grasps); build ``q_full`` with :meth:`Hand.q_full_from_names`."""
    q = np.asarray(q_full, dtype=float).reshape(-1)
    if q.shape != (hand.model.nq,) or not np.all(np.isfinite(q)):
        raise ValueError(f"q_full must be {hand.model.nq} finite numbers (Pinocchio q order), got shape {np.shape(q_full)}")
    root = hand.root_pose(palm_pose)
    tips, tip_R, shape_R, shape_p = placements_in_root(hand, data, q)
    R, p = root.rotation, root.translation
    return HandPlacements(
        tips=tips @ R.T + p,
        tip_rotations=R @ tip_R,
        shape_positions=shape_p @ R.T + p,
        shape_rotations=R @ shape_R,
    )


def fingertip_jacobians(hand: Hand, data: pin.Data, q_act, palm_pose=None) -> np.ndarray:
    """World-frame Jacobians of the fingertips with respect to ``q_act``.

    Returns
    -------
    (n_tips, 6, n_act) ndarray
        Rows 0-2: velocity of the contact-sphere centre (m/s per rad/s); rows 3-5: angular
        velocity of the fingertip frame; both in world axes. Couplings are included.
    """
    q_full = hand.q_full(q_act)
    model = hand.model
    pin.computeJointJacobians(model, data, q_full)
    pin.updateFramePlacements(model, data)
    R = hand.root_pose(palm_pose).rotation
    out = np.empty((hand.n_tips, 6, hand.n_act))
    for k, tip in enumerate(hand.fingertips):
        fid = model.getFrameId(tip.frame)
        J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        r = data.oMf[fid].rotation @ tip.offset
        J_lin = J[:3] - pin.skew(r) @ J[3:]
        out[k, :3] = R @ J_lin @ hand.coupling
        out[k, 3:] = R @ J[3:] @ hand.coupling
    return out
