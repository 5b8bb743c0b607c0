"""certify() and the Certificate record: consistency with the metrics, the examples' regimes,
provenance, back-end agreement, serialization and bad input."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import solver_cases as sc
from firmopt import Certificate, certify
from firmopt import friction as F
from firmopt import metrics as M
from firmopt.examples import example, example_grasps, example_names
from firmopt.records import to_jsonable
from firmopt.solvers import SolverNotFound, available_solvers


@pytest.fixture(scope="module")
def certificates():
    """name -> prior name -> certificate (with exact Q_beta), computed once."""
    return {g.id.split("/")[1]: {p: certify(g, F.PRESETS[p]) for p in ("nominal", "adverse")}
            for g in example_grasps()}


def ref_eps(cs, mu: float) -> float:
    """Independent signed radius: bare qhull and Wolfe's distance (``tests/solver_cases.py``)."""
    return sc.ref_signed_radius(cs.basis(8).W(mu))


def ref_mu_star(cs) -> float:
    """Critical friction by bisection on the reference signs (qhull), to 1e-8; 0 when closed at
    every friction probed above 0, inf when not closed at mu = 10."""
    closed = lambda m: ref_eps(cs, m) > sc.CLASSIFY_TOL  # noqa: E731
    if not closed(10.0):
        return math.inf
    if closed(1e-7):
        return 0.0
    lo, hi = 1e-7, 10.0
    while hi - lo > 1e-8:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if closed(mid) else (mid, hi)
    return hi


def ref_q_beta(cs, prior_name: str, beta: float, ms: float, n: int = 40) -> float:
    """CVaR_beta(eps(mu)) = E[eps(mu) | mu <= q_beta] (eps is non-decreasing in mu), in closed
    form for the priors: the adverse tail at beta = 0.9 is uniform on [0.1, 0.14]; the nominal
    tail has the normal density below ``q = 0.7 + 0.1 Phi^-1(0.1)`` (its truncation at 0 lies 7 std
    below the mean: negligible). Gauss-Legendre in mu, split at mu_star (eps has a kink there)."""
    from scipy import stats

    alpha = 1.0 - beta
    if prior_name == "adverse":
        lo, q = 0.1, 0.1 + 0.4 * alpha
        density = lambda m: np.full_like(m, 1.0 / (q - lo))  # noqa: E731
    else:
        lo, q = 0.0, 0.7 + 0.1 * stats.norm.ppf(alpha)
        density = lambda m: stats.norm.pdf(m, 0.7, 0.1) / alpha  # noqa: E731
    total = 0.0
    cuts = [lo] + ([ms] if lo < ms < q else []) + [q]
    if prior_name == "nominal":
        cuts = [lo, 0.3] + [c for c in cuts[1:] if c > 0.3]  # the density is ~0 below 0.3
    x, w = np.polynomial.legendre.leggauss(n)
    for a, b in zip(cuts[:-1], cuts[1:]):
        m = a + 0.5 * (b - a) * (x + 1.0)
        total += 0.5 * (b - a) * float(np.sum(w * density(m) * np.array([ref_eps(cs, mu) for mu in m])))
    return total


def ref_beta_c(prior_name: str, ms: float) -> float:
    from scipy import optimize, stats

    from test_metrics import adverse_beta_c

    if prior_name == "adverse":
        return adverse_beta_c(ms)
    if ms <= 0.0:
        return 1.0
    if ms >= 0.7:
        return 0.0
    f = lambda b: 0.7 - 0.1 * stats.norm.pdf(stats.norm.ppf(1 - b)) / (1 - b) - ms  # noqa: E731
    return optimize.brentq(f, 1e-12, 1 - 1e-12, xtol=1e-14)


