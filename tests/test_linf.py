"""The L-infinity wrench space (``wrench_space="linf"``): the Minkowski sum over contacts of
``conv{0, w_i1, ..., w_ik}``, against brute force and the theorems that hold for L1.

References independent of the code under test: a bare qhull of all ``(k+1)^n`` vertex sums
(:func:`solver_cases.ref_linf_radius`, ``n <= 3`` contacts), scipy's linprog for the budgeted
ray-shooting LP, the vertex sums' maximum for the support function, and the inclusions
``conv(W) <= conv(W + 0) <= P <= n conv(W + 0)`` (so ``eps_l1 <= eps_linf <= n eps_l1`` inside
force closure, and ``eps_linf = 0`` outside it).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import solver_cases as sc
from firmopt.solvers import available_solvers, lp_solvers
from hypothesis import given, settings
from hypothesis import strategies as st

from firmopt import certify
from firmopt import friction as F
from firmopt.prior_specs import parse_prior
from firmopt import metrics as M
from firmopt.certificate import Certificate
from firmopt.examples import example
from firmopt.inscribed import signed_radius
from firmopt.programs import ray_shoot, support, support_points, support_values


def small_grasp(seed: int, n: int = 3) -> object:
    return sc.random_sphere_grasp(seed, n=n)


#: name -> (contacts, mu, n_edges): constructed (symmetric: many facets at the radius) and random
#: grasps of <= 3 contacts, small enough for the brute-force hull of every vertex sum.
BRUTE = {
    "tripod_4_edges": (example("sphere_tripod").contacts, 0.5, 4),
    "tripod_8_edges": (example("sphere_tripod").contacts, 0.5, 8),
    "ring_5_edges": (sc.sphere_ring(0.3), 0.5, 5),
    "ring_at_critical_friction": (sc.sphere_ring(0.3), math.tan(0.3), 6),
    "ring_below_critical": (sc.sphere_ring(0.3), 0.2, 6),
    "plateau_inside": (sc.plateau_grasp(*sc.PLATEAU), 0.4, 4),
    "plateau_past_exit": (sc.plateau_grasp(*sc.PLATEAU), 0.6, 4),
    "random_3x4": (sc.random_sphere_grasp(2, n=3), 1.5, 4),
    **{f"random_{seed}_{k}_edges": (small_grasp(seed), mu, k)
       for seed, mu, k in [(0, 0.8, 3), (4, 1.0, 4), (8, 0.6, 5), (11, 1.2, 6), (25, 0.5, 4), (51, 0.9, 6),
                           (13, 0.5, 4)]},
    "random_2_contacts": (small_grasp(4, n=2), 0.9, 6),  # two contacts: rank <= 6, usually not closed
    # 4 and 5 contacts (625 and 1024 vertex sums): the inner hull grows over several rounds
    "cylinder_4_contacts": (example("cylinder_opposed").contacts, 0.7, 4),
    "random_4_contacts": (sc.random_sphere_grasp(3), 0.8, 4),
    "cube_5_contacts": (example("cube_five").contacts, 0.6, 3),
}


@pytest.fixture(scope="module")
def brute():
    return {name: sc.ref_linf_radius(cs.basis(k).W(mu), cs.n) for name, (cs, mu, k) in BRUTE.items()}


@pytest.mark.parametrize("name", list(BRUTE))
def test_radius_equals_the_brute_force_hull(name, brute):
    cs, mu, k = BRUTE[name]
    r = M.eps_result(cs, mu, k, wrench_space="linf")
    assert r.value == pytest.approx(brute[name], abs=1e-10, rel=1e-9)
    assert r.lower <= brute[name] + 1e-12 and r.upper >= brute[name] - 1e-12  # the interval holds the truth
    assert r.accurate and r.status == ("interior" if brute[name] > 1e-10 else "boundary")


def test_the_brute_force_cases_cover_both_classes(brute):
    values = np.array(list(brute.values()))
    assert np.sum(values > 1e-9) >= 8 and np.sum(values == 0.0) >= 3


@pytest.mark.parametrize("name", ["random_3x4", "plateau_inside", "ring_at_critical_friction"])
@pytest.mark.parametrize("lp", lp_solvers)
def test_lp_method_with_budgets_agrees_on_every_lp_back_end(name, lp, brute):
    """The facet-free branch and bound with per-contact budgets (the fallback and oracle) closes its
    gap on these within its LP budget, on every LP back end (the origin on the boundary of the
    L1 hull in two of them: exactly 0)."""
    cs, mu, k = BRUTE[name]
    r = M.eps_result(cs, mu, k, wrench_space="linf", method="lp", lp_solver=lp)
    assert r.lower - 1e-9 <= brute[name] <= r.upper + 1e-9
    assert r.accurate and r.value == pytest.approx(brute[name], abs=1e-9)


@pytest.mark.parametrize("qp", available_solvers)
@pytest.mark.parametrize("name", sc.CASE_NAMES)
def test_sign_matches_l1_on_the_shared_cases_for_every_back_end(name, qp):
    """Force closure is one set for both spaces: on the shared case matrix, the L-infinity margin is
    interior exactly where the L1 reference is, else exactly 0 (never negative), and never below
    the L1 radius nor above n times it."""
    cs, mu, k, *ts = sc.contacts_and_mu()[name]
    c = sc.cases()[name]
    r = M.eps_result(cs, mu, k, torque_scale=ts[0] if ts else 1.0, wrench_space="linf", qp_solver=qp)
    assert r.value >= 0.0
    if c.kind == "interior":
        assert r.status == "interior"
        assert c.eps - 1e-10 <= r.value <= cs.n * c.eps + 1e-10
    else:
        assert r.status == "boundary" and r.value == 0.0


# -- the generator structure: support function and budgeted ray shooting ---------------------------

@pytest.mark.parametrize("name", ["tripod_4_edges", "random_3x4", "random_8_5_edges"])
def test_support_function_is_the_vertex_sums_maximum(name):
    cs, mu, k = BRUTE[name]
    W = cs.basis(k).W(mu)
    pts = sc.minkowski_vertex_sums(W, cs.n)
    U = np.random.default_rng(3).normal(size=(40, 6))
    X, h = support_points(W, U, cs.n)
    np.testing.assert_allclose(h, np.max(U @ pts, axis=1), rtol=0, atol=1e-14)
    np.testing.assert_allclose(np.sum(U * X, axis=1), h, rtol=0, atol=1e-14)  # the points attain it
    np.testing.assert_allclose(support_values(W, U, cs.n), h, rtol=0, atol=1e-14)
    np.testing.assert_allclose(support_values(W, U), np.max(U @ W, axis=1), rtol=0, atol=1e-14)
    assert support(W, U[0], cs.n) == pytest.approx(h[0], rel=1e-14)
    assert support(W, U[0]) == pytest.approx(np.max(U[0] @ W), rel=1e-14)  # L1: the hull's


@pytest.mark.parametrize("solver", lp_solvers)
@pytest.mark.parametrize("name", ["tripod_8_edges", "random_3x4", "plateau_past_exit"])
def test_budgeted_ray_shoot(name, solver):
    cs, mu, k = BRUTE[name]
    W = cs.basis(k).W(mu)
    dirs = np.random.default_rng(1).normal(size=(5, 6))
    for d in np.vstack([np.eye(6)[:2], dirs / np.linalg.norm(dirs, axis=1, keepdims=True)]):
        r = ray_shoot(W, d, solver, blocks=cs.n)
        assert np.linalg.norm(r.normal) == pytest.approx(1.0, abs=1e-12)
        assert r.offset == pytest.approx(support(W, r.normal, cs.n), abs=1e-15)  # a valid supporting plane
        if r.found:
            assert r.t == pytest.approx(sc.ref_linf_ray(W, cs.n, d), abs=1e-8)
            assert r.t <= r.offset / max(r.normal @ d, 1e-300) + 1e-9


def test_generator_structure_is_checked():
    W = sc.cases()["random_3x4"].W
    with pytest.raises(ValueError, match="blocks must be None or a positive integer dividing the 12 columns"):
        ray_shoot(W, np.eye(6)[0], blocks=5)
    with pytest.raises(ValueError, match="n_contacts must be a positive integer dividing"):
        signed_radius(W, wrench_space="linf")
    with pytest.raises(ValueError, match="wrench_space must be one of 'l1', 'linf'"):
        signed_radius(W, wrench_space="l2")


# -- theorems of L1 that hold for L-infinity too ---------------------------------------------

GRASPS = [small_grasp(s) for s in (0, 4, 11, 59)] + [example("sphere_ring_low").contacts]


@settings(max_examples=12, deadline=None)
@given(g=st.integers(0, len(GRASPS) - 1), mu=st.floats(0.0, 2.0), k=st.sampled_from([4, 6]))
def test_inclusions_and_the_same_force_closure(g, mu, k):
    """conv(W) <= P <= n conv(W + 0): eps_l1 <= eps_linf <= n eps_l1 when closed, eps_linf = 0 when not."""
    cs = GRASPS[g]
    l1, linf = M.eps(cs, mu, k), M.eps(cs, mu, k, wrench_space="linf")
    if l1 > 1e-10:
        assert l1 - 1e-12 <= linf <= cs.n * l1 + 1e-12
    else:
        assert linf == 0.0


@settings(max_examples=10, deadline=None)
@given(g=st.integers(0, len(GRASPS) - 1), a=st.floats(0.0, 1.5), b=st.floats(0.0, 1.5))
def test_eps_is_non_decreasing_in_friction(g, a, b):
    """The cones nest (n_ij(mu) is a convex combination of n_ij(mu') and the normal), so the sums
    do: the premise of the exact Q_beta."""
    cs = GRASPS[g]
    lo, hi = sorted((a, b))
    assert M.eps(cs, lo, 4, wrench_space="linf") <= M.eps(cs, hi, 4, wrench_space="linf") + 1e-12


@pytest.mark.parametrize("g", range(len(GRASPS)))
def test_mu_star_and_beta_c_are_the_same_in_both_spaces(g):
    cs = GRASPS[g]
    B1, Bi = cs.basis(6), cs.basis(6, wrench_space="linf")
    ms = M.mu_star(B1)
    assert M.mu_star(Bi) == ms
    assert M.beta_c(Bi, "adverse") == M.beta_c(B1, "adverse")
    if math.isfinite(ms):  # the sign changes at mu_star in both spaces
        assert M.eps(Bi, ms * 1.01 + 1e-6) > 0.0 and M.eps(Bi, ms * 0.99) == 0.0


@settings(max_examples=12, deadline=None)
@given(g=st.integers(0, len(GRASPS) - 1), b1=st.floats(0.05, 0.95), b2=st.floats(0.05, 0.95),
       prior=st.sampled_from(["adverse", "nominal", "normal:0.6,0.2"]))
def test_eps_beta_is_non_increasing_in_beta(g, b1, b2, prior):
    cs = GRASPS[g]
    lo, hi = sorted((b1, b2))
    e = [M.eps_beta(cs, prior, b, 4, wrench_space="linf") for b in (lo, hi)]
    assert e[0] >= e[1] - 1e-12


@pytest.mark.parametrize("g, prior, beta", [(0, "nominal", 0.95), (1, "nominal", 0.5), (2, "normal:0.6,0.2", 0.5),
                                            (3, "adverse", 0.5), (3, "normal:0.6,0.2", 0.95), (4, "normal:0.6,0.2", 0.8)])
def test_certificate_holds_by_sampling(g, prior, beta):
    """eps_beta > 0 => P(eps(mu) > 0) >= beta (paper Cor. 1), the L-infinity margins evaluated at
    frictions drawn from the prior (binomial slack: 3 standard deviations); several of these
    certificates sit just below their beta_c, where the claim is tight."""
    cs = GRASPS[g]
    c = certify(cs, prior, beta, n_edges=4, wrench_space="linf", q_beta_method=None)
    assert c.eps_beta > 0.0 and c.certified
    mus = parse_prior(prior).sample(120, g)
    closed = np.mean([M.eps(cs, m, 4, wrench_space="linf") > 0.0 for m in mus])
    assert closed >= beta - 3.0 * math.sqrt(beta * (1.0 - beta) / mus.size)


@settings(max_examples=8, deadline=None)
@given(g=st.integers(0, len(GRASPS) - 1), mu=st.floats(0.1, 1.5))
def test_point_mass_prior_is_the_nominal_margin(g, mu):
    cs = GRASPS[g]
    c = certify(cs, F.PointMass(mu), 0.9, mu_nom=mu, n_edges=4, wrench_space="linf")
    e = M.eps(cs, mu, 4, wrench_space="linf")
    assert c.eps_beta == c.eps_nom == e
    assert c.q_beta == pytest.approx(e, abs=1e-12)


# -- the record ----------------------------------------------------------------------------------

def test_certificate_records_the_space_and_old_records_load_as_l1():
    g = example("sphere_ring_low")
    c = certify(g, "nominal", wrench_space="linf", q_beta_method=None)
    assert c.convention["wrench_space"] == "linf" == c.wrench_space
    assert Certificate.from_dict(c.to_dict()) == c
    assert "linf" in str(c)
    old = c.to_dict()
    del old["convention"]["wrench_space"]
    assert Certificate.from_dict(old).wrench_space == "l1"
    l1 = certify(g, "nominal", q_beta_method=None)
    assert l1.wrench_space == "l1" and (l1.mu_star, l1.beta_c, l1.certified) == (c.mu_star, c.beta_c, c.certified)
    assert l1.l_star == c.l_star  # FRoGGeR's metric is the L1 one in both


@pytest.mark.parametrize("call", [
    lambda: M.eps(example("sphere_tripod"), 0.5, wrench_space="l2"),
    lambda: M.eps_curve(example("sphere_tripod"), [0.5], wrench_space="Linf"),
    lambda: M.q_beta(example("sphere_tripod"), "adverse", wrench_space="inf"),
    lambda: M.mu_star(example("sphere_tripod"), wrench_space=2),
    lambda: certify(example("sphere_tripod"), "adverse", wrench_space="l_inf"),
])
def test_a_bad_wrench_space_lists_both(call):
    with pytest.raises(ValueError, match=r"wrench_space must be one of 'l1', 'linf'"):
        call()


def test_curve_and_q_beta_in_the_linf_space():
    """eps_curve is eps point by point; the exact Q_beta (quadrature over the tail) agrees with the
    paper's Monte Carlo estimator on L-infinity margins to its sampling error."""
    cs = GRASPS[4]
    mus = [0.1, 0.3, 0.7]
    np.testing.assert_array_equal(M.eps_curve(cs, mus, 4, wrench_space="linf"),
                                  [M.eps(cs, m, 4, wrench_space="linf") for m in mus])
    exact = M.q_beta(cs, "nominal", 0.8, n_edges=4, wrench_space="linf")
    n = 400
    mc = M.q_beta(cs, "nominal", 0.8, method="mc", n_edges=4, n_samples=n, rng=7, wrench_space="linf")
    tail = np.sort(F.NOMINAL.sample(n, 7))[: math.ceil(0.2 * n)]
    spread = np.std([M.eps(cs, m, 4, wrench_space="linf") for m in tail[::8]])
    assert exact > 0.0 and abs(exact - mc) <= 4.0 * spread / math.sqrt(tail.size) + 1e-9
    assert exact <= M.eps(cs, F.NOMINAL.var(0.8), 4, wrench_space="linf")  # the tail's mean margin is below its top
