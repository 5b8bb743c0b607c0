"""Grasp synthesis: one seed end to end, its first Ipopt solve, the independent check, one round's slots.

Medians: ``python -m pytest tests/benchmarks/test_bench_synthesis.py --benchmark-enable``. The
programs are built before timing (a one-off per problem, ``GraspSynthesis.build``). Seeds cycle,
so every round solves a fresh initial condition; the table of every hand and object is
``python -m firmopt.studies.bench_synthesis``.
"""

import itertools

import numpy as np
import pytest

import firmopt as fo
from firmopt.geometry import quat_to_rot_numeric, rot_to_quat
from firmopt.problems import GraspSynthesis
from firmopt.problems.attempts import check_iterate, starting_point
from firmopt.problems.samplers import sample_initial


@pytest.fixture(scope="module", params=["allegro", "shadow"])
def problem(request):
    prob = GraspSynthesis(request.param, "cylinder", prior=fo.friction.ADVERSE, beta=0.9)
    prob.build()
    return prob


def test_solve_one_seed(benchmark, problem):
    """Sampling, Ipopt (with collision re-solves), checks, resampling and the certificate."""
    seeds = itertools.count()
    result = benchmark(lambda: problem.solve(seed=next(seeds)))
    assert result.status == "converged"


def _starts(problem, n=8):
    out = []
    for seed in range(n):
        guess = sample_initial(problem.hand, problem.obj, np.random.default_rng([seed, 0]), problem.sampler)
        x0, axes = starting_point(problem, guess)
        out.append((x0, np.concatenate([[problem.mu_objective], axes.ravel(order="F")])))
    return out


def test_first_solve(benchmark, problem):
    """One Ipopt solve of the program without slots (the stand-in rows only)."""
    program = problem.compiled("min_weight")
    starts = itertools.cycle(_starts(problem))

    def run():
        x0, p = next(starts)
        return program.solve(x0, p)

    assert benchmark(run).status != "error"


def test_independent_check_and_slot_assignment(benchmark, problem):
    """What a collision round costs besides Ipopt: the Coal check and linearizing the slots."""
    solved = problem.solve(seed=0)
    T = solved.grasp.palm_pose
    x = np.concatenate([T[:3, 3], rot_to_quat(T[:3, :3]), solved.grasp.q])

    def run():
        report = check_iterate(problem, x)
        return problem.witness.assign(report.placements, quat_to_rot_numeric(x[3:7]), activation=0.02)

    assert benchmark(run).values.shape == (problem.witness.n_params,)


def test_constraint_jacobian_on_a_mesh(benchmark, shared_assets):
    """Ipopt's constraint Jacobian of a mesh program (the B-spline SDF's values and gradients at
    the fingertips lifted to variables, so each call node is differentiated once per direction)."""
    obj = fo.objects.ycb("056_tennis_ball", root=shared_assets / "ycb")
    prob = GraspSynthesis("allegro", obj, prior=fo.friction.ADVERSE)
    jac_g = prob.compiled("min_weight").solver.get_function("nlp_jac_g")
    x0, p = _starts(prob, n=1)[0]
    assert benchmark(lambda: jac_g(x0, p))[1].shape[1] == x0.size
