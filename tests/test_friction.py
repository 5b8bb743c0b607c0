"""Friction priors against closed forms and independent implementations (firmopt/ARCHITECTURE.md, Conventions).

References used here never call firmopt's own formulas: scipy.stats.truncnorm (cdf, ppf, mean and
CVaR by quadrature of its ppf), the textbook CVaR of the normal and the uniform, partial
expectations of the gamma and log-normal, hand-computed empirical tails, bisection on the CDF and
2e5-sample Monte Carlo.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import integrate, optimize, stats

from firmopt import friction as F
from firmopt import prior_specs as PS

BETAS = (0.5, 0.8, 0.9, 0.95, 0.99)

#: Reference values (the closed forms evaluated by hand): beta -> (v_beta nominal, v_beta adverse).
REFERENCE_TABLE = {
    0.50: (0.62021, 0.20000),
    0.80: (0.56002, 0.14000),
    0.90: (0.52450, 0.12000),
    0.95: (0.49373, 0.11000),
    0.99: (0.43348, 0.10200),
}


# -- independent references --------------------------------------------------------------------

def truncnorm_ref(mean: float, std: float):
    """scipy's truncated normal on [0, inf)."""
    return stats.truncnorm(-mean / std, np.inf, loc=mean, scale=std)


def cvar_by_ppf_quadrature(ppf, beta: float, points=()) -> float:
    """``1/(1-beta) int_0^{1-beta} ppf(u) du`` by adaptive quadrature."""
    alpha = 1.0 - beta
    pts = [p for p in points if 0.0 < p < alpha] or None
    val, _ = integrate.quad(lambda u: float(ppf(u)), 0.0, alpha, points=pts, epsabs=1e-13, epsrel=1e-12, limit=400)
    return val / alpha


def normal_cvar_untruncated(m: float, s: float, beta: float) -> float:
    """Textbook lower-tail CVaR of N(m, s^2): ``m - s phi(z) / alpha`` with ``z = Phi^-1(alpha)``."""
    alpha = 1.0 - beta
    return m - s * stats.norm.pdf(stats.norm.ppf(alpha)) / alpha


def uniform_cvar(low: float, high: float, beta: float) -> float:
    return low + 0.5 * (1.0 - beta) * (high - low)


def empirical_cvar(samples, beta: float) -> float:
    """Exact lower-tail CVaR of the uniform distribution on ``samples`` (fractional last atom)."""
    x = np.sort(np.asarray(samples, dtype=float))
    mass = (1.0 - beta) * x.size  # number of samples in the tail, possibly fractional
    k = int(math.floor(mass + 1e-12))
    frac = mass - k
    total = x[:k].sum() + (frac * x[k] if frac > 1e-12 else 0.0)
    return float(total / mass)


def mc_cvar(samples: np.ndarray, beta: float) -> float:
    """The paper's estimator: the mean of the worst ceil((1-beta) n) samples."""
    s = np.sort(samples)
    return float(s[: int(math.ceil((1.0 - beta) * s.size))].mean())


def adverse_v_beta(beta: float) -> float:
    """v_beta of 0.5 U(0.7, 1) + 0.5 U(0.1, 0.3), solved by hand (see test_metrics for beta_c)."""
    alpha = 1.0 - beta
    if alpha <= 0.5:
        return 0.1 + 0.2 * alpha  # the tail is U(0.1, 0.1 + 0.4 alpha)
    x = alpha - 0.5  # all of the low component (mass 0.5, mean 0.2) + U(0.7, 0.7 + 0.6 x)
    return (0.5 * 0.2 + x * (0.7 + 0.3 * x)) / alpha


# -- the reference table and closed forms ------------------------------------------------------

@pytest.mark.parametrize("beta", BETAS)
def test_reference_table(beta):
    nominal, adverse = REFERENCE_TABLE[beta]
    assert F.NOMINAL.cvar(beta) == pytest.approx(nominal, abs=1e-5)
    assert F.ADVERSE.cvar(beta) == pytest.approx(adverse, abs=1e-5)
    # and against the closed forms (the untruncated normal differs by ~1e-11 at 7 std)
    assert F.NOMINAL.cvar(beta) == pytest.approx(normal_cvar_untruncated(0.7, 0.1, beta), abs=1e-9)
    assert F.ADVERSE.cvar(beta) == pytest.approx(adverse_v_beta(beta), abs=1e-13)


def test_presets_are_the_papers():
    assert F.NOMINAL == F.Normal(0.7, 0.1)
    assert F.ADVERSE.mean == pytest.approx(0.5 * 0.85 + 0.5 * 0.2, abs=1e-15)
    assert F.ADVERSE.ess_inf == 0.1
    assert set(F.PRESETS) == {"nominal", "adverse"}


