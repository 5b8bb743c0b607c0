"""The attempts of a synthesis solve: start, Ipopt, the independent check, repairs, the L1 polish.

Attempt ``k`` of seed ``s`` starts from the sampler's initial condition drawn with
``numpy.random.default_rng([s, k])`` (:func:`problems.samplers.sample_initial`; the first attempt
from the user's initial guess where one is given, the sampler filling the rest) and solves the
min-weight phase (:mod:`problems.nlp`). Its answer goes to the independent check
(:func:`problems.checks.check_grasp`); while only collisions fail, up to :data:`COLLISION_ROUNDS`
re-solves from the last answer add Coal's distances linearized at the witness points as a few
parameter-driven rows (:class:`problems.collision.WitnessSlots`; no callback inside Ipopt). With
``risk_l1`` a grasp that passes is polished by the L1 phase, warm-started from ray-shooting LPs,
and the polished grasp replaces it only if it passes too. An attempt is accepted when the check
passes, the user's constraints hold to Ipopt's ``acceptable_constr_viol_tol`` (the check does not
know them, and Ipopt's verdict alone does not decide), the joint torques of its execution targets
stay within the hand's effort limits (:func:`with_targets`, unless ``effort_check`` is off) and the
certificate finds the grasp force-closed at ``mu_nom``; the first accepted attempt whose limits
also allow the squeeze that resists the axis pushes (``ExecutionTargets.resists_disturbance``) ends
the solve. One that passes everything but that is kept, and the solve spends up to
``disturbance_retries`` more attempts looking for one that resists; if none does, the kept grasp
whose limits allow the largest share of its pushed squeeze is returned (``converged``, the message
says it does not resist).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from firmopt.certificate import certify
from firmopt.geometry import quat_to_rot_numeric, rot_to_quat
from firmopt.grasp import Grasp
from firmopt.targets import GRAVITY
from firmopt.wrench import reference_axes

from .checks import FeasibilityReport, check_grasp
from .ipopt import NLPResult
from .nlp import CompiledNLP, l1_directions, l1_scale
from .result import Answer, AttemptRecord, ConstraintValues, SynthesisResult, grasp_record
from .samplers import InitialGuess, sample_initial

if TYPE_CHECKING:
    from .synthesis import GraspSynthesis

__all__ = ["run_attempts", "with_targets", "push_shortfall", "starting_point", "solve_phase", "l1_warm_start", "check_iterate", "unpack", "user_rows",
           "PhaseOutcome", "COLLISION_ROUNDS"]

#: Re-solves with Coal-linearized collision rows after an attempt's first solve.
COLLISION_ROUNDS = 4


@dataclass(frozen=True)
class PhaseOutcome:
    """The last answer of a phase (iterations and time summed over its solves), its check, the
    number of repair rounds and the compiled program that produced it."""

    nlp: NLPResult
    report: FeasibilityReport
    rounds: int
    program: CompiledNLP


def unpack(x: np.ndarray, n_act: int) -> tuple[np.ndarray, np.ndarray]:
    """The palm pose (4x4) and the joint angles of an iterate (not clipped to the limits)."""
    T = np.eye(4)
    T[:3, :3] = quat_to_rot_numeric(x[3:7])
    T[:3, 3] = x[:3]
    return T, x[7:7 + n_act]


def starting_point(problem: GraspSynthesis, guess: InitialGuess,
                   given: dict[str, np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """x0 of the min-weight phase and the tangent reference axes (3 x n_tips) at a sampled
    ``guess``, with the variables in ``given`` (``palm_position``, ``palm_quaternion``, ``q``)
    replacing the sampled ones; the lifted variables follow by kinematics, the weights are uniform."""
    from firmopt.robots import forward_kinematics

    T, q, quaternion = guess.palm_pose, guess.q, None
    if given:
        T = T.copy()
        if "palm_quaternion" in given:
            quaternion = given["palm_quaternion"]
            T[:3, :3] = quat_to_rot_numeric(quaternion)
        if "palm_position" in given:
            T[:3, 3] = given["palm_position"]
        q = given.get("q", q)
    hand = problem.hand
    tips = forward_kinematics(hand, hand.data(), q, palm_pose=T).tips
    axes = reference_axes(problem.obj.normal(tips)).T
    lifted = [tips.ravel()]
    if problem.n_lifted > tips.size:  # the SDF's values and gradients there
        values = [problem.sdf_grad(c) for c in tips]
        lifted += [np.array([float(v) for v, _ in values]), np.concatenate([np.asarray(g).ravel() for _, g in values])]
    x0 = np.concatenate([T[:3, 3], rot_to_quat(T[:3, :3]) if quaternion is None else quaternion, q, *lifted,
                         problem.extension_start(T, q), np.full(problem.m, (1.0 - problem.l_target) / problem.m)])
    return x0, axes


def check_iterate(problem: GraspSynthesis, x: np.ndarray) -> FeasibilityReport:
    """The independent check of an iterate (q clipped to the joint limits)."""
    hand = problem.hand
    T, q = unpack(x, hand.n_act)
    return check_grasp(hand, problem.obj, np.clip(q, hand.lower, hand.upper), T, d_min=problem.d_min,
                       d_pen=problem.d_pen, self_margin=problem.self_margin, table_height=problem.table_height,
                       edge_margin=problem.edge_margin, pad_angle=problem.pad_angle,
                       distance=problem.check_distance)


def solve_phase(problem: GraspSynthesis, phase: str, x0: np.ndarray, p: np.ndarray) -> PhaseOutcome:
    """Solve ``phase`` from ``x0``; while only collisions fail the independent check, linearize
    the collision rows at Coal's witness points there and re-solve from the last answer, at most
    :data:`COLLISION_ROUNDS` times."""
    program = problem.compiled(phase)
    nlp = program.solve(x0, p)
    iterations, wall, rounds, slots = nlp.iterations, nlp.wall_time, 0, None
    report = check_iterate(problem, nlp.x)
    while rounds < COLLISION_ROUNDS and nlp.status != "error" and report.failed \
            and all("collision" in f for f in report.failed):
        slots = problem.witness.assign(report.placements, quat_to_rot_numeric(nlp.x[3:7]), slots)
        slotted = problem.compiled(phase, slots=True)
        again = slotted.solve(nlp.x, np.concatenate([p, slots.values]))
        rounds, iterations, wall = rounds + 1, iterations + again.iterations, wall + again.wall_time
        if again.status == "error":
            break
        nlp, report, program = again, check_iterate(problem, again.x), slotted
    total = NLPResult(nlp.x, nlp.f, nlp.g, nlp.status, nlp.return_status, iterations, wall)
    return PhaseOutcome(total, report, rounds, program)


def l1_warm_start(problem: GraspSynthesis, x_mw: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """x0 of the L1 phase from a min-weight answer: for each direction ``d_k``, the ray-shooting
    LP's weights of ``t_k d_k`` mixed with the min-weight weights so that they reach the common
    radius ``r0 = min_k t_k`` (LPs on the ``problem.lp_solver`` back end)."""
    from firmopt.programs import min_weight, ray_shoot, simplex_distance

    lp, m = problem.lp_solver, problem.m
    W = problem.numeric_W(x_mw, problem.mu_objective, axes)
    D = l1_directions(l1_scale(problem.obj))
    base = min_weight(W, lp)
    a0 = base.weights if base.weights is not None and base.value > 0 else np.full(m, 1.0 / m)
    a0 = np.clip(a0, 0.0, None)
    a0 /= a0.sum()
    shots = [ray_shoot(W, D[:, k] / np.linalg.norm(D[:, k]), lp) for k in range(12)]
    t = np.array([max(s.t, 0.0) / np.linalg.norm(D[:, k]) for k, s in enumerate(shots)])
    r0 = float(t.min())
    alphas = np.zeros((m, 12))
    for k, s in enumerate(shots):
        if t[k] > 0 and s.found:
            # r0 d_k = (r0/t_k) (t_k d_k) + (1 - r0/t_k) 0: mix the ray's weights with the origin's
            sol_w = simplex_distance(W - (D[:, k] * t[k])[:, None], lp).weights
            lam = r0 / t[k]
            alphas[:, k] = lam * sol_w + (1 - lam) * a0
        else:
            alphas[:, k] = a0
    n = problem.hand_variables.shape[0]
    return np.concatenate([x_mw[:n], alphas.ravel(order="F"), [r0]])


def user_rows(problem: GraspSynthesis, outcome: PhaseOutcome, p: np.ndarray) -> tuple[ConstraintValues, ...]:
    """The user's constraints at the last iterate of a phase, one record each in the order added."""
    values = outcome.program.user_values(outcome.nlp.x, p)
    out, start = [], 0
    for k, c in enumerate(problem.constraints):
        out.append(ConstraintValues(k, c.label, values[start:start + c.n], c.lower, c.upper))
        start += c.n
    return tuple(out)


