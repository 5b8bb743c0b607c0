"""The piecewise eps(mu) behind the exact Q_beta (firmopt.eps_pieces) against a hull at every
quadrature node (the adaptive quadrature it replaces, an independent integration path) and against
the exact radius on a grid."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from solver_cases import random_sphere_grasp, sphere_ring

from firmopt import eps_pieces as EP
from firmopt import friction as F
from firmopt import metrics as M
from firmopt import prior_base
from firmopt.eps_planes import Node
from firmopt.examples import example

PRIORS = {
    "nominal": F.NOMINAL,
    "adverse": F.ADVERSE,
    "uniform": F.Uniform(0.1, 1.5),
    "empirical": F.Empirical([0.12, 0.2, 0.33, 0.41, 0.5, 0.64, 0.8]),
    "mixture": F.Mixture([(0.3, F.Normal(0.5, 0.1)), (0.7, F.Uniform(0.3, 0.9))]),
}


def hull_every_node(cs, prior, beta, points=()):
    """Q_beta with a signed radius (qhull) at every quadrature node, split at mu_star (and ``points``)."""
    B = M.basis_of(cs)
    ms = M.mu_star(B)
    return prior.tail_mean(lambda m: M.eps_result(B, m).value, beta, [*([ms] if np.isfinite(ms) else []), *points])


def accurate_reference(cs, prior, beta, monkeypatch):
    """The same with the quadrature's tolerances 1e-10 relative / 1e-14 absolute and the tail split
    on a uniform grid of 16: independent of the pieces, and accurate well below 1e-8 at the kinks."""
    monkeypatch.setattr(prior_base, "QUAD_EPSREL", 1e-10)
    monkeypatch.setattr(prior_base, "QUAD_EPSABS", 1e-14)
    grid = np.linspace(prior.tail_lower, prior.var(beta), 17)[1:-1]
    value = hull_every_node(cs, prior, beta, grid)
    monkeypatch.undo()
    return value


#: The adaptive quadrature with a hull at every node, split at mu_star only, is itself accurate only
#: to ~1e-5 at the kinks it is not told about (e.g. cylinder_opposed, U(0, 0.8), beta 0.5: 1e-7;
#: sphere_ring_low, nominal, beta 0.5: 2.5e-6, against :func:`accurate_reference`).
OLD_PATH_RTOL = 2e-5


@pytest.mark.parametrize("case", [("cylinder_opposed", "nominal", 0.9), ("cylinder_opposed", "uniform_0", 0.5),
                                  ("sphere_ring_low", "nominal", 0.5), ("cube_five", "mixture", 0.7)],
                         ids=lambda c: f"{c[0]}-{c[1]}-{c[2]}")
def test_q_beta_against_an_accurate_reference(case, monkeypatch):
    """To 1e-8 relative: symmetric grasp with two flips of its nearest facets in the nominal tail,
    a tail down to the critical friction 0 (the hull degenerates there), mu_star inside the tail."""
    name, prior, beta = case
    prior = {**PRIORS, "uniform_0": F.Uniform(0.0, 0.8)}[prior]
    cs = example(name)
    assert M.q_beta(cs, prior, beta) == pytest.approx(accurate_reference(cs, prior, beta, monkeypatch), rel=1e-8)


@pytest.mark.parametrize("prior", list(PRIORS))
@pytest.mark.parametrize("name", ["cylinder_opposed", "sphere_ring_low", "cube_five"])
def test_q_beta_matches_a_hull_at_every_node(name, prior):
    cs = example(name)
    for beta in (0.9, 0.5):
        assert M.q_beta(cs, PRIORS[prior], beta) == pytest.approx(hull_every_node(cs, PRIORS[prior], beta),
                                                                   rel=OLD_PATH_RTOL, abs=1e-12)


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), prior=st.sampled_from(["nominal", "adverse", "uniform"]))
def test_random_grasps(seed, prior):
    cs = random_sphere_grasp(seed)
    assert M.q_beta(cs, PRIORS[prior], 0.7) == pytest.approx(hull_every_node(cs, PRIORS[prior], 0.7),
                                                             rel=OLD_PATH_RTOL, abs=1e-12)


@pytest.mark.parametrize("lo, hi", [(0.1, 0.8), (0.3, 0.45)])
def test_pieces_equal_the_exact_radius_on_a_grid(lo, hi):
    """cylinder_opposed has kinks near mu 0.307 and 0.401 (flips of its nearest facets)."""
    B = M.basis_of(example("cylinder_opposed"))
    g = EP.PiecewiseEps(B, lo, hi, lambda m: M.eps(B, m), 1e-10)
    assert g.n_hulls <= 8
    for mu in np.linspace(lo, hi, 97):
        assert g(mu) == pytest.approx(M.eps(B, mu), rel=1e-9)
    assert g.n_exact == 0


def test_kinks_become_breakpoints():
    """Between the flips the slope of eps changes: the pieces end at them."""
    B = M.basis_of(example("cylinder_opposed"))
    g = EP.PiecewiseEps(B, 0.1, 0.572, lambda m: M.eps(B, m), 1e-10)
    inner = [p for p in g.breakpoints if 0.1 < p < 0.572]
    assert any(abs(p - 0.3066) < 1e-3 for p in inner) and any(abs(p - 0.4015) < 1e-3 for p in inner)
    for k in (0.3066429715, 0.4014600686):
        left = (M.eps(B, k) - M.eps(B, k - 1e-3)) / 1e-3
        right = (M.eps(B, k + 1e-3) - M.eps(B, k)) / 1e-3
        assert abs(right - left) > 1e-4  # a real kink


def test_fallback_path_is_exact():
    """Nodes that never give planes (forced): every piece is a hull at every evaluation."""
    cs = example("cylinder_opposed")
    B = M.basis_of(cs)
    planeless = lambda m: Node(m, np.nan, np.empty((0, 6), dtype=int))
    calls = []
    g = EP.PiecewiseEps(B, 0.1, 0.14, lambda m: calls.append(m) or M.eps(B, m), 1e-10, F.ADVERSE, node=planeless)
    assert all(p.kind == "exact" for p in g.pieces)
    ref = hull_every_node(cs, F.ADVERSE, 0.9)
    assert F.ADVERSE.tail_mean(g, 0.9, g.breakpoints) == pytest.approx(ref, rel=1e-9)
    assert len(calls) > 20


def test_ring_with_critical_friction_inside_the_tail():
    """sphere_ring_low: mu_star ~ 0.27 inside the uniform tail; below it the exterior path."""
    cs = sphere_ring(np.radians(15.0))
    prior = F.Uniform(0.1, 0.9)
    assert M.mu_star(cs) < prior.var(0.5)
    assert M.q_beta(cs, prior, 0.5) == pytest.approx(hull_every_node(cs, prior, 0.5), rel=1e-6)


@pytest.mark.parametrize("n_edges, normalization", [(8, "unit_edge"), (6, "unit_normal")])
def test_other_conventions(n_edges, normalization):
    """Unit-edge cones scale every plane by s(mu); another number of edges, another hull."""
    B = example("cylinder_opposed").contacts.basis(n_edges, normalization=normalization)
    ms = M.mu_star(B)
    for prior in (F.ADVERSE, F.Uniform(0.1, 1.5)):
        old = prior.tail_mean(lambda m: M.eps_result(B, m).value, 0.5, [ms])
        assert M.q_beta(B, prior, 0.5) == pytest.approx(old, rel=OLD_PATH_RTOL)


def test_l_infinity_and_lp_keep_a_radius_at_every_node(monkeypatch):
    """The pieces serve the L1 hull with qhull only: other spaces and methods never build them."""
    monkeypatch.setattr(EP.PiecewiseEps, "__init__", lambda *a, **k: pytest.fail("pieces built"))
    assert M.q_beta(example("cylinder_opposed"), F.PointMass(0.5), 0.9, wrench_space="linf") > 0
    assert M.q_beta(example("sphere_ring_above"), F.PointMass(0.3), 0.9, radius_method="lp") < 0
