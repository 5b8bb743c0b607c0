"""Forward-kinematics speed: Pinocchio (numeric) and the CasADi FK with its Jacobian.

Medians: ``python -m pytest tests/benchmarks/test_bench_fk.py --benchmark-enable``. The CasADi
benchmarks time one call from Python with ``casadi.DM`` arguments; ``test_casadi_call_overhead``
times a Function that only copies the same inputs, so the difference is the evaluation cost a
solver sees inside CasADi (Ipopt calls the compiled expressions without Python in between).
"""

import casadi as ca
import numpy as np
import pytest

import firmopt.robots as robots
from firmopt.robots import forward_kinematics


@pytest.fixture(scope="module", params=robots.available_hands())
def hand(request):
    return robots.load(request.param)


def _fk_with_jacobian(hand, wrt_palm: bool) -> ca.Function:
    """All outputs of casadi_fk stacked, and their Jacobian w.r.t. q_act (and T_palm)."""
    f = robots.casadi_fk(hand)
    T, q = ca.SX.sym("T", 4, 4), ca.SX.sym("q", hand.n_act)
    out = ca.vertcat(*[ca.vec(o) for o in f(T, q)])
    x = ca.vertcat(ca.vec(T), q) if wrt_palm else q
    return ca.Function("fk_jac", [T, q], [out, ca.jacobian(out, x)], {"cse": True})


def _args(hand):
    return ca.DM(np.eye(4)), ca.DM(hand.q_open)


def test_pinocchio_forward_kinematics(benchmark, hand):
    data = hand.data()
    P = benchmark(forward_kinematics, hand, data, hand.q_open)
    assert P.tips.shape == (hand.n_tips, 3)


def test_casadi_call_overhead(benchmark):
    hand = robots.load("allegro")
    T, q = ca.SX.sym("T", 4, 4), ca.SX.sym("q", hand.n_act)
    copy = ca.Function("copy", [T, q], [T, q])
    out = benchmark(copy, *_args(hand))
    assert out[1].shape == (hand.n_act, 1)


def test_casadi_fk(benchmark, hand):
    out = benchmark(robots.casadi_fk(hand), *_args(hand))
    assert out[0].shape == (3, hand.n_tips)


def test_casadi_fk_jacobian_q(benchmark, hand):
    """Evaluation + Jacobian of every output with respect to q_act."""
    out = benchmark(_fk_with_jacobian(hand, wrt_palm=False), *_args(hand))
    assert out[1].shape[1] == hand.n_act


def test_casadi_fk_jacobian_palm_q(benchmark, hand):
    """Evaluation + Jacobian of every output with respect to (T_palm, q_act)."""
    out = benchmark(_fk_with_jacobian(hand, wrt_palm=True), *_args(hand))
    assert out[1].shape == (12 * (hand.n_tips + len(hand.collision_shapes)), 16 + hand.n_act)
