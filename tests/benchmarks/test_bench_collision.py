"""Self-collision terms: exact Coal distances, numeric and as the experimental CasADi callback.

Medians: ``python -m pytest tests/benchmarks/test_bench_collision.py --benchmark-enable``. The
callback benchmarks cycle through 16 random configurations, so the one-entry memo never answers
from a previous round: every call runs the Coal queries. The cutoff rows measure how much of the
cost the bounding-sphere cutoff of ``SelfDistance`` saves at random configurations.
"""

import itertools

import casadi as ca
import numpy as np
import pytest

import firmopt.robots as robots
from firmopt.experimental import self_distance_function
from firmopt.geometry import to_fk_layout
from firmopt.robots import SelfDistance, forward_kinematics


@pytest.fixture(scope="module", params=robots.available_hands())
def hand(request):
    return robots.load(request.param)


@pytest.fixture(scope="module")
def allegro():
    return robots.load("allegro")


def _layouts(hand, n=16):
    rng = np.random.default_rng(0)
    out = []
    for q in hand.random_q(rng, n):
        P = forward_kinematics(hand, hand.data(), q)
        out.append(tuple(ca.DM(a) for a in to_fk_layout(P.shape_positions, P.shape_rotations)))
    return out


CUTOFFS = pytest.mark.parametrize("cutoff", [None, 0.02], ids=["exact", "cutoff-2cm"])


@CUTOFFS
def test_self_distance_query(benchmark, hand, cutoff):
    """Numeric: every self-collision pair with witness points (PairQuery), at q_open."""
    self_distance = SelfDistance(hand, cutoff=cutoff)
    P = forward_kinematics(hand, hand.data(), hand.q_open)
    query = benchmark(self_distance, P)
    assert query.distance.shape == (len(hand.self_collision_pairs),)


@CUTOFFS
def test_self_distance_callback_value(benchmark, allegro, cutoff):
    f = self_distance_function(SelfDistance(allegro, cutoff=cutoff))
    inputs = itertools.cycle(_layouts(allegro))
    d = benchmark(lambda: f(*next(inputs)))
    assert d.shape == (len(allegro.self_collision_pairs), 1)


@CUTOFFS
def test_self_distance_callback_value_jacobian(benchmark, allegro, cutoff):
    """Value and sparse Jacobian w.r.t. (shape_p, shape_R) in one Function (one Coal pass)."""
    callback = self_distance_function(SelfDistance(allegro, cutoff=cutoff))  # alive while f is used
    n = len(allegro.collision_shapes)
    p, R = ca.MX.sym("p", 3, n), ca.MX.sym("R", 3, 3 * n)
    d = callback(p, R)
    f = ca.Function("value_jacobian", [p, R], [d, ca.jacobian(d, ca.vertcat(ca.vec(p), ca.vec(R)))])
    inputs = itertools.cycle(_layouts(allegro))
    out = benchmark(lambda: f(*next(inputs)))
    assert out[1].nnz() == 24 * len(allegro.self_collision_pairs)


@CUTOFFS
def test_exact_chain_value_jacobian_q(benchmark, allegro, cutoff):
    """The Coal callback composed with the FK, value + dd/dq (what an exact phase inside Ipopt pays)."""
    callback = self_distance_function(SelfDistance(allegro, cutoff=cutoff))  # alive while f is used
    q = ca.MX.sym("q", allegro.n_act)
    _, _, shape_p, shape_R = robots.casadi_fk(allegro)(ca.DM(np.eye(4)), q)
    d = callback(shape_p, shape_R)
    f = ca.Function("exact_chain", [q], [d, ca.jacobian(d, q)])
    configurations = itertools.cycle(allegro.random_q(np.random.default_rng(1), 16))
    out = benchmark(lambda: f(next(configurations)))
    assert out[1].shape == (len(allegro.self_collision_pairs), allegro.n_act)
