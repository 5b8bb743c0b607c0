"""The NLP runner: closed-form answers and one status per way a run ends."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from firmopt.problems.ipopt import NLP_STATUSES, STATUS, ipopt_solver, solve_nlp

INF = np.inf


def _projection_nlp():
    """min (x - 1)^2 + (y - 2)^2  s.t.  x + y <= 1: the projection of (1, 2), i.e. (0, 1)."""
    x = ca.SX.sym("x", 2)
    p = ca.SX.sym("p", 2)
    return {"x": x, "p": p, "f": ca.sumsqr(x - p), "g": x[0] + x[1]}


def test_closed_form_answer_and_status():
    solver = ipopt_solver(_projection_nlp())
    r = solve_nlp(solver, [0.0, 0.0], [1.0, 2.0], [-INF, -INF], [INF, INF], [-INF], [1.0])
    assert r.status == "converged" and r.success and r.return_status == "Solve_Succeeded"
    np.testing.assert_allclose(r.x, [0.0, 1.0], atol=1e-7)
    assert r.f == pytest.approx(2.0, abs=1e-7) and r.g == pytest.approx([1.0], abs=1e-7)
    # a new parameter value moves the answer without a new solver: the projection of (0, 0) is itself
    r = solve_nlp(solver, [0.5, 0.5], [0.0, 0.0], [-INF, -INF], [INF, INF], [-INF], [1.0])
    np.testing.assert_allclose(r.x, [0.0, 0.0], atol=1e-7)


def test_infeasible_problem():
    solver = ipopt_solver(_projection_nlp())
    r = solve_nlp(solver, [0.0, 0.0], [1.0, 2.0], [0.0, 0.0], [0.2, 0.2], [1.0], [INF])  # x + y >= 1 in [0, 0.2]^2
    assert r.status == "infeasible" and not r.success


def test_iteration_budget():
    x = ca.SX.sym("x", 2)
    rosenbrock = {"x": x, "f": (1 - x[0]) ** 2 + 100 * (x[1] - x[0] ** 2) ** 2, "g": ca.SX(0, 1)}
    solver = ipopt_solver(rosenbrock, options={"max_iter": 2})
    r = solve_nlp(solver, [-1.2, 1.0], [], [-INF, -INF], [INF, INF], [], [])
    assert r.status == "max_iter" and r.iterations == 2


def test_evaluation_failure_is_an_error_status():
    x = ca.SX.sym("x")
    solver = ipopt_solver({"x": x, "f": ca.sqrt(x) + x * x, "g": ca.SX(0, 1)})
    r = solve_nlp(solver, [-1.0], [], [-INF], [INF], [], [])  # sqrt of a negative number at the start
    assert r.status == "error" and not r.success


def test_status_map_speaks_the_documented_vocabulary():
    assert set(STATUS.values()) | {"error"} == set(NLP_STATUSES)
