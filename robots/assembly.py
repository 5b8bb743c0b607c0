"""A hand mounted on an arm, as one :class:`~firmopt.robots.Hand` (:class:`Assembly`, :func:`assemble`).

The assembly is built on the Hand machinery, not beside it: Pinocchio's ``appendModel`` bolts the
hand's model onto the arm's flange through the hand's mount (:data:`firmopt.robots.arm.MOUNTS`),
and the validating assembler (:func:`firmopt.robots.assemble.build_hand`) turns the composed model
into a Hand whose actuated joints are the arm's seven joints followed by the hand's actuated joints
(hardware order), whose couplings are the hand's, whose collision shapes are the arm's capsule
proxies followed by the hand's shapes, and whose fingertips are the hand's. So
:func:`~firmopt.robots.forward_kinematics`, :func:`~firmopt.robots.fingertip_jacobians`,
:func:`~firmopt.robots.casadi_fk`, :func:`~firmopt.robots.pair_distances` /
:class:`~firmopt.robots.SelfDistance` and :func:`~firmopt.robots.to_mjspec` all take
``assembly.hand``.

Frames: ``assembly.hand``'s root frame is the arm's base link and its ``palm_frame`` is the
identity, so the ``palm_pose`` argument of every Hand function is the **pose of the arm base** in
the world (``assembly.base_pose``); the canonical palm frame of the carried hand rides on the flange
(:meth:`Assembly.palm_pose`).

Self-collision pairs: the hand's own pairs, every arm-hand pair except shapes on adjacent bodies
(the hand's root body is rigidly bolted to link 7, so it counts as link 7 and is adjacent to
link 6), and the arm-arm pairs the arm's SRDF does not disable.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass

import casadi as ca
import numpy as np
import pinocchio as pin

from .actuation import Actuation, actuation_of
from .arm import ArmDescription, arm_description, mount_of
from .assemble import Mimic, build_hand
from .frames import as_se3
from .model import Hand
from .symbolic import casadi_fk

__all__ = ["Assembly", "assemble"]


@dataclass(frozen=True, eq=False)
class Assembly:
    """A hand on an arm.

    Attributes
    ----------
    hand : Hand
        The composed description (module docstring): ``q_act = [q_arm (n_arm), q_hand (tool.n_act)]``.
    tool : Hand
        The carried hand on its own (its canonical palm frame, its ``q_act`` order).
    arm : ArmDescription
    base_pose : pinocchio.SE3
        Pose of the arm's base link in the world (object) frame.
    mount : pinocchio.SE3
        Pose of the hand's root frame in the flange frame.
    """

    hand: Hand
    tool: Hand
    arm: ArmDescription
    base_pose: pin.SE3
    mount: pin.SE3

    @property
    def name(self) -> str:
        return self.hand.name

    @property
    def n_arm(self) -> int:
        return self.arm.nq

    @property
    def palm_in_flange(self) -> pin.SE3:
        """The carried hand's canonical palm frame in the flange frame."""
        return self.mount * self.tool.palm_frame

    @property
    def flange_frame_id(self) -> int:
        return self.hand.model.getFrameId(self.arm.flange)

    def q(self, q_arm, q_hand) -> np.ndarray:
        """The assembly's ``q_act`` from the arm joints and the hand's ``q_act``."""
        return np.concatenate([np.asarray(q_arm, dtype=float).reshape(-1), self.tool.as_q_act(q_hand, "q_hand")])

    def split(self, q_act) -> tuple[np.ndarray, np.ndarray]:
        """``(q_arm, q_hand)`` of an assembly ``q_act``."""
        q = self.hand.as_q_act(q_act)
        return q[: self.n_arm].copy(), q[self.n_arm:].copy()

    def with_base(self, base_pose) -> Assembly:
        """The same assembly on another base pose."""
        return dataclasses.replace(self, base_pose=as_se3(base_pose, "base_pose"))

    def flange_pose(self, q_act, data: pin.Data | None = None) -> pin.SE3:
        """World pose of the flange (Pinocchio)."""
        data = self.hand.data() if data is None else data
        pin.framesForwardKinematics(self.hand.model, data, self.hand.q_full(q_act))
        return self.base_pose * data.oMf[self.flange_frame_id]

    def palm_pose(self, q_act, data: pin.Data | None = None) -> np.ndarray:
        """World pose (4x4) of the carried hand's canonical palm frame: the floating hand's ``palm_pose``."""
        return (self.flange_pose(q_act, data) * self.palm_in_flange).homogeneous

    def flange_jacobian(self, q_act, data: pin.Data | None = None) -> np.ndarray:
        """(6, n_arm) Jacobian of the flange (linear; angular velocity) in world axes w.r.t. the arm joints."""
        data = self.hand.data() if data is None else data
        q = self.hand.q_full(q_act)
        J = pin.computeFrameJacobian(self.hand.model, data, q, self.flange_frame_id, pin.LOCAL_WORLD_ALIGNED)
        R = self.base_pose.rotation
        arm_columns = [self.hand.model.joints[j].idx_v for j in range(1, self.n_arm + 1)]
        return np.vstack([R @ J[:3, arm_columns], R @ J[3:, arm_columns]])

    def translated(self, q_act, offset, iterations: int = 100, tol: float = 1e-6) -> np.ndarray:
        """Arm joints moving the flange by ``offset`` (3, world m) at the same orientation: damped
        least-squares steps on the 6-D flange error within the joint limits (hand joints kept).
        Returns the assembly's ``q_act``; ValueError when the pose is not reached within 1 mm."""
        q = self.hand.as_q_act(q_act).copy()
        data, n = self.hand.data(), self.n_arm
        start = self.flange_pose(q, data)
        goal = pin.SE3(start.rotation, start.translation + np.asarray(offset, dtype=float).reshape(3))
        for _ in range(iterations):
            M = self.flange_pose(q, data)
            err = np.concatenate([goal.translation - M.translation, pin.log3(goal.rotation @ M.rotation.T)])
            if np.linalg.norm(err) < tol:
                break
            J = self.flange_jacobian(q, data)
            step = J.T @ np.linalg.solve(J @ J.T + 1e-6 * np.eye(6), err)
            q[:n] = np.clip(q[:n] + step, self.hand.lower[:n], self.hand.upper[:n])
        reached = self.flange_pose(q, data).translation
        if np.linalg.norm(reached - goal.translation) > 1e-3:
            raise ValueError(f"the flange cannot move by {np.round(offset, 4).tolist()} m from this configuration "
                             f"(stops {np.linalg.norm(reached - goal.translation) * 1e3:.3g} mm short)")
        return q

    @functools.cached_property
    def palm_anchor(self) -> tuple[int, pin.SE3]:
        """``(k, C)``: collision shape ``k`` rides on the flange's body (link 7) and the canonical
        palm frame is ``shape_k_pose * C`` (what :meth:`casadi_palm` reads off ``casadi_fk``)."""
        model, shapes = self.hand.model, self.hand.attachments.shapes
        flange = model.frames[self.flange_frame_id]
        k = int(np.flatnonzero(shapes.joints == flange.parentJoint)[0])
        shape_in_joint = pin.SE3(shapes.rotations[k], shapes.translations[k])
        return k, shape_in_joint.inverse() * flange.placement * self.palm_in_flange

    def casadi_palm(self) -> ca.Function:
        """``casadi.Function`` ``(T_base 4x4, q_act) -> (palm_p 3x1, palm_R 3x3)``: the canonical palm
        frame in the world from :func:`~firmopt.robots.casadi_fk` (smooth in ``q_act``)."""
        k, C = self.palm_anchor
        T, q = ca.SX.sym("T_base", 4, 4), ca.SX.sym("q_act", self.hand.n_act)
        _, _, shape_p, shape_R = casadi_fk(self.hand)(T, q)
        R = shape_R[:, 3 * k:3 * k + 3]
        return ca.Function("palm", [T, q], [ca.mtimes(R, ca.DM(C.translation)) + shape_p[:, k],
                                            ca.mtimes(R, ca.DM(C.rotation))], ["T_base", "q_act"], ["palm_p", "palm_R"])

    def manipulability(self, q_act, data: pin.Data | None = None) -> float:
        """Yoshikawa's manipulability ``sqrt(det(J J^T))`` of the arm's 6 x n_arm flange Jacobian
        (:meth:`flange_jacobian`; m^3/rad^3 units mixed as in Yoshikawa 1985; 0 at a singularity)."""
        J = self.flange_jacobian(q_act, data)
        return float(np.sqrt(max(np.linalg.det(J @ J.T), 0.0)))


