"""The NLP of each synthesis phase: the program's rows, bounds and objective, compiled once.

Phases (:data:`PHASES`):

``"min_weight"``
    FRoGGeR's lifted min-weight LP at the program's friction ``mu``, in slack form:
    ``W alpha = 0`` rows, ``slack`` in ``[0, 2]``, objective ``-m l`` rewarded up to ``l_target``
    only (a row ``m l <= l_target``: every grasp whose normals balance reaches ``l = 1/m``, and
    pushing there drives all m weights to one value for little change of the grasp), plus the
    centring cost :func:`centroid_cost` when the problem sets one (both in the program's
    ``builtin_objective``; the L1 polish goes without it, its radius would be outweighed).
``"l1"``
    The largest L1 ball (torques scaled by :func:`l1_scale`) inscribed in the wrench space,
    ``max r  s.t.  r d_k in conv W(mu)`` for the 12 directions ``d_k`` of :func:`l1_directions`,
    one weight vector per direction.

Every phase shares the hand rows: the unit quaternion, the lifted centres (and SDF values) equal
to the kinematics, every contact sphere on the object (signed distance of its centre = radius,
down to ``d_pen`` of penetration), every contact normal within ``pad_angle`` of its fingertip's
pad axis (:func:`pad_rows`), an optional table plane, the contacts off the edges and rims of a box
or cylinder (:func:`problems.edges.edge_rows`, when an edge margin is set), the smooth collision stand-ins of
:mod:`problems.standins` and the user's constraints (last, in the order added). ``slots=True``
adds the Coal-linearized collision rows of :class:`problems.collision.WitnessSlots` for the
repair rounds; the first solve goes without them, since every row costs Ipopt time per
iteration, free rows included (``studies/bench_synthesis.py`` and
``tests/benchmarks/test_bench_synthesis.py`` measure it).

Parameters of every program: ``mu``, the tangent reference axes, the user's parameters (and the
slots' witness data).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .collision import WitnessSlots
from .ipopt import NLPResult, ipopt_solver, solve_nlp
from .program import Rows, SynthesisProgram
from .standins import finger_gap_rows, palm_plane_rows, tip_plane_rows

__all__ = ["CompiledNLP", "compile_phase", "table_rows", "pad_rows", "l1_scale", "l1_directions", "centroid_cost", "PHASES",
           "SYNTHESIS_IPOPT_OPTIONS", "ROUND_MAX_ITER", "L1_MAX_ITER"]

PHASES = ("min_weight", "l1")

#: Ipopt settings of synthesis. L-BFGS Hessians: fewer iterations than the exact Hessian here and far
#: cheaper ones. Tolerances loose for metres and unit wrenches, since the independent check decides
#: (surface within 0.2 mm, collisions within 0.2 mm). ``studies/bench_synthesis.py`` measures them
#: against the defaults of :mod:`problems.ipopt`.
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

#: Ipopt iteration caps of a repair round (with slots) and of the L1 polish: a solve that has not
#: converged by then rarely does, resampling is cheaper (``studies/bench_synthesis.py``).
ROUND_MAX_ITER = 80
L1_MAX_ITER = 60


@dataclass(frozen=True)
class CompiledNLP:
    """One phase's NLP, compiled: the Ipopt solver, its bounds, its symbols and where the user's
    constraints sit among its rows.

    Attributes
    ----------
    x : casadi.SX
        The decision vector (the program's hand variables, then the phase's weights).
    p : casadi.SX
        The parameters a user can read (``mu``, the reference axes, the user's), the leading
        entries of the solver's parameter vector (the slots' witness data follow).
    user_rows : casadi.Function
        ``(x, p) -> `` the user constraints' rows, stacked in the order added.
    """

    phase: str
    slots: bool
    solver: ca.Function
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    x: ca.SX
    p: ca.SX
    user_rows: ca.Function

    def solve(self, x0: np.ndarray, p: np.ndarray) -> NLPResult:
        """Run Ipopt from ``x0`` at parameters ``p`` (never raises on a numerical failure)."""
        return solve_nlp(self.solver, x0, p, self.lbx, self.ubx, self.lbg, self.ubg)

    def user_values(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        """The user constraints' rows at ``x`` (``p``: at least the readable parameters)."""
        n = self.p.shape[0]
        return np.asarray(self.user_rows(x, p[:n]), dtype=float).ravel()


def l1_scale(obj) -> float:
    """Characteristic length of the L1 ball's torque axes: the object's bounding radius."""
    return max(float(obj.bounding_radius), 1e-3)


