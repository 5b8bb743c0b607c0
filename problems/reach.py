"""The arm-reachability gate for floating-hand grasps (the paper's ``app:leapext`` gate).

A floating-hand grasp fixes the palm pose and the hand joints in the object frame; the gate asks
whether the arm carrying the hand (:class:`firmopt.robots.Assembly`) reaches that palm pose above
the table without touching it or the object, at a manipulability above a threshold:

* **pre-checks** (statuses without Ipopt): the table plane above the arm's base (the table inside
  the arm base); the flange farther from the shoulder than the sum of the arm's link lengths
  (beyond reach);
* **inverse kinematics**: one Ipopt NLP compiled per gate, over the arm joints within their limits,
  minimizing ``|p - p*|^2 / L^2 + |R - R*|_F^2 / 2`` (``L`` = :data:`POSE_LENGTH`; plus a 1e-6
  pull to the arm's neutral posture) with the hand joints fixed to the grasp's, subject to every
  arm shape (links 1-7) above the table plane and off an optional pedestal by ``clearance`` and
  links 1-6 outside the object's bounding sphere by ``clearance`` (smooth rows, :meth:`ReachabilityGate.arm_rows`);
  started from the neutral arm and seeded random configurations (``n_starts``);
* **independent checks** of each solution: the palm pose error (``position_tol``, ``rotation_tol``),
  Coal distances of every arm shape to the table half-space and to the object's collision
  geometry and of the arm-hand and arm-arm pairs (all > 0), then the manipulability.

Manipulability is Yoshikawa's ``sqrt(det(J J^T))`` of the arm's 6 x 7 flange Jacobian
(:meth:`firmopt.robots.Assembly.manipulability`, world axes, m and rad); the default threshold
:data:`MIN_MANIPULABILITY` is an eighth of its value at the Panda's neutral posture (0.080).

Statuses (:data:`REACH_STATUSES`): ``reachable``; ``unreachable`` (the palm pose is not reached
within tolerance, or beyond reach); ``below_manipulability`` (reached, collision-free, but too
close to a singularity); ``collision`` (reached only in contact with the table, the object or
itself, or the table inside the arm base); ``solver_failed`` (Ipopt errored on every start). When
no start is reachable the status of the start that got furthest is reported (that order).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from collections.abc import Iterable, Sequence

import casadi as ca
import coal
import numpy as np
import pinocchio as pin

from firmopt.geometry import Cylinder, coal_transform, distance_request
from firmopt.robots import casadi_fk, forward_kinematics, pair_distances
from firmopt.robots.assembly import Assembly
from firmopt.validation import check_int, check_nonnegative, check_number, check_positive

from .ipopt import ipopt_solver, solve_nlp
from .program import Rows

__all__ = ["MIN_MANIPULABILITY", "POSE_LENGTH", "REACH_STATUSES", "ReachResult", "ReachabilityGate",
           "filter_reachable"]

REACH_STATUSES = ("reachable", "unreachable", "below_manipulability", "collision", "solver_failed")
#: The order in which a failed start "got further" (the report's status when nothing is reachable).
_PROGRESS = ("solver_failed", "unreachable", "collision", "below_manipulability", "reachable")
MIN_MANIPULABILITY = 0.01
"""Default Yoshikawa threshold (module docstring)."""
POSE_LENGTH = 0.1
"""m: the IK objective's position scale (1 mm of position costs as much as 0.01 rad of rotation)."""
_IK_OPTIONS = {"tol": 1e-10, "acceptable_tol": 1e-8, "max_iter": 200, "hessian_approximation": "exact"}