def with_targets(problem: GraspSynthesis, grasp: Grasp) -> tuple[Grasp, list[str]]:
    """The grasp with its execution targets, and the failed check when the effort limits do not allow
    the least squeeze (:data:`firmopt.targets.MIN_GRIP`; not with ``problem.effort_check`` off)."""
    from firmopt.robots import execution_targets

    targets = execution_targets(problem.hand, grasp, problem.obj.mass * GRAVITY)
    grasp = replace(grasp, targets=targets)
    if not problem.effort_check or targets.within_limits:
        return grasp, []
    k = int(targets.torque_ratio.argmax())
    return grasp, [(f"joint torque over the effort limit ({problem.hand.actuated_joint_names[k]}: holding the "
                    f"weight needs {abs(targets.tau[k]):.3g} N m > {targets.effort[k]:.3g} N m)")]


def push_shortfall(grasp: Grasp) -> tuple[float, str]:
    """How much of the squeeze that resists the axis pushes the grasp's limits allow (``grip / need``,
    1 when it resists) and, when short, the failed check naming both."""
    t = grasp.targets
    if t.resists_disturbance:
        return 1.0, ""
    need = t.extras["grip_disturbance"]
    if need is None:
        return 0.0, "squeeze cannot resist the disturbance (no squeeze resists the axis pushes)"
    return t.grip / need, (f"squeeze cannot resist the disturbance (the axis pushes need {need:.3g} weights; the "
                           f"effort limits allow {t.grip:.3g})")


