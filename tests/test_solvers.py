"""Every installed QP/LP back end on the same case matrix (``tests/solver_cases.py``), qpsolvers' style.

The contract (issue 2, section 6): a back end either matches the reference to the stated accuracy
or says it did not (``accurate=False``, status ``"uncertain"``, ``found=False``, a wide certified
interval) -- it never returns a wrong sign, and every certified interval contains the truth.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from qpsolvers import Problem
from scipy.optimize import nnls

import solver_cases as sc
from firmopt.solvers import (
    DEFAULT_QP_SOLVER,
    SolverNotFound,
    available_solvers,
    check_solver,
    lp_solvers,
    default_lp_solver,
    solve_problem,
)
from firmopt.inscribed import DEFAULT_TOL, METHODS, signed_radius
from firmopt.programs import min_weight, ray_shoot, simplex_distance

CASES = sc.cases()
#: Slack on certified bounds for floating-point round-off in the reference itself.
ROUND = 1e-12
#: The accuracy ``signed_radius`` promises when it reports ``accurate=True``.
ACCURACY = 1e-9


def test_the_usual_back_ends_are_installed():
    """pyproject.toml declares all six; a missing one would silently shrink the test matrix."""
    assert set(available_solvers) == {"proxsuite", "daqp", "clarabel", "highs", "osqp", "quadprog"}
    assert DEFAULT_QP_SOLVER == "proxsuite"
    assert set(lp_solvers) <= set(available_solvers)


# -- the references themselves ----------------------------------------------------------------

@pytest.mark.parametrize("name", sc.CASE_NAMES)
def test_reference_distance_agrees_with_nnls(name):
    """Wolfe's min-norm point against scipy's NNLS on the augmented system (two independent
    references), and against the expected sign class."""
    c = CASES[name]
    m = c.W.shape[1]
    big = 1e4
    a, _ = nnls(np.vstack([c.W, big * np.ones((1, m))]), np.r_[np.zeros(6), big], maxiter=50 * m)
    a /= a.sum()
    assert np.linalg.norm(c.W @ a) == pytest.approx(c.dist, abs=1e-8)
    assert (c.eps < 0) == (c.dist > 0)


@pytest.mark.parametrize("name", list(sc.PLATEAU_KINDS))
def test_reference_agrees_with_the_hand_derived_plateau(name):
    """The plateau grasp's sign classes by hand (``sc.plateau_grasp``) and by the references."""
    assert CASES[name].kind == sc.PLATEAU_KINDS[name][1]
    assert (CASES[name].l_star > 1e-9) == (sc.PLATEAU_KINDS[name][1] == "interior")


def test_reference_classes_cover_every_regime():
    kinds = {c.kind for c in CASES.values()}
    assert kinds == {"interior", "boundary", "exterior"}
    assert any(math.isinf(c.l_star) for c in CASES.values())


# -- signed radius on every back end ---------------------------------------------------------

@pytest.mark.parametrize("expect_interior", [False, True])
@pytest.mark.parametrize("solver", available_solvers)
@pytest.mark.parametrize("name", sc.CASE_NAMES)
def test_signed_radius(name, solver, expect_interior):
    """Every case on every back end, with the exterior QP first and with the hull first
    (``expect_interior`` orders the work only: a wrong hint, on the exterior, boundary and flat
    cases, must give the same certified answer)."""
    c = CASES[name]
    r = signed_radius(c.W, qp_solver=solver, expect_interior=expect_interior)
    assert r.qp_solver == solver and r.method in METHODS and r.lp_solver == default_lp_solver(solver)
    # the certified interval always contains the truth
    assert r.lower - ROUND <= c.eps <= r.upper + ROUND, (r.lower, c.eps, r.upper)
    assert r.lower <= r.value <= r.upper or r.status == "boundary"
    # never a wrong sign: either the right class or an honest "uncertain"
    if r.status != "uncertain":
        assert r.status == c.kind, (r.status, c.kind)
        assert r.sign == c.sign
    else:
        assert r.sign is None and not r.accurate
    if r.accurate:
        assert r.value == pytest.approx(c.eps, abs=ACCURACY)
    if r.status == "boundary":
        assert r.value == 0.0