def l1_directions(scale: float) -> np.ndarray:
    """The 12 vertex directions of the L1 ball (6 x 12): ``+-e_i`` for forces, ``+-scale e_i`` for torques."""
    D = np.zeros((6, 12))
    for i in range(6):
        D[i, 2 * i], D[i, 2 * i + 1] = (1.0, -1.0) if i < 3 else (scale, -scale)
    return D


def table_rows(hand, shape_p: ca.SX, shape_R: ca.SX, height: float) -> Rows:
    """Every hand shape's lowest point above the table plane ``z = height`` (object frame): the
    shapes' own rows (:meth:`firmopt.geometry.shapes.Primitive.lowest_z_rows`), which the
    independent check evaluates numerically (``lowest_z``)."""
    e = ca.vertcat(*[s.shape.lowest_z_rows(shape_p[:, k], shape_R[:, 3 * k:3 * k + 3])
                     for k, s in enumerate(hand.collision_shapes)])
    return Rows(e, np.full(e.shape[0], height), np.full(e.shape[0], np.inf))


def pad_rows(program: SynthesisProgram, pad_angle: float) -> Rows:
    """Each contact's inward normal within the cone of half-angle ``pad_angle`` (rad) about its
    fingertip's pad axis: ``a_i . n_i >= cos(pad_angle)``, smooth (both are unit vectors: the pad
    axis by kinematics, the normal by the SDF gradient), so the fingers press with their pads, not
    their sides or backs. The independent check measures the same angle with Pinocchio's frames
    and the object's exact normal (:func:`problems.checks.check_grasp`)."""
    e = ca.sum1(program.pad_axes * program.normals).T
    n = e.shape[0]
    return Rows(e, np.full(n, np.cos(pad_angle)), np.full(n, np.inf), "pad cone")


def _standin_rows(program: SynthesisProgram, self_margin: float, d_min: float) -> list[Rows]:
    """The smooth collision stand-ins of :mod:`problems.standins` with their clearances."""
    hand, obj = program.hand, program.obj
    P, R = program.shape_positions, program.shape_rotations
    terms = [
        (tip_plane_rows(hand, P, R, program.contact_points, -program.normals), 0.0),
        (finger_gap_rows(hand, program.palm_shape_positions, program.palm_shape_rotations), self_margin),
        (palm_plane_rows(hand, obj, P, R, program.palm_rotation[:, 2]), d_min),
    ]
    return [Rows(rows, np.full(rows.shape[0], low), np.full(rows.shape[0], np.inf)) for rows, low in terms
            if rows.shape[0]]


def centroid_cost(program: SynthesisProgram, weight: float) -> ca.SX:
    """``weight * |c|^2 / L^2``: the squared distance of the contacts' centroid ``c`` from the object's
    centre of mass (the object frame's origin), in units of ``L``, half the object's smallest extent.

    A disturbance acting at the centre of mass (the six-direction test's pushes, the weight in a
    lift) exerts a moment ``F x c`` about contacts centred at ``c``; a grip resists it only by
    shifting load between its contacts, so the fingers on one side unload and the object turns
    about the thumb's opposition axis. Contacts around the centre of mass take the push without
    that moment.
    """
    c = ca.sum2(program.contact_points) / program.contact_points.shape[1]
    half = 0.5 * float(np.min(program.obj.extents))
    return float(weight) * ca.sumsqr(c) / half**2


def _phase_terms(program: SynthesisProgram, phase: str, l_target: float):
    """The phase's weights (variables), rows, objective and the weights' bounds."""
    m = program.m
    if phase == "min_weight":
        rows = [Rows(ca.mtimes(program.W, program.alpha), np.zeros(6), np.zeros(6))]
        if l_target < 1.0:  # m l <= l_target: beyond it the objective is flat
            rows.append(Rows(ca.sum1(program.slack), np.array([1.0 - l_target]), np.array([np.inf])))
        return program.slack, rows, program.builtin_objective, np.zeros(m), np.full(m, 2.0)
    alphas = ca.SX.sym("alphas", m, 12)
    r = ca.SX.sym("r")
    scale = l1_scale(program.obj)
    D = l1_directions(scale)
    rows = [Rows(ca.mtimes(program.W, alphas[:, k]) - r * ca.DM(D[:, k]), np.zeros(6), np.zeros(6)) for k in range(12)]
    rows.append(Rows(ca.sum1(alphas).T - 1.0, np.zeros(12), np.zeros(12)))
    return (ca.vertcat(ca.vec(alphas), r), rows, -r / scale, np.concatenate([np.zeros(12 * m), [-1.0]]),
            np.concatenate([np.ones(12 * m), [1.0]]))