@pytest.mark.parametrize("prior_name", ["nominal", "adverse"])
@pytest.mark.parametrize("name", example_names())
def test_fields_match_independent_references(certificates, name, prior_name):
    """Every field of the certificate against code that shares nothing with certify(): bare qhull
    and Wolfe's distance for the margins, scipy's linprog for l_star, bisection on the reference
    signs for mu_star, closed-form CVaR for v_beta and beta_c, Gauss-Legendre over the prior's
    tail density for Q_beta."""
    cs, c = example(name).contacts, certificates[name][prior_name]
    v = {"nominal": 0.7 - 0.1 * math.exp(-0.5 * 1.2815515655446004 ** 2) / math.sqrt(2 * math.pi) / 0.1,
         "adverse": 0.12}[prior_name]
    assert c.v_beta == pytest.approx(v, abs=1e-9) and c.beta == 0.9 and c.mu_nom == 0.7
    assert c.eps_nom == pytest.approx(ref_eps(cs, 0.7), abs=1e-9)
    assert c.eps_beta == pytest.approx(ref_eps(cs, v), abs=1e-9)
    assert c.l_star == pytest.approx(sc.ref_min_weight(cs.basis(8).W(0.7)), abs=1e-9)
    assert c.l_star_beta == pytest.approx(sc.ref_min_weight(cs.basis(8).W(v)), abs=1e-9)
    ms = ref_mu_star(cs)
    assert c.mu_star == ms or c.mu_star == pytest.approx(ms, abs=2e-8)
    assert c.beta_c == pytest.approx(ref_beta_c(prior_name, ms), abs=1e-6)
    assert c.q_beta == pytest.approx(ref_q_beta(cs, prior_name, 0.9, ms), abs=1e-7)
    assert c.certified == (ref_eps(cs, v) > sc.CLASSIFY_TOL)
    assert c.status == "ok" and c.notes == ()


@pytest.mark.parametrize("name", list(sc.CRITICAL_FRICTION))
def test_certificate_mu_star_and_beta_c_exact_on_plateaus(name):
    """certify() and metrics.mu_star give one answer, the exact critical friction (by hand), and
    beta_c follows in closed form (test_metrics.adverse_beta_c: v_beta of the adverse mixture)."""
    from test_metrics import adverse_beta_c

    make, exact = sc.CRITICAL_FRICTION[name]
    cs = make()
    c = certify(cs, F.ADVERSE, q_beta_method=None)
    assert c.mu_star == M.mu_star(cs)
    assert c.mu_star == pytest.approx(exact, abs=1e-9)
    assert c.beta_c == pytest.approx(adverse_beta_c(exact), abs=1e-8)
    assert c.certified == (c.v_beta > exact) and c.status == "ok"


#: name -> (certified nominal, certified adverse, force-closed at 0.7, mu_star reference or None)
REGIMES = {
    "sphere_tripod": (True, True, True, 0.0),
    "sphere_ring_above": (False, False, True, None),  # ~0.61 with these tangent frames
    "sphere_ring_low": (True, False, True, None),  # ~0.27
    "cylinder_opposed": (True, True, True, 0.0),  # closed for every mu > 0 (see test_metrics)
    "box_pinch": (False, False, False, math.inf),
    "cube_five": (True, True, True, 0.0),
}


@pytest.mark.parametrize("name", example_names())
def test_example_regimes(certificates, name):
    cert_nom, cert_adv, closed, ms = REGIMES[name]
    c_nom, c_adv = certificates[name]["nominal"], certificates[name]["adverse"]
    assert c_nom.certified == cert_nom and c_adv.certified == cert_adv
    assert c_nom.force_closed_nominal == closed
    assert c_adv.friction_sensitive == (closed and not cert_adv)
    if ms is not None:
        assert c_nom.mu_star == ms
    # certified under a prior means v_beta above mu_star, and beta_c >= beta
    for c in (c_nom, c_adv):
        assert c.certified == (c.v_beta > c.mu_star)
        assert c.certified == (c.beta_c >= c.beta) or c.beta_c == pytest.approx(c.beta, abs=1e-9)


