"""The Opti-like API of GraspSynthesis: objective, values at the answer, initial guesses,
parameters, the debug report and back ends from configuration.

References are independent of the code under test where one exists: Pinocchio's forward
kinematics for the fingertips, the certifier's min weight at the record's contacts, closed forms
(a constraint's value beyond a joint limit, the edge sum of a friction cone, the L1 rows).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

import firmopt as fo
from firmopt.problems import DebugReport, GraspSynthesis, InitialGuess, palm_pose_guess
from firmopt.problems.attempts import l1_warm_start, starting_point
from firmopt.problems.nlp import l1_directions, l1_scale
from firmopt.problems.result import AttemptRecord, ConstraintValues, SynthesisResult
from firmopt.problems.samplers import sample_initial
from firmopt.solvers import SolverNotFound
from firmopt.solvers import default_lp_solver

PRIOR = fo.friction.ADVERSE


@pytest.fixture(scope="module")
def allegro():
    return fo.robots.load("allegro")


@pytest.fixture(scope="module")
def solved(allegro):
    prob = GraspSynthesis(allegro, "cylinder", prior=PRIOR)
    result = prob.solve(seed=0)
    assert result.status == "converged", result.message
    return prob, result


@pytest.fixture(scope="module")
def impossible(allegro):
    """A problem whose first constraint cannot hold (beyond a joint's upper limit, a bound of q)."""
    prob = GraspSynthesis(allegro, "cylinder", prior=PRIOR)
    assert prob.subject_to(prob.q[0] >= allegro.upper[0] + 0.5) == 0
    assert prob.subject_to(prob.palm_position[2] <= 10.0) == 1  # never near its bound
    return prob, prob.solve(seed=0, max_attempts=2)


def _pinocchio_tips(hand, q, palm_pose):
    model = hand.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, hand.q_full(q))
    root = pin.SE3(palm_pose[:3, :3], palm_pose[:3, 3]) * hand.palm_frame.inverse()
    return np.array([(root * data.oMf[model.getFrameId(t.frame)]).act(t.offset) for t in hand.fingertips])


# ------------------------------------------------------------------ result.value
def test_value_evaluates_expressions_at_the_accepted_answer(solved, allegro):
    prob, r = solved
    g = r.grasp
    np.testing.assert_array_equal(np.clip(r.value(prob.q), allegro.lower, allegro.upper), g.q)
    np.testing.assert_allclose(r.value(prob.tips).T, _pinocchio_tips(allegro, g.q, g.palm_pose), atol=1e-6)
    np.testing.assert_allclose(r.value(prob.tip_positions), r.value(prob.tips), atol=1e-4)  # lifted == kinematics
    assert r.value(prob.builtin_objective) == pytest.approx(g.provenance["nlp_objective"], abs=1e-12)
    assert r.value(prob.mu) == prob.mu_objective and r.value(3.0) == 3.0
    # contacts of the program agree with the independent check's, to the solver's tolerance
    np.testing.assert_allclose(r.value(prob.contact_points).T, g.contacts.points, atol=1e-4)
    normals = r.value(prob.normals)
    np.testing.assert_allclose(normals.T, g.contacts.normals, atol=1e-2)
    # a cone's edges sum to n_edges times its normal force (the tangent terms cancel over a circle)
    W = r.value(prob.W)
    assert W.shape == (6, prob.m)
    forces = W[:3].reshape(3, allegro.n_tips, prob.n_edges).sum(axis=2)
    np.testing.assert_allclose(forces, prob.n_edges * normals, atol=1e-12)


def test_value_refuses_foreign_symbols_and_missing_answers(solved, impossible, allegro):
    prob, r = solved
    with pytest.raises(ValueError, match="symbols.*z"):
        r.value(ca.SX.sym("z"))
    other = GraspSynthesis(allegro, "cylinder", prior=PRIOR)
    with pytest.raises(ValueError, match="symbols"):
        r.value(other.q)
    with pytest.raises(ValueError, match="SX"):
        r.value(ca.MX.sym("m"))
    with pytest.raises(ValueError, match="no accepted answer"):
        impossible[1].value(impossible[0].q)


# ------------------------------------------------------------------ objective
def test_minimize_replaces_the_objective(allegro):
    """As Opti: the last minimize is the whole objective (the built-in -m l is gone); the
    constraint that keeps the min weight up holds at the LP of the record's contacts."""
    prob = GraspSynthesis(allegro, "cylinder", prior=PRIOR)
    prob.minimize(0.5 * ca.sumsqr(prob.palm_position))
    reach = ca.sumsqr(prob.q - allegro.q_open)
    prob.minimize(reach)
    prob.subject_to(prob.m * prob.l >= 0.3)
    r = prob.solve(seed=0)
    assert r.status == "converged", r.message
    assert r.grasp.provenance["nlp_objective"] == pytest.approx(r.value(reach), abs=1e-12)
    assert r.value(prob.m * prob.l) >= 0.3 - 5e-5
    # the certificate builds its cones with tangents chosen at the final normals, the NLP with the
    # reference axes fixed at the start of the solve: rotated 8-edge cones move l* by a few percent
    assert prob.m * r.certificate.l_star_beta >= 0.3 * 0.95