def compile_phase(program: SynthesisProgram, phase: str, *, slots: bool, witness: WitnessSlots, d_pen: float,
                  l_target: float, table_height: float | None, self_margin: float, d_min: float,
                  ipopt_options: dict, pad_angle: float | None = None, edge: ca.SX | None = None,
                  verbose: bool = False) -> CompiledNLP:
    """Assemble and compile the NLP of ``phase`` (see the module docstring).

    Parameters
    ----------
    program : SynthesisProgram
    phase : {"min_weight", "l1"}
    slots : bool
        Add ``witness.rows`` (:class:`problems.collision.WitnessSlots`) and its parameters.
    d_pen, l_target, table_height, self_margin, d_min, pad_angle
        The problem's settings (see :class:`problems.synthesis.GraspSynthesis`).
    edge : casadi.SX, optional
        Rows ``>= 0`` keeping the contacts off edges (:func:`problems.edges.edge_rows`).
    ipopt_options : dict
        Ipopt options (iteration caps :data:`ROUND_MAX_ITER`, :data:`L1_MAX_ITER` applied on top).
    verbose : bool
        Print Ipopt's log.
    """
    if phase not in PHASES:
        raise ValueError(f"phase must be one of {PHASES}, got {phase!r}")
    hand, n_tips = program.hand, program.hand.n_tips
    rows = [
        Rows(ca.sumsqr(program.palm_quaternion) - 1.0, np.zeros(1), np.zeros(1)),
        Rows(ca.vertcat(ca.vec(program.tip_positions - program.tips), *program.lifted_rows),
             np.zeros(program.n_lifted), np.zeros(program.n_lifted)),
        Rows(program.tip_sdf - ca.DM([t.radius for t in hand.fingertips]), np.full(n_tips, -d_pen), np.zeros(n_tips)),
    ]
    extra, phase_rows, objective, extra_lb, extra_ub = _phase_terms(program, phase, l_target)
    rows += phase_rows
    if pad_angle is not None:
        rows.append(pad_rows(program, pad_angle))
    if edge is not None and edge.shape[0]:
        rows.append(Rows(edge, np.zeros(edge.shape[0]), np.full(edge.shape[0], np.inf), "edge margin"))
    if table_height is not None:
        rows.append(table_rows(hand, program.shape_positions, program.shape_rotations, table_height))
    rows += _standin_rows(program, self_margin, d_min)
    rows += program.extension_rows
    if slots:
        rows.append(Rows(witness.rows, np.zeros(witness.n_slots), np.full(witness.n_slots, np.inf)))
    rows += program.constraints
    if program.user_objective is not None:
        objective = program.user_objective
    objective = objective + sum(program.costs, ca.SX(0))
    x = ca.vertcat(program.hand_variables, extra)
    p = ca.vertcat(program.mu, ca.vec(program.reference_axes), program.user_parameters)
    g = ca.vertcat(*[r.expr for r in rows])
    lbg = np.concatenate([np.atleast_1d(r.lower) for r in rows])
    ubg = np.concatenate([np.atleast_1d(r.upper) for r in rows])
    reach = float(program.obj.bounding_radius) + 0.35
    lifted = np.full(program.n_lifted, reach)
    lifted[4 * n_tips:] = 2.0  # SDF gradients (unit vectors up to the B-spline's error)
    lbx = np.concatenate([np.full(3, -reach), np.full(4, -1.01), hand.lower, -lifted, program.extension_lower, extra_lb])
    ubx = np.concatenate([np.full(3, reach), np.full(4, 1.01), hand.upper, lifted, program.extension_upper, extra_ub])
    nlp = {"x": x, "p": ca.vertcat(p, witness.params) if slots else p, "f": objective, "g": g}
    options = dict(ipopt_options)
    cap = ROUND_MAX_ITER if slots else L1_MAX_ITER if phase == "l1" else None
    if cap is not None:
        options["max_iter"] = min(int(options.get("max_iter", cap)), cap)
    name = f"grasp_{phase}{'_slots' if slots else ''}"
    solver = ipopt_solver(nlp, name=name, options=options, verbose=verbose)
    user = ca.vertcat(*[r.expr for r in program.constraints]) if program.constraints else ca.SX(0, 1)
    return CompiledNLP(phase, slots, solver, lbx, ubx, lbg, ubg, x, p, ca.Function(f"{name}_user_rows", [x, p], [user]))
