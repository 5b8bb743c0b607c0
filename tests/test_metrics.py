"""Metrics against independent implementations and the paper's theorems as properties.

References: bare qhull + Wolfe's min-norm point (``tests/solver_cases.py``), hand geometry with
known critical friction (the analytic ring: ``mu_star = tan(elevation)``), closed-form v_beta
and beta_c of the priors, trapezoid quadrature and sampling for Q_beta, sampling for the
probabilistic certificate (paper Cor. 1), the support-function bound (paper Prop. ordering).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example as hypothesis_example
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import optimize, stats
from scipy.spatial import ConvexHull

import solver_cases as sc
from firmopt import friction as F
from firmopt import metrics as M
from firmopt.examples import example
from firmopt.solvers import SolverNotFound
from firmopt.wrench import ContactSet

TOL = 1e-10


def ring_with_mu_star(mu_star: float, n: int = 3) -> ContactSet:
    """The analytic ring whose critical friction is exactly ``mu_star``."""
    return sc.sphere_ring(math.atan(mu_star), n=n)


def random_grasps():
    return [sc.random_sphere_grasp(seed, n=n) for seed, n in ((10, 3), (11, 4), (12, 4), (13, 5), (14, 3), (15, 4))]


# -- eps against independent implementations ---------------------------------------------------

@pytest.mark.parametrize("k", range(6))
@pytest.mark.parametrize("mu", [0.2, 0.5, 1.0])
def test_eps_against_bare_qhull_and_wolfe(k, mu):
    cs = random_grasps()[k]
    W = cs.basis(8).W(mu)
    assert M.eps(cs, mu) == pytest.approx(sc.ref_signed_radius(W), abs=1e-9)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 100_000), n=st.integers(3, 5), mu=st.floats(0.05, 1.5), n_edges=st.sampled_from([4, 6, 8]))
def test_interior_radius_from_unmerged_facets_equals_the_merged_hull(seed, n, mu, n_edges):
    """The certifier's first qhull call skips pre-merging and checks its facets; its radius must be
    scipy's default (merged) hull's to round-off, on random grasps inside and outside closure."""
    cs = sc.random_sphere_grasp(seed, n=n)
    W = cs.basis(n_edges).W(mu)
    assert M.eps(cs, mu, n_edges=n_edges) == pytest.approx(sc.ref_signed_radius(W), abs=1e-11)


def test_random_grasps_cover_both_signs():
    signs = {sc.sign(sc.ref_signed_radius(cs.basis(8).W(mu))) for cs in random_grasps() for mu in (0.2, 0.5, 1.0)}
    assert signs == {-1, 1}


@pytest.mark.parametrize("name", ["sphere_tripod", "sphere_ring_low", "cylinder_opposed", "cube_five"])
def test_inscribed_ball_fits_and_is_tight(name):
    """An independent check of the interior radius: the ball of radius eps fits (every point
    eps * d is in the hull, by linprog) and the facet that defines it is touched."""
    cs = example(name).contacts
    W = cs.basis(8).W(0.7)
    r = M.eps(cs, 0.7)
    assert r > 0
    eq = ConvexHull(W.T).equations
    normal = eq[np.argmax(eq[:, -1]), :6]
    rng = np.random.default_rng(1)
    for d in np.vstack([normal, rng.normal(size=(5, 6))]):
        d = d / np.linalg.norm(d)
        assert sc.ref_ray(W, d) >= r - 1e-10
    assert sc.ref_ray(W, normal) == pytest.approx(r, abs=1e-10)


def test_eps_methods_agree_on_a_small_grasp():
    cs = sc.random_sphere_grasp(2, n=3)
    q = M.eps_result(cs, 1.5, n_edges=4)
    lp = M.eps_result(cs, 1.5, n_edges=4, method="lp")
    assert q.method == "qhull" and lp.method == "lp" and lp.accurate
    assert lp.value == pytest.approx(q.value, abs=1e-9)


def test_eps_result_records_provenance():
    r = M.eps_result(example("cube_five"), 0.7, qp_solver="clarabel")
    assert (r.method, r.qp_solver, r.status, r.rank) == ("qhull", "clarabel", "interior", 6)
    assert r.lower <= r.value <= r.upper


# -- hand-built degenerate cases ---------------------------------------------------------------

@pytest.mark.parametrize("mu", [0.0, 0.3, 0.7, 2.0])
def test_two_antipodal_contacts(mu):
    """A pinch has no resistance to rotation about its axis: eps = 0 (not positive) at every
    friction, l_star > 0 (origin in the relative interior) but not force-closed."""
    g = example("box_pinch")
    r = M.eps_result(g, mu)
    assert r.value == 0.0 and r.status == "boundary" and r.rank <= 5
    assert M.l_star(g, mu) == pytest.approx(1 / 16, abs=1e-9)
    assert not M.force_closed(g, mu)
    assert M.mu_star(g) == math.inf


def test_single_contact():
    cs = sc.single_contact()
    for mu in (0.0, 0.5, 3.0):
        assert M.eps(cs, mu) < -0.5
        assert M.l_star(cs, mu) == -math.inf
    # at mu = 0 every generator is the normal wrench: eps = -|[n; p x n]|
    assert M.eps(cs, 0.0) == pytest.approx(-1.0, abs=1e-12)
    assert M.mu_star(cs) == math.inf
    assert M.beta_c(cs, F.ADVERSE) == 0.0


@pytest.mark.parametrize("mu", [0.3, 1.0, 5.0])
def test_all_contacts_on_one_side(mu):
    cs = sc.box_top_face()
    assert M.eps(cs, mu) < -0.5
    assert M.l_star(cs, mu) < 0
    assert not M.force_closed(cs, mu)
    assert M.mu_star(cs) == math.inf


def test_two_contacts_at_right_angles_are_outside():
    cs = ContactSet([[0.03, 0, 0], [0, 0.03, 0]], [[-1.0, 0, 0], [0, -1.0, 0]])
    r = M.eps_result(cs, 0.5)
    assert r.rank == 5 and r.value < -0.1
    assert r.value == pytest.approx(sc.ref_signed_radius(cs.basis(8).W(0.5)), abs=1e-9)


def test_rank_deficient_at_zero_friction():
    """At mu = 0 the tripod's wrenches are its three balanced normal wrenches (rank 2): the origin
    is in the relative interior of a flat hull, so eps = 0 and l_star = 1/m."""
    g = example("sphere_tripod")
    r = M.eps_result(g, 0.0)
    assert r.rank < 6 and r.value == 0.0 and r.status == "boundary"
    assert M.l_star(g, 0.0) == pytest.approx(1 / 24, abs=1e-12)
    assert not M.force_closed(g, 0.0)


@pytest.mark.parametrize("name", ["cylinder_opposed", "sphere_ring_low", "sphere_ring_above"])
def test_duplicated_contacts_give_the_same_answer(name):
    cs = example(name).contacts
    dup = sc.duplicated(cs)
    for mu in (0.2, 0.7):
        assert M.eps(dup, mu) == pytest.approx(M.eps(cs, mu), abs=1e-12)
        # splitting each weight over the two copies: the min-weight halves exactly
        assert M.l_star(dup, mu) == pytest.approx(M.l_star(cs, mu) / 2, abs=1e-9)
    assert M.mu_star(dup) == pytest.approx(M.mu_star(cs), abs=1e-9)
    assert M.beta_c(dup, F.NOMINAL) == pytest.approx(M.beta_c(cs, F.NOMINAL), abs=1e-8)


def test_normalization_and_torque_scale():
    """Unit edges scale the polytope by 1/sqrt(1+mu^2) (so eps too); a torque scale is a linear
    map, which changes eps but not force closure (mu_star)."""
    cs = example("cube_five").contacts
    mu = 0.7
    assert M.eps(cs, mu, normalization="unit_edge") == pytest.approx(M.eps(cs, mu) / math.sqrt(1 + mu * mu), rel=1e-12)
    ring = ring_with_mu_star(0.3)
    for ts in (0.1, 10.0):
        assert M.mu_star(ring, torque_scale=ts) == pytest.approx(0.3, abs=1e-9)
        assert M.eps(ring, 0.35, torque_scale=ts) > 0 > M.eps(ring, 0.25, torque_scale=ts)


# -- eps in mu ---------------------------------------------------------------------------------

@pytest.mark.parametrize("k", range(4))
def test_eps_non_decreasing_in_mu(k):
    cs = random_grasps()[k]
    mus = np.linspace(0.0, 1.5, 31)
    curve = M.eps_curve(cs, mus)
    assert curve.shape == mus.shape
    assert np.all(np.diff(curve) >= -1e-12)
    np.testing.assert_allclose(curve[[3, 17]], [M.eps(cs, mus[3]), M.eps(cs, mus[17])], atol=0)


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(2, 5), mu1=st.floats(0.0, 1.5), mu2=st.floats(0.0, 1.5))
@hypothesis_example(seed=62, n=2, mu1=1e-5, mu2=1e-5)  # found by hypothesis: the min-weight LP fails (nan)
def test_random_grasp_properties(seed, n, mu1, mu2):
    """eps non-decreasing in mu; eps > tol exactly when force-closed (LP test); l_star < 0 when
    eps < 0; eps never exceeds any support value h(d) (paper Prop. ordering, pointwise)."""
    cs = sc.random_sphere_grasp(seed, n=n)
    lo, hi = sorted((mu1, mu2))
    e_lo, e_hi = M.eps(cs, lo), M.eps(cs, hi)
    assert e_lo <= e_hi + 1e-12
    assert (e_hi > TOL) == M.force_closed(cs, hi)
    W = cs.basis(8).W(hi)
    if e_hi < -1e-8:
        sv = np.linalg.svd(W, compute_uv=False)
        # the LP may fail (nan) only where W is numerically rank-deficient: its value is then set by
        # round-off (two contacts at mu ~ 1e-5: sigma_6 / sigma_1 ~ 1e-18, weights ~ 1e6)
        l = M.l_star(cs, hi)
        assert l < 0 or (math.isnan(l) and sv[-1] < 1e-12 * sv[0]), (l, sv)
    d = np.random.default_rng(seed).normal(size=(20, 6))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    assert e_hi <= np.min(np.max(d @ W, axis=1)) + 1e-12


def test_force_closed_agrees_with_eps_at_tiny_friction():
    g = example("cylinder_opposed")  # mu_star = 0: closed for every mu > 0
    assert M.eps(g, 3e-7) > TOL
    assert M.force_closed(g, 3e-7)


def test_force_closed_at_tiny_friction_with_highs():
    g = example("cylinder_opposed")
    assert M.force_closed(g, 3e-7, lp_solver="highs")
    assert M.l_star(g, 3e-7, lp_solver="highs") == pytest.approx(
        sc.ref_min_weight(g.contacts.basis(8).W(3e-7)), rel=1e-6)


# -- l_star ------------------------------------------------------------------------------------

@pytest.mark.parametrize("mu", [0.0, 0.1, 0.5, 2.0])
def test_l_star_saturates_when_normals_balance(mu):
    """sum_i [n_i; p_i x n_i] = 0 for the tripod: l_star = 1/m independently of mu (FRoGGeR's closed form)."""
    cs = example("sphere_tripod").contacts
    assert np.allclose(cs.basis(8).W_n.sum(axis=1), 0.0, atol=1e-13)
    assert M.l_star(cs, mu) == pytest.approx(1 / 24, abs=1e-12)
    assert M.l_star(cs, mu, n_edges=4) == pytest.approx(1 / 12, abs=1e-12)


@pytest.mark.parametrize("name", ["cylinder_opposed", "cube_five", "sphere_ring_above"])
def test_l_star_against_linprog(name):
    cs = example(name).contacts
    for mu in (0.3, 0.7):
        assert M.l_star(cs, mu) == pytest.approx(sc.ref_min_weight(cs.basis(8).W(mu)), abs=1e-9)
    assert M.l_star_beta(cs, F.ADVERSE, 0.9) == pytest.approx(M.l_star(cs, F.ADVERSE.cvar(0.9)), abs=0)


# -- mu_star -----------------------------------------------------------------------------------

@pytest.mark.parametrize("target", [0.05, 0.2, 0.3639, 0.6, 1.2, 3.0])
@pytest.mark.parametrize("n_edges", [4, 8, 16])
def test_mu_star_analytic_ring(target, n_edges):
    """Contacts on a circle of latitude e with the first tangent on the meridian: mu_star = tan e
    exactly (the steepest edge is in every cone, whatever n_edges)."""
    assert M.mu_star(ring_with_mu_star(target), n_edges=n_edges) == pytest.approx(target, abs=1e-9)


@pytest.mark.parametrize("cs", [ring_with_mu_star(0.25), ring_with_mu_star(0.7, n=4)]
                         + [example(n).contacts for n in ("sphere_ring_above", "sphere_ring_low")]
                         + random_grasps()[:4], ids=lambda c: f"{c.n}c")
def test_mu_star_brackets_the_sign_change(cs):
    ms = M.mu_star(cs)
    if ms == 0.0:
        assert M.eps(cs, 1e-6) > 0
        return
    if ms == math.inf:
        assert M.eps(cs, 100.0) <= TOL
        return
    d = max(1e-6, 1e-6 * ms)
    # the certified sign classes (the value just below is a distance of ~1e-8, certified only to
    # ~1e-8 by the QP's separating hyperplane: the sign is what the bracket is about)
    below, above = M.eps_result(cs, ms - d), M.eps_result(cs, ms + d)
    assert below.status in ("exterior", "boundary") and below.upper <= TOL, below
    assert above.status == "interior" and above.value > 0.0, above
    assert not M.force_closed(cs, ms - d) and M.force_closed(cs, ms + d)


@pytest.mark.parametrize("lp_solver", ["daqp", "highs"])
@pytest.mark.parametrize("name", list(sc.CRITICAL_FRICTION))
def test_mu_star_exact_on_boundary_plateaus(name, lp_solver):
    """mu_star = inf{mu : eps(mu) > 0}: the plateau's right end (by hand, ``sc.plateau_grasp``),
    not its left end where the distance to the hull first reaches 0."""
    make, exact = sc.CRITICAL_FRICTION[name]
    assert M.mu_star(make(), lp_solver=lp_solver) == pytest.approx(exact, abs=1e-9)


@pytest.mark.parametrize("qp_solver", ["proxsuite", "daqp", "clarabel", "highs", "osqp", "quadprog"])
def test_eps_exactly_zero_across_a_plateau(qp_solver):
    """On the plateau [0.3, 0.5] eps is 0 to round-off (status boundary) on every back end,
    including the entry (where the QP alone leaves ~1e-6) and the exit; it has a sign outside."""
    cs = sc.plateau_grasp(0.3, 0.5)
    for mu in (0.3, 0.3 + 1e-9, 0.3 + 1e-6, 0.4, 0.5 - 1e-6, 0.5 - 1e-9, 0.5):
        r = M.eps_result(cs, mu, qp_solver=qp_solver)
        assert r.status == "boundary" and r.value == 0.0, (mu, r)
        assert -1e-11 <= r.lower <= r.upper <= 1e-11
    assert M.eps_result(cs, 0.29, qp_solver=qp_solver).status == "exterior"
    assert M.eps_result(cs, 0.501, qp_solver=qp_solver).status == "interior"


def test_mu_star_ends():
    assert M.mu_star(example("sphere_tripod")) == 0.0  # balanced normals: closed for every mu > 0
    assert M.eps(example("sphere_tripod"), 1e-4) > 0
    assert M.mu_star(example("box_pinch")) == math.inf


def test_mu_star_with_a_bracket():
    ring = ring_with_mu_star(0.4)
    assert M.mu_star(ring, bracket=(0.1, 0.9)) == pytest.approx(0.4, abs=1e-9)
    assert M.mu_star(ring, bracket=(0.5, 0.9)) == pytest.approx(0.4, abs=1e-9)  # a wrong bracket is ignored


@pytest.mark.parametrize("lp_solver", ["daqp", "highs", "proxsuite", "clarabel"])
def test_mu_star_on_other_lp_back_ends(lp_solver):
    assert M.mu_star(ring_with_mu_star(0.3), lp_solver=lp_solver) == pytest.approx(0.3, abs=1e-8)


# -- beta_c ------------------------------------------------------------------------------------

def adverse_beta_c(ms: float) -> float:
    """Solve v_beta = ms for 0.5 U(0.7, 1) + 0.5 U(0.1, 0.3) in closed form.

    alpha = 1 - beta <= 0.5: v = 0.1 + 0.2 alpha. alpha > 0.5 (x = alpha - 0.5): v alpha =
    0.1 + x (0.7 + 0.3 x), i.e. 0.3 x^2 + (0.7 - ms) x + 0.1 - 0.5 ms = 0.
    """
    if ms < 0.1:
        return 1.0
    if ms >= 0.525:
        return 0.0
    if ms <= 0.2:
        return 1.0 - (ms - 0.1) / 0.2
    a, b, c = 0.3, 0.7 - ms, 0.1 - 0.5 * ms
    x = (-b + math.sqrt(b * b - 4 * a * c)) / (2 * a)
    return 1.0 - (0.5 + x)


@pytest.mark.parametrize("ms", [0.05, 0.12, 0.15, 0.2, 0.3, 0.45, 0.52, 0.6])
def test_beta_c_adverse_closed_form(ms):
    ring = ring_with_mu_star(ms)
    bc = M.beta_c(ring, F.ADVERSE)
    assert bc == pytest.approx(adverse_beta_c(ms), abs=1e-8)
    if 0.0 < bc < 1.0:
        assert F.ADVERSE.cvar(bc) == pytest.approx(ms, abs=1e-8)
        assert M.eps_beta(ring, F.ADVERSE, bc - 1e-4) > 0 >= M.eps_beta(ring, F.ADVERSE, bc + 1e-4)


@pytest.mark.parametrize("ms", [0.3, 0.5, 0.62, 0.69])
def test_beta_c_nominal(ms):
    """Solve the textbook normal CVaR m - s phi(Phi^-1(alpha)) / alpha = ms (truncation at 7 std
    is negligible)."""
    f = lambda b: 0.7 - 0.1 * stats.norm.pdf(stats.norm.ppf(1 - b)) / (1 - b) - ms  # noqa: E731
    ref = optimize.brentq(f, 1e-12, 1 - 1e-12, xtol=1e-14)
    assert M.beta_c(ring_with_mu_star(ms), F.NOMINAL) == pytest.approx(ref, abs=1e-7)


def test_beta_c_ends():
    assert M.beta_c(example("sphere_tripod"), F.ADVERSE) == 1.0  # mu_star = 0 < ess inf 0.1
    assert M.beta_c(example("box_pinch"), F.NOMINAL) == 0.0  # never closed
    assert M.beta_c(ring_with_mu_star(0.8), F.NOMINAL) == 0.0  # mu_star above the mean
    assert M.beta_c(None, F.ADVERSE, mu_star_value=0.15) == pytest.approx(0.75, abs=1e-9)


# -- eps_beta and the probabilistic certificate ------------------------------------------------

def test_eps_beta_is_eps_at_v_beta():
    cs = example("cylinder_opposed")
    for prior in (F.NOMINAL, F.ADVERSE, F.Uniform(0.2, 0.6)):
        for beta in (0.5, 0.9):
            assert M.eps_beta(cs, prior, beta) == M.eps(cs, prior.cvar(beta))


@pytest.mark.parametrize("v", [0.0, 0.15, 0.5, 1.0])
def test_point_mass_prior_gives_the_nominal_margins(v):
    cs = example("sphere_ring_low")
    for beta in (0.1, 0.5, 0.9, 0.99):
        assert M.eps_beta(cs, F.PointMass(v), beta) == M.eps(cs, v)
        assert M.q_beta(cs, F.PointMass(v), beta) == pytest.approx(M.eps(cs, v), abs=1e-15)


@pytest.mark.parametrize("prior", [F.ADVERSE, F.Uniform(0.1, 0.5), F.Empirical([0.15, 0.2, 0.3, 0.45, 0.6])],
                         ids=["adverse", "uniform", "empirical"])
@pytest.mark.parametrize("name", ["sphere_ring_low", "cylinder_opposed"])
def test_risk_margins_non_increasing_in_beta(prior, name):
    cs = example(name)
    e = [M.eps_beta(cs, prior, b) for b in (0.05, 0.3, 0.5, 0.7, 0.85, 0.95, 0.99)]
    q = [M.q_beta(cs, prior, b) for b in (0.3, 0.7, 0.9, 0.99)]
    assert np.all(np.diff(e) <= 1e-12) and np.all(np.diff(q) <= 1e-9)
    assert e[-1] < e[0] and q[-1] < q[0]  # and they do move


@pytest.mark.parametrize("prior, beta, mu_stars", [
    (F.Uniform(0.2, 0.6), 0.8, [0.1, 0.235, 0.245, 0.35]),  # v_beta = 0.24
    (F.ADVERSE, 0.9, [0.105, 0.119, 0.121, 0.2]),  # v_beta = 0.12
    (F.NOMINAL, 0.9, [0.5, 0.52, 0.53]),  # v_beta = 0.5245
], ids=["uniform", "adverse", "nominal"])
def test_certificate_implies_closure_with_probability_beta(prior, beta, mu_stars):
    """Paper Cor. 1: eps_beta > 0 implies P[eps(mu) > 0] >= beta, checked by sampling mu from the
    prior and exactly by 1 - F(mu_star) >= beta, on rings whose mu_star straddles v_beta."""
    n = 160
    certified = []
    for ms in mu_stars:
        ring = ring_with_mu_star(ms)
        if M.eps_beta(ring, prior, beta) <= TOL:
            certified.append(False)
            continue
        certified.append(True)
        assert 1.0 - prior.cdf(M.mu_star(ring)) >= beta
        mus = prior.sample(n, np.random.default_rng(int(ms * 1e4)))
        closed = np.mean([M.eps(ring, m) > 0 for m in mus])
        assert closed >= beta - 3 * math.sqrt(beta * (1 - beta) / n)
    # the certificate is not vacuous here and flips where mu_star crosses v_beta
    v = prior.cvar(beta)
    assert certified == [ms < v for ms in mu_stars]


# -- Q_beta ------------------------------------------------------------------------------------

@pytest.mark.parametrize("beta", [0.5, 0.8, 0.9])
def test_q_beta_exact_against_trapezoid(beta):
    """Uniform prior: Q_beta = (1/(q - low)) int_low^q eps(mu) dmu; trapezoid on eps_curve with
    the grid split at mu_star (the kink)."""
    cs = ring_with_mu_star(0.2126)
    prior = F.Uniform(0.1, 0.5)
    q = prior.var(beta)
    ms = M.mu_star(cs)
    pieces = [np.linspace(0.1, ms, 120), np.linspace(ms, q, 120)] if ms < q else [np.linspace(0.1, q, 200)]
    integral = sum(np.trapezoid(M.eps_curve(cs, g), g) for g in pieces)
    assert M.q_beta(cs, prior, beta) == pytest.approx(integral / (q - 0.1), abs=2e-6)


def test_q_beta_exact_for_an_empirical_prior():
    """With atoms the CVaR is a weighted sum over the lowest samples (fractional last weight)."""
    cs = example("sphere_ring_low")
    samples = [0.15, 0.2, 0.3, 0.45, 0.6]
    e = [M.eps(cs, s) for s in samples]
    # beta = 0.5: alpha n = 2.5 samples -> (e0 + e1 + 0.5 e2) / 2.5
    assert M.q_beta(cs, F.Empirical(samples), 0.5) == pytest.approx((e[0] + e[1] + 0.5 * e[2]) / 2.5, abs=1e-12)
    assert M.q_beta(cs, F.Empirical(samples), 0.9) == pytest.approx(e[0], abs=1e-12)


def test_q_beta_mc_is_the_papers_estimator():
    """Sort eps over the same samples and average the worst ceil((1-beta) n)."""
    cs = example("sphere_ring_low")
    n, beta = 301, 0.8
    mus = F.ADVERSE.sample(n, np.random.default_rng(4))
    e = np.sort(M.eps_curve(cs, mus))
    ref = e[: int(math.ceil((1 - beta) * n))].mean()
    assert M.q_beta(cs, F.ADVERSE, beta, method="mc", n_samples=n, rng=np.random.default_rng(4)) == pytest.approx(
        ref, abs=1e-14)


@pytest.mark.parametrize("prior, beta", [(F.Uniform(0.1, 0.5), 0.8), (F.ADVERSE, 0.9), (F.NOMINAL, 0.9)],
                         ids=["uniform", "adverse", "nominal"])
def test_q_beta_exact_against_monte_carlo(prior, beta):
    cs = ring_with_mu_star(0.2126) if prior is not F.NOMINAL else ring_with_mu_star(0.5)
    exact = M.q_beta(cs, prior, beta)
    mc = M.q_beta(cs, prior, beta, method="mc", n_samples=4000, rng=np.random.default_rng(0))
    assert mc == pytest.approx(exact, abs=2.5e-3)


def _tail_support(W_n, W_t, prior, beta, d):
    """h_beta(d) = CVaR of the support function max_k d'(w_n + mu w_t)_k (non-decreasing in mu)."""
    a, b = d @ W_n, d @ W_t
    return prior.tail_mean(lambda m: float(np.max(a + m * b)), beta)


@pytest.mark.parametrize("prior, beta", [(F.Uniform(0.1, 0.5), 0.8), (F.ADVERSE, 0.9), (F.ADVERSE, 0.5),
                                         (F.Empirical([0.15, 0.2, 0.3, 0.45, 0.6]), 0.5)],
                         ids=["uniform", "adverse_0.9", "adverse_0.5", "empirical"])
@pytest.mark.parametrize("name", ["sphere_ring_low", "cylinder_opposed"])
def test_q_beta_and_eps_beta_below_the_risk_support(prior, beta, name):
    """Paper Prop. ordering: Q_beta <= min_d h_beta(d) and eps_beta <= min_d h_beta(d), over random
    directions and the directions that make the bound tight (the facet normal of the inscribed
    ball, or the nearest-point direction outside, at frictions across the tail)."""
    cs = example(name).contacts
    B = cs.basis(8)
    rng = np.random.default_rng(2)
    dirs = list(rng.normal(size=(30, 6)))
    for u in (0.05, 0.5, 0.95):
        W = B.W(prior.ppf(u * (1 - beta)))
        if sc.ref_signed_radius(W) > 0:
            eq = ConvexHull(W.T).equations
            dirs.append(eq[np.argmax(eq[:, -1]), :6])
        else:
            _, a = sc.min_norm_point(W)
            dirs.append(-(W @ a))
    h = min(_tail_support(B.W_n, B.W_t, prior, beta, d / np.linalg.norm(d)) for d in dirs)
    assert M.q_beta(cs, prior, beta) <= h + 1e-9
    assert M.eps_beta(cs, prior, beta) <= h + 1e-9


def test_q_beta_positive_certifies_too():
    """Thm. 3: Q_beta > 0 implies P[eps > 0] >= beta (here exactly through mu_star)."""
    prior, beta = F.Uniform(0.2, 0.6), 0.5
    positive = []
    for ms in (0.1, 0.3, 0.45):
        ring = ring_with_mu_star(ms)
        positive.append(M.q_beta(ring, prior, beta) > TOL)
        if positive[-1]:
            assert 1.0 - prior.cdf(ms) >= beta
    assert positive[0] and not positive[-1]


# -- bad input ---------------------------------------------------------------------------------

@pytest.mark.parametrize("call, match", [
    (lambda: M.eps(example("cube_five"), -0.1), "mu"),
    (lambda: M.eps(example("cube_five"), float("nan")), "mu"),
    (lambda: M.eps(example("cube_five"), 0.5, method="facets"), "method"),
    (lambda: M.eps(example("cube_five"), 0.5, n_edges=2), "n_edges"),
    (lambda: M.eps("not contacts", 0.5), "contacts"),
    (lambda: M.l_star(example("cube_five"), float("inf")), "mu"),
    (lambda: M.eps_beta(example("cube_five"), F.ADVERSE, 1.0), "beta"),
    (lambda: M.eps_beta(example("cube_five"), F.ADVERSE, float("nan")), "beta"),
    (lambda: M.q_beta(example("cube_five"), F.ADVERSE, 0.0), "beta"),
    (lambda: M.q_beta(example("cube_five"), F.ADVERSE, 0.9, method="quad"), "method"),
    (lambda: M.q_beta(example("cube_five"), F.ADVERSE, 0.9, method="mc", n_samples=0), "n_samples"),
    (lambda: M.l_star_beta(example("cube_five"), F.ADVERSE, -0.1), "beta"),
    (lambda: M.eps_result(example("cube_five"), 0.5, expect_interior="yes"), "expect_interior"),
])
def test_bad_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_unknown_back_end():
    with pytest.raises(SolverNotFound, match="installed back ends"):
        M.eps(example("cube_five"), 0.5, qp_solver="cplex")
    with pytest.raises(SolverNotFound, match="installed back ends"):
        M.mu_star(example("cube_five"), lp_solver="cplex")


# -- scalar entry points say when a value is not certified --------------------------------------

def _near_boundary():
    """Frictions just below mu_star of the random grasps: exterior by 1e-7-ish, where the distance
    QP's separating hyperplane often certifies much less than the value (a wide interval)."""
    out = []
    for cs in random_grasps():
        ms = M.mu_star(cs)
        if 0.0 < ms < 100.0:
            out += [(cs, ms * (1 - 1e-6)), (cs, ms * (1 - 1e-4))]
    return out


def test_eps_warns_exactly_when_the_value_is_not_certified(monkeypatch):
    import warnings

    seen = []  # the real eps_result's answers, as eps received them (near the boundary the QP's
    real = M.eps_result  # answer is not bit-reproducible from call to call)

    def spy(*args, **kwargs):
        seen.append(real(*args, **kwargs))
        return seen[-1]

    monkeypatch.setattr(M, "eps_result", spy)

    def uncertified(r) -> bool:
        return r.status == "uncertain" or r.upper - r.lower > max(1e-9, 1e-7 * abs(r.value))

    cases = _near_boundary() + [(cs, 1.0) for cs in random_grasps()]
    flagged = 0
    for cs, mu in cases:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            value = M.eps(cs, mu)
        r = seen[-1]
        ours = [w for w in caught if issubclass(w.category, M.UncertainValueWarning)]
        assert value == r.value and len(ours) == int(uncertified(r)), (mu, r)
        if ours:
            flagged += 1
            assert f"[{r.lower:.6g}, {r.upper:.6g}]" in str(ours[0].message)
        try:
            M.eps(cs, mu, on_uncertain="raise")
            assert not uncertified(seen[-1])
        except M.UncertainValueError as exc:
            assert uncertified(seen[-1]) and "proxsuite" in str(exc)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            M.eps(cs, mu, on_uncertain="ignore")
            M.eps_beta(cs, F.PointMass(mu), on_uncertain="ignore")
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            M.eps_curve(cs, [mu])
        assert len([w for w in caught if issubclass(w.category, M.UncertainValueWarning)]) == int(uncertified(seen[-1]))
    # the near-boundary cases exercise the warning (at the time of writing: most of them)
    assert flagged >= 1


def test_metrics_take_prior_specs_like_certify():
    cs = random_grasps()[1]
    for spec, prior in (("adverse", F.ADVERSE), ("normal:0.7,0.1", F.Normal(0.7, 0.1)),
                        (F.ADVERSE.to_dict(), F.ADVERSE)):
        assert M.eps_beta(cs, spec) == M.eps_beta(cs, prior) == M.eps(cs, prior.cvar(0.9))
        assert M.l_star_beta(cs, spec) == M.l_star(cs, prior.cvar(0.9))
        assert M.beta_c(cs, spec) == M.beta_c(cs, prior)
    assert M.q_beta(cs, "point:0.5") == pytest.approx(M.eps(cs, 0.5), abs=1e-12)  # a point mass: eps(mu)