#: (case, back end) pairs allowed to stay uncertain or inaccurate in the signed radius (none today:
#: every back end's answer is finished by the exact distance method and qhull).
SIGNED_RADIUS_KNOWN_UNCERTAIN: dict[tuple[str, str], str] = {}


@pytest.mark.parametrize("solver", available_solvers)
def test_signed_radius_success_floor(solver):
    """Honesty is not enough: on every case each back end must give the right sign class and reach
    the accuracy (apart from the listed exceptions), so test_signed_radius's 'uncertain' branch
    cannot hide a back end that never answers."""
    misses = []
    for name in sc.CASE_NAMES:
        c = CASES[name]
        r = signed_radius(c.W, qp_solver=solver)
        good = r.status == c.kind and r.accurate and (r.value == pytest.approx(c.eps, abs=ACCURACY))
        if not good and (name, solver) not in SIGNED_RADIUS_KNOWN_UNCERTAIN:
            misses.append((name, r.status, r.value, c.eps))
    assert not misses


@pytest.mark.parametrize("name", ["tripod_interior", "cube_five", "cylinder_duplicated", "random_4x8_a",
                                  "ring_above_exterior", "pinch_flat", "single_contact"])
def test_signed_radius_default_back_end_is_accurate(name):
    """On well-posed cases the default back end must actually reach the accuracy, not just be honest."""
    c = CASES[name]
    r = signed_radius(c.W)
    assert r.accurate and r.status == c.kind
    assert r.value == pytest.approx(c.eps, abs=ACCURACY)


EXTERIOR = [n for n in sc.CASE_NAMES if CASES[n].kind == "exterior"]


@pytest.mark.parametrize("solver", available_solvers)
@pytest.mark.parametrize("name", EXTERIOR)
def test_exterior_distance_is_exact_on_every_back_end(name, solver):
    """Outside the hull every back end's answer is certified to the stated accuracy (DAQP alone
    stops percents away on ``exterior_daqp_*``): accurate, and equal to Wolfe's distance."""
    c = CASES[name]
    d = simplex_distance(c.W, solver)
    assert d.gap <= 1e-10 and d.distance == pytest.approx(c.dist, abs=1e-10)
    r = signed_radius(c.W, qp_solver=solver)
    assert r.accurate and r.status == "exterior"
    assert r.value == pytest.approx(c.eps, abs=1e-10)


@pytest.mark.parametrize("name", ["ring_at_critical_friction", "nearly_flat_within_tol"])
def test_origin_on_the_boundary_is_zero_not_a_random_sign(name):
    r = signed_radius(CASES[name].W)
    assert r.status == "boundary" and r.value == 0.0 and r.sign == 0


def test_flat_hull_never_reaches_qhull_and_reports_rank():
    r = signed_radius(CASES["pinch_flat"].W)
    assert r.rank == 5 and r.status == "boundary"
    assert signed_radius(CASES["tripod_mu_zero"].W).rank == 2  # 3 distinct normal wrenches, balanced


def test_tolerance_moves_the_boundary_band():
    W = CASES["nearly_flat_above_tol"].W  # eps ~ 2.5e-10
    assert signed_radius(W, tol=1e-10).status == "interior"
    assert signed_radius(W, tol=1e-9).status == "boundary"


