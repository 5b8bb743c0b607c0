"""Risk-sensitive grasp synthesis as a declarative CasADi program solved by Ipopt.

The paper's problem ``prob:rsrgs``: find a palm pose and joint angles whose fingertips touch the
object and whose grasp keeps force closure in the adverse tail of the friction prior. As in
FRoGGeR, force closure enters the NLP through the *lifted* min-weight LP ``W(mu) alpha = 0``,
``1'alpha = 1``, ``alpha >= l``, maximize ``l``, here in slack form: ``alpha = l + slack`` with
``slack >= 0`` and ``l = (1 - 1'slack) / m`` (the form with ``alpha >= l`` rows is degenerate
where ``l`` saturates). The objectives (chosen by name):

``"min_weight"``
    FRoGGeR's ``l_star`` at ``mu_nom`` (the baseline).
``"risk_min_weight"``
    the paper's ``l_star^(beta)``: the same program at the risk-adjusted friction ``v_beta``.
``"risk_l1"``
    ours: the largest L1 ball (torques scaled by the object's size) inscribed in the wrench
    space at ``v_beta``, ``max r  s.t.  r d_k in conv W(v_beta)`` for the 12 directions ``d_k``
    (a lower bound of ``eps_beta`` up to the scale; it keeps depending on ``mu`` where ``l_star``
    saturates at ``1/m`` because the normals balance). Solved after a ``risk_min_weight`` phase
    that makes the grasp force-closed, warm-started from ray-shooting LPs.

Both min-weight objectives reward ``m l`` up to ``l_target`` (default 0.7): every grasp whose
normals balance reaches ``l = 1/m``, and pushing there drives all m weights to one value for
little change of the grasp (measured: 7x the iterations).

Decision variables: the palm position (3) and a quaternion (4, unit norm as a constraint: a
well-posed, singularity-free parameterization of SO(3)), the actuated joint angles, the fingertip
sphere centres (lifted, ``== `` the kinematics; for a mesh also the SDF values and gradients
there) and the weights. Contacts: every fingertip contact sphere on the object (signed distance
of its centre = radius, down to ``d_pen`` of penetration), the contact normal from the SDF
gradient, the contact point the projection of the centre. Collisions, in two layers:

* smooth stand-ins inside the program (:mod:`problems.standins`): the fingertip links behind the
  contacts' tangent planes, neighbouring fingers apart, the object in front of the palm;
* then the independent Coal check (:mod:`problems.checks`); while only collisions fail, rounds of
  re-solves with Coal's distances linearized at the witness points as a few parameter-driven
  rows (:mod:`problems.collision`), no callback inside Ipopt.

An optional table plane. Every expression is built once per problem and compiled
(:meth:`GraspSynthesis.build`); solving again only changes the numbers. Measured costs and the
benchmark: ``python -m firmopt.studies.bench_synthesis``.

Users add their own terms before :meth:`GraspSynthesis.solve`, CasADi ``Opti`` style::

    prob = GraspSynthesis(hand, obj, prior=fo.friction.ADVERSE, beta=0.9)
    prob.subject_to(prob.palm_position[2] >= 0.02)      # palm above the object's centre
    prob.minimize(1e-2 * casadi.sumsqr(prob.q - hand.q_open))
    result = prob.solve(seed=0)
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from firmopt.certificate import Certificate, certify
from firmopt.friction import NOMINAL, Prior, check_beta, parse_prior
from firmopt.grasp import Grasp
from .ipopt import NLPResult, ipopt_solver, solve_nlp
from firmopt.wrench import ContactSet, check_mu

from .checks import FeasibilityReport, check_grasp, object_clearances, object_distance
from .collision import WitnessSlots
from .samplers import SamplerConfig, principal_axes, sample_initial, sampler_for
from .standins import finger_gap_rows, palm_plane_rows, tip_plane_rows

__all__ = ["GraspSynthesis", "SynthesisResult", "AttemptRecord", "OBJECTIVES", "STATUSES"]

OBJECTIVES = ("min_weight", "risk_min_weight", "risk_l1")

#: Default ``l_target``: the min-weight objectives reward ``m l`` up to this level only. ``l`` saturates
#: at ``1/m`` on every grasp whose normals balance, so pushing the last 30% makes Ipopt drive all m
#: weights to one value for little change of the grasp; measured on Allegro/cylinder (12 seeds,
#: slack form): median 226 -> 32 Ipopt iterations.
L_TARGET = 0.7

#: Re-solves with Coal-linearized collision rows after the first solve (see ``_run_attempt``), their
#: Ipopt iteration cap (one that has not converged by then rarely does: resample instead; measured
#: on Allegro and Shadow, big cans and the mustard bottle: 300 -> 80 cut the median by 0-20%) and the
#: number of rows (slots) for hand-object and self-collision constraints.
COLLISION_ROUNDS = 4
ROUND_MAX_ITER = 80
L1_MAX_ITER = 60
OBJECT_SLOTS = 6
PAIR_SLOTS = 6

#: Ipopt settings of synthesis. L-BFGS Hessians: fewer iterations than the exact Hessian here and far
#: cheaper ones. Tolerances loose for metres and unit wrenches (the independent check decides:
#: surface within 0.2 mm, collisions within 0.2 mm): measured on Allegro/cylinder, 12 seeds, median
#: 40 -> 29 iterations against the defaults of :mod:`problems.ipopt`.
SYNTHESIS_IPOPT_OPTIONS = {
    "hessian_approximation": "limited-memory",
    "tol": 1e-4,
    "constr_viol_tol": 2e-5,
    "dual_inf_tol": 1e-2,
    "compl_inf_tol": 1e-4,
    "acceptable_tol": 1e-2,
    "acceptable_iter": 1,
    "acceptable_constr_viol_tol": 5e-5,
    "max_iter": 150,
}
STATUSES = ("converged", "infeasible", "budget_exhausted", "error")


@dataclass(frozen=True)
class AttemptRecord:
    """One sampled initial condition and what became of it (``rounds``: re-solves with
    Coal-linearized collision rows; ``wall_time``: its Ipopt solves)."""

    attempt: int
    nlp_status: str
    iterations: int
    wall_time: float
    accepted: bool
    failed_checks: tuple[str, ...] = ()
    rounds: int = 0


@dataclass(frozen=True)
class SynthesisResult:
    """Outcome of :meth:`GraspSynthesis.solve`.

    Attributes
    ----------
    status : str
        ``"converged"`` (an accepted grasp), ``"infeasible"`` (every attempt failed its checks),
        ``"budget_exhausted"`` (the time limit stopped the attempts) or ``"error"``.
    grasp : Grasp or None
        The accepted grasp (contacts and inward normals in the object frame, q, palm pose).
    certificate : Certificate or None
        Its certificate under the problem's prior and beta (computed post hoc at the true contacts).
    checks : FeasibilityReport or None
        The independent feasibility check of the accepted grasp.
    attempts : int
    iterations : int
        Ipopt iterations over all attempts.
    wall_time : float
        Seconds over all attempts (sampling, Ipopt, checks, the certificate), without the one-off
        compilation of the programs (``build_time``).
    log : tuple of AttemptRecord
    seed : int
    message : str
    build_time : float
        Seconds this call spent compiling (0 once the problem is built, see :meth:`GraspSynthesis.build`).
    certify_time : float
        Seconds of ``wall_time`` spent in the certificate.
    """

    status: str
    grasp: Grasp | None
    certificate: Certificate | None
    checks: FeasibilityReport | None
    attempts: int
    iterations: int
    wall_time: float
    log: tuple[AttemptRecord, ...]
    seed: int
    message: str = ""
    build_time: float = 0.0
    certify_time: float = 0.0

    @property
    def success(self) -> bool:
        return self.status == "converged"


def _quat_to_rot(q):
    """Rotation matrix of the (normalized) quaternion ``q = (w, x, y, z)``."""
    q = q / ca.sqrt(ca.sumsqr(q) + 1e-12)
    w, x, y, z = q[0], q[1], q[2], q[3]
    return ca.vertcat(
        ca.horzcat(1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        ca.horzcat(2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        ca.horzcat(2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)),
    )


def _rot_to_quat(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method)."""
    tr = np.trace(R)
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        q = np.zeros(4)
        q[0] = (R[k, j] - R[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (R[j, i] + R[i, j]) / s
        q[1 + k] = (R[k, i] + R[i, k]) / s
    q = np.asarray(q, dtype=float)
    return q / np.linalg.norm(q)


def quat_rotation(q: np.ndarray) -> np.ndarray:
    """Numeric rotation matrix of a quaternion (normalized first)."""
    return np.asarray(ca.DM(_quat_to_rot(ca.DM(q))), dtype=float)


def _wrench_function(n_tips: int, n_edges: int) -> ca.Function:
    """SX function (centres, sdf values, sdf gradients, mu, reference axes) -> (W, points, normals).

    Contact point = centre projected onto the surface, inward normal = -gradient (normalized),
    tangents from the reference axis (fixed per solve, so they vary smoothly with the normal).
    """
    c = ca.SX.sym("c", 3, n_tips)
    d = ca.SX.sym("d", n_tips)
    g = ca.SX.sym("g", 3, n_tips)
    mu = ca.SX.sym("mu")
    a = ca.SX.sym("a", 3, n_tips)
    ang = 2.0 * np.pi * np.arange(n_edges) / n_edges
    cols, points, normals = [], [], []
    for i in range(n_tips):
        gi = g[:, i] / ca.sqrt(ca.sumsqr(g[:, i]) + 1e-16)
        p = c[:, i] - d[i] * gi
        n = -gi
        tx = a[:, i] - ca.dot(a[:, i], n) * n
        tx = tx / ca.sqrt(ca.sumsqr(tx) + 1e-16)
        ty = ca.cross(n, tx)
        for th in ang:
            f = n + mu * (math.cos(th) * tx + math.sin(th) * ty)
            cols.append(ca.vertcat(f, ca.cross(p, f)))
        points.append(p)
        normals.append(n)
    return ca.Function(
        "grasp_wrenches", [c, d, g, mu, a], [ca.horzcat(*cols), ca.horzcat(*points), ca.horzcat(*normals)],
        ["c", "d", "g", "mu", "a"], ["W", "points", "normals"], {"cse": True},
    )


class GraspSynthesis:
    """A grasp-synthesis problem for one hand and one object (see the module docstring).

    Parameters
    ----------
    hand : firmopt.robots.Hand or str
    obj : firmopt.objects.Object or str
    prior : Prior or str
        Friction prior of the risk objectives and of the certificate.
    beta : float
        Confidence level in (0, 1).
    objective : {"min_weight", "risk_min_weight", "risk_l1"}
    n_edges : int
        Friction-cone edges (also of the certificate).
    mu_nom : float
        Nominal friction (the ``min_weight`` objective and ``eps_nom``).
    d_min : float
        Clearance (m) between the object and hand shapes not on a fingertip link.
    d_pen : float
        Largest fingertip penetration (m) of a contact sphere into the object.
    edge_margin : float
        Reject grasps (post hoc, then resample) with a contact closer than this (m) to an edge, rim or
        corner of the object, where the contact normal is ill-defined and a real fingertip slides off
        (the point ``edge_margin`` under the contact must be ``edge_margin`` deep). 0 (default) accepts
        edge contacts. Measured on Allegro/cylinder: the min-weight optimum often sits on a rim, and
        imposing the margin inside the NLP (as a constraint or a penalty) stalls Ipopt (the condition
        is only C1 near edges), so it is a filter.
    self_margin : float
        Clearance (m) of the self-collision pairs.
    table_height : float, optional
        z (object frame) of a table plane every hand shape must stay above.
    sampler : SamplerConfig, optional
        Initial-condition settings (default: the hand's, :data:`problems.samplers.HAND_SAMPLERS`).
    ipopt_options : dict, optional
        Overrides of :data:`SYNTHESIS_IPOPT_OPTIONS` and :data:`problems.ipopt.DEFAULT_IPOPT_OPTIONS`.
    sdf_backend : str, optional
        Mesh SDF back end (``obj.casadi_sdf(backend)``).
    accept_l_star : float
        Smallest normalized min weight ``m l_star`` (at ``mu_nom``) accepted as force-closed.
    qp_solver : str
        Back end of the post-hoc certificate.
    l_target : float
        Normalized min weight ``m l`` in (0, 1] beyond which the min-weight objectives stop rewarding
        (a constraint ``m l <= l_target``; 1 = plain maximization). See :data:`L_TARGET`.
    """

    def __init__(
        self,
        hand: Any,
        obj: Any,
        prior: Prior | str = NOMINAL,
        beta: float = 0.9,
        objective: str = "risk_min_weight",
        n_edges: int = 8,
        mu_nom: float = 0.7,
        d_min: float = 0.002,
        d_pen: float = 0.002,
        edge_margin: float = 0.0,
        self_margin: float = 0.0,
        table_height: float | None = None,
        sampler: SamplerConfig | None = None,
        ipopt_options: dict | None = None,
        sdf_backend: str | None = None,
        accept_l_star: float = 1e-3,
        qp_solver: str = "proxsuite",
        l_target: float = L_TARGET,
    ):
        import firmopt.objects as objects
        import firmopt.robots as robots

        self.hand = robots.load(hand) if isinstance(hand, str) else hand
        self.obj = objects.get(obj) if isinstance(obj, str) else obj
        if not isinstance(self.hand, robots.Hand):
            raise ValueError(f"hand must be a firmopt.robots.Hand or a hand name, got {type(hand).__name__}")
        if not isinstance(self.obj, objects.Object):
            raise ValueError(f"obj must be a firmopt.objects.Object or an object name, got {type(obj).__name__}")
        self.prior = parse_prior(prior)
        self.beta = check_beta(beta)
        if objective not in OBJECTIVES:
            raise ValueError(f"objective must be one of {OBJECTIVES}, got {objective!r}")
        self.objective = objective
        if int(n_edges) != n_edges or n_edges < 3:
            raise ValueError(f"n_edges must be an integer >= 3, got {n_edges!r}")
        self.n_edges = int(n_edges)
        self.mu_nom = check_mu(mu_nom, "mu_nom")
        for name, value in (("d_min", d_min), ("d_pen", d_pen), ("edge_margin", edge_margin),
                            ("self_margin", self_margin)):
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a finite distance >= 0 m, got {value!r}")
        self.d_min, self.d_pen, self.self_margin = float(d_min), float(d_pen), float(self_margin)
        self.edge_margin = float(edge_margin)
        self.table_height = None if table_height is None else float(table_height)
        self.sampler = sampler_for(self.hand.name) if sampler is None else sampler
        self._approach_axes = principal_axes(self.obj.mesh.vertices)  # the sampler's, once per problem
        self.ipopt_options = {**SYNTHESIS_IPOPT_OPTIONS, **(ipopt_options or {})}
        self.sdf_backend = sdf_backend
        self.accept_l_star = float(accept_l_star)
        if not (math.isfinite(l_target) and 0.0 < l_target <= 1.0):
            raise ValueError(f"l_target must be in (0, 1], got {l_target!r}")
        self.l_target = float(l_target)
        self.qp_solver = qp_solver
        self.v_beta = self.prior.cvar(self.beta)
        #: friction at which the objective's wrench space is built
        self.mu_objective = self.mu_nom if objective == "min_weight" else self.v_beta
        self._check_span()
        self._user_constraints: list[tuple[ca.SX, np.ndarray, np.ndarray]] = []
        self._user_costs: list[ca.SX] = []
        self._compiled: dict[Any, Any] = {}
        self._verbose = False
        self._declare()

    # ------------------------------------------------------------------ declaration
    def _check_span(self) -> None:
        width = float(np.min(self.obj.extents))
        if width > self.hand.max_aperture:
            raise ValueError(
                f"object {self.obj.id!r} is {1000 * width:.0f} mm across at its narrowest, more than hand "
                f"{self.hand.name!r} can span ({1000 * self.hand.max_aperture:.0f} mm)"
            )

    def _declare(self) -> None:
        hand, n_tips = self.hand, self.hand.n_tips
        self.m = n_tips * self.n_edges
        #: decision variables (SX symbols: each program is one SX graph; Coal only runs between solves)
        self.palm_position = ca.SX.sym("palm_position", 3)
        self.palm_quaternion = ca.SX.sym("palm_quaternion", 4)
        self.q = ca.SX.sym("q", hand.n_act)
        #: the lifted min-weight LP in slack form: ``alpha = l + slack`` with ``slack >= 0`` (bounds) and
        #: ``l = (1 - sum slack) / m`` (so ``1'alpha = 1``); ``l`` and ``alpha`` are expressions of it.
        #: (The form with ``alpha``, ``l`` as variables and ``alpha >= l`` rows is degenerate where
        #: ``l`` saturates at ``1/m``: m + 2 active constraints on m + 1 variables, and Ipopt's
        #: multipliers blow up there; measured 3-5x the iterations.)
        self.slack = ca.SX.sym("slack", self.m)
        self.l = (1.0 - ca.sum1(self.slack)) / self.m
        self.alpha = self.l + self.slack
        #: parameters: the objective's friction and the tangent reference axes
        self.mu = ca.SX.sym("mu")
        self._axes = ca.SX.sym("axes", 3, n_tips)

        R = _quat_to_rot(self.palm_quaternion)
        self.palm_rotation = R
        # forward kinematics in the palm frame (self-collision rows live there), then placed by the palm
        tips0, _, palm_p, palm_R = hand.casadi_fk()(ca.DM.eye(4), self.q)
        tips = ca.mtimes(R, tips0) + ca.repmat(self.palm_position, 1, n_tips)
        shape_p = ca.mtimes(R, palm_p) + ca.repmat(self.palm_position, 1, palm_p.shape[1])
        shape_R = ca.mtimes(R, palm_R)
        #: fingertip sphere centres by forward kinematics (3 x n_tips) and as decision variables
        #: ``tip_positions`` (``== tips`` is a constraint): the object's SDF and everything built on it
        #: (contacts, normals, wrenches) read the lifted centres. When the SDF is a call node (a mesh's
        #: B-spline), its values and gradients at them are lifted too (``tip_sdf``, ``tip_gradients``
        #: with equality rows): CasADi's SX Jacobian then differentiates the call nodes in 3 directions
        #: each instead of once per column colour of every row that uses a normal. Measured on the
        #: tennis-ball mesh: 4.9 ms -> 0.7 ms per constraint Jacobian.
        self.tips = tips
        self.tip_positions = ca.SX.sym("tip_positions", 3, n_tips)
        sdf = self.obj.casadi_sdf(self.sdf_backend)
        self._sdf = sdf
        p_sym = ca.MX.sym("p", 3) if sdf.is_a("MXFunction") else ca.SX.sym("p", 3)
        self._sdf_grad = ca.Function("sdf_grad", [p_sym], [sdf(p_sym), ca.gradient(sdf(p_sym), p_sym)])
        d, g = [], []
        for i in range(n_tips):
            di, gi = self._sdf_grad(self.tip_positions[:, i])
            d.append(di)
            g.append(gi)
        d, g = ca.vertcat(*d), ca.horzcat(*g)
        lifted = [ca.vec(self.tip_positions)]
        self._sdf_rows, self._lifted_sdf = [], {}
        if not sdf.is_a("SXFunction"):
            values, gradients = ca.SX.sym("tip_sdf", n_tips), ca.SX.sym("tip_gradients", 3, n_tips)
            self._sdf_rows = [ca.vertcat(values - d, ca.vec(gradients - g))]
            d, g = values, gradients
            lifted += [values, ca.vec(gradients)]
            self._lifted_sdf = {"tip_sdf": values, "tip_gradients": gradients}
        #: the SDF and its gradient at the fingertip centres (n_tips, 3 x n_tips)
        self.tip_sdf, self.tip_gradients = d, g
        W, points, normals = _wrench_function(n_tips, self.n_edges)(self.tip_positions, d, g, self.mu, self._axes)
        #: contact points (3 x n_tips), inward normals, primitive wrenches (6 x m) at ``mu``
        self.contact_points, self.normals, self.W = points, normals, W
        #: the decision variables before the weights: palm position, quaternion, q, the lifted ones
        self._hand_x = ca.vertcat(self.palm_position, self.palm_quaternion, self.q, *lifted)
        self._n_lifted = self._hand_x.shape[0] - 7 - hand.n_act
        self._shape_p, self._shape_R = shape_p, shape_R
        self._palm_shape_p, self._palm_shape_R = palm_p, palm_R
        #: Coal-linearized collision rows (parameters refreshed between rounds, see ``_run_attempt``)
        others = [k for k, s in enumerate(hand.collision_shapes) if not s.is_fingertip]
        self._witness = WitnessSlots(hand, self.obj, shape_p, shape_R, palm_p, palm_R, OBJECT_SLOTS, PAIR_SLOTS,
                                     object_clearances(hand, others, self.d_min), self.self_margin,
                                     cutoff=0.02 + max(self.d_min, self.self_margin))
        #: the independent check's exact Coal distance (built once, see ``_check``)
        self._check_distance = object_distance(hand, self.obj)

    @property
    def variables(self) -> dict[str, ca.SX]:
        """The decision variables by name (``alpha`` and ``l`` are expressions of ``slack``; with a
        mesh SDF, ``tip_sdf`` and ``tip_gradients`` are variables too)."""
        return {"palm_position": self.palm_position, "palm_quaternion": self.palm_quaternion, "q": self.q,
                "tip_positions": self.tip_positions, **self._lifted_sdf, "slack": self.slack}

    def subject_to(self, expr: ca.SX, lower: Any = None, upper: Any = None) -> None:
        """Add a constraint on the problem's symbols: a CasADi relation (``a <= b``, ``a >= b``,
        ``a == b``, scalar or elementwise) or ``lower <= expr <= upper``. Call it before :meth:`solve`
        (a later call recompiles the problem)."""
        if lower is None and upper is None:
            e = ca.SX(expr) if not isinstance(expr, ca.SX) else expr
            parts, lows = [], []
            for k in range(e.numel()):
                el = e[k]
                if not (el.n_dep() == 2 and (el.is_op(ca.OP_LE) or el.is_op(ca.OP_LT) or el.is_op(ca.OP_EQ))):
                    raise ValueError("subject_to needs a relation (a <= b, a >= b, a == b) or explicit lower/upper bounds")
                parts.append(el.dep(0) - el.dep(1))
                lows.append(0.0 if el.is_op(ca.OP_EQ) else -np.inf)
            self._add_constraint(ca.vertcat(*parts), np.array(lows), 0.0)
            return
        lo = -np.inf if lower is None else lower
        up = np.inf if upper is None else upper
        self._add_constraint(ca.SX(expr), lo, up)

    def _add_constraint(self, e: ca.SX, lo: Any, up: Any) -> None:
        e = ca.vec(e)
        n = e.shape[0]
        lo = np.broadcast_to(np.asarray(lo, dtype=float), (n,)).copy()
        up = np.broadcast_to(np.asarray(up, dtype=float), (n,)).copy()
        if np.any(lo > up):
            raise ValueError("constraint lower bound exceeds its upper bound")
        self._user_constraints.append((e, lo, up))
        self._compiled.clear()

    def minimize(self, expr: ca.SX) -> None:
        """Add a scalar cost term (minimized together with the objective)."""
        e = ca.SX(expr)
        if e.numel() != 1:
            raise ValueError(f"a cost term must be scalar, got shape {e.shape}")
        self._user_costs.append(e)
        self._compiled.clear()

    # ------------------------------------------------------------------ compilation
    def _run_attempt(self, x0: np.ndarray, p: np.ndarray, phase: str) -> tuple[NLPResult, FeasibilityReport, int]:
        """Solve from ``x0``; while only collisions fail the independent check, linearize the
        collision rows at Coal's witness points there (:class:`WitnessSlots`) and re-solve from the
        last solution, at most ``COLLISION_ROUNDS`` times. Returns the last solution (iterations
        and time summed over the solves), its check and the number of re-solves."""
        solver, lbx, ubx, lbg, ubg = self._compile(phase)
        nlp = solve_nlp(solver, x0, p, lbx, ubx, lbg, ubg)
        iterations, wall, rounds, slots = nlp.iterations, nlp.wall_time, 0, None
        report = self._check(nlp.x)
        while rounds < COLLISION_ROUNDS and nlp.status != "error" and report.failed \
                and all("collision" in f for f in report.failed):
            slots = self._witness.assign(report.placements, quat_rotation(nlp.x[3:7]), slots)
            solver, lbx, ubx, lbg, ubg = self._compile(phase, slots=True)
            again = solve_nlp(solver, nlp.x, np.concatenate([p, slots.values]), lbx, ubx, lbg, ubg)
            rounds, iterations, wall = rounds + 1, iterations + again.iterations, wall + again.wall_time
            if again.status == "error":
                break
            nlp, report = again, self._check(again.x)
        return NLPResult(nlp.x, nlp.f, nlp.g, nlp.status, nlp.return_status, iterations, wall), report, rounds

    def _check(self, x: np.ndarray) -> FeasibilityReport:
        T, q = self._unpack(x)
        return check_grasp(self.hand, self.obj, np.clip(q, self.hand.lower, self.hand.upper), T, d_min=self.d_min,
                           d_pen=self.d_pen, self_margin=self.self_margin, table_height=self.table_height,
                           edge_margin=self.edge_margin, distance=self._check_distance)

    def _standin_terms(self):
        """The smooth collision stand-ins of :mod:`problems.standins` with their clearances."""
        hand = self.hand
        terms = [
            (tip_plane_rows(hand, self._shape_p, self._shape_R, self.contact_points, -self.normals), 0.0),
            (finger_gap_rows(hand, self._palm_shape_p, self._palm_shape_R), self.self_margin),
            (palm_plane_rows(hand, self.obj, self._shape_p, self._shape_R, self.palm_rotation[:, 2]), self.d_min),
        ]
        return [(rows, np.full(rows.shape[0], low), np.full(rows.shape[0], np.inf)) for rows, low in terms if rows.shape[0]]

    def _table_term(self):
        hand = self.hand
        lows = []
        for k, s in enumerate(hand.collision_shapes):
            c = self._shape_p[:, k]
            z_axis = self._shape_R[:, 3 * k + 2]
            if s.kind == "sphere":
                lows.append(c[2] - s.size[0])
            elif s.kind in ("capsule", "cylinder"):
                r, length = s.size
                lows += [c[2] + sgn * 0.5 * length * z_axis[2] - r for sgn in (-1.0, 1.0)]
            else:
                half = np.asarray(s.size) / 2.0
                reach = sum(half[a] * ca.fabs(self._shape_R[2, 3 * k + a]) for a in range(3))
                lows.append(c[2] - reach)
        e = ca.vertcat(*lows)
        return e, np.full(e.shape[0], self.table_height), np.full(e.shape[0], np.inf)

    def _compile(self, phase: str, slots: bool = False):
        """Build (once) the NLP of a phase: ``"min_weight"`` (l_star at the objective's friction) or
        ``"l1"`` (the inscribed L1 ball); ``slots`` adds the Coal-linearized collision rows
        (:class:`WitnessSlots`, for the re-solves; measured on Allegro/cylinder they cost 1.8 ms per
        Ipopt iteration against 1.4 ms without, so the first solve goes without).
        Parameters: the friction, the tangent reference axes (and the slots' witness data)."""
        key = (phase, slots)
        if key in self._compiled:
            return self._compiled[key]
        hand, n_tips = self.hand, self.hand.n_tips
        g_terms = [
            (ca.sumsqr(self.palm_quaternion) - 1.0, np.zeros(1), np.zeros(1)),
            (ca.vertcat(ca.vec(self.tip_positions - self.tips), *self._sdf_rows), np.zeros(self._n_lifted),
             np.zeros(self._n_lifted)),
            (self.tip_sdf - ca.DM([t.radius for t in hand.fingertips]), np.full(n_tips, -self.d_pen), np.zeros(n_tips)),
        ]
        if phase == "min_weight":
            extra = self.slack
            g_terms.append((ca.mtimes(self.W, self.alpha), np.zeros(6), np.zeros(6)))
            if self.l_target < 1.0:  # m l <= l_target: beyond it the objective is flat
                g_terms.append((ca.sum1(self.slack), np.array([1.0 - self.l_target]), np.array([np.inf])))
            objective = -self.m * self.l
            extra_lb = np.zeros(self.m)
            extra_ub = np.full(self.m, 2.0)
        else:
            alphas = ca.SX.sym("alphas", self.m, 12)
            r = ca.SX.sym("r")
            D = self._l1_directions()
            extra = ca.vertcat(ca.vec(alphas), r)
            for k in range(12):
                g_terms.append((ca.mtimes(self.W, alphas[:, k]) - r * ca.DM(D[:, k]), np.zeros(6), np.zeros(6)))
            g_terms.append((ca.sum1(alphas).T - 1.0, np.zeros(12), np.zeros(12)))
            objective = -r / self._l1_scale()
            extra_lb = np.concatenate([np.zeros(12 * self.m), [-1.0]])
            extra_ub = np.concatenate([np.ones(12 * self.m), [1.0]])
        if self.table_height is not None:
            g_terms.append(self._table_term())
        g_terms += self._standin_terms()
        witness = self._witness
        if slots:
            g_terms.append((witness.rows, np.zeros(witness.n_slots), np.full(witness.n_slots, np.inf)))
        g_terms += self._user_constraints
        objective = objective + sum(self._user_costs, ca.SX(0))
        x = ca.vertcat(self._hand_x, extra)
        p = ca.vertcat(self.mu, ca.vec(self._axes), witness.params) if slots else ca.vertcat(self.mu, ca.vec(self._axes))
        g = ca.vertcat(*[t[0] for t in g_terms])
        lbg = np.concatenate([np.atleast_1d(t[1]) for t in g_terms])
        ubg = np.concatenate([np.atleast_1d(t[2]) for t in g_terms])
        reach = float(self.obj.bounding_radius) + 0.35
        lifted = np.full(self._n_lifted, reach)
        lifted[4 * n_tips:] = 2.0  # SDF gradients (unit vectors up to the B-spline's error)
        lbx = np.concatenate([np.full(3, -reach), np.full(4, -1.01), self.hand.lower, -lifted, extra_lb])
        ubx = np.concatenate([np.full(3, reach), np.full(4, 1.01), self.hand.upper, lifted, extra_ub])
        nlp = {"x": x, "p": p, "f": objective, "g": g}
        options = dict(self.ipopt_options)
        cap = ROUND_MAX_ITER if slots else L1_MAX_ITER if phase == "l1" else None
        if cap is not None:
            options["max_iter"] = min(int(options.get("max_iter", cap)), cap)
        solver = ipopt_solver(nlp, name=f"grasp_{phase}{'_slots' if slots else ''}", options=options,
                              verbose=self._verbose)
        compiled = (solver, lbx, ubx, lbg, ubg)
        self._compiled[key] = compiled
        return compiled

    def _l1_scale(self) -> float:
        """Characteristic length of the L1 ball's torque axes: the object's bounding radius."""
        return max(float(self.obj.bounding_radius), 1e-3)

    def _l1_directions(self) -> np.ndarray:
        """The 12 vertex directions of the L1 ball (6 x 12): +-e_i for forces, +-L e_i for torques."""
        L = self._l1_scale()
        D = np.zeros((6, 12))
        for i in range(6):
            D[i, 2 * i], D[i, 2 * i + 1] = (1.0, -1.0) if i < 3 else (L, -L)
        return D

    # ------------------------------------------------------------------ solving
    def _axes_for(self, normals: np.ndarray) -> np.ndarray:
        """Tangent reference axes (3 x n_tips): the world axis least aligned with each normal."""
        axes = np.zeros((3, normals.shape[0]))
        axes[np.argmin(np.abs(normals), axis=1), np.arange(normals.shape[0])] = 1.0
        return axes

    def _initial_x(self, guess) -> tuple[np.ndarray, np.ndarray]:
        """x0 of the min-weight phase and the tangent reference axes for an initial guess."""
        from firmopt.robots import forward_kinematics

        tips = forward_kinematics(self.hand, self.hand.data(), guess.q, palm_pose=guess.palm_pose).tips
        axes = self._axes_for(self.obj.normal(tips))
        lifted = [tips.ravel()]
        if self._n_lifted > tips.size:  # the SDF's values and gradients there
            values = [self._sdf_grad(c) for c in tips]
            lifted += [np.array([float(v) for v, _ in values]), np.concatenate([np.asarray(g).ravel() for _, g in values])]
        x0 = np.concatenate([guess.palm_pose[:3, 3], _rot_to_quat(guess.palm_pose[:3, :3]), guess.q, *lifted,
                             np.full(self.m, (1.0 - self.l_target) / self.m)])
        return x0, axes

    def _unpack(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = self.hand.n_act
        T = np.eye(4)
        T[:3, :3] = quat_rotation(x[3:7])
        T[:3, 3] = x[:3]
        return T, x[7:7 + n]

    def _l1_warm_start(self, x_mw: np.ndarray, axes: np.ndarray) -> np.ndarray:
        """x0 of the L1 phase from a min-weight solution: ray-shooting LPs along the 12 directions."""
        from firmopt.solvers.programs import min_weight, ray_shoot

        W = self._numeric_W(x_mw, axes)
        D = self._l1_directions()
        base = min_weight(W, "daqp")
        a0 = base.weights if base.weights is not None and base.value > 0 else np.full(self.m, 1.0 / self.m)
        a0 = np.clip(a0, 0.0, None)
        a0 /= a0.sum()
        shots = [ray_shoot(W, D[:, k] / np.linalg.norm(D[:, k]), "daqp") for k in range(12)]
        t = np.array([max(s.t, 0.0) / np.linalg.norm(D[:, k]) for k, s in enumerate(shots)])
        r0 = float(t.min())
        alphas = np.zeros((self.m, 12))
        for k, s in enumerate(shots):
            if t[k] > 0 and s.found:
                # r0 d_k = (r0/t_k) (t_k d_k) + (1 - r0/t_k) 0: mix the ray's weights with the origin's
                sol_w = self._ray_weights(W, D[:, k] * t[k])
                lam = r0 / t[k]
                alphas[:, k] = lam * sol_w + (1 - lam) * a0
            else:
                alphas[:, k] = a0
        n = self._hand_x.shape[0]
        return np.concatenate([x_mw[:n], alphas.ravel(order="F"), [r0]])

    @staticmethod
    def _ray_weights(W: np.ndarray, point: np.ndarray) -> np.ndarray:
        from firmopt.solvers.programs import simplex_distance

        shifted = W - point[:, None]
        return simplex_distance(shifted, "daqp").weights

    def _numeric_W(self, x: np.ndarray, axes: np.ndarray) -> np.ndarray:
        if "W_num" not in self._compiled:
            self._compiled["W_num"] = ca.Function("W_num", [self._hand_x, self.mu, self._axes], [self.W])
        n = self._hand_x.shape[0]
        return np.asarray(self._compiled["W_num"](x[:n], self.mu_objective, axes), dtype=float)

    def _make_grasp(self, T: np.ndarray, q: np.ndarray, seed: int, attempt: int, nlp: NLPResult,
                    report: FeasibilityReport) -> Grasp:
        contacts = ContactSet(report.contact_points, report.contact_normals)
        return Grasp(
            contacts,
            hand=self.hand.name,
            q=q,
            palm_pose=T,
            object=self.obj.id,
            contact_names=self.hand.fingertip_names,
            provenance={
                "source": "firmopt.problems.GraspSynthesis",
                "objective": self.objective,
                "mu_objective": self.mu_objective,
                "prior": self.prior.to_dict(),
                "beta": self.beta,
                "seed": seed,
                "attempt": attempt,
                "nlp_status": nlp.status,
                "iterations": nlp.iterations,
                "nlp_objective": float(nlp.f),
                "l_target": self.l_target,
            },
            meta={"stand_in": bool(getattr(self.obj, "stand_in", False))},
            id=self.grasp_id(seed),
        )

    def grasp_id(self, seed: int) -> str:
        """Id of the grasp seed ``seed`` gives: ``<hand>/<object id>/<objective>/seed-<seed>``."""
        return f"{self.hand.name}/{self.obj.id}/{self.objective}/seed-{seed}"

    def build(self) -> float:
        """Compile every program :meth:`solve` uses (once per problem and verbosity; :meth:`solve`
        calls it). Returns the seconds spent, 0.0 when everything was built already."""
        keys = [(phase, slots) for phase in (("min_weight", "l1") if self.objective == "risk_l1" else ("min_weight",))
                for slots in (False, True)]
        if all(k in self._compiled for k in keys):
            return 0.0
        t0 = time.perf_counter()
        for phase, slots in keys:
            self._compile(phase, slots)
        return time.perf_counter() - t0

    def solve(self, seed: int = 0, max_attempts: int = 10, time_limit: float | None = None,
              verbose: bool = False) -> SynthesisResult:
        """Sample initial conditions and solve until a grasp passes every independent check.

        Parameters
        ----------
        seed : int
            Seeds the sampler (attempt ``k`` uses ``numpy.random.default_rng([seed, k])``): the same
            seed gives the same result.
        max_attempts : int
            Largest number of sampled initial conditions.
        time_limit : float, optional
            Wall-clock budget (s) over the attempts, checked between attempts (the one-off
            compilation does not count).
        verbose : bool
            Print Ipopt's log.
        """
        if int(max_attempts) != max_attempts or max_attempts < 1:
            raise ValueError(f"max_attempts must be an integer >= 1, got {max_attempts!r}")
        if time_limit is not None and not time_limit > 0:
            raise ValueError(f"time_limit must be > 0 s, got {time_limit!r}")
        if int(seed) != seed:
            raise ValueError(f"seed must be an integer, got {seed!r}")
        seed = int(seed)
        if verbose != self._verbose:
            self._compiled.clear()
        self._verbose = bool(verbose)
        try:
            build_time = self.build()
        except Exception as exc:  # a problem that cannot be built is an error status, not a traceback
            return SynthesisResult("error", None, None, None, 0, 0, 0.0, (), seed,
                                   f"could not build the NLP: {type(exc).__name__}: {exc}")
        t0 = time.perf_counter()
        log: list[AttemptRecord] = []
        iterations, certify_time = 0, 0.0
        for attempt in range(int(max_attempts)):
            elapsed = time.perf_counter() - t0
            if time_limit is not None and elapsed >= time_limit:
                return SynthesisResult("budget_exhausted", None, None, None, attempt, iterations, elapsed, tuple(log),
                                       seed, f"time limit of {time_limit:g} s reached", build_time, certify_time)
            rng = np.random.default_rng([seed, attempt])
            guess = sample_initial(self.hand, self.obj, rng, self.sampler, self._approach_axes)
            x0, axes = self._initial_x(guess)
            p = np.concatenate([[self.mu_objective], axes.ravel(order="F")])
            nlp, report, rounds = self._run_attempt(x0, p, "min_weight")
            iterations += nlp.iterations
            if self.objective == "risk_l1" and nlp.status != "error" and not report.failed:
                # enlarge the L1 ball from the feasible min-weight grasp; keep the latter unless the
                # polished grasp passes the checks too
                nlp_l1, report_l1, rounds_l1 = self._run_attempt(self._l1_warm_start(nlp.x, axes), p, "l1")
                iterations += nlp_l1.iterations
                rounds += rounds_l1
                if nlp_l1.status != "error" and not report_l1.failed:
                    nlp, report = nlp_l1, report_l1
            T, q = self._unpack(nlp.x)
            q = np.clip(q, self.hand.lower, self.hand.upper)
            grasp = self._make_grasp(T, q, seed, attempt, nlp, report)
            cert = None
            failed = list(report.failed)
            if not failed:
                tc = time.perf_counter()
                cert = certify(grasp, self.prior, beta=self.beta, mu_nom=self.mu_nom, n_edges=self.n_edges,
                               qp_solver=self.qp_solver, q_beta_method=None)
                certify_time += time.perf_counter() - tc
                if not (cert.eps_nom > cert.tol and self.m * cert.l_star >= self.accept_l_star):
                    failed.append(f"not force-closed at mu_nom (eps_nom {cert.eps_nom:.3g}, "
                                  f"m*l_star {self.m * cert.l_star:.3g})")
            log.append(AttemptRecord(attempt, nlp.status, nlp.iterations, nlp.wall_time, not failed, tuple(failed),
                                     rounds))
            if not failed:
                return SynthesisResult("converged", grasp, cert, report, attempt + 1, iterations,
                                       time.perf_counter() - t0, tuple(log), seed, "", build_time, certify_time)
        reasons = sorted({f.split(" (")[0] for rec in log for f in rec.failed_checks})
        return SynthesisResult("infeasible", None, None, None, int(max_attempts), iterations, time.perf_counter() - t0,
                               tuple(log), seed, f"no attempt passed the checks ({'; '.join(reasons)})", build_time,
                               certify_time)