@dataclass(frozen=True)
class ReachResult:
    """What the gate found for one palm pose.

    Attributes
    ----------
    status : str
        One of :data:`REACH_STATUSES`.
    q_arm : (n_arm,) ndarray or None
        The arm joints (rad) of the best start (None when no start ran).
    position_error, rotation_error : float
        Palm pose error (m, rad) at ``q_arm`` (inf without one).
    manipulability : float
        Yoshikawa's measure at ``q_arm`` (0 without one).
    table_clearance, object_clearance, self_clearance : float
        Coal distances (m) at ``q_arm``: arm links 1-7 to the table half-space, every arm shape to
        the object, arm-hand and arm-arm pairs (inf where there is no table/object/pair).
    reason : str
        Why, in words.
    starts : int
        Inverse-kinematics starts run.
    time : float
        Seconds.
    """

    status: str
    q_arm: np.ndarray | None
    position_error: float = np.inf
    rotation_error: float = np.inf
    manipulability: float = 0.0
    table_clearance: float = np.inf
    object_clearance: float = np.inf
    self_clearance: float = np.inf
    reason: str = ""
    starts: int = 0
    time: float = 0.0

    @property
    def reachable(self) -> bool:
        return self.status == "reachable"

    def to_dict(self) -> dict:
        out = dataclasses.asdict(self)
        out["q_arm"] = None if self.q_arm is None else self.q_arm.tolist()
        return {k: (None if isinstance(v, float) and not np.isfinite(v) else v) for k, v in out.items()}


def _rotation_angle(R: np.ndarray, R_target: np.ndarray) -> float:
    return float(np.arccos(np.clip((np.trace(R.T @ R_target) - 1.0) / 2.0, -1.0, 1.0)))


