"""Forward-kinematics speed: Pinocchio (numeric) and the CasADi FK with its Jacobian.

Medians: ``python -m pytest tests/benchmarks/test_bench_fk.py --benchmark-enable``. The CasADi
benchmarks evaluate a ``Function.map`` over ``N_BATCH`` configurations in one call, so the median
divided by ``N_BATCH`` is the cost of one evaluation inside CasADi (what Ipopt sees), without the
Python call overhead; ``*_python_call`` measures a single call from Python for comparison.
"""

import casadi as ca
import numpy as np
import pytest

import firmopt.robots as robots
from firmopt.robots import forward_kinematics

N_BATCH = 256


@pytest.fixture(scope="module", params=robots.available_hands())
def hand(request):
    return robots.load(request.param)


def _fk_with_jacobian(hand, wrt_palm: bool) -> ca.Function:
    f = hand.casadi_fk()
    T, q = ca.SX.sym("T", 4, 4), ca.SX.sym("q", hand.n_act)
    out = ca.vertcat(*[ca.vec(o) for o in f(T, q)])
    x = ca.vertcat(ca.vec(T), q) if wrt_palm else q
    return ca.Function("fk_jac", [T, q], [out, ca.jacobian(out, x)], {"cse": True})


def _batch(hand, F):
    rng = np.random.default_rng(0)
    T = ca.DM(np.tile(np.eye(4), (1, N_BATCH)))
    Q = ca.DM(hand.random_q(rng, N_BATCH).T)
    mapped = F.map(N_BATCH, "serial")
    return lambda: mapped(T, Q)


def test_pinocchio_forward_kinematics(benchmark, hand):
    data = hand.data()
    P = benchmark(forward_kinematics, hand, data, hand.q_open)
    assert P.tips.shape == (hand.n_tips, 3)


def test_casadi_fk_x256(benchmark, hand):
    out = benchmark(_batch(hand, hand.casadi_fk()))
    assert out[0].shape == (3, hand.n_tips * N_BATCH)


def test_casadi_fk_jacobian_q_x256(benchmark, hand):
    """All outputs and their Jacobian with respect to q_act."""
    out = benchmark(_batch(hand, _fk_with_jacobian(hand, wrt_palm=False)))
    assert out[1].shape[1] == hand.n_act * N_BATCH


def test_casadi_fk_jacobian_palm_q_x256(benchmark, hand):
    """All outputs and their Jacobian with respect to (T_palm, q_act)."""
    out = benchmark(_batch(hand, _fk_with_jacobian(hand, wrt_palm=True)))
    assert out[1].shape[1] == (16 + hand.n_act) * N_BATCH


def test_casadi_fk_jacobian_python_call(benchmark):
    hand = robots.load("allegro")
    F = _fk_with_jacobian(hand, wrt_palm=True)
    T, q = ca.DM(np.eye(4)), ca.DM(hand.q_open)
    out = benchmark(F, T, q)
    assert out[1].shape == (3 * hand.n_tips * 4 + 12 * len(hand.collision_shapes), 16 + hand.n_act)