@pytest.mark.parametrize("beta", (0.05, 0.3, 0.5, 0.7, 0.9, 0.99))
@pytest.mark.parametrize("low, high", [(0.0, 1.0), (0.1, 0.3), (0.7, 1.0), (0.25, 0.26)])
def test_uniform_closed_forms(low, high, beta):
    p = F.Uniform(low, high)
    ref = stats.uniform(loc=low, scale=high - low)
    assert p.var(beta) == pytest.approx(ref.ppf(1 - beta), abs=1e-14)
    assert p.cvar(beta) == pytest.approx(uniform_cvar(low, high, beta), abs=1e-14)
    xs = np.linspace(low - 0.1, high + 0.1, 17)
    np.testing.assert_allclose(p.cdf(xs), ref.cdf(xs), atol=1e-14)
    assert p.mean == pytest.approx(ref.mean(), abs=1e-15)
    assert p.ess_inf == low


@pytest.mark.parametrize("mean, std", [(0.7, 0.1), (0.5, 0.2), (0.2, 0.3), (0.0, 0.4), (0.05, 1.0)])
def test_truncated_normal_against_scipy_truncnorm(mean, std):
    """cdf, ppf, mean and CVaR (quadrature of truncnorm.ppf): an independent implementation,
    with cases where the truncation at 0 matters (mean within a few std of 0)."""
    p, ref = F.Normal(mean, std), truncnorm_ref(mean, std)
    xs = np.linspace(0.0, mean + 4 * std, 41)
    np.testing.assert_allclose(p.cdf(xs), ref.cdf(xs), atol=1e-13)
    assert p.cdf(-0.5) == 0.0
    us = np.array([1e-9, 1e-4, 0.01, 0.1, 0.3, 0.5, 0.7, 0.9, 0.99, 1 - 1e-6])
    np.testing.assert_allclose(p.ppf(us), ref.ppf(us), rtol=1e-9, atol=1e-13)
    assert p.mean == pytest.approx(ref.mean(), rel=1e-12)
    assert p.ess_inf == 0.0
    for beta in (0.1, 0.5, 0.8, 0.9, 0.95, 0.99):
        assert p.var(beta) == pytest.approx(ref.ppf(1 - beta), rel=1e-10)
    for beta in (0.1, 0.9, 0.99):
        assert p.cvar(beta) == pytest.approx(cvar_by_ppf_quadrature(ref.ppf, beta), rel=1e-8, abs=1e-12)


def test_truncation_is_exact_not_clipped():
    """A clipped normal would put an atom at 0 (P[mu = 0] = Phi(-mean/std)); the truncated one has none."""
    p = F.Normal(0.0, 0.4)
    assert p.cdf(0.0) == 0.0
    assert p.mean == pytest.approx(0.4 * math.sqrt(2 / math.pi), rel=1e-12)  # half-normal mean
    assert p.var(0.5) == pytest.approx(0.4 * stats.norm.ppf(0.75), rel=1e-12)  # half-normal median


def test_point_mass():
    p = F.PointMass(0.42)
    for beta in (0.01, 0.5, 0.9, 0.999):
        assert p.var(beta) == 0.42
        assert p.cvar(beta) == 0.42
    assert p.mean == p.ess_inf == 0.42
    assert p.cdf(0.42) == 1.0 and p.cdf(0.4199999) == 0.0
    np.testing.assert_array_equal(p.sample(5, 0), np.full(5, 0.42))


@pytest.mark.parametrize("samples", [
    [0.3, 0.1, 0.5, 0.5, 0.2],
    [0.7],
    [0.2, 0.2, 0.2, 0.9],
    np.random.default_rng(3).uniform(0.1, 1.0, 37).tolist(),
])
@pytest.mark.parametrize("beta", (0.1, 0.3, 0.5, 0.65, 0.8, 0.9, 0.99))
def test_empirical_is_exact(samples, beta):
    p = F.Empirical(samples)
    x = np.sort(samples)
    assert p.cvar(beta) == pytest.approx(empirical_cvar(samples, beta), abs=1e-14)
    # the lower VaR is the ceil((1-beta) n)-th smallest sample
    assert p.var(beta) == x[int(math.ceil((1 - beta) * x.size - 1e-12)) - 1]
    assert p.mean == pytest.approx(np.mean(samples), abs=1e-15)
    assert p.ess_inf == x[0]
    assert p.cdf(x[0]) == pytest.approx(np.sum(x == x[0]) / x.size)


def test_empirical_hand_values():
    p = F.Empirical([0.3, 0.1, 0.5, 0.5, 0.2])
    # alpha n = 4.5 samples: (0.1 + 0.2 + 0.3 + 0.5 + 0.5 * 0.5) / 4.5
    assert p.cvar(0.1) == pytest.approx(1.35 / 4.5, abs=1e-15)
    # alpha n = 1.5: (0.1 + 0.5 * 0.2) / 1.5
    assert p.cvar(0.7) == pytest.approx(0.2 / 1.5, abs=1e-15)