def test_coplanar_wrenches_that_stop_a_bare_qhull_stay_on_the_qhull_path():
    """A synthesized RealHand L6 box grasp (four contacts on one face) at mu = 0.12: a bare qhull
    stops on a wide merge; signed_radius retries with merges allowed instead of falling back to
    the (far slower) LP method, and agrees with a joggled hull."""
    from scipy.spatial import ConvexHull, QhullError

    from firmopt import ContactSet

    points = [[0.02, -0.029690495630091067, -0.03780594324517686], [0.02, -0.0086996882949279, -0.04098218347095264],
              [0.02, 0.010924721066776864, -0.04572381586275416], [0.02, 0.02970934294361354, -0.05],
              [-0.02, 0.0005609701551327773, -0.04362798569318377]]  # full precision: qhull's failure is numerical
    normals = [[-1.0, 0, 0], [-1.0, 0, 0], [-1.0, 0, 0], [-1.0, 0, 1.6014790403698837e-09], [1.0, 0, 0]]
    W = ContactSet(points, normals).basis(8).W(0.12)
    Wu = np.unique(np.round(W, 15), axis=1)
    with pytest.raises(QhullError, match="Q12"):
        ConvexHull(Wu.T)
    joggled = -ConvexHull(Wu.T, qhull_options="QJ").equations[:, -1].max()
    r = signed_radius(W)
    assert r.method == "qhull" and r.status == "interior" and r.n_lps == 0
    assert r.value == pytest.approx(joggled, abs=1e-9) and joggled > 1e-3


# -- the facet-free method --------------------------------------------------------------------

def test_lp_method_exact_on_a_small_random_grasp():
    """3 contacts x 4 edges: the branch and bound closes its gap and matches qhull."""
    W = sc.random_sphere_grasp(2, n=3).basis(4).W(1.5)
    ref = sc.ref_signed_radius(W)
    r = signed_radius(W, method="lp")
    assert ref > 0 and r.method == "lp" and r.status == "interior" and r.n_lps > 12
    assert r.accurate and r.value == pytest.approx(ref, abs=ACCURACY)
    assert r.lower - ROUND <= ref <= r.upper + ROUND


def test_lp_method_interval_on_a_symmetric_grasp_with_a_small_budget():
    """On a symmetric polytope the gap closes slowly; within a budget the interval stays certified."""
    W = sc.sphere_ring(math.radians(20)).basis(4).W(0.6)
    ref = sc.ref_signed_radius(W)
    r = signed_radius(W, method="lp", max_lps=300)
    assert r.status == "interior" and r.n_lps <= 300 + 2
    assert r.lower - ROUND <= ref <= r.upper + ROUND
    assert r.value == pytest.approx(ref, abs=ACCURACY)  # the best facet found is the true one
    assert r.accurate == (r.upper - r.lower <= ACCURACY)


@pytest.mark.parametrize("name", ["ring_above_exterior", "pinch_flat", "single_contact", "random_3x4"])
def test_lp_method_outside_and_flat(name):
    c = CASES[name]
    r = signed_radius(c.W, method="lp")
    assert r.status == c.kind and r.lower - ROUND <= c.eps <= r.upper + ROUND


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="method='lp' branch and bound does not close its gap on a symmetric "
                                       "3x4 ring within 2000 ray-shooting LPs (its lower bound stays more than "
                                       "15% below the radius)")
def test_lp_method_closes_the_gap_on_a_symmetric_grasp():
    W = sc.sphere_ring(math.radians(20)).basis(4).W(0.6)
    r = signed_radius(W, method="lp", max_lps=2000)
    assert r.accurate


# -- simplex distance -------------------------------------------------------------------------

@pytest.mark.parametrize("solver", available_solvers)
@pytest.mark.parametrize("name", sc.CASE_NAMES)
def test_simplex_distance(name, solver):
    c = CASES[name]
    d = simplex_distance(c.W, solver)
    assert d.solver == solver
    a = d.weights
    assert np.all(a >= 0.0) and a.sum() == pytest.approx(1.0, abs=1e-12)
    assert d.distance == pytest.approx(float(np.linalg.norm(c.W @ a)), abs=1e-15)
    # certified interval [lower, distance] contains the reference distance
    assert d.lower - ROUND <= c.dist <= d.distance + ROUND, (d.lower, c.dist, d.distance)
    assert d.gap >= 0.0