def test_ring_regimes_against_geometry(certificates):
    """The ring examples' critical friction lies between the circular-cone bound tan(e) and the
    value at which the certificate flips."""
    above, low = certificates["sphere_ring_above"]["nominal"], certificates["sphere_ring_low"]["nominal"]
    assert math.tan(math.radians(30)) <= above.mu_star < 0.7
    assert math.tan(math.radians(15)) <= low.mu_star < F.NOMINAL.cvar(0.9)
    assert above.eps_nom > 0 > above.eps_beta


def test_box_pinch_is_zero_and_never_certified(certificates):
    for c in certificates["box_pinch"].values():
        assert c.eps_nom == c.eps_beta == c.q_beta == 0.0
        assert not c.certified and c.mu_star == math.inf and c.beta_c == 0.0
        assert c.l_star == pytest.approx(1 / 16, abs=1e-9)  # relative interior, yet not closed


def test_provenance_is_recorded(certificates):
    c = certificates["cube_five"]["adverse"]
    assert c.prior == F.ADVERSE.to_dict()
    assert c.convention == {"n_edges": 8, "normalization": "unit_normal", "torque_scale": 1.0, "wrench_space": "l1"}
    assert (c.method, c.qp_solver, c.lp_solver) == ("qhull", "proxsuite", "daqp")
    assert (c.tol, c.q_beta_method) == (1e-10, "exact")
    assert (c.grasp_id, c.object, c.hand, c.n_contacts) == ("example/cube_five", "cube", None, 5)


def test_conventions_change_the_numbers_and_are_recorded():
    g = example("cube_five")
    a = certify(g, "adverse", q_beta_method=None)
    b = certify(g, "adverse", n_edges=4, normalization="unit_edge", torque_scale=10.0, q_beta_method=None)
    assert b.convention == {"n_edges": 4, "normalization": "unit_edge", "torque_scale": 10.0, "wrench_space": "l1"}
    assert b.eps_nom == pytest.approx(M.eps(g, 0.7, n_edges=4, normalization="unit_edge", torque_scale=10.0), abs=1e-12)
    assert b.eps_nom != a.eps_nom
    c = certify(g, "adverse", q_beta_method=None, wrench_space="linf")
    assert c.convention["wrench_space"] == "linf" and c.eps_nom == M.eps(g, 0.7, wrench_space="linf") > a.eps_nom
    assert math.isnan(a.q_beta) and a.q_beta_method is None


def test_contact_set_and_prior_spec_accepted():
    cs = example("sphere_ring_low").contacts
    c = certify(cs, "normal:0.7,0.1", beta=0.8, mu_nom=0.5, q_beta_method=None)
    assert c.grasp_id is None and c.prior == F.NOMINAL.to_dict()
    assert c.v_beta == F.NOMINAL.cvar(0.8) and c.mu_nom == 0.5
    assert c.eps_nom == pytest.approx(M.eps(cs, 0.5), abs=1e-12)


@pytest.mark.slow  # certify's MC uses 2e5 samples: ~2e4 hulls
def test_q_beta_by_monte_carlo():
    g = example("sphere_ring_low")
    c = certify(g, F.ADVERSE, q_beta_method="mc")
    assert c.q_beta_method == "mc"
    assert c.q_beta == pytest.approx(M.q_beta(g, F.ADVERSE, 0.9), abs=3e-3)


@pytest.mark.parametrize("solver", available_solvers)
def test_back_ends_agree(certificates, solver):
    for name in ("sphere_ring_above", "cylinder_opposed", "box_pinch"):
        ref = certificates[name]["adverse"]
        c = certify(example(name), F.ADVERSE, qp_solver=solver, q_beta_method=None)
        assert c.qp_solver == solver
        assert c.certified == ref.certified
        if c.status == "ok":
            assert c.eps_nom == pytest.approx(ref.eps_nom, abs=1e-9)
            assert c.eps_beta == pytest.approx(ref.eps_beta, abs=1e-9)
        assert c.mu_star == pytest.approx(ref.mu_star, abs=1e-8) or c.mu_star == ref.mu_star
        assert c.l_star == pytest.approx(ref.l_star, abs=1e-8)