def test_minimize_of_builtin_objective_plus_a_term_is_add_cost(allegro):
    a = GraspSynthesis(allegro, "cylinder", prior=PRIOR)
    a.add_cost(ca.sumsqr(a.q - allegro.q_closed))
    b = GraspSynthesis(allegro, "cylinder", prior=PRIOR)
    b.minimize(b.builtin_objective + ca.sumsqr(b.q - allegro.q_closed))
    ra, rb = a.solve(seed=0), b.solve(seed=0)
    assert ra.status == rb.status == "converged"
    np.testing.assert_allclose(ra.grasp.q, rb.grasp.q, atol=1e-9)
    assert ra.grasp.provenance["nlp_objective"] == pytest.approx(rb.grasp.provenance["nlp_objective"], abs=1e-9)


def test_risk_l1_polish_and_a_user_objective(allegro):
    """risk_l1 answers from its L1 phase (which has no slack); with a user objective the polish,
    which exists for its objective, is neither built nor run."""
    prob = GraspSynthesis(allegro, "cylinder", prior=PRIOR, objective="risk_l1")
    r = prob.solve(seed=1)
    assert r.status == "converged" and r.answer.phase == "l1" and prob.compilations == 4
    with pytest.raises(ValueError, match="slack"):
        r.value(prob.l)
    prob.minimize(prob.builtin_objective)
    assert prob.build() > 0.0 and prob.compilations == 6  # min_weight with and without slots only
    r = prob.solve(seed=1)
    assert r.status == "converged" and r.answer.phase == "min_weight"
    assert r.value(prob.builtin_objective) == pytest.approx(r.grasp.provenance["nlp_objective"], abs=1e-12)


# ------------------------------------------------------------------ initial guess
def test_guess_at_an_accepted_solution_converges_at_once(solved, allegro):
    prob, r = solved
    g = r.grasp
    sampled = prob.solve(seed=123)
    guessed = prob.solve(seed=123, initial_guess=InitialGuess(g.palm_pose, g.q))
    assert guessed.status == "converged" and guessed.attempts == 1
    assert guessed.log[0].iterations <= 20 and guessed.iterations < sampled.iterations
    np.testing.assert_array_equal(prob.solve(seed=123, initial_guess=g).grasp.q, guessed.grasp.q)  # a record
    # set_initial gives the same start, hence the same answer
    again = GraspSynthesis(allegro, "cylinder", prior=PRIOR)
    again.set_initial(palm_pose_guess(g.palm_pose))
    again.set_initial(again.q, g.q)
    np.testing.assert_array_equal(again.solve(seed=123).grasp.q, guessed.grasp.q)


def test_the_sampler_fills_what_the_guess_leaves_out(solved, allegro):
    prob, _ = solved
    guess = sample_initial(allegro, prob.obj, np.random.default_rng([7, 0]), prob.sampler, prob.approach_axes)
    x_sampled, _ = starting_point(prob, guess)
    q = allegro.q_open
    x_given, _ = starting_point(prob, guess, prob.initial_values({"q": q}))
    n = allegro.n_act
    np.testing.assert_array_equal(x_given[7:7 + n], q)
    np.testing.assert_array_equal(x_given[:7], x_sampled[:7])
    # the lifted centres start at the kinematics of the given q
    np.testing.assert_allclose(x_given[7 + n:7 + n + 3 * allegro.n_tips].reshape(-1, 3),
                               _pinocchio_tips(allegro, q, guess.palm_pose), atol=1e-12)


def test_bad_initial_values_are_refused(solved, allegro):
    prob, _ = solved
    with pytest.raises(ValueError, match="palm_position, palm_quaternion, q"):
        prob.set_initial(prob.tip_positions, np.zeros(3 * allegro.n_tips))
    with pytest.raises(ValueError, match="q must be"):
        prob.set_initial(prob.q, np.zeros(allegro.n_act + 1))
    with pytest.raises(ValueError, match="limits"):
        prob.set_initial("q", allegro.upper + 0.3)
    with pytest.raises(ValueError, match="non-zero"):
        prob.set_initial(prob.palm_quaternion, np.zeros(4))
    with pytest.raises(ValueError, match="InitialGuess"):
        prob.solve(seed=0, initial_guess=[0.0, 0.0, 0.1])


# ------------------------------------------------------------------ parameters
def test_parameters_are_set_per_solve_without_recompiling(allegro):
    prob = GraspSynthesis(allegro, "cylinder", prior=PRIOR)
    h = prob.parameter(name="h")
    prob.subject_to(prob.palm_position[2] >= h)
    with pytest.raises(ValueError, match="no value"):
        prob.solve(seed=1)
    prob.set_value(h, -1.0)
    low = prob.solve(seed=1)
    assert low.status == "converged" and low.value(h) == -1.0
    built = prob.compilations
    high = prob.solve(seed=1, parameters=[(h, low.grasp.palm_pose[2, 3] + 0.02)])
    assert high.status == "converged", high.message
    assert prob.compilations == built and high.build_time == 0.0
    assert high.grasp.palm_pose[2, 3] >= low.grasp.palm_pose[2, 3] + 0.02 - 1e-6  # the answer moved with h
    assert prob.solve(seed=1).value(h) == -1.0  # set_value's value is kept