# -- min-weight LP ----------------------------------------------------------------------------

#: (case, back end) -> why the bare back end's min-weight answer is known to be wrong (strict xfail
#: without the HiGHS fallback; with it, min_weight re-solves near-zero answers and must be right).
MIN_WEIGHT_KNOWN_WRONG = {
    ("cylinder_tiny_friction", "daqp"): "DAQP's proximal-point LP stops early and reports 'optimal' with "
    "l_star = 9.0e-11 (below the 1e-10 tolerance) where linprog finds 7.5e-8: force closure is missed",
}


def _min_weight_params():
    for name in sc.CASE_NAMES:
        for solver in available_solvers:
            for fallback in (True, False):
                reason = None if fallback else MIN_WEIGHT_KNOWN_WRONG.get((name, solver))
                marks = [pytest.mark.xfail(strict=True, reason=reason)] if reason else []
                tag = "fallback" if fallback else "no_fallback"
                yield pytest.param(name, solver, fallback, marks=marks, id=f"{name}-{solver}-{tag}")


@pytest.mark.parametrize("name, solver, fallback", list(_min_weight_params()))
def test_min_weight(name, solver, fallback):
    c = CASES[name]
    r = min_weight(c.W, solver, fallback=fallback, refine=fallback)
    assert r.solver.split("->")[0] == solver
    if r.status == "optimal":
        assert r.value == pytest.approx(c.l_star, abs=1e-7), (r.value, c.l_star)
        # the decision taken on l_star (force closure, mu_star's root): positive beyond the tolerance
        assert (r.value > DEFAULT_TOL) == (c.l_star > DEFAULT_TOL)
        if abs(c.l_star) > 1e-7:
            assert np.sign(r.value) == np.sign(c.l_star)
        assert r.residual <= 1e-8
        assert r.weights.min() == pytest.approx(r.value, abs=1e-7)
    elif r.status == "infeasible":
        assert math.isinf(c.l_star) and r.value == -math.inf
    else:
        assert r.status == "failed" and math.isnan(r.value)
        assert not fallback or solver == "highs", "with the HiGHS fallback an LP must not fail"
    if math.isinf(c.l_star):
        assert r.status in ("infeasible", "failed")


#: Fraction of the case matrix each bare back end (no HiGHS fallback) must answer (optimal or
#: infeasible); the exact LP engines and Clarabel answer every case, the first-order and dual
#: QP engines miss a few degenerate ones (proxsuite/quadprog: tiny friction, thin torques; OSQP:
#: a few exterior sets).
MIN_WEIGHT_FLOOR = {"daqp": 1.0, "highs": 1.0, "clarabel": 1.0, "proxsuite": 0.9, "quadprog": 0.9, "osqp": 0.8}


@pytest.mark.parametrize("solver", available_solvers)
def test_min_weight_success_floor(solver):
    """test_min_weight accepts 'failed' from a bare back end; this bounds how often it may."""
    answered = [min_weight(CASES[n].W, solver, fallback=False, refine=False).status != "failed" for n in sc.CASE_NAMES]
    assert np.mean(answered) >= MIN_WEIGHT_FLOOR[solver], [n for n, a in zip(sc.CASE_NAMES, answered) if not a]


def test_min_weight_takes_back_end_aliases():
    """An alias of HiGHS is HiGHS: one simplex solve, not a second one as its own fallback."""
    c = CASES["cylinder_tiny_friction"]
    r = min_weight(c.W, "HiGHS")
    assert r.solver == "highs" and r.value == pytest.approx(c.l_star, abs=1e-7)
    with pytest.raises(SolverNotFound, match="installed"):
        min_weight(c.W, "gurobi")


