"""Exporter: MuJoCo model of a Hand (``mujoco.MjSpec``): same primitives, couplings as equalities, servos.

Naming (``mj_names`` returns them for a prefix): one body per Pinocchio joint, named after its
child link (the root link for the root body); joints keep the hand's joint names; geoms are the
collision shapes' names; a site ``tip_<finger>`` marks each contact-sphere centre; position
actuators are named after their joints; coupled joints get an equality ``couple_<joint>``. The
mount is a free joint ``base_free`` on the root body (``base="free"``), three world-aligned slide
joints ``base_x``, ``base_y``, ``base_z`` on a body ``mount`` (``base="slide"``), or nothing
(``base="fixed"``). All names carry ``prefix``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np
import pinocchio as pin

from firmopt.validation import check_choice

from .actuation import actuation_of
from .frames import body_names, joint_axis

if TYPE_CHECKING:  # pragma: no cover
    from .model import Hand

__all__ = ["BASES", "MjNames", "mj_names", "to_mjspec", "add_mesh_geom"]

BASES = ("free", "slide", "fixed")
MIN_MASS = 1e-4  # kg; MuJoCo rejects massless moving bodies
MIN_INERTIA = 1e-9  # kg m^2


@dataclass(frozen=True)
class MjNames:
    """Names of the elements :func:`to_mjspec` creates (see the module docstring)."""

    root_body: str
    base_joints: tuple[str, ...]
    bodies: tuple[str, ...]
    joints: tuple[str, ...]
    actuators: tuple[str, ...]
    geoms: tuple[str, ...]
    fingertip_geoms: tuple[str, ...]
    fingertip_sites: tuple[str, ...]
    fingertip_bodies: tuple[str, ...]


def mj_names(hand: "Hand", prefix: str = "", base: str = "free") -> MjNames:
    """The element names of ``to_mjspec(hand, base=base, prefix=prefix)``."""
    check_choice(base, "base", BASES)
    bodies = body_names(hand.model)
    tip_bodies = [bodies[j] for j in hand.attachments.tips.joints]
    base_joints = {"free": ("base_free",), "slide": ("base_x", "base_y", "base_z"), "fixed": ()}[base]
    p = prefix
    return MjNames(
        root_body=p + bodies[0],
        base_joints=tuple(p + n for n in base_joints),
        bodies=tuple(p + n for n in bodies),
        joints=tuple(p + n for n in hand.joint_names),
        actuators=tuple(p + n for n in hand.actuated_joint_names),
        geoms=tuple(p + s.name for s in hand.collision_shapes),
        fingertip_geoms=tuple(p + hand.collision_shapes[k].name for k in hand.fingertip_shape_indices),
        fingertip_sites=tuple(f"{p}tip_{t.name}" for t in hand.fingertips),
        fingertip_bodies=tuple(p + b for b in tip_bodies),
    )


def _quat(R: np.ndarray) -> list[float]:
    q = pin.Quaternion(R)
    q.normalize()
    return [q.w, q.x, q.y, q.z]


def _set_inertia(body, inertia: pin.Inertia) -> None:
    I = np.asarray(inertia.inertia) + MIN_INERTIA * np.eye(3)
    body.mass = max(float(inertia.mass), MIN_MASS)
    body.ipos = np.asarray(inertia.lever, dtype=float)
    body.fullinertia = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]
    body.explicitinertial = True


def to_mjspec(
    hand: "Hand",
    base: str = "free",
    palm_pose=None,
    *,
    kp: float | np.ndarray | None = None,
    kv: float | np.ndarray | None = None,
    damping: float = 0.02,
    armature: float = 1e-3,
    friction: tuple[float, float, float] = (1.0, 0.005, 0.0001),
    gravity_compensation: bool = True,
    prefix: str = "",
) -> mujoco.MjSpec:
    """A MuJoCo model of the hand, to compile or attach to a scene.

    Parameters
    ----------
    hand : Hand
    base : {"free", "slide", "fixed"}
        Mount of the root body (see the module docstring); slides are world-aligned.
    palm_pose : (4, 4) array or pinocchio.SE3, optional
        Pose of the canonical palm frame in the world at ``qpos = 0`` of the base (identity).
    kp : float or (n_act,) array, optional
        Position-servo stiffness of the actuated joints (N m/rad), ``q_act`` order (default: the
        hand's :func:`~firmopt.robots.actuation_of` gains). The actuators' force range is the
        hand's effort limit (:mod:`firmopt.robots.actuation`).
    kv : float or (n_act,) array, optional
        Servo damping (N m s/rad), default the hand's.
    damping, armature : float
        Joint damping (N m s/rad) and armature (kg m^2) of every hand joint; the URDF's
        damping/friction values are not used (they are tuned for other simulators).
    friction : (3,) floats
        MuJoCo geom friction (sliding, torsional, rolling) of every collision geom.
    gravity_compensation : bool
        Compensate the weight of the hand's bodies (MuJoCo ``gravcomp``), as the arm carrying a
        real hand does, so servo errors and grip forces do not depend on the hand's own weight.
    prefix : str
        Prepended to every name (several hands in one scene).

    Returns
    -------
    mujoco.MjSpec
        Joint ranges equal the Pinocchio limits; actuator control ranges are the hand's actuated
        limits; coupled (mimic) joints follow their master through joint equalities; body pairs
        with no shape pair in ``hand.self_collision_pairs`` are excluded from contact.
    """
    names = mj_names(hand, prefix, base)
    model = hand.model
    actuation = actuation_of(hand)
    kp, kv = (np.broadcast_to(np.asarray(default if v is None else v, dtype=float), (hand.n_act,))
              for v, default in ((kp, actuation.kp), (kv, actuation.kv)))
    if np.any(kp <= 0) or np.any(kv < 0):
        raise ValueError(f"kp must be > 0 and kv >= 0 (N m/rad, N m s/rad), got kp={kp}, kv={kv}")
    spec = mujoco.MjSpec()
    spec.modelname = f"{prefix}{hand.name}"
    spec.compiler.degree = False
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE

    root_pose = hand.root_pose(palm_pose)
    parent = spec.worldbody
    if base == "slide":
        parent = spec.worldbody.add_body(name=f"{prefix}mount", pos=root_pose.translation)
        _set_inertia(parent, pin.Inertia(MIN_MASS, np.zeros(3), np.eye(3) * MIN_INERTIA))
        for axis, joint in zip(np.eye(3), names.base_joints):
            parent.add_joint(name=joint, type=mujoco.mjtJoint.mjJNT_SLIDE, axis=axis)
        root_pose = pin.SE3(root_pose.rotation, np.zeros(3))
    bodies = [parent.add_body(name=names.bodies[0], pos=root_pose.translation, quat=_quat(root_pose.rotation))]
    if base == "free":
        bodies[0].add_freejoint(name=names.base_joints[0])
    _set_inertia(bodies[0], model.inertias[0])

    for j in range(1, model.njoints):
        M = model.jointPlacements[j]
        body = bodies[model.parents[j]].add_body(name=names.bodies[j], pos=M.translation, quat=_quat(M.rotation))
        _set_inertia(body, model.inertias[j])
        kind, axis = joint_axis(model.joints[j])
        iq = model.joints[j].idx_q
        body.add_joint(
            name=names.joints[iq],
            type=mujoco.mjtJoint.mjJNT_HINGE if kind == "R" else mujoco.mjtJoint.mjJNT_SLIDE,
            axis=axis,
            range=[model.lowerPositionLimit[iq], model.upperPositionLimit[iq]],
            limited=mujoco.mjtLimited.mjLIMITED_TRUE,
            damping=damping,
            armature=armature,
        )
        bodies.append(body)

    tips, shapes = hand.attachments.tips, hand.attachments.shapes  # in joint frames
    for k, shape in enumerate(hand.collision_shapes):
        bodies[shapes.joints[k]].add_geom(
            name=names.geoms[k], type=shape.shape.mj_type, size=shape.shape.mj_size, pos=shapes.translations[k],
            quat=_quat(shapes.rotations[k]), friction=list(friction),
            rgba=[0.85, 0.55, 0.2, 1.0] if shape.is_fingertip else [0.35, 0.4, 0.5, 1.0],
        )
    for k in range(hand.n_tips):
        bodies[tips.joints[k]].add_site(name=names.fingertip_sites[k], pos=tips.translations[k],
                                        quat=_quat(tips.rotations[k]), size=[0.002, 0, 0])

    for j, joint in enumerate(hand.joint_names):  # couplings: q_j = offset + ratio * q_master
        (k,) = np.flatnonzero(hand.coupling[j])
        master = hand.actuated_joint_names[k]
        if master != joint:
            eq = spec.add_equality(
                name=f"{prefix}couple_{joint}", type=mujoco.mjtEq.mjEQ_JOINT, name1=prefix + joint,
                name2=prefix + master,
            )
            data = np.zeros(len(eq.data))  # polycoef: q_j = c0 + c1 q_master (+ c2..c4 = 0)
            data[:2] = hand.coupling_offset[j], hand.coupling[j, k]
            eq.data = data

    effort = actuation.effort
    for k, joint in enumerate(hand.actuated_joint_names):
        act = spec.add_actuator(name=names.actuators[k], target=prefix + joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_position(kp=kp[k], kv=kv[k])
        act.ctrlrange = [hand.lower[k], hand.upper[k]]
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = [-effort[k], effort[k]]
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE

    joints_of_shape = shapes.joints.tolist()
    checked = {frozenset((joints_of_shape[i], joints_of_shape[j])) for i, j in hand.self_collision_pairs}
    with_geoms = sorted(set(joints_of_shape))
    for a in range(len(with_geoms)):
        for b in range(a + 1, len(with_geoms)):
            ja, jb = with_geoms[a], with_geoms[b]
            if frozenset((ja, jb)) not in checked:
                spec.add_exclude(bodyname1=names.bodies[ja], bodyname2=names.bodies[jb])
    if gravity_compensation:
        for body in bodies:
            body.gravcomp = 1.0
    return spec


def add_mesh_geom(spec: mujoco.MjSpec, body: mujoco.MjsBody, name: str, vertices, faces, **geom) -> mujoco.MjsGeom:
    """A mesh geom ``name`` of ``body`` with its mesh asset ``<name>_mesh`` (MuJoCo draws the
    triangles and collides with their convex hull); ``geom`` keyword arguments (``contype``,
    ``rgba`` ...) are passed to ``MjsBody.add_geom``."""
    g = body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_MESH, **geom)
    mesh = spec.add_mesh(name=f"{name}_mesh")
    mesh.uservert = np.asarray(vertices, dtype=float).ravel().tolist()
    mesh.userface = np.asarray(faces, dtype=np.int64).ravel().tolist()
    mesh.inertia = mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL  # geometry only; masses are explicit
    g.meshname = mesh.name
    return g
