"""Grasp synthesis with the arm in the loop: :class:`ArmGraspSynthesis` (the paper's ``prob:rsrgs``
on the arm-hand-object system).

The floating-hand program (:class:`problems.synthesis.GraspSynthesis`, every row and phase of it)
extended (:meth:`problems.program.SynthesisProgram.extend`) by the arm's joints ``q_arm`` as
decision variables within the arm's limits, and rows:

* the palm pose **follows from the arm's forward kinematics**: ``palm_position = p(q_arm)`` and the
  rotation ``R(palm_quaternion) = R(q_arm)`` (the three skew entries of ``R(q_arm)^T R`` zero, its
  trace above 1 so the two frames are not half a turn apart): the palm variables are lifted, as the
  fingertip centres are;
* the arm's clearance rows of :meth:`problems.reach.ReachabilityGate.arm_rows` (links 1-7 above
  the table plane, links 1-6 outside the object's bounding sphere, by ``arm_clearance``);
* the manipulability row ``det(J J^T) >= min_manipulability^2`` (Yoshikawa's measure of the arm's
  6 x 7 flange Jacobian, :meth:`firmopt.robots.Assembly.manipulability`; ``J`` symbolic, its
  angular rows ``vee(dR/dq_i R^T)``).

Each attempt's ``q_arm`` starts at the inverse kinematics to the sampled palm pose (the gate's
solver, :meth:`problems.reach.ReachabilityGate.solve_ik`: a *reach-aware* start, the best start's
joints even where the pose is out of reach), and an accepted attempt also passes the gate's
independent arm checks (Coal: the arm's proxies off the table, the object and the hand, the
manipulability): a failed one is a failed check, so the attempt resamples. The accepted grasp's
record carries ``meta["arm"]``: the arm's name, its base pose and ``q_arm``.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from firmopt.robots import casadi_fk, forward_kinematics
from firmopt.robots.assembly import Assembly
from firmopt.validation import check_nonnegative

from .program import Rows
from .reach import MIN_MANIPULABILITY, ReachabilityGate
from .result import SynthesisResult
from .synthesis import GraspSynthesis

__all__ = ["ArmGraspSynthesis"]


def _vee(S: ca.SX) -> ca.SX:
    return ca.vertcat(S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1]) / 2.0


class ArmGraspSynthesis(GraspSynthesis):
    """Synthesis for a hand on an arm (module docstring).

    Parameters
    ----------
    assembly : firmopt.robots.Assembly or str
        The hand on its arm, ``assembly.base_pose`` in the object frame; or a hand name, mounted
        on ``arm`` at ``base_pose`` (4x4, object frame).
    obj : firmopt.objects.Object or str
    table_height : float, optional
        z (object frame) of the table plane the hand and the arm stay above.
    pedestal : (radius, height), optional
        m: the object stands on a pedestal (a cylinder on the table under its centre, the paper's
        ``(0.075, 0.04)``): the hand stays above the pedestal's top, the arm above the table and off
        the pedestal (:class:`problems.reach.ReachabilityGate`).
    arm_clearance : float
        m, the arm's margin from the table and the object's bounding sphere in the NLP.
    min_manipulability : float
        Yoshikawa threshold (:data:`problems.reach.MIN_MANIPULABILITY`).
    ik_starts : int
        Inverse-kinematics starts of each attempt's reach-aware start.
    **kwargs
        Everything else :class:`problems.synthesis.GraspSynthesis` takes.
    """

    def __init__(self, assembly: Assembly | str, obj: Any, *, table_height: float | None = None,
                 pedestal: tuple[float, float] | None = None, arm_clearance: float = 0.005,
                 min_manipulability: float = MIN_MANIPULABILITY, ik_starts: int = 2,
                 arm: str | None = None, base_pose=None, **kwargs):
        if isinstance(assembly, str):  # a hand name with arm= and base_pose= (the pool's JSON settings)
            from firmopt import robots

            assembly = robots.load(assembly, arm=arm or "panda",
                                   base_pose=None if base_pose is None else np.asarray(base_pose, dtype=float))
        if not isinstance(assembly, Assembly):
            raise TypeError(f"assembly must be a firmopt.robots.Assembly (robots.load(hand, arm=...)), "
                            f"got {type(assembly).__name__}")
        self.arm_clearance = check_nonnegative(arm_clearance, "arm_clearance", "m")
        import firmopt.objects as objects

        obj = objects.get(obj) if isinstance(obj, str) else obj
        self.gate = ReachabilityGate(assembly, obj, table_height=table_height, pedestal=pedestal,
                                     clearance=self.arm_clearance, min_manipulability=min_manipulability,
                                     n_starts=ik_starts)
        hand_floor = table_height if pedestal is None else table_height + float(pedestal[1])
        super().__init__(assembly.tool, obj, table_height=hand_floor, **kwargs)
        self.assembly = assembly
        #: the table plane the arm stands on (``table_height`` is the hand's floor: the pedestal's top)
        self.arm_table_height = table_height
        self.pedestal = pedestal
        n_arm = assembly.n_arm
        #: the arm's joints (decision variables)
        self.q_arm = ca.SX.sym("q_arm", n_arm)
        self.extend("q_arm", self.q_arm, assembly.hand.lower[:n_arm], assembly.hand.upper[:n_arm])
        T_base = ca.DM(assembly.base_pose.homogeneous)
        q_all = ca.vertcat(self.q_arm, self.q)
        palm_p, palm_R = assembly.casadi_palm()(T_base, q_all)
        _, _, shape_p, shape_R = casadi_fk(assembly.hand)(T_base, q_all)
        R = self.palm_rotation
        rows = [
            Rows(ca.vertcat(self.palm_position - palm_p, _vee(ca.mtimes(palm_R.T, R))), np.zeros(6), np.zeros(6),
                 "palm pose = arm FK"),
            Rows(ca.trace(ca.mtimes(palm_R.T, R)), np.ones(1), np.full(1, 3.5), "palm rotation = arm FK"),
            *self.gate.arm_rows(shape_p, shape_R),
        ]
        if min_manipulability > 0:
            rows.append(Rows(self._manipulability_squared(palm_p, palm_R), np.full(1, min_manipulability**2),
                             np.full(1, np.inf), "manipulability"))
        self.extension_rows = rows

    def _manipulability_squared(self, palm_p: ca.SX, palm_R: ca.SX) -> ca.SX:
        """``det(J J^T)`` of the flange Jacobian (world axes) w.r.t. ``q_arm``."""
        to_flange = self.assembly.palm_in_flange.inverse()
        flange_p = ca.mtimes(palm_R, ca.DM(to_flange.translation)) + palm_p
        J_lin = ca.jacobian(flange_p, self.q_arm)
        dR = ca.jacobian(ca.vec(palm_R), self.q_arm)
        J_ang = ca.horzcat(*[_vee(ca.mtimes(ca.reshape(dR[:, i], 3, 3), palm_R.T)) for i in range(self.q_arm.shape[0])])
        J = ca.vertcat(J_lin, J_ang)
        return ca.det(ca.mtimes(J, J.T))

    # ------------------------------------------------------------------ the extension's hooks
    def extension_start(self, palm_pose: np.ndarray, q: np.ndarray) -> np.ndarray:
        """The arm joints of the inverse kinematics to the sampled palm pose (reach-aware start)."""
        found = self.gate.solve_ik(palm_pose, np.clip(q, self.hand.lower, self.hand.upper))
        return self.assembly.arm.q_neutral.copy() if found.q_arm is None else found.q_arm

    def _split(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        from .attempts import unpack

        n = self.hand_variables.shape[0]
        T, q = unpack(x, self.hand.n_act)
        q_arm = np.asarray(x[n - self.assembly.n_arm:n], dtype=float)
        lo, hi = self.assembly.hand.lower[:self.assembly.n_arm], self.assembly.hand.upper[:self.assembly.n_arm]
        return T, np.clip(q, self.hand.lower, self.hand.upper), np.clip(q_arm, lo, hi)

    def extension_failures(self, x: np.ndarray) -> list[str]:
        """The gate's independent arm checks at the iterate (palm pose within tolerance of the arm's
        FK, Coal clearances, manipulability)."""
        T, q, q_arm = self._split(x)
        found = self.gate.check_arm(q_arm, q, T)
        return [] if found.reachable else [f"arm {found.status} ({found.reason})"]

    def _beyond_reach(self) -> str:
        """Why no palm pose near the object is reachable ('' when one may be): the object's bounding
        sphere farther from the shoulder than the arm's reach plus the flange-to-fingertip length."""
        shoulder, reach = self.gate.reach_bound
        placements = forward_kinematics(self.hand, self.hand.data(), self.hand.q_open)
        to_palm = float(np.linalg.norm(self.assembly.palm_in_flange.translation))
        span = to_palm + float(np.max(np.linalg.norm(placements.tips, axis=1)))
        gap = float(np.linalg.norm(self.assembly.base_pose.act(shoulder))) - float(self.obj.bounding_radius)
        if gap > reach + span:
            return (f"the object is beyond the arm's reach: {gap:.3g} m from the shoulder, the arm and the hand "
                    f"reach {reach + span:.3g} m")
        return ""

    def solve(self, *args, **kwargs) -> SynthesisResult:
        """:meth:`problems.synthesis.GraspSynthesis.solve`; the accepted grasp's ``meta["arm"]``
        holds the arm's name, base pose (4x4, object frame) and joints."""
        import dataclasses

        far = self._beyond_reach()
        if far:
            seed = kwargs.get("seed", args[0] if args else 0)
            return SynthesisResult("infeasible", None, None, None, 0, 0, 0.0, (), seed, far)
        result = super().solve(*args, **kwargs)
        if result.grasp is None or result.answer is None:
            return result
        _, _, q_arm = self._split(result.answer.x)
        arm = {"arm": self.assembly.arm.name, "base_pose": self.assembly.base_pose.homogeneous.tolist(),
               "table_height": self.arm_table_height, "pedestal": None if self.pedestal is None else list(self.pedestal),
               "q_arm": q_arm.tolist(), "manipulability": self.assembly.manipulability(
                   self.assembly.q(q_arm, result.grasp.q))}
        grasp = dataclasses.replace(result.grasp, meta={**result.grasp.meta, "arm": arm})
        return dataclasses.replace(result, grasp=grasp)