def test_min_weight_saturates_when_normals_balance():
    """FRoGGeR's closed form: l_star = 1/m whenever sum_i [n_i; p_i x n_i] = 0."""
    c = CASES["tripod_interior"]
    assert min_weight(c.W).value == pytest.approx(1.0 / c.W.shape[1], abs=1e-12)


# -- ray shooting ----------------------------------------------------------------------------

@pytest.mark.parametrize("solver", lp_solvers)
@pytest.mark.parametrize("name", ["tripod_interior", "cube_five", "random_4x8_a", "cylinder_duplicated"])
def test_ray_shoot(name, solver):
    c = CASES[name]
    rng = np.random.default_rng(0)
    dirs = rng.normal(size=(4, 6))
    for d in np.vstack([np.eye(6)[:2], dirs / np.linalg.norm(dirs, axis=1, keepdims=True)]):
        r = ray_shoot(c.W, d, solver)
        assert np.linalg.norm(r.normal) == pytest.approx(1.0, abs=1e-12)
        assert np.max(r.normal @ c.W) <= r.offset + 1e-14  # a valid supporting hyperplane
        assert r.offset >= c.eps - ROUND  # so it bounds the inscribed radius from above
        if r.found:
            assert r.t == pytest.approx(sc.ref_ray(c.W, d), abs=1e-8)
            assert r.normal @ r.point <= r.offset + 1e-9


# -- dispatch and failure statuses ------------------------------------------------------------

INFEASIBLE = {
    # x1 + x2 = 1 and x1 + x2 = 2
    "inconsistent_equalities": Problem(np.eye(2), np.zeros(2), None, None, np.array([[1.0, 1.0], [1.0, 1.0]]),
                                       np.array([1.0, 2.0]), np.zeros(2), None),
    # x1 + x2 = 1 with 0 <= x <= 0.2
    "infeasible_bounds": Problem(np.eye(2), np.zeros(2), None, None, np.ones((1, 2)), np.ones(1), np.zeros(2),
                                 np.full(2, 0.2)),
}


@pytest.mark.parametrize("solver", available_solvers)
def test_inconsistent_equalities_return_a_status(solver):
    """DAQP itself reports found=True here (x = (0.75, 0.75), residual 0.5); solve_problem must not."""
    sol = solve_problem(INFEASIBLE["inconsistent_equalities"], solver)
    assert sol.extras["solver"] == solver
    assert not sol.found


@pytest.mark.parametrize("solver", available_solvers)
def test_infeasible_bounds_return_a_status(solver):
    sol = solve_problem(INFEASIBLE["infeasible_bounds"], solver)
    assert sol.extras["solver"] == solver
    assert not sol.found


@pytest.mark.parametrize("solver", available_solvers)
def test_a_simple_qp_to_round_off(solver):
    """min 1/2 |x|^2 - x1 on the simplex: x = (1, 0) (unique; one active bound). solve_problem
    promises agreement to round-off once the right active set is found."""
    problem = Problem(np.eye(2), np.array([-1.0, 0.0]), None, None, np.ones((1, 2)), np.ones(1), np.zeros(2), None)
    sol = solve_problem(problem, solver)
    assert sol.found
    np.testing.assert_allclose(sol.x, [1.0, 0.0], atol=1e-12)


#: min 1/2 x'Px + q'x on the simplex with a non-diagonal P: x = (0.8, 0.2, 0) (KKT by hand:
#: P x + q = (-1.1, -1.1, -1.0) = lambda 1 + mu e_3 with lambda = -1.1 and mu = 0.1 >= 0).
SIMPLEX_QP = dict(P=np.array([[2.0, 1.0, 0.0], [1.0, 2.0, 0.0], [0.0, 0.0, 1.0]]), q=np.array([-2.9, -2.3, -1.0]),
                  A=np.ones((1, 3)), b=np.ones(1), lb=np.zeros(3))