class ReachabilityGate:
    """Inverse kinematics on a hand-arm assembly to floating-hand palm poses (module docstring).

    Parameters
    ----------
    assembly : firmopt.robots.Assembly
        The hand on its arm, ``assembly.base_pose`` in the object frame.
    obj : firmopt.objects.Object, optional
        The object (origin at its centre of mass); None: no arm-object rows or checks.
    table_height : float, optional
        z (object frame, m) of the table plane; None: no table.
    pedestal : (radius, height), optional
        m: a cylinder standing on the table under the object's centre (the paper's 150 x 40 mm
        pedestal is ``(0.075, 0.04)``): the arm's links 1-7 stay off it too (``table_clearance``
        reports the nearer of the two).
    clearance : float
        m, the NLP's margin of the arm from the table and the object's bounding sphere.
    min_manipulability : float
        Yoshikawa threshold (:data:`MIN_MANIPULABILITY`).
    n_starts : int
        IK starts: the neutral arm, then seeded uniform configurations within the limits.
    position_tol, rotation_tol : float
        m and rad: the palm pose counts as reached within them.
    """

    def __init__(self, assembly: Assembly, obj=None, *, table_height: float | None = None,
                 pedestal: tuple[float, float] | None = None, clearance: float = 0.005,
                 min_manipulability: float = MIN_MANIPULABILITY, n_starts: int = 4, position_tol: float = 1e-3,
                 rotation_tol: float = 1e-2):
        if not isinstance(assembly, Assembly):
            raise TypeError(f"assembly must be a firmopt.robots.Assembly (robots.load(hand, arm=...)), "
                            f"got {type(assembly).__name__}")
        self.assembly, self.obj = assembly, obj
        self.table_height = None if table_height is None else check_number(table_height, "table_height", unit="m")
        self.pedestal = None
        if pedestal is not None:
            if self.table_height is None or np.ndim(pedestal) != 1 or len(pedestal) != 2:
                raise ValueError(f"pedestal must be (radius, height) in m, on a table (table_height), got {pedestal!r}")
            radius, height = (check_positive(v, f"pedestal {n}", unit="m") for v, n in zip(pedestal, ("radius", "height")))
            self.pedestal = Cylinder(radius, height)
            self.pedestal_centre = np.array([0.0, 0.0, self.table_height + height / 2])
        self.clearance = check_nonnegative(clearance, "clearance", unit="m")
        self.min_manipulability = check_nonnegative(min_manipulability, "min_manipulability")
        self.n_starts = check_int(n_starts, "n_starts", low=1)
        self.position_tol = check_positive(position_tol, "position_tol", unit="m")
        self.rotation_tol = check_positive(rotation_tol, "rotation_tol", unit="rad")
        hand, arm = assembly.hand, assembly.arm
        n_arm_shapes = len(arm.shapes)
        joints = hand.attachments.shapes.joints
        self._arm_shapes = np.arange(n_arm_shapes)
        self._moving = [k for k in range(n_arm_shapes) if joints[k] != 0]  # links 1-7 (joint 0: the base)
        self._link7 = [k for k in range(n_arm_shapes) if joints[k] == assembly.n_arm]
        self._free = [k for k in self._moving if k not in self._link7]  # links 1-6
        self._pairs = [(i, j) for i, j in hand.self_collision_pairs if i < n_arm_shapes or j < n_arm_shapes]
        self.reach_bound = self._reach_bound()
        self._object_distance = None
        if obj is not None:
            from firmopt.objects import HandObjectDistance

            self._object_distance = HandObjectDistance([hand.collision_shapes[k].geometry for k in self._arm_shapes],
                                                       obj, cutoff=None)
        self._solver, self._bounds = self._compile()

    # ------------------------------------------------------------------ construction
    def _reach_bound(self) -> tuple[np.ndarray, float]:
        """``reach_bound``: (shoulder in the base frame, the largest shoulder-flange distance): the second joint's
        origin (the first's position is constant) and the sum of the segment lengths between the
        joint origins and the flange, which bounds their distance in every configuration."""
        model, a = self.assembly.hand.model, self.assembly
        data = model.createData()
        pin.framesForwardKinematics(model, data, a.hand.q_full(a.hand.q_open))
        points = [data.oMi[j].translation for j in range(2, a.n_arm + 1)]
        points.append(data.oMf[a.flange_frame_id].translation)
        return points[0].copy(), float(sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))

    def _compile(self):
        a, hand = self.assembly, self.assembly.hand
        n_arm, n_hand = a.n_arm, a.tool.n_act
        q_arm, q_hand = ca.SX.sym("q_arm", n_arm), ca.SX.sym("q_hand", n_hand)
        p_star, R_star = ca.SX.sym("p_star", 3), ca.SX.sym("R_star", 3, 3)
        T_base = ca.DM(a.base_pose.homogeneous)
        q = ca.vertcat(q_arm, q_hand)
        palm_p, palm_R = a.casadi_palm()(T_base, q)
        _, _, shape_p, shape_R = casadi_fk(hand)(T_base, q)
        f = ca.sumsqr(palm_p - p_star) / POSE_LENGTH**2 + 0.5 * ca.sumsqr(palm_R - R_star)
        f = f + 1e-6 * ca.sumsqr(q_arm - a.arm.q_neutral)
        rows = self.arm_rows(shape_p, shape_R)
        g = ca.vertcat(*[r.expr for r in rows]) if rows else ca.SX(0, 1)
        lower = np.concatenate([r.lower for r in rows]) if rows else np.zeros(0)
        nlp = {"x": q_arm, "p": ca.vertcat(q_hand, p_star, ca.vec(R_star)), "f": f, "g": g}
        solver = ipopt_solver(nlp, "reach", dict(_IK_OPTIONS))
        lbx, ubx = hand.lower[:n_arm], hand.upper[:n_arm]
        return solver, (lbx, ubx, lower, np.full(len(lower), np.inf))

    def arm_rows(self, shape_p: ca.SX, shape_R: ca.SX) -> list[Rows]:
        """The smooth clearance rows of the arm at the assembly's shape placements (``casadi_fk``
        layout, object frame): links 1-7 above the table plane and outside the pedestal (five points
        on each capsule's axis), links 1-6 outside the object's bounding sphere (three points), all
        by ``clearance``."""
        hand, rows = self.assembly.hand, []
        if self.table_height is not None:
            e = ca.vertcat(*[hand.collision_shapes[k].shape.lowest_z_rows(shape_p[:, k], shape_R[:, 3 * k:3 * k + 3])
                             for k in self._moving])
            rows.append(Rows(e, np.full(e.shape[0], self.table_height + self.clearance), np.full(e.shape[0], np.inf),
                             "arm above the table"))
        if self.pedestal is not None:
            e, low = [], []
            for k in self._moving:
                s = hand.collision_shapes[k].shape
                for t in np.linspace(-0.5, 0.5, 5):
                    point = shape_p[:, k] + t * s.length * shape_R[:, 3 * k + 2] - ca.DM(self.pedestal_centre)
                    e.append(self.pedestal.sdf(point))
                    low.append(s.radius + self.clearance)
            rows.append(Rows(ca.vertcat(*e), np.array(low), np.full(len(low), np.inf), "arm off the pedestal"))
        if self.obj is not None:
            radius, e, low = float(self.obj.bounding_radius), [], []
            for k in self._free:
                s = hand.collision_shapes[k].shape
                for t in (-0.5, 0.0, 0.5):
                    e.append(ca.sumsqr(shape_p[:, k] + t * s.length * shape_R[:, 3 * k + 2]))
                    low.append((radius + s.radius + self.clearance) ** 2)
            rows.append(Rows(ca.vertcat(*e), np.array(low), np.full(len(low), np.inf), "arm off the object"))
        return rows

    # ------------------------------------------------------------------ checks
    def _table_distance(self, placements, shapes: Sequence[int]) -> float:
        if self.table_height is None or not len(shapes):
            return np.inf
        plane = coal.Halfspace(np.array([0.0, 0.0, 1.0]), self.table_height)
        request, identity, out = distance_request(), coal.Transform3s(), np.inf
        for k in shapes:
            result = coal.DistanceResult()
            T = coal_transform(placements.shape_positions[k], placements.shape_rotations[k])
            out = min(out, coal.distance(self.assembly.hand.collision_shapes[k].geometry, T, plane, identity,
                                         request, result))
        return float(out)

    def _pedestal_distance(self, placements) -> float:
        if self.pedestal is None:
            return np.inf
        geometry, request = self.pedestal.coal_geometry(), distance_request()
        T, out = coal_transform(self.pedestal_centre, np.eye(3)), np.inf
        for k in self._moving:
            result = coal.DistanceResult()
            S = coal_transform(placements.shape_positions[k], placements.shape_rotations[k])
            out = min(out, coal.distance(self.assembly.hand.collision_shapes[k].geometry, S, geometry, T, request, result))
        return float(out)

    def check_arm(self, q_arm, q_hand, target: np.ndarray) -> ReachResult:
        """The independent checks of an arm configuration carrying the hand at ``q_hand`` to the palm
        pose ``target`` (module docstring): its :class:`ReachResult`."""
        a = self.assembly
        q = a.q(q_arm, q_hand)
        palm = a.palm_pose(q)
        pos_err = float(np.linalg.norm(palm[:3, 3] - target[:3, 3]))
        rot_err = _rotation_angle(palm[:3, :3], target[:3, :3])
        common = {"q_arm": np.asarray(q_arm, dtype=float).copy(), "position_error": pos_err, "rotation_error": rot_err}
        if pos_err > self.position_tol or rot_err > self.rotation_tol:
            return ReachResult("unreachable", reason=f"palm pose missed by {pos_err * 1e3:.3g} mm, "
                               f"{np.degrees(rot_err):.3g} deg", **common)
        placements = forward_kinematics(a.hand, a.hand.data(), q, palm_pose=a.base_pose, check_limits=False)
        table = min(self._table_distance(placements, self._moving), self._pedestal_distance(placements))
        obj = np.inf
        if self._object_distance is not None:
            P = np.array([np.eye(4) for _ in self._arm_shapes])
            P[:, :3, :3] = placements.shape_rotations[self._arm_shapes]
            P[:, :3, 3] = placements.shape_positions[self._arm_shapes]
            obj = float(self._object_distance(P).distance.min())
        own = float(pair_distances(a.hand, placements, self._pairs).min()) if self._pairs else np.inf
        manip = a.manipulability(q)
        common.update(table_clearance=table, object_clearance=obj, self_clearance=own, manipulability=manip)
        if min(table, obj, own) <= 0.0:
            what = [n for n, d in (("the table", table), ("the object", obj), ("itself", own)) if d <= 0.0]
            return ReachResult("collision", reason=f"the arm touches {' and '.join(what)}", **common)
        if manip < self.min_manipulability:
            return ReachResult("below_manipulability", reason=f"manipulability {manip:.3g} < "
                               f"{self.min_manipulability:.3g}", **common)
        return ReachResult("reachable", reason="", **common)

    def _prechecks(self, target: np.ndarray) -> ReachResult | None:
        a = self.assembly
        base = a.base_pose
        if self.table_height is not None and base.translation[2] < self.table_height - 1e-9:
            return ReachResult("collision", None, reason=f"the table plane z = {self.table_height:.4g} m is inside the "
                               f"arm base (base at z = {base.translation[2]:.4g} m)")
        flange = pin.SE3(target) * a.palm_in_flange.inverse()
        shoulder = base.act(self.reach_bound[0])
        distance = float(np.linalg.norm(flange.translation - shoulder))
        if distance > self.reach_bound[1]:
            return ReachResult("unreachable", None, reason=f"the flange would be {distance:.3g} m from the shoulder, "
                               f"beyond the arm's reach ({self.reach_bound[1]:.3g} m)")
        return None

    # ------------------------------------------------------------------ public
    def __call__(self, palm_pose, q_hand, seed: int = 0) -> ReachResult:
        """Gate one floating-hand grasp: its palm pose (4x4, object frame) and hand joints."""
        t0 = time.perf_counter()
        target = np.asarray(palm_pose, dtype=float)
        if target.shape != (4, 4) or not np.all(np.isfinite(target)):
            raise ValueError(f"palm_pose must be a finite 4x4 matrix, got shape {target.shape}")
        q_hand = self.assembly.tool.as_q_act(q_hand, "q_hand")
        early = self._prechecks(target)
        if early is not None:
            return dataclasses.replace(early, time=time.perf_counter() - t0)
        return dataclasses.replace(self.solve_ik(target, q_hand, seed), time=time.perf_counter() - t0)

    def solve_ik(self, target: np.ndarray, q_hand: np.ndarray, seed: int = 0) -> ReachResult:
        """The inverse-kinematics starts and checks of :meth:`__call__` (no pre-checks): the first
        reachable start, else the one that got furthest."""
        a = self.assembly
        lbx, ubx, lbg, ubg = self._bounds
        p = np.concatenate([q_hand, target[:3, 3], target[:3, :3].ravel(order="F")])
        rng = np.random.default_rng(seed)
        starts = [a.arm.q_neutral] + [rng.uniform(lbx, ubx) for _ in range(self.n_starts - 1)]
        best, runs = None, 0
        for x0 in starts:
            runs += 1
            result = solve_nlp(self._solver, x0, p, lbx, ubx, lbg, ubg)
            if result.status == "error":
                found = ReachResult("solver_failed", None, reason=f"Ipopt: {result.return_status}")
            else:
                found = self.check_arm(np.clip(result.x, lbx, ubx), q_hand, target)
            if best is None or _PROGRESS.index(found.status) > _PROGRESS.index(best.status):
                best = found
            if best.reachable:
                break
        return dataclasses.replace(best, starts=runs)

    def check(self, grasp, seed: int = 0) -> ReachResult:
        """Gate a grasp record (``firmopt.grasp.Grasp`` of the carried hand, with ``palm_pose`` and ``q``)."""
        if grasp.palm_pose is None or grasp.q is None:
            raise ValueError("grasp: the gate needs a record with palm_pose and q (a synthesized grasp)")
        if grasp.hand not in (None, self.assembly.tool.name):
            raise ValueError(f"grasp.hand is {grasp.hand!r}, the gate's hand is {self.assembly.tool.name!r}")
        return self(grasp.palm_pose, grasp.q, seed=seed)


def filter_reachable(gate: ReachabilityGate, grasps: Iterable, seed: int = 0) -> tuple[list, list[ReachResult]]:
    """The grasps ``gate`` accepts (each with ``meta["reach"]``: the result as a dict, its arm
    joints) and every grasp's :class:`ReachResult`, in input order."""
    kept, results = [], []
    for grasp in grasps:
        result = gate.check(grasp, seed=seed)
        results.append(result)
        if result.reachable:
            kept.append(dataclasses.replace(grasp, meta={**grasp.meta, "reach": result.to_dict()}))
    return kept, results