def test_bad_parameter_values_are_refused(allegro):
    prob = GraspSynthesis(allegro, "cylinder", prior=PRIOR)
    w = prob.parameter(3, name="w")
    with pytest.raises(ValueError, match="shape"):
        prob.set_value(w, [1.0, 2.0])
    with pytest.raises(ValueError, match="finite"):
        prob.set_value("w", [1.0, np.nan, 0.0])
    with pytest.raises(ValueError, match="no parameter named"):
        prob.set_value("v", 1.0)
    with pytest.raises(ValueError, match="taken"):
        prob.parameter(name="w")
    prob.set_value(w, 2.0)  # a scalar fills the parameter
    np.testing.assert_array_equal(prob.parameter_vector(), [2.0, 2.0, 2.0])


# ------------------------------------------------------------------ debug report
def test_debug_reports_a_constraint_that_cannot_hold(impossible, allegro, solved):
    prob, r = impossible
    assert r.status == "infeasible" and len(r.log) == 2
    assert all(any(f.startswith("user constraint 0 violated") for f in a.failed_checks) for a in r.log)
    report = r.debug()
    assert {f.constraint for f in report.findings} == {0}  # the far bound is neither active nor violated
    assert [f.attempt for f in report.violated()] == [0, 1]
    for f in report.violated():
        # the row is (upper + 0.5) - q0 <= 0, and q0 stays within its bounds: at least 0.5 too far
        assert f.value >= 0.5 - 1e-6 and f.upper == 0.0
    assert "constraint 0" in str(report)
    assert solved[1].debug().findings == ()  # only rejected attempts are reported


def test_debug_classifies_rows_by_their_bounds():
    rows = ConstraintValues(2, "c", np.array([0.0, 0.5, 1.0 + 1e-3, -1e-8]), np.array([0.0, 0.0, -np.inf, 0.0]),
                            np.array([1.0, 1.0, 1.0, 0.0]))
    log = (AttemptRecord(0, "infeasible", 5, 0.1, False, ("x",), 0, (rows,)),
           AttemptRecord(1, "converged", 5, 0.1, True, (), 0, (rows,)))
    r = SynthesisResult("converged", None, None, None, 2, 10, 0.2, log, 0)
    report = r.debug(tol=1e-6)
    assert isinstance(report, DebugReport)
    assert [(f.attempt, f.row, f.state) for f in report.findings] == [(0, 0, "active"), (0, 2, "violated"),
                                                                        (0, 3, "active")]
    assert rows.violation() == pytest.approx(1e-3)
    with pytest.raises(ValueError, match="tol"):
        r.debug(tol=-1.0)


# ------------------------------------------------------------------ back ends
def test_back_ends_come_from_configuration(allegro):
    with pytest.raises(SolverNotFound, match="installed back ends"):
        GraspSynthesis(allegro, "cylinder", qp_solver="gurobi")
    with pytest.raises(SolverNotFound, match="installed back ends"):
        GraspSynthesis(allegro, "cylinder", lp_solver="gurobi")
    prob = GraspSynthesis(allegro, "cylinder", prior=PRIOR)
    assert prob.lp_solver == default_lp_solver(prob.qp_solver)
    assert GraspSynthesis(allegro, "cylinder", qp_solver="highs").lp_solver == "highs"


def test_l1_warm_start_on_either_lp_back_end(solved, allegro):
    """The warm start of the L1 polish on two LP engines: the same radius r0 (the smallest
    ray-shooting distance), and weights that put r0 d_k in conv W up to the accuracy of the
    nearest-point QPs (a residual of the order of the square root of their tolerance)."""
    _, r = solved
    starts = {}
    for lp in ("daqp", "highs"):
        prob = GraspSynthesis(allegro, "cylinder", prior=PRIOR, objective="risk_l1", lp_solver=lp)
        assert prob.lp_solver == lp
        x, axes = starting_point(prob, InitialGuess(r.grasp.palm_pose, r.grasp.q))
        x0 = l1_warm_start(prob, x, axes)
        n, m = prob.hand_variables.shape[0], prob.m
        np.testing.assert_array_equal(x0[:n], x[:n])
        alphas, r0 = x0[n:n + 12 * m].reshape(12, m).T, x0[-1]
        W = prob.numeric_W(x, prob.mu_objective, axes)
        assert r0 > 0
        np.testing.assert_allclose(W @ alphas, r0 * l1_directions(l1_scale(prob.obj)), atol=1e-2 * r0)
        np.testing.assert_allclose(alphas.sum(axis=0), 1.0, atol=1e-9)
        assert alphas.min() >= 0.0
        starts[lp] = r0
    assert starts["daqp"] == pytest.approx(starts["highs"], rel=1e-9)
