"""Certificate speed at 4 contacts x 8 edges (issue 2, section 9).

Medians: ``OMP_NUM_THREADS=1 python -m pytest tests/benchmarks/test_bench_certify.py --benchmark-enable``.
Targets: ``eps`` within 1.5x of a bare ``scipy.spatial.ConvexHull`` on the same wrenches; a full
certificate (eps_nom, eps_beta, l_star, l_star_beta, mu_star, beta_c: ``q_beta_method=None``)
<= 10 ms median on one core. The certificate with the exact Q_beta (the prior's tail quadrature on
the piecewise-smooth eps(mu) of :mod:`firmopt.eps_pieces`, a few hulls at the piece ends; target
<= 50 ms under both presets), and Q_beta alone. The grasp is the built-in
``cylinder_opposed`` (4 contacts, force-closed at mu = 0.7, certified under both presets).

Per back end: the simplex-distance QP (outside the hull, the certifier's first step), the
min-weight LP (``l_star``, ``mu_star``'s root finding), and the facet-free LP method of the signed
radius on a fixed budget of ray-shooting LPs against one qhull call: the numbers behind the
back-end pairing (:func:`firmopt.solvers.default_lp_solver`) and qhull's retry options
(:data:`firmopt.hull.QHULL_OPTIONS`).

L-infinity rows (``wrench_space="linf"``, target: ``eps`` <= 50 ms median at 4 x 8): the inner hull
on the same grasp (symmetric: many facets of the Minkowski sum touch its inscribed ball), on a
random 4 x 8 grasp, and in the full certificate.
"""

from __future__ import annotations

import pytest
from scipy.spatial import ConvexHull

from firmopt import certify
from firmopt import friction as F
from firmopt import metrics as M
from firmopt.examples import example
from firmopt.inscribed import signed_radius
from firmopt.programs import min_weight, simplex_distance
from firmopt.solvers import available_solvers, lp_solvers
from solver_cases import random_sphere_grasp

GRASP = example("cylinder_opposed")
BASIS = GRASP.contacts.basis(8)
W = BASIS.W(0.7)
#: sphere_ring_above at the adverse v_0.9: outside the hull (the QP decides, no hull is built)
W_OUTSIDE = example("sphere_ring_above").contacts.basis(8).W(0.12)


def test_bare_qhull(benchmark):
    benchmark.group = "eps 4x8"
    hull = benchmark(ConvexHull, W.T)
    assert -hull.equations[:, -1].max() == pytest.approx(M.eps(GRASP, 0.7), abs=1e-12)


def test_eps_from_contacts(benchmark):
    """The public call: basis, W(mu), rank check, hull, classification."""
    benchmark.group = "eps 4x8"
    assert benchmark(M.eps, GRASP, 0.7) > 0


def test_eps_from_basis(benchmark):
    benchmark.group = "eps 4x8"
    assert benchmark(M.eps, BASIS, 0.7) > 0


def test_signed_radius_of_W(benchmark):
    benchmark.group = "eps 4x8"
    assert benchmark(signed_radius, W).status == "interior"


def test_mu_star(benchmark):
    benchmark.group = "certificate 4x8"
    assert benchmark(M.mu_star, BASIS) == 0.0


@pytest.mark.parametrize("prior", ["nominal", "adverse"])
def test_full_certificate(benchmark, prior):
    """eps_nom, eps_beta, l_star, l_star_beta, mu_star, beta_c (no Q_beta)."""
    benchmark.group = "certificate 4x8"
    c = benchmark(certify, GRASP, F.PRESETS[prior], q_beta_method=None)
    assert c.certified and c.status == "ok"


@pytest.mark.parametrize("prior", ["nominal", "adverse"])
def test_sign_only_certificate(benchmark, prior):
    """certified, mu_star, beta_c on LPs alone (``radii=False``, pool screening; target <= 1 ms)."""
    benchmark.group = "certificate 4x8"
    c = benchmark(certify, GRASP, F.PRESETS[prior], radii=False)
    assert c.certified and c.mu_star == 0.0


@pytest.mark.parametrize("prior", ["nominal", "adverse"])
def test_sign_only_certificate_ring(benchmark, prior):
    """The same on a grasp with mu_star > 0 (sphere_ring_low, 3 contacts): the root search's LPs."""
    benchmark.group = "certificate 4x8"
    c = benchmark(certify, example("sphere_ring_low"), F.PRESETS[prior], radii=False)
    assert c.mu_star > 0.2


@pytest.mark.parametrize("prior", ["nominal", "adverse"])
def test_full_certificate_with_exact_q_beta(benchmark, prior):
    benchmark.group = "certificate 4x8 + exact Q_beta"
    c = benchmark.pedantic(certify, args=(GRASP, F.PRESETS[prior]), rounds=10, iterations=1)
    assert c.q_beta > 0


@pytest.mark.parametrize("prior", ["nominal", "adverse"])
def test_exact_q_beta(benchmark, prior):
    """Q_beta alone (its mu_star given, as certify() passes it): a few hulls at the piece ends of
    eps(mu) over the prior's tail (firmopt.eps_pieces; target <= 50 ms with the certificate)."""
    benchmark.group = "certificate 4x8 + exact Q_beta"
    q = benchmark.pedantic(M.q_beta, args=(BASIS, F.PRESETS[prior], 0.9), kwargs={"mu_star_value": 0.0},
                           rounds=10, iterations=1)
    assert q > 0


@pytest.mark.parametrize("grasp", ["cylinder_opposed", "random_4x8"])
def test_eps_linf(benchmark, grasp):
    """The L-infinity margin at 4 x 8 (Minkowski sum of the contacts' cones; target <= 50 ms)."""
    benchmark.group = "eps 4x8 L-infinity"
    cs = GRASP.contacts if grasp == "cylinder_opposed" else random_sphere_grasp(0)
    r = benchmark(M.eps_result, cs, 0.7, wrench_space="linf")
    assert r.status == "interior" and r.accurate


@pytest.mark.parametrize("prior", ["nominal", "adverse"])
def test_full_certificate_linf(benchmark, prior):
    benchmark.group = "certificate 4x8 L-infinity"
    c = benchmark(certify, GRASP, F.PRESETS[prior], q_beta_method=None, wrench_space="linf")
    assert c.certified and c.status == "ok" and c.eps_beta > 0


@pytest.mark.parametrize("solver", available_solvers)
def test_simplex_distance_qp(benchmark, solver):
    benchmark.group = "simplex-distance QP 3x8 (outside)"
    d = benchmark(simplex_distance, W_OUTSIDE, solver)
    assert d.lower > 0.0 and d.gap <= 1e-9


@pytest.mark.parametrize("solver", lp_solvers)
def test_min_weight_lp(benchmark, solver):
    benchmark.group = "min-weight LP 4x8"
    r = benchmark(min_weight, W, solver)
    assert r.status == "optimal" and r.value > 0.0


def test_signed_radius_lp_method_200_lps(benchmark):
    """The facet-free method on a budget of 200 ray-shooting LPs (it does not close the gap
    within it here), against ``test_signed_radius_of_W``'s single qhull call."""
    benchmark.group = "eps 4x8"
    r = benchmark.pedantic(signed_radius, args=(W,), kwargs=dict(method="lp", max_lps=200), rounds=3, iterations=1)
    assert r.status == "interior" and r.n_lps <= 202
