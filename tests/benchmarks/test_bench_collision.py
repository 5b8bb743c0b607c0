"""Self-collision terms: exact Coal distances (numeric and the CasADi callback) and proxy spheres.

Medians: ``python -m pytest tests/benchmarks/test_bench_collision.py --benchmark-enable``. The
callback benchmarks cycle through 16 random configurations, so the one-entry memo never answers
from a previous round: every call runs the Coal queries.
"""

import itertools

import casadi as ca
import numpy as np
import pytest

import firmopt.robots as robots
from firmopt.robots import SelfDistance, forward_kinematics, proxy_spheres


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
        out.append((ca.DM(P.shape_positions.T), ca.DM(P.shape_rotations.transpose(1, 0, 2).reshape(3, -1))))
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
    f = SelfDistance(allegro, cutoff=cutoff).casadi_function()
    inputs = itertools.cycle(_layouts(allegro))
    d = benchmark(lambda: f(*next(inputs)))
    assert d.shape == (len(allegro.self_collision_pairs), 1)


@CUTOFFS
def test_self_distance_callback_value_jacobian(benchmark, allegro, cutoff):
    """Value and sparse Jacobian w.r.t. (shape_p, shape_R) in one Function (one Coal pass)."""
    self_distance = SelfDistance(allegro, cutoff=cutoff)
    n = len(allegro.collision_shapes)
    p, R = ca.MX.sym("p", 3, n), ca.MX.sym("R", 3, 3 * n)
    d = self_distance.casadi_function()(p, R)
    f = ca.Function("value_jacobian", [p, R], [d, ca.jacobian(d, ca.vertcat(ca.vec(p), ca.vec(R)))])
    inputs = itertools.cycle(_layouts(allegro))
    out = benchmark(lambda: f(*next(inputs)))
    assert out[1].nnz() == 24 * len(allegro.self_collision_pairs)


def _proxy_chain(hand, smoothing):
    """SX (q_act) -> (proxy distances, their Jacobian) through casadi_fk at the identity palm pose."""
    proxies = proxy_spheres(hand)
    q = ca.SX.sym("q", hand.n_act)
    _, _, shape_p, shape_R = hand.casadi_fk()(ca.DM(np.eye(4)), q)
    d = proxies.pair_distance_function(smoothing)(shape_p, shape_R)
    return ca.Function("proxy_chain", [q], [d, ca.jacobian(d, q)], {"cse": True})


@pytest.mark.parametrize("smoothing", [None, 1e-3], ids=["sphere-pairs", "softmin-1mm"])
def test_proxy_distances_value_jacobian_q(benchmark, allegro, smoothing):
    """Proxy spheres (tolerance None: 87 spheres, 3080 sphere pairs) with the FK, value + dd/dq."""
    f = _proxy_chain(allegro, smoothing)
    out = benchmark(f, ca.DM(allegro.q_open))
    assert out[1].shape[1] == allegro.n_act


@CUTOFFS
def test_exact_chain_value_jacobian_q(benchmark, allegro, cutoff):
    """The Coal callback composed with the FK, value + dd/dq (for comparison with the proxies)."""
    self_distance = SelfDistance(allegro, cutoff=cutoff)
    q = ca.MX.sym("q", allegro.n_act)
    _, _, shape_p, shape_R = allegro.casadi_fk()(ca.DM(np.eye(4)), q)
    d = self_distance.casadi_function()(shape_p, shape_R)
    f = ca.Function("exact_chain", [q], [d, ca.jacobian(d, q)])
    configurations = itertools.cycle(allegro.random_q(np.random.default_rng(1), 16))
    out = benchmark(lambda: f(next(configurations)))
    assert out[1].shape == (len(allegro.self_collision_pairs), allegro.n_act)