@pytest.mark.parametrize("name", ["exterior_daqp_a", "exterior_daqp_b", "exterior_daqp_c"])
def test_daqp_certificate_outside_force_closure_is_exact(name):
    """Contact sets outside force closure where DAQP's QP alone is 4-240% off: the certificate's
    margins equal the independent reference (Wolfe's distance) and it is ``ok`` only because they do."""
    cs, mu, _ = sc.contacts_and_mu()[name]
    c = certify(cs, F.PointMass(mu), mu_nom=mu, qp_solver="daqp", q_beta_method=None)
    ref = sc.cases()[name].eps
    assert ref < -1e-5
    assert c.eps_nom == pytest.approx(ref, abs=1e-10) and c.eps_beta == pytest.approx(ref, abs=1e-10)
    assert c.status == "ok" and c.notes == ()


def test_lp_back_end_choice():
    c = certify(example("sphere_ring_low"), F.ADVERSE, lp_solver="highs", q_beta_method=None)
    assert c.lp_solver == "highs"
    assert c.mu_star == pytest.approx(certify(example("sphere_ring_low"), F.ADVERSE, q_beta_method=None).mu_star,
                                      abs=1e-9)


def test_facet_free_method():
    cs = sc.random_sphere_grasp(2, n=3)
    a = certify(cs, F.NOMINAL, n_edges=4, mu_nom=1.5, q_beta_method=None)
    b = certify(cs, F.NOMINAL, n_edges=4, mu_nom=1.5, q_beta_method=None, method="lp")
    assert b.method == "lp" and b.eps_nom == pytest.approx(a.eps_nom, abs=1e-9)
    assert b.certified == a.certified


def test_sign_inside_the_tolerance_band_is_the_boundary_on_every_back_end():
    """A nearly flat grasp whose eps (~2.5e-12) lies inside the tolerance band: every back end
    finds the boundary (eps = 0, status ok), never certified and never a guessed sign."""
    cs = sc.near_pinch(1e-11)
    for solver in available_solvers:
        c = certify(cs, F.PointMass(0.7), qp_solver=solver, q_beta_method=None)
        assert not c.certified
        assert c.status == "ok" and c.eps_nom == 0.0, solver


def test_an_interval_straddling_the_band_is_uncertain():
    """The classification of a certified interval: a sign is only given when the whole interval is
    beyond the tolerance; an interval that straddles it is 'uncertain' (certify then notes it)."""
    from firmopt.inscribed import classify

    tol = 1e-10
    assert classify(2e-10, 3e-10, tol) == "interior"
    assert classify(-3e-10, -2e-10, tol) == "exterior"
    assert classify(-5e-11, 5e-11, tol) == "boundary"
    assert classify(-1e-9, 5e-11, tol) == "uncertain"
    assert classify(5e-11, 1e-9, tol) == "uncertain"


def test_tolerance_is_used_for_the_classification():
    g = example("cube_five")
    assert certify(g, F.ADVERSE, q_beta_method=None).certified
    c = certify(g, F.ADVERSE, q_beta_method=None, tol=0.01)
    assert c.tol == 0.01 and not c.certified


# -- the record --------------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["box_pinch", "sphere_ring_above", "cube_five"])
def test_to_dict_from_dict_round_trip_through_json(certificates, name):
    c = certificates[name]["adverse"]
    text = json.dumps(to_jsonable(c.to_dict()))
    back = Certificate.from_dict(json.loads(text))
    assert back == c  # the run-time field is excluded from equality
    assert back.mu_star == c.mu_star and back.notes == c.notes


def test_from_dict_with_missing_q_beta():
    d = certify(example("cube_five"), F.NOMINAL, q_beta_method=None).to_dict()
    d["q_beta"] = None
    d["extra_field_from_a_newer_version"] = 1
    back = Certificate.from_dict(d)
    assert math.isnan(back.q_beta)