def run_attempts(problem: GraspSynthesis, seed: int, max_attempts: int, time_limit: float | None,
                 initial: dict[str, np.ndarray], parameters: np.ndarray, build_time: float) -> SynthesisResult:
    """The attempts of :meth:`GraspSynthesis.solve` (see the module docstring): ``initial`` holds
    the first attempt's given variables, ``parameters`` the user parameters' values."""
    hand, n_act = problem.hand, problem.hand.n_act
    polish = problem.objective == "risk_l1" and problem.user_objective is None
    tol = float(problem.ipopt_options["acceptable_constr_viol_tol"])
    t0 = time.perf_counter()
    log: list[AttemptRecord] = []
    iterations, certify_time = 0, 0.0
    kept, first_kept = None, None  # (share, result, check): the best grasp short of the pushed squeeze
    for attempt in range(max_attempts):
        elapsed = time.perf_counter() - t0
        if time_limit is not None and elapsed >= time_limit:
            if kept is not None:
                attempt -= 1  # this one did not run
                break
            return SynthesisResult("budget_exhausted", None, None, None, attempt, iterations, elapsed, tuple(log),
                                   seed, f"time limit of {time_limit:g} s reached", build_time, certify_time)
        rng = np.random.default_rng([seed, attempt])
        guess = sample_initial(hand, problem.obj, rng, problem.sampler, problem.approach_axes, problem.table_height)
        x0, axes = starting_point(problem, guess, initial if attempt == 0 else None)
        p = np.concatenate([[problem.mu_objective], axes.ravel(order="F"), parameters])
        out = solve_phase(problem, "min_weight", x0, p)
        iterations += out.nlp.iterations
        rounds = out.rounds
        if polish and out.nlp.status != "error" and not out.report.failed:
            # enlarge the L1 ball from the feasible min-weight grasp; keep the latter unless the
            # polished grasp passes the checks too
            out_l1 = solve_phase(problem, "l1", l1_warm_start(problem, out.nlp.x, axes), p)
            iterations += out_l1.nlp.iterations
            rounds += out_l1.rounds
            if out_l1.nlp.status != "error" and not out_l1.report.failed:
                out = out_l1
        nlp, report = out.nlp, out.report
        T, q = unpack(nlp.x, n_act)
        q = np.clip(q, hand.lower, hand.upper)
        grasp = grasp_record(problem, T, q, seed, attempt, nlp, report)
        cert = None
        rows = user_rows(problem, out, p)
        failed = list(report.failed) + [f"user constraint {c.index} violated ({c.label}: {c.violation():.3g})"
                                        for c in rows if c.violation() > tol] + problem.extension_failures(nlp.x)
        if not failed:
            grasp, over = with_targets(problem, grasp)
            failed += over
        if not failed:
            tc = time.perf_counter()
            cert = certify(grasp, problem.prior, beta=problem.beta, mu_nom=problem.mu_nom, n_edges=problem.n_edges,
                           qp_solver=problem.qp_solver, q_beta_method=None)
            certify_time += time.perf_counter() - tc
            if not (cert.eps_nom > cert.tol and problem.m * cert.l_star >= problem.accept_l_star):
                failed.append(f"not force-closed at mu_nom (eps_nom {cert.eps_nom:.3g}, "
                              f"m*l_star {problem.m * cert.l_star:.3g})")
        share, short = push_shortfall(grasp) if not failed else (0.0, "")
        log.append(AttemptRecord(attempt, nlp.status, nlp.iterations, nlp.wall_time, not failed and not short,
                                 tuple(failed) + ((short,) if short else ()), rounds, rows))
        if not failed:
            answer = Answer(out.program.phase, out.program.x, nlp.x, out.program.p, p)
            result = SynthesisResult("converged", grasp, cert, report, attempt + 1, iterations,
                                     time.perf_counter() - t0, tuple(log), seed, "", build_time, certify_time, answer)
            if not short:
                return result
            if kept is None or share > kept[0]:
                kept = (share, result, short)
            first_kept = attempt if first_kept is None else first_kept
        if kept is not None and attempt - first_kept >= problem.disturbance_retries:
            break
    if kept is not None:
        return replace(kept[1], attempts=attempt + 1, iterations=iterations, wall_time=time.perf_counter() - t0,
                       log=tuple(log), certify_time=certify_time,
                       message=f"no attempt resisted the axis pushes; kept the closest: {kept[2]}")
    reasons = sorted({f.split(" (")[0] for rec in log for f in rec.failed_checks})
    return SynthesisResult("infeasible", None, None, None, max_attempts, iterations, time.perf_counter() - t0,
                           tuple(log), seed, f"no attempt passed the checks ({'; '.join(reasons)})", build_time,
                           certify_time)
