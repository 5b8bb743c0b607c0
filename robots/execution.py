"""Execution targets of a grasp (pure functions): contact Jacobians, joint torques, servo targets.

>>> J = contact_jacobians(hand, hand.data(), q, palm_pose, points)      # (n, 3, n_act)
>>> tau = joint_torques(J, forces)                                     # sum_i J_i^T f_i
>>> targets = execution_targets(hand, grasp, weight=obj.mass * 9.81)   # firmopt.targets.ExecutionTargets

The contact forces ``f*`` are the grasp's balanced internal forces (:func:`firmopt.grip.internal_grip`)
scaled so their normal forces sum to ``grip`` weights (cut to what the effort limits allow); ``tau = J(q)^T f*`` with each contact
point's Jacobian (the fingertip's linear and angular Jacobians from Pinocchio, moved from the
sphere centre to the contact point), through the hand's actuated-to-joint map, so a coupled
(mimic) joint adds its torque to its master's, as the coupling's equality constraint transmits it
in MuJoCo and in a tendon-driven hand. ``squeeze = q + K^-1 tau`` with the servo stiffness ``K``
(:mod:`firmopt.robots.actuation`); the pregrasp opens ``q`` back along ``-K^-1 tau``, the direction
that moves every contact away from the object (``f^T J K^-1 J^T f > 0``).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from firmopt.grasp import Grasp
from firmopt.grip import Grip, internal_grip
from firmopt.targets import (DISTURBANCE, DISTURBANCE_MARGIN, GRIP_BUDGET, MIN_GRIP, MU_DISTURBANCE, PREGRASP,
                             ExecutionTargets)
from firmopt.validation import check_nonnegative, check_number, check_positive

from .actuation import actuation_of
from .compliance import AXIS_DISTURBANCES, contact_stiffness, disturbance_grip, disturbance_response
from .kinematics import fingertip_jacobians, forward_kinematics
from .model import Hand

__all__ = ["contact_jacobians", "joint_torques", "execution_targets", "contact_fingertips", "require_pose"]


def require_pose(grasp: Grasp, what: str) -> None:
    """ValueError naming what ``grasp`` lacks (``q``, ``palm_pose``, ``hand``) for ``what``."""
    if not isinstance(grasp, Grasp):
        raise ValueError(f"{what} needs a firmopt.Grasp record, got {type(grasp).__name__}")
    missing = [name for name in ("q", "palm_pose") if getattr(grasp, name) is None]
    if missing:
        raise ValueError(f"{what} needs the grasp's joint angles q and palm_pose; record {grasp.id!r} has no "
                         f"{' and no '.join(missing)}")


def contact_fingertips(hand: Hand, grasp: Grasp) -> np.ndarray:
    """Index into ``hand.fingertips`` of each contact: by ``grasp.contact_names``, else in order when
    there is one contact per fingertip."""
    names = grasp.contact_names
    if names is None:
        if grasp.contacts.n != hand.n_tips:
            raise ValueError(f"grasp {grasp.id!r} has {grasp.contacts.n} contacts without contact_names; "
                             f"{hand.name} has {hand.n_tips} fingertips")
        return np.arange(hand.n_tips)
    unknown = [n for n in names if n not in hand.fingertip_names]
    if unknown:
        raise ValueError(f"grasp {grasp.id!r}: contacts {unknown} are not fingertips of {hand.name} "
                         f"({', '.join(hand.fingertip_names)})")
    return np.array([hand.fingertip_names.index(n) for n in names], dtype=int)


def contact_jacobians(hand: Hand, data: pin.Data, q_act, palm_pose, points, tips=None) -> np.ndarray:
    """Linear Jacobians ``(n, 3, n_act)`` of contact points moving with the fingertips.

    Parameters
    ----------
    q_act : (n_act,) array_like
    palm_pose : (4, 4) array
        Pose of the canonical palm frame in the frame of ``points`` (the object frame of a record).
    points : (n, 3) array_like
        Contact points, each rigidly attached to fingertip ``tips[i]`` (default: ``i``).
    tips : (n,) ints, optional

    Returns
    -------
    ndarray
        ``J_i = J_centre - [p_i - c_i]_x J_angular``: the velocity of point ``i`` per actuated joint
        velocity, couplings included.
    """
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    tips = np.arange(points.shape[0]) if tips is None else np.asarray(tips, dtype=int)
    J = fingertip_jacobians(hand, data, q_act, palm_pose=palm_pose)[tips]
    centres = forward_kinematics(hand, data, q_act, palm_pose=palm_pose, check_limits=False).tips[tips]
    r = points - centres
    skew = np.zeros((r.shape[0], 3, 3))
    skew[:, 0, 1], skew[:, 0, 2], skew[:, 1, 2] = -r[:, 2], r[:, 1], -r[:, 0]
    skew -= skew.transpose(0, 2, 1)
    return J[:, :3] - skew @ J[:, 3:]


def joint_torques(jacobians: np.ndarray, forces: np.ndarray) -> np.ndarray:
    """``tau = sum_i J_i^T f_i`` (N m) of contact forces ``f_i`` exerted by the fingers on the object,
    with the ``(n, 3, n_act)`` contact Jacobians."""
    J = np.asarray(jacobians, dtype=float)
    f = np.asarray(forces, dtype=float).reshape(J.shape[0], 3)
    return np.einsum("nik,ni->k", J, f)


def execution_targets(hand: Hand, grasp: Grasp, weight: float, *, grip: float = GRIP_BUDGET,
                      min_grip: float = MIN_GRIP, pregrasp: float = PREGRASP,
                      internal: Grip | None = None, disturbance: float = DISTURBANCE,
                      mu_disturbance: float = MU_DISTURBANCE, margin: float = DISTURBANCE_MARGIN) -> ExecutionTargets:
    """The :class:`~firmopt.targets.ExecutionTargets` of a grasp record on ``hand``.

    The squeeze is sized to ``grip`` weights, raised to ``margin`` times the least multiple whose
    servoed contacts resist a push of ``disturbance`` weights along each object axis at friction
    ``mu_disturbance`` (:func:`firmopt.robots.compliance.disturbance_grip`), and reduced to the largest multiple the
    effort limits allow (the torques are linear in it); ``within_limits`` of the result is False
    when even ``min_grip`` weights (the weight alone at :data:`~firmopt.targets.MU_DESIGN`) need
    more torque than some joint has, and ``tau`` is then the torque ``min_grip`` needs;
    ``resists_disturbance`` is False when the limits cut the squeeze below the push's least one.

    Parameters
    ----------
    hand : Hand
    grasp : Grasp
        Needs ``q`` and ``palm_pose`` (a ValueError names what is missing).
    weight : float
        The object's weight ``m g`` (N), > 0.
    grip : float
        Sum of the contact normal forces in weights (default :data:`firmopt.targets.GRIP_BUDGET`).
    min_grip : float
        The least squeeze (weights) a grasp must get within the effort limits
        (default :data:`firmopt.targets.MIN_GRIP`), ``<= grip``.
    pregrasp : float
        Opening (rad) of the pregrasp at the joint that moves most, >= 0.
    internal : Grip, optional
        The internal force shares (default :func:`firmopt.grip.internal_grip` of the contacts).
    disturbance : float
        Push (weights, >= 0; 0: no push sizing) the squeeze must resist along each object axis
        (default :data:`firmopt.targets.DISTURBANCE`).
    mu_disturbance : float
        Friction (> 0) at which it must (default :data:`firmopt.targets.MU_DISTURBANCE`).
    margin : float
        Factor (>= 1) on that least squeeze (default :data:`firmopt.targets.DISTURBANCE_MARGIN`).
    """
    require_pose(grasp, "execution targets")
    weight = check_positive(weight, "weight", "N")
    grip = check_positive(grip, "grip", "weights")
    min_grip = check_positive(min_grip, "min_grip", "weights")
    if min_grip > grip:
        raise ValueError(f"min_grip ({min_grip:g}) must be <= grip ({grip:g})")
    pregrasp = check_nonnegative(pregrasp, "pregrasp", "rad")
    disturbance = check_nonnegative(disturbance, "disturbance", "weights")
    mu_disturbance = check_positive(mu_disturbance, "mu_disturbance")
    margin = check_number(margin, "margin", low=1.0)
    q = hand.clip(hand.as_q_act(grasp.q, "grasp.q"))
    tips = contact_fingertips(hand, grasp)
    shares = internal_grip(grasp.contacts) if internal is None else internal
    unit_forces = shares.contact_forces(grasp.contacts, weight)  # normal forces summing to one weight
    J = contact_jacobians(hand, hand.data(), q, grasp.palm_pose, grasp.contacts.points, tips)
    unit_tau = joint_torques(J, unit_forces)
    act = actuation_of(hand)
    with np.errstate(divide="ignore"):
        limit = float(np.min(act.effort / np.abs(unit_tau)))  # largest grip (weights) within the limits
    extras = {"grip_budget": grip, "grip_limit": limit}
    if disturbance > 0:
        pushes = disturbance * weight * AXIS_DISTURBANCES
        response = disturbance_response(grasp.contacts, contact_stiffness(J, act.kp), pushes)
        need = disturbance_grip(grasp.contacts, unit_forces, response, mu_disturbance)[0]
        extras.update(grip_disturbance=need if np.isfinite(need) else None, disturbance=disturbance,
                      mu_disturbance=mu_disturbance, disturbance_margin=margin)
        if np.isfinite(need) or np.isfinite(limit):  # no squeeze resists: as hard as the limits allow
            grip = max(grip, margin * need if np.isfinite(need) else limit)
    used = max(min(grip, limit), min_grip)
    forces, tau = used * unit_forces, used * unit_tau
    offset = tau / act.kp
    raw = q + offset
    squeeze = np.clip(raw, hand.lower, hand.upper)
    clipped = tuple(n for n, a, b in zip(hand.actuated_joint_names, raw, squeeze) if abs(a - b) > 1e-9)
    largest = float(np.max(np.abs(offset), initial=0.0))
    direction = offset / largest if largest > 0 else np.zeros_like(offset)
    pre = np.clip(q - pregrasp * direction, hand.lower, hand.upper)
    return ExecutionTargets(pregrasp_qpos=pre, grasp_qpos=q, squeeze_qpos=squeeze, tau=tau, forces=forces,
                            effort=act.effort, kp=act.kp, grip=used, weight=weight, clipped=clipped,
                            grip_status=shares.status, extras=extras)