@pytest.mark.parametrize("sparse", [False, True], ids=["dense", "csc"])
@pytest.mark.parametrize("solver", available_solvers)
def test_each_back_end_gets_the_matrices_it_takes(solver, sparse):
    """Dense or CSC input, every back end answers without a warning: the sparse back ends
    (Clarabel, OSQP, HiGHS) get CSC matrices (qpsolvers warns when it has to convert), the dense
    ones get arrays (quadprog refuses sparse matrices), OSQP is told how to report a failure."""
    import scipy.sparse as spa

    c = dict(SIMPLEX_QP)
    if sparse:
        c.update(P=spa.csc_matrix(c["P"]), A=spa.csc_matrix(c["A"]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sol = solve_problem(Problem(c["P"], c["q"], None, None, c["A"], c["b"], c["lb"], None), solver)
    assert sol.found and sol.extras["solver"] == solver
    np.testing.assert_allclose(sol.x, [0.8, 0.2, 0.0], atol=1e-12)


MALFORMED = {
    "P not n x n": (dict(P=np.eye(4)), "P must have shape"),
    "A with the wrong width": (dict(A=np.ones((1, 4))), "A must have shape"),
    "b of the wrong size": (dict(b=np.ones(2)), "b must have shape"),
    "lb of the wrong size": (dict(lb=np.zeros(2)), "lb must have shape"),
    "NaN in q": (dict(q=np.array([np.nan, 0.0, 0.0])), "q must be finite"),
    "inf in A": (dict(A=np.array([[1.0, np.inf, 1.0]])), "A must be finite"),
    "lb of +inf": (dict(lb=np.full(3, np.inf)), "lb must be finite or -inf"),
}


@pytest.mark.parametrize("case", list(MALFORMED))
@pytest.mark.parametrize("solver", available_solvers)
def test_a_malformed_problem_raises_instead_of_becoming_a_status(solver, case):
    """Back ends disagree on a malformed problem (some raise, some solve another problem and
    report success): the front door refuses it with a ValueError naming the part."""
    change, match = MALFORMED[case]
    c = {**SIMPLEX_QP, **change}
    with pytest.raises(ValueError, match=match):
        solve_problem(Problem(c["P"], c["q"], None, None, c["A"], c["b"], c["lb"], None), solver)


@pytest.mark.parametrize("solver", available_solvers)
def test_a_setting_the_back_end_does_not_know_raises(solver):
    c = SIMPLEX_QP
    with pytest.raises((TypeError, ValueError, AttributeError)):
        solve_problem(Problem(c["P"], c["q"], None, None, c["A"], c["b"], c["lb"], None), solver,
                      no_such_setting=1)


#: back end -> a well-formed problem it cannot set up (its own failure, not the caller's): a
#: non-convex P that OSQP cannot factorize and quadprog cannot Cholesky-factor; an unbounded
#: unconstrained LP that qpsolvers' Clarabel path refuses.
SETUP_FAILURES = {
    "osqp": Problem(-np.eye(2), np.zeros(2), None, None, np.ones((1, 2)), np.ones(1), np.zeros(2), None),
    "quadprog": Problem(-np.eye(2), np.zeros(2), None, None, np.ones((1, 2)), np.ones(1), np.zeros(2), None),
    "clarabel": Problem(np.zeros((2, 2)), np.array([-1.0, 0.0])),
}


@pytest.mark.parametrize("solver", [s for s in SETUP_FAILURES if s in available_solvers])
def test_a_back_end_that_cannot_set_up_a_problem_returns_a_status(solver):
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "QP is unconstrained", UserWarning)  # qpsolvers' note on Clarabel's path
        sol = solve_problem(SETUP_FAILURES[solver], solver)
    assert not sol.found and sol.x is None
    assert sol.extras["solver"] == solver and sol.extras["reason"]


@pytest.mark.parametrize("solver", available_solvers)
def test_an_infeasible_problem_says_why(solver):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the failure is a status, not a printed warning
        sol = solve_problem(INFEASIBLE["infeasible_bounds"], solver)
    assert not sol.found and sol.extras["reason"]


def test_unknown_back_end_lists_the_installed_ones():
    with pytest.raises(SolverNotFound) as err:
        check_solver("gurobi")
    assert isinstance(err.value, ValueError)
    for name in available_solvers:
        assert name in str(err.value)
    assert "gurobi" in str(err.value)
    for call in (lambda: signed_radius(CASES["cube_five"].W, qp_solver="nope"),
                 lambda: signed_radius(CASES["cube_five"].W, lp_solver="nope"),
                 lambda: simplex_distance(CASES["cube_five"].W, "nope"),
                 lambda: min_weight(CASES["cube_five"].W, "nope")):
        with pytest.raises(SolverNotFound, match="installed back ends"):
            call()


@pytest.mark.parametrize("alias, name", [("proxqp", "proxsuite"), ("highspy", "highs"), ("DAQP", "daqp")])
def test_aliases(alias, name):
    assert check_solver(alias) == name


def test_lp_pairing():
    """Exact LP engines answer their own LPs; the others hand LPs to DAQP (HiGHS if missing)."""
    for name in available_solvers:
        lp = default_lp_solver(name)
        assert lp in lp_solvers
        assert lp == name if name in ("daqp", "highs") else lp == "daqp"


@pytest.mark.parametrize("W, kwargs, match", [
    (np.zeros((5, 8)), {}, "shape"),
    (np.zeros((6, 0)), {}, "shape"),
    (np.full((6, 8), np.nan), {}, "finite"),
    (np.eye(6), {"method": "facets"}, "method"),
])
def test_signed_radius_rejects(W, kwargs, match):
    with pytest.raises(ValueError, match=match):
        signed_radius(W, **kwargs)


def test_default_tolerance_is_documented():
    assert DEFAULT_TOL == sc.CLASSIFY_TOL == 1e-10


# -- every solve is bounded: a limit is a status, never a hang ----------------------------------

def _min_weight_problem(W: np.ndarray) -> Problem:
    m = W.shape[1]
    q = np.zeros(m + 1)
    q[-1] = -1.0
    A = np.zeros((7, m + 1))
    A[:6, :m] = W
    A[6, :m] = 1.0
    b = np.zeros(7)
    b[6] = 1.0
    G = np.hstack([-np.eye(m), np.ones((m, 1))])
    return Problem(np.zeros((m + 1, m + 1)), q, G, np.zeros(m), A, b, None, None)


def test_highs_has_time_and_iteration_limits_and_reports_hitting_them(monkeypatch):
    from firmopt.solvers import highs_

    assert highs_.LIMITS["time_limit"] > 0 and highs_.LIMITS["simplex_iteration_limit"] > 0
    problem = _min_weight_problem(sc.random_sphere_grasp(11, n=4).basis(8).W(0.7))
    assert solve_problem(problem, "highs").found  # within the default limits
    sol = solve_problem(problem, "highs", time_limit=1e-9)
    assert not sol.found and "time limit" in sol.extras["reason"]
    sol = solve_problem(problem, "highs", simplex_iteration_limit=0)
    assert not sol.found and "iteration limit" in sol.extras["reason"]
    for name, words in (("osqp", "time limit"), ("clarabel", "MaxTime")):  # the other time-limited back ends
        if name in available_solvers:
            sol = solve_problem(problem, name, time_limit=1e-9)
            assert not sol.found and words in sol.extras["reason"]
    # the programs above a back end turn the limit into their status (no value, no hang)
    monkeypatch.setitem(highs_.LIMITS, "simplex_iteration_limit", 0)
    r = min_weight(sc.random_sphere_grasp(11, n=4).basis(8).W(0.7), "highs")
    assert r.status == "failed" and math.isnan(r.value)