def _mimics(hand: Hand) -> list[Mimic]:
    """The hand's couplings as mimic relations by joint name."""
    out = []
    for j, joint in enumerate(hand.joint_names):
        (k,) = np.flatnonzero(hand.coupling[j])
        master = hand.actuated_joint_names[k]
        if master != joint:
            out.append(Mimic(joint, master, float(hand.coupling[j, k]), float(hand.coupling_offset[j])))
    return out


def assemble(tool: Hand, arm: str | ArmDescription = "panda", base_pose=None, mount=None) -> Assembly:
    """Mount ``tool`` on ``arm`` (module docstring).

    Parameters
    ----------
    tool : Hand
        A built-in hand (its mount comes from :data:`firmopt.robots.arm.MOUNTS`) or any hand with
        ``mount`` given.
    arm : str or ArmDescription
        ``"panda"`` (:data:`firmopt.robots.arm.ARMS`).
    base_pose : (4, 4) array or pinocchio.SE3, optional
        Pose of the arm's base in the world; identity if omitted.
    mount : (4, 4) array or pinocchio.SE3, optional
        Pose of the hand's root frame in the flange frame; default the hand's documented mount.
    """
    arm = arm_description(arm) if isinstance(arm, str) else arm
    base = pin.SE3.Identity() if base_pose is None else as_se3(base_pose, "base_pose")
    mount = mount_of(tool.name) if mount is None else as_se3(mount, "mount")
    clash = sorted(set(arm.joint_names) & set(tool.joint_names))
    if clash:
        raise ValueError(f"arm {arm.name!r} and hand {tool.name!r} share joint names {clash}")
    flange = arm.model.getFrameId(arm.flange)
    model = pin.appendModel(arm.model, tool.model, flange, mount)
    model.name = f"{tool.name}_on_{arm.name}"
    q_open = {**dict(zip(arm.joint_names, arm.q_neutral)), **dict(zip(tool.actuated_joint_names, tool.q_open))}
    q_closed = {**dict(zip(arm.joint_names, arm.q_neutral)), **dict(zip(tool.actuated_joint_names, tool.q_closed))}
    # arm-arm pairs the SRDF disables, and the hand's own exclusions (its hand.toml's, by link)
    hand_exclusions = _excluded_links(tool)
    composed = build_hand(
        model, name=model.name, mimics=_mimics(tool), fingertips=tool.fingertips, palm_frame=pin.SE3.Identity(),
        actuated=arm.joint_names + tool.actuated_joint_names, q_open=q_open, q_closed=q_closed,
        collision_shapes=arm.shapes + tool.collision_shapes,
        exclude_pairs=list(arm.disabled_pairs) + hand_exclusions, source=f"{arm.name} + {tool.source}",
    )
    tool_actuation = actuation_of(tool)
    arm_effort = np.asarray(arm.model.effortLimit, dtype=float)
    actuation = Actuation(np.concatenate([arm_effort, tool_actuation.effort]),
                          np.concatenate([arm.kp, tool_actuation.kp]), np.concatenate([arm.kv, tool_actuation.kv]),
                          tool_actuation.defaulted)
    return Assembly(hand=dataclasses.replace(composed, actuation=actuation), tool=tool, arm=arm,
                    base_pose=base, mount=mount)


def _excluded_links(tool: Hand) -> list[tuple[str, str]]:
    """Link pairs of ``tool`` whose shapes are on distinct non-adjacent bodies but never checked
    (its description's ``exclude_pairs``): recovered from the pairs it does check."""
    from .collision import self_collision_pairs

    full = set(self_collision_pairs(tool.model, tool.collision_shapes))
    missing = full - set(tool.self_collision_pairs)
    return sorted({(tool.collision_shapes[i].frame, tool.collision_shapes[j].frame) for i, j in missing})