def _bisect_ppf(cdf, u: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """inf{x : cdf(x) >= u} by (vectorized) bisection on the CDF alone."""
    lo, hi = np.full(u.shape, lo), np.full(u.shape, hi)
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        reach = cdf(mid) >= u
        hi, lo = np.where(reach, mid, hi), np.where(reach, lo, mid)
    return hi


def _scipy_component(c: F.Prior):
    """The scipy.stats twin of a Uniform/Normal component (None for an atom)."""
    if isinstance(c, F.Uniform):
        return stats.uniform(c.low, c.high - c.low)
    if isinstance(c, F.Normal):
        return truncnorm_ref(c.loc, c.scale)
    assert isinstance(c, F.PointMass)
    return None


def mixture_cdf(p: F.Prior):
    """The CDF of a mixture (or single component) written from the components' scipy CDFs."""
    comps = [(w, c, _scipy_component(c)) for w, c in (p.components if isinstance(p, F.Mixture) else [(1.0, p)])]

    def cdf(x):
        x = np.asarray(x, dtype=float)
        return sum(w * (d.cdf(x) if d is not None else (x >= c.value).astype(float)) for w, c, d in comps)

    return cdf


def tail_reference(p: F.Prior, beta: float, g=lambda x: x) -> float:
    """CVaR of ``g(mu)`` (``g`` non-decreasing, vectorized) independently of firmopt's formulas.

    The quantile ``q`` comes from bisection on the scipy CDF, the tail expectation from scipy's
    densities by Gauss-Legendre quadrature in ``x`` (pieces split at the uniform ends and every
    normal std, so each piece is smooth) plus the atoms below ``q``; the atom at ``q`` (if any)
    fills the remaining tail mass: ``(E[g; mu < q] + g(q) (alpha - P[mu < q])) / alpha``.
    """
    alpha = 1.0 - beta
    comps = list(p.components) if isinstance(p, F.Mixture) else [(1.0, p)]
    q = float(_bisect_ppf(mixture_cdf(p), np.array(alpha), 0.0, 5.0))
    cuts, dens, expect, mass = {0.0, q}, [], 0.0, 0.0
    for w, c in comps:
        d = _scipy_component(c)
        if d is None:
            if c.value < q:
                expect, mass = expect + w * g(c.value), mass + w
            continue
        dens.append((w, d))
        mass += w * d.cdf(q)
        cuts |= {c.low, c.high} if isinstance(c, F.Uniform) else {c.loc + k * c.scale for k in range(-9, 10)}
    cuts = sorted(x for x in cuts if 0.0 <= x <= q)
    nodes, weights = np.polynomial.legendre.leggauss(30)
    for a, b in zip(cuts[:-1], cuts[1:]):
        x = 0.5 * (b - a) * nodes + 0.5 * (a + b)
        f = sum(w * d.pdf(x) for w, d in dens)
        expect += 0.5 * (b - a) * float(np.dot(weights, g(x) * f))
    return (expect + g(q) * (alpha - mass)) / alpha


MIXTURES = {
    "adverse": F.ADVERSE,
    "three_uniforms": F.Mixture([(0.2, F.Uniform(0.1, 0.4)), (0.5, F.Uniform(0.3, 0.6)), (0.3, F.Uniform(0.9, 1.0))]),
    "uniform_and_atoms": F.Mixture([(0.3, F.PointMass(0.2)), (0.5, F.Uniform(0.4, 0.8)), (0.2, F.PointMass(0.5))]),
    "normal_and_uniform": F.Mixture([(0.6, F.Normal(0.7, 0.1)), (0.4, F.Uniform(0.1, 0.3))]),
    "two_normals": F.Mixture([(0.5, F.Normal(0.8, 0.05)), (0.5, F.Normal(0.3, 0.1))]),
}


@pytest.mark.parametrize("name", sorted(MIXTURES))
def test_mixture_ppf_against_bisection(name):
    """Piecewise-linear inversion (uniform/atom mixtures) and bisection (others) against an
    independent bisection on the mixture CDF written out from the components' scipy CDFs."""
    p = MIXTURES[name]
    cdf = mixture_cdf(p)
    us = np.array([1e-6, 0.05, 0.1, 0.25, 0.3, 0.3 + 1e-9, 0.45, 0.5, 0.7, 0.8, 0.95, 0.999])
    np.testing.assert_allclose(p.ppf(us), _bisect_ppf(cdf, us, 0.0, 3.0), atol=1e-9)
    xs = np.linspace(0.0, 1.2, 13)
    np.testing.assert_allclose(p.cdf(xs), cdf(xs), atol=1e-13)


@pytest.mark.parametrize("name", sorted(MIXTURES))
def test_mixture_cvar_and_mean(name):
    p = MIXTURES[name]
    assert p.mean == pytest.approx(sum(w * c.mean for w, c in p.components), abs=1e-15)
    assert p.ess_inf == min(c.ess_inf for _, c in p.components)
    for beta in (0.2, 0.5, 0.8, 0.9, 0.97):
        assert p.cvar(beta) == pytest.approx(tail_reference(p, beta), abs=1e-9), beta


def test_mixture_with_atoms_hand_values():
    """0.3 delta(0.2) + 0.5 U(0.4, 0.8) + 0.2 delta(0.5): F jumps to 0.3 at 0.2, rises with slope 1.25
    to F(0.5-) = 0.425, jumps to 0.625 at 0.5."""
    p = MIXTURES["uniform_and_atoms"]
    assert p.ppf(0.3) == 0.2
    assert p.var(0.9) == 0.2 and p.cvar(0.9) == pytest.approx(0.2, abs=1e-15)
    # alpha = 0.4: on the linear piece, q = 0.4 + 0.1 / 1.25 = 0.48; tail = atom + U(0.4, 0.48) (mass 0.1)
    assert p.var(0.6) == pytest.approx(0.48, abs=1e-12)
    assert p.cvar(0.6) == pytest.approx((0.3 * 0.2 + 0.1 * 0.44) / 0.4, abs=1e-12)
    # alpha = 0.5 and 0.6: the quantile is the atom at 0.5, which fills the tail's remaining mass
    for alpha in (0.5, 0.6):
        assert p.var(1 - alpha) == pytest.approx(0.5, abs=1e-12)
        tail = 0.3 * 0.2 + 0.125 * 0.45 + (alpha - 0.425) * 0.5
        assert p.cvar(1 - alpha) == pytest.approx(tail / alpha, abs=1e-12)


@pytest.mark.parametrize("dist, partial_expectation", [
    # E[X; X < q] for gamma(a, scale): mean * GammaCDF_{a+1}(q)
    (stats.gamma(a=20.0, scale=0.035), lambda q: 20.0 * 0.035 * stats.gamma(a=21.0, scale=0.035).cdf(q)),
    # log-normal(s, scale=e^m): exp(m + s^2/2) Phi((ln q - m - s^2)/s)
    (stats.lognorm(s=0.25, scale=0.6),
     lambda q: 0.6 * math.exp(0.25 ** 2 / 2) * stats.norm.cdf((math.log(q) - math.log(0.6) - 0.25 ** 2) / 0.25)),
])
@pytest.mark.filterwarnings("error::scipy.integrate.IntegrationWarning")
def test_from_scipy_against_partial_expectations(dist, partial_expectation):
    p = F.FromScipy(dist)
    assert p.mean == pytest.approx(dist.mean(), rel=1e-12)
    assert p.ess_inf == 0.0
    for beta in (1e-6, 0.1, 0.5, 0.9, 0.99):  # 1e-6: the tail's ppf is singular near 1
        alpha = 1 - beta
        q = dist.ppf(alpha)
        assert p.var(beta) == pytest.approx(q, rel=1e-12)
        assert p.cvar(beta) == pytest.approx(partial_expectation(q) / alpha, rel=1e-8)
    np.testing.assert_allclose(p.cdf([0.2, 0.6, 1.0]), dist.cdf([0.2, 0.6, 1.0]), rtol=1e-14)


# -- Monte Carlo, ordering, monotonicity, limits -----------------------------------------------

ALL_PRIORS = {
    "nominal": F.NOMINAL,
    "adverse": F.ADVERSE,
    "normal_truncated": F.Normal(0.15, 0.2),
    "uniform": F.Uniform(0.2, 0.9),
    "empirical": F.Empirical(np.random.default_rng(0).gamma(9.0, 0.06, 50)),
    "atoms": MIXTURES["uniform_and_atoms"],
    "normal_and_uniform": MIXTURES["normal_and_uniform"],
    "gamma": F.FromScipy(stats.gamma(a=20.0, scale=0.035)),
    "lognormal": F.FromScipy(stats.lognorm(s=0.25, scale=0.6)),
}


@pytest.mark.parametrize("name", sorted(ALL_PRIORS))
def test_monte_carlo_agreement(name):
    p = ALL_PRIORS[name]
    x = p.sample(200_000, np.random.default_rng(12345))
    assert x.shape == (200_000,) and np.all(x >= 0.0)
    assert x.mean() == pytest.approx(p.mean, abs=2e-3)
    for beta in BETAS:
        assert mc_cvar(x, beta) == pytest.approx(p.cvar(beta), abs=2e-3), beta
        # the quantile as a generalized inverse (flat CDF pieces and atoms make it non-unique)
        q = p.var(beta)
        assert np.mean(x < q) <= 1 - beta + 3e-3 and np.mean(x <= q) >= 1 - beta - 3e-3, beta


@pytest.mark.parametrize("name", sorted(ALL_PRIORS))
def test_samples_follow_the_cdf(name):
    p = ALL_PRIORS[name]
    x = p.sample(20_000, 7)
    if name in ("empirical", "atoms"):  # atoms: compare the empirical CDF pointwise
        for t in (0.2, 0.4, 0.45, 0.5, 0.6):
            assert np.mean(x <= t) == pytest.approx(p.cdf(t), abs=0.015)
    else:
        assert stats.kstest(x, p.cdf).pvalue > 1e-3


def test_sample_is_reproducible():
    a = F.ADVERSE.sample(10, np.random.default_rng(5))
    b = F.ADVERSE.sample(10, 5)
    np.testing.assert_array_equal(a, b)
    assert F.ADVERSE.sample(0, 1).shape == (0,)


@pytest.mark.parametrize("name", sorted(ALL_PRIORS))
def test_cvar_below_var_and_monotone(name):
    p = ALL_PRIORS[name]
    betas = np.linspace(0.01, 0.99, 8 if isinstance(p, F.FromScipy) else 25)  # FromScipy: quadrature
    cv = np.array([p.cvar(b) for b in betas])
    vr = np.array([p.var(b) for b in betas])
    assert np.all(cv <= vr + 1e-12)
    assert np.all(np.diff(cv) <= 1e-12)  # non-increasing in beta
    assert np.all(np.diff(vr) <= 1e-12)
    assert np.all(cv >= p.ess_inf - 1e-12)
    assert np.all(cv <= p.mean + 1e-12)


@pytest.mark.parametrize("name", sorted(ALL_PRIORS))
@pytest.mark.filterwarnings("error::scipy.integrate.IntegrationWarning")  # the quadratures converge
def test_limits(name):
    """beta -> 0: the mean; beta -> 1: the essential infimum."""
    p = ALL_PRIORS[name]
    assert p.cvar(1e-9) == pytest.approx(p.mean, abs=1e-6)
    if name in ("nominal", "normal_and_uniform", "gamma", "lognormal"):
        return  # the infimum (0) is approached too slowly to test at 1 - 1e-9; see below
    assert p.cvar(1 - 1e-9) == pytest.approx(p.ess_inf, abs=1e-6)


def test_limit_at_one_for_a_normal_near_zero():
    assert F.Normal(0.1, 0.1).cvar(1 - 1e-9) == pytest.approx(0.0, abs=1e-8)
    assert F.NOMINAL.cvar(1 - 1e-9) < F.NOMINAL.cvar(0.99)


# -- tail_mean: CVaR of a non-decreasing g(mu) ------------------------------------------------

TAIL_PRIORS = {k: ALL_PRIORS[k] for k in ("nominal", "adverse", "normal_truncated", "uniform", "empirical", "atoms")}


@pytest.mark.parametrize("name", sorted(TAIL_PRIORS))
@pytest.mark.parametrize("beta", (0.3, 0.9, 0.99))
def test_tail_mean_linear(name, beta):
    p = TAIL_PRIORS[name]
    assert p.tail_mean(lambda m: 2.0 + 3.0 * m, beta) == pytest.approx(2.0 + 3.0 * p.cvar(beta), abs=1e-7)
    assert p.tail_mean(lambda m: -1.0, beta) == pytest.approx(-1.0, abs=1e-9)


@pytest.mark.parametrize("name", ["gamma", "lognormal", "normal_and_uniform"])
def test_tail_mean_linear_numeric_priors(name):
    """Priors whose tail expectation is a quadrature (FromScipy) or mixes closed forms and bisection."""
    p = ALL_PRIORS[name]
    for beta in (0.5, 0.9):
        assert p.tail_mean(lambda m: 2.0 + 3.0 * m, beta) == pytest.approx(2.0 + 3.0 * p.cvar(beta), abs=1e-7)


def _uniform_tail_square(lo: float, q: float) -> float:
    """E[mu^2] for mu ~ U(lo, q)."""
    return (q ** 3 - lo ** 3) / (3 * (q - lo))


def _quadratic_reference(p: F.Prior, beta: float) -> float:
    """CVaR of mu^2 (non-decreasing for mu >= 0): uniform and empirical closed forms, otherwise
    scipy densities (:func:`tail_reference`)."""
    if isinstance(p, F.Uniform):
        return _uniform_tail_square(p.low, p.low + (1 - beta) * (p.high - p.low))
    if isinstance(p, F.Empirical):
        return empirical_cvar(np.square(p.samples), beta)
    return tail_reference(p, beta, g=lambda x: x * x)


@pytest.mark.parametrize("name", sorted(TAIL_PRIORS))
@pytest.mark.parametrize("beta", (0.6, 0.9, 0.99))
def test_tail_mean_quadratic(name, beta):
    p = TAIL_PRIORS[name]
    ref = _quadratic_reference(p, beta)
    assert p.tail_mean(lambda m: m * m, beta) == pytest.approx(ref, rel=1e-6, abs=1e-10)


@pytest.mark.parametrize("beta", (0.5, 0.8, 0.95))
def test_tail_mean_with_a_kink(beta):
    """g(mu) = max(mu - c, 0) with the kink passed as a breakpoint; uniform closed form."""
    p, c = F.Uniform(0.2, 0.9), 0.3
    alpha = 1 - beta
    q = 0.2 + alpha * 0.7
    ref = 0.0 if q <= c else (q - c) ** 2 / 2 / (q - 0.2)
    assert p.tail_mean(lambda m: max(m - c, 0.0), beta, breakpoints=[c]) == pytest.approx(ref, abs=1e-9)


def test_tail_mean_point_mass():
    assert F.PointMass(0.3).tail_mean(lambda m: m ** 2 + 1, 0.9) == pytest.approx(1.09, abs=1e-15)


# -- hypothesis: random priors and mixtures ----------------------------------------------------

@st.composite
def component(draw):
    kind = draw(st.sampled_from(["uniform", "point", "normal"]))
    if kind == "uniform":
        lo = draw(st.floats(0.0, 1.5))
        return F.Uniform(lo, lo + draw(st.floats(0.01, 1.0)))
    if kind == "point":
        return F.PointMass(draw(st.floats(0.0, 2.0)))
    return F.Normal(draw(st.floats(0.0, 1.5)), draw(st.floats(0.02, 0.5)))


@st.composite
def mixture(draw):
    comps = draw(st.lists(component(), min_size=1, max_size=4))
    raw = np.array(draw(st.lists(st.floats(0.05, 1.0), min_size=len(comps), max_size=len(comps))))
    weights = raw / raw.sum()
    return F.Mixture(list(zip(weights.tolist(), comps)))


@settings(max_examples=40, deadline=None)
@given(p=mixture(), u=st.floats(1e-6, 1 - 1e-6))
def test_ppf_is_the_generalized_inverse(p, u):
    x = p.ppf(u)
    assert p.cdf(x) >= u - 1e-9
    if x > 1e-6:
        assert p.cdf(x - 1e-6) < u + 1e-9


@settings(max_examples=30, deadline=None)
@given(p=mixture(), beta=st.floats(0.05, 0.98))
def test_random_mixture_cvar(p, beta):
    cv = p.cvar(beta)
    assert cv == pytest.approx(tail_reference(p, beta), abs=1e-8)
    assert p.ess_inf - 1e-12 <= cv <= p.var(beta) + 1e-12
    assert p.cvar(min(beta + 0.01, 0.99)) <= cv + 1e-12
    lin = p.tail_mean(lambda m: 0.5 + 2.0 * m, beta)
    assert lin == pytest.approx(0.5 + 2.0 * cv, abs=1e-6)


@settings(max_examples=30, deadline=None)
@given(samples=st.lists(st.floats(0.0, 2.0), min_size=1, max_size=30), beta=st.floats(0.01, 0.99))
def test_random_empirical_cvar(samples, beta):
    p = F.Empirical(samples)
    assert p.cvar(beta) == pytest.approx(empirical_cvar(samples, beta), abs=1e-12)


@settings(max_examples=20, deadline=None)
@given(p=mixture(), betas=st.lists(st.floats(0.01, 0.99), min_size=1, max_size=12))
def test_a_prior_keeps_its_cvar_values_without_changing_any(p, betas):
    """A prior remembers its last CVaR values: each is the one an equal fresh prior computes, and
    the prior still equals, hashes and serializes as that fresh one."""
    parts = list(p.components)
    p = F.Mixture(parts)
    for beta in betas + betas[::-1] + betas:
        fresh = F.Mixture(parts)
        assert p.cvar(beta) == fresh.cvar(beta)
        assert p == fresh and hash(p) == hash(fresh) and p.to_dict() == fresh.to_dict()


# -- serialization and parsing ----------------------------------------------------------------

@pytest.mark.parametrize("name", sorted(ALL_PRIORS))
def test_to_dict_round_trip(name):
    p = ALL_PRIORS[name]
    q = PS.prior_from_dict(p.to_dict())
    for beta in (0.5, 0.9):
        assert q.cvar(beta) == pytest.approx(p.cvar(beta), abs=1e-15)
    assert q.mean == pytest.approx(p.mean, abs=1e-15)


@pytest.mark.parametrize("spec, expected", [
    ("nominal", F.NOMINAL),
    ("ADVERSE", F.ADVERSE),
    ("normal:0.6,0.05", F.Normal(0.6, 0.05)),
    ("uniform:0.2,0.5", F.Uniform(0.2, 0.5)),
    ("point:0.4", F.PointMass(0.4)),
    ('{"type": "uniform", "low": 0.1, "high": 0.2}', F.Uniform(0.1, 0.2)),
])
def test_parse_prior(spec, expected):
    assert PS.parse_prior(spec) == expected


def test_priors_are_immutable():
    with pytest.raises(dataclasses.FrozenInstanceError):
        F.NOMINAL.loc = 0.1  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        F.Uniform(0.1, 0.2).low = 0.0  # type: ignore[misc]


# -- bad input ---------------------------------------------------------------------------------

@pytest.mark.parametrize("beta", [0, 1, -0.1, 1.5, float("nan"), float("inf"), "abc", None])
@pytest.mark.parametrize("method", ["var", "cvar", "tail_mean"])
def test_invalid_beta(beta, method):
    p = F.ADVERSE
    call = (lambda: p.tail_mean(lambda m: m, beta)) if method == "tail_mean" else (lambda: getattr(p, method)(beta))
    with pytest.raises(ValueError, match="beta"):
        call()


@pytest.mark.parametrize("make, param", [
    (lambda: F.Normal(-0.1, 0.1), "mean"),
    (lambda: F.Normal(float("nan"), 0.1), "mean"),
    (lambda: F.Normal(float("inf"), 0.1), "mean"),
    (lambda: F.Normal(0.7, -0.1), "std"),
    (lambda: F.Normal(0.7, 0.0), "std"),
    (lambda: F.Normal(0.7, float("inf")), "std"),
    (lambda: F.Uniform(-0.1, 0.3), "low"),
    (lambda: F.Uniform(float("nan"), 0.3), "low"),
    (lambda: F.Uniform(0.1, float("inf")), "high"),
    (lambda: F.Uniform(0.3, 0.1), "high"),
    (lambda: F.Uniform(0.3, 0.3), "high"),
    (lambda: F.PointMass(-1.0), "value"),
    (lambda: F.PointMass(float("nan")), "value"),
    (lambda: F.Empirical([]), "samples"),
    (lambda: F.Empirical([0.1, -0.2]), "samples"),
    (lambda: F.Empirical([0.1, float("nan")]), "samples"),
    (lambda: F.Empirical([0.1, float("inf")]), "samples"),
    (lambda: F.Mixture([(0.5, F.NOMINAL), (0.4, F.ADVERSE)]), "sum to 1"),
    (lambda: F.Mixture([(1.2, F.NOMINAL), (-0.2, F.ADVERSE)]), "weights"),
    (lambda: F.Mixture([(float("nan"), F.NOMINAL)]), "weights"),
    (lambda: F.Mixture([]), "components"),
    (lambda: F.Mixture([(1.0, 0.7)]), "Prior"),
    (lambda: F.Mixture([F.NOMINAL]), "pair"),
    (lambda: F.FromScipy(stats.norm(0.7, 0.1)), "support"),
    (lambda: F.FromScipy(0.7), "dist"),
])
def test_invalid_parameters(make, param):
    with pytest.raises(ValueError, match=param):
        make()


@pytest.mark.parametrize("u", [-0.01, 1.01, float("nan")])
def test_invalid_ppf_argument(u):
    with pytest.raises(ValueError, match="u must"):
        F.NOMINAL.ppf(u)


def test_invalid_cdf_and_sample_arguments():
    with pytest.raises(ValueError, match="NaN"):
        F.NOMINAL.cdf(float("nan"))
    with pytest.raises(ValueError, match="n must"):
        F.NOMINAL.sample(-1)
    with pytest.raises(ValueError, match="n must"):
        F.NOMINAL.sample(2.5)


@pytest.mark.parametrize("spec", ["gauss:1,2", "normal:0.7", "uniform:a,b", "", '{"type": "cauchy"}'])
def test_parse_prior_rejects(spec):
    with pytest.raises(ValueError):
        PS.parse_prior(spec)


def test_mixture_weights_within_tolerance_are_accepted():
    p = F.Mixture([(1 / 3, F.Uniform(0, 1)), (1 / 3, F.Uniform(1, 2)), (1 / 3, F.Uniform(2, 3))])
    assert p.mean == pytest.approx(1.5, abs=1e-12)
    assert sum(w for w, _ in p.components) == pytest.approx(1.0, abs=1e-15)
    # bisection agrees with the closed form inverse on a simple case
    assert optimize.brentq(lambda x: p.cdf(x) - 0.5, 0, 3) == pytest.approx(p.ppf(0.5), abs=1e-9)


# -- one parser for every form: one spec, several specs in one option, records ------------------

ADVERSE_JSON = json.dumps(F.ADVERSE.to_dict())


@pytest.mark.parametrize("text, expected", [
    ("nominal,adverse", [F.NOMINAL, F.ADVERSE]),
    ("normal:0.7,0.1,adverse", [F.Normal(0.7, 0.1), F.ADVERSE]),
    ("uniform:0.2, 0.6, normal:0.7,0.1", [F.Uniform(0.2, 0.6), F.Normal(0.7, 0.1)]),
    ("point:.5,point:-0", [F.PointMass(0.5), F.PointMass(0.0)]),
    (f"nominal,{ADVERSE_JSON},point:0.3", [F.NOMINAL, F.ADVERSE, F.PointMass(0.3)]),
    (f"{ADVERSE_JSON}, {ADVERSE_JSON}", [F.ADVERSE, F.ADVERSE]),
    (f'[{ADVERSE_JSON}, "normal:0.6,0.05"]', [F.ADVERSE, F.Normal(0.6, 0.05)]),
    ("  adverse , ", [F.ADVERSE]),
])
def test_several_priors_in_one_option(text, expected):
    assert PS.parse_priors(text) == expected
    # each piece is itself a spec, and the pieces are the user's text (names in tables)
    specs = PS.split_prior_specs(text)
    assert [PS.parse_prior(s) for s in specs] == expected


def test_a_json_mixture_keeps_its_text_as_its_name():
    text = '{"type": "mixture", "components": [[0.25, {"type": "point", "value": 0.2}], [0.75, {"type": "uniform", "low": 0.5, "high": 0.9}]]}'
    (spec,) = PS.split_prior_specs(text)
    assert spec == text
    p = PS.parse_prior(spec)
    # lower-tail CVaR at beta = 0.8: the worst 20% is the whole atom at 0.2
    assert p.cvar(0.8) == pytest.approx(0.2, abs=1e-15)
    assert p.cvar(0.5) == pytest.approx((0.25 * 0.2 + 0.25 * (0.5 + 0.5 + 0.4 / 3) / 2) / 0.5, abs=1e-12)


def test_records_and_python_parse_the_same_way():
    for p in (F.NOMINAL, F.ADVERSE, F.Empirical([0.2, 0.4]), F.PointMass(0.3)):
        d = p.to_dict()
        assert PS.parse_prior(d) == PS.parse_prior(json.dumps(d)) == PS.prior_from_dict(d)
        assert PS.parse_priors([d, json.dumps(d)]) == [PS.prior_from_dict(d)] * 2


@pytest.mark.parametrize("text, message", [
    ("", "must name at least one prior"),
    (",", "must name at least one prior"),
    ('nominal,{"type": "normal", "mean": 0.7', "invalid JSON at character"),
    ('{"type": "point", "value": 0.3} adverse', "expected ','"),
    ("[1, 2]", "a JSON list must hold prior specs"),
    ("normal:0.7,0.1,slippery", "cannot parse prior 'slippery'"),
])
def test_parse_priors_rejects(text, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        PS.parse_priors(text)


@pytest.mark.parametrize("d, field", [
    ({"type": "normal"}, "'mean'"),
    ({"type": "normal", "mean": 0.7}, "'std'"),
    ({"type": "uniform", "high": 0.3}, "'low'"),
    ({"type": "point"}, "'value'"),
    ({"type": "empirical"}, "'samples'"),
    ({"type": "empirical", "samples": "0.3"}, "'samples'"),
    ({"type": "empirical", "samples": ["a"]}, "'samples'"),
    ({"type": "mixture"}, "'components'"),
    ({"type": "mixture", "components": 3}, "'components'"),
    ({"type": "mixture", "components": [[1.0]]}, "'components'"),
    ({"type": "mixture", "components": [[1.0, "nominal"]]}, "'type' key"),
    ({"type": "scipy"}, "'name'"),
    ({"type": "scipy", "name": "nope"}, "'name'"),
    ({"type": "scipy", "name": "gamma", "args": [-1.0]}, "scipy.stats.gamma refuses"),
    ({"type": "scipy", "name": "gamma", "args": 3}, "'args'"),
    ({"type": "normal", "mean": "a", "std": 0.1}, "mean must be a finite number"),
    ({"type": "cauchy"}, "unknown prior type 'cauchy'"),
    ({"mean": 0.7}, "'type' key"),
    ([1, 2], "'type' key"),
])
def test_prior_from_dict_names_the_field(d, field):
    with pytest.raises(ValueError, match=re.escape(field)):
        PS.prior_from_dict(d)
    with pytest.raises(ValueError, match=re.escape(field)):
        PS.parse_prior(json.dumps(d))


@pytest.mark.parametrize("spec", [None, 0.7, ["nominal"], b"nominal"])
def test_parse_prior_refuses_other_types(spec):
    with pytest.raises(ValueError, match="a prior must be a Prior, a dict or a string"):
        PS.parse_prior(spec)