def test_str_lists_every_metric(certificates):
    text = str(certificates["sphere_ring_low"]["adverse"])
    for key in ("v_beta", "eps_nom", "eps_beta", "q_beta", "l_star", "l_star_beta", "mu_star", "beta_c", "certified"):
        assert key in text
    assert "certified   no" in text and "qhull/proxsuite/daqp" in text
    assert "inf" in str(certificates["box_pinch"]["adverse"])


def test_str_says_when_q_beta_was_not_computed():
    """Certificates without Q_beta (the synthesis job's) never print a bare 'nan': they say it was
    not computed and how to get it."""
    text = str(certify(example("cube_five"), F.ADVERSE, q_beta_method=None))
    line = next(ln for ln in text.splitlines() if ln.strip().startswith("q_beta"))
    assert "nan" not in line and "not computed" in line and "--q-beta exact" in line
    for key in ("v_beta", "eps_nom", "eps_beta", "l_star", "l_star_beta", "mu_star", "beta_c", "certified"):
        assert key in text


@pytest.mark.parametrize("prior_name", ["nominal", "adverse"])
def test_sign_only_certificate_agrees_with_the_full_one(certificates, prior_name):
    """radii=False: the same certified / mu_star / beta_c as the full certificate (the examples and
    the plateau grasps), the margins not computed and said so."""
    grasps = {n: example(n) for n in example_names()}
    grasps.update({n: make() for n, (make, _) in sc.CRITICAL_FRICTION.items()})
    for name, g in grasps.items():
        prior = F.PRESETS[prior_name]
        full = certificates[name][prior_name] if name in certificates else certify(g, prior, q_beta_method=None)
        s = certify(g, prior, radii=False)
        assert (s.certified, s.mu_star, s.beta_c, s.v_beta) == (full.certified, full.mu_star, full.beta_c, full.v_beta)
        assert not s.radii and s.status == "ok"
        assert all(math.isnan(x) for x in (s.eps_nom, s.eps_beta, s.q_beta, s.l_star, s.l_star_beta))
    text = str(s)
    assert "nan" not in text and text.count("not computed") == 5
    text = json.dumps(to_jsonable(s.to_dict()))
    assert json.dumps(to_jsonable(Certificate.from_dict(json.loads(text)).to_dict())) == text


def test_certificate_is_immutable(certificates):
    import dataclasses

    with pytest.raises(dataclasses.FrozenInstanceError):
        certificates["cube_five"]["adverse"].certified = False  # type: ignore[misc]


# -- bad input ---------------------------------------------------------------------------------

@pytest.mark.parametrize("kwargs, error, match", [
    ({"beta": 0.0}, ValueError, "beta"),
    ({"beta": 1.0}, ValueError, "beta"),
    ({"beta": -0.1}, ValueError, "beta"),
    ({"beta": 1.5}, ValueError, "beta"),
    ({"beta": float("nan")}, ValueError, "beta"),
    ({"mu_nom": -0.7}, ValueError, "mu_nom"),
    ({"mu_nom": float("inf")}, ValueError, "mu_nom"),
    ({"prior": "slippery"}, ValueError, "prior"),
    ({"method": "facets"}, ValueError, "method"),
    ({"q_beta_method": "quadrature"}, ValueError, "q_beta_method"),
    ({"qp_solver": "gurobi"}, SolverNotFound, "installed back ends"),
    ({"lp_solver": "glpk"}, SolverNotFound, "installed back ends"),
    ({"n_edges": 2}, ValueError, "n_edges"),
    ({"normalization": "unit"}, ValueError, "normalization"),
    ({"torque_scale": 0.0}, ValueError, "torque_scale"),
    ({"radii": "no"}, ValueError, "radii"),
])
def test_bad_input(kwargs, error, match):
    kw = {"prior": F.ADVERSE, **kwargs}
    with pytest.raises(error, match=match):
        certify(example("cube_five"), **kw)


def test_bad_contacts():
    with pytest.raises(ValueError, match="contacts must be"):
        certify(np.zeros((3, 3)), F.ADVERSE)
