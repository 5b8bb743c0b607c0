"""Grasp quality metrics under friction uncertainty (paper sections ``sec:bkgd``-``sec:theory``).

All functions take the contacts as a :class:`~firmopt.wrench.ContactSet`, a
:class:`~firmopt.grasp.Grasp` or a prebuilt :class:`~firmopt.wrench.WrenchBasis` and the wrench
convention (``n_edges``, ``normalization``, ``torque_scale``, ``wrench_space``; see
:mod:`firmopt.wrench`). ``wrench_space="linf"`` measures the margins in the L-infinity space (the
Minkowski sum of the contacts' cones: 0 outside force closure, see :mod:`firmopt.inscribed`);
force closure, and so ``mu_star``, ``beta_c`` and the sign of every margin, is the same in both
spaces, and ``l_star`` is FRoGGeR's metric on the L1 space whatever the wrench space.

Names from the paper:

``eps(mu)``
    the *signed* Ferrari-Canny margin: inscribed radius of the grasp wrench space ``W(mu)`` when
    the origin is interior, minus the origin-to-hull distance otherwise (0 on the boundary).
``v_beta``
    the risk-adjusted friction ``CVaR_beta(mu)`` of the prior (:meth:`Prior.cvar`).
``eps_beta``
    the risk-adjusted margin ``eps(v_beta)``; ``eps_beta > 0`` certifies force closure with
    probability at least ``beta`` (paper Cor. 1).
``q_beta``
    the CVaR margin ``Q_beta = CVaR_beta(eps(mu))`` (paper eq. ``eq:Qbeta``; Thm. 3 certificate).
``l_star``, ``l_star_beta``
    FRoGGeR's min-weight metric at ``mu`` and at ``v_beta``.
``mu_star``
    the critical friction ``inf{mu : eps(mu) > 0}`` (``inf`` if never force-closed).
``beta_c``
    the critical confidence: the largest ``beta`` with ``eps_beta > 0``.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from typing import Any, Sequence

import numpy as np

from .friction import MAX_SAMPLES, Prior, check_beta, check_friction

from .prior_specs import parse_prior
from .eps_pieces import PiecewiseEps
from .inscribed import DEFAULT_TOL, RadiusResult, signed_radius
from .programs import min_weight
from .solvers import DEFAULT_QP_SOLVER, default_lp_solver
from .validation import check_choice, check_int, check_number
from .wrench import WRENCH_SPACES, ContactSet, WrenchBasis

__all__ = [
    "basis_of",
    "eps",
    "eps_result",
    "eps_curve",
    "eps_beta",
    "q_beta",
    "l_star",
    "l_star_beta",
    "mu_star",
    "beta_c",
    "force_closed",
    "MU_MAX",
    "Q_BETA_METHODS",
    "ON_UNCERTAIN",
    "UncertainValueWarning",
    "UncertainValueError",
]

#: What the scalar entry points (:func:`eps`, :func:`eps_beta`, :func:`eps_curve`, :func:`q_beta`) do
#: with a value that is not certified (status ``uncertain``, or an interval wider than
#: ``CERTIFIED_WIDTH`` and ``CERTIFIED_RELATIVE`` times the value): warn (default), raise :class:`UncertainValueError`, or stay quiet
#: (:func:`eps_result` and :func:`firmopt.certify` report the status instead).
ON_UNCERTAIN = ("warn", "raise", "ignore")


class UncertainValueWarning(UserWarning):
    """A metric's value that the back end could not certify (see :data:`ON_UNCERTAIN`)."""


class UncertainValueError(ArithmeticError):
    """Raised instead of :class:`UncertainValueWarning` with ``on_uncertain="raise"``."""


#: A value counts as certified when its interval is at most this wide, absolutely or relative to it.
CERTIFIED_WIDTH, CERTIFIED_RELATIVE = 1e-9, 1e-7


def _checked(r: RadiusResult, on_uncertain: str, what: str) -> float:
    """``r.value`` after warning or raising (``on_uncertain``) when it is not certified: the sign
    is uncertain, or the interval is wider than ``CERTIFIED_WIDTH`` and ``CERTIFIED_RELATIVE |value|``."""
    wide = r.upper - r.lower > max(CERTIFIED_WIDTH, CERTIFIED_RELATIVE * abs(r.value))
    if on_uncertain != "ignore" and (r.status == "uncertain" or wide):
        why = ("the sign is not certified" if r.status == "uncertain" else
               f"the value is certified only to {r.upper - r.lower:.2g}")
        message = (f"{what} = {r.value:.6g} from back end {r.qp_solver}: {why} (interval [{r.lower:.6g}, "
                   f"{r.upper:.6g}]); use eps_result() for the status, or another qp_solver")
        if on_uncertain == "raise":
            raise UncertainValueError(message)
        warnings.warn(message, UncertainValueWarning, stacklevel=3)
    return r.value

#: How :func:`q_beta` integrates: the exact 1-D quadrature or the paper's Monte Carlo estimator.
Q_BETA_METHODS = ("exact", "mc")
#: Largest friction searched for ``mu_star``; beyond it a grasp counts as never force-closed.
MU_MAX = 1e4
#: A critical friction found below this is reported as 0: there ``l_star(mu) ~ mu`` is comparable
#: to the LPs' round-off (1e-10), so the root is not resolved better.
ZERO_RESOLUTION = 1e-8


def basis_of(contacts: Any, n_edges: int = 8, normalization: str = "unit_normal", torque_scale: float = 1.0,
             wrench_space: str | None = None) -> WrenchBasis:
    """The wrench basis of a ContactSet / Grasp (a WrenchBasis is returned unchanged, or with its
    convention's ``wrench_space`` replaced when one is given; None: the basis's own, else L1)."""
    if wrench_space is not None:
        check_choice(wrench_space, "wrench_space", WRENCH_SPACES)
    if isinstance(contacts, WrenchBasis):
        if wrench_space is None or wrench_space == contacts.convention.wrench_space:
            return contacts
        return dataclasses.replace(contacts, convention=dataclasses.replace(contacts.convention,
                                                                            wrench_space=wrench_space))
    cs = getattr(contacts, "contacts", contacts)  # a Grasp record holds its ContactSet
    if not isinstance(cs, ContactSet):
        raise ValueError(f"contacts must be a ContactSet, a Grasp or a WrenchBasis, got {type(contacts).__name__}")
    return cs.basis(n_edges=n_edges, normalization=normalization, torque_scale=torque_scale,
                    wrench_space=wrench_space or "l1")


def eps_result(
    contacts: Any,
    mu: float,
    n_edges: int = 8,
    normalization: str = "unit_normal",
    torque_scale: float = 1.0,
    method: str = "qhull",
    qp_solver: str = DEFAULT_QP_SOLVER,
    lp_solver: str | None = None,
    tol: float = DEFAULT_TOL,
    wrench_space: str | None = None,
    expect_interior: bool = False,
) -> RadiusResult:
    """Signed Ferrari-Canny margin at friction ``mu`` with its provenance (method, back ends,
    certified interval, classification); see :func:`firmopt.inscribed.signed_radius`.
    ``wrench_space`` (``"l1"`` or ``"linf"``; None: a basis's own, else ``"l1"``) picks the space;
    ``expect_interior`` only orders the work (hull before the exterior QP), never the answer."""
    B = basis_of(contacts, n_edges, normalization, torque_scale, wrench_space)
    return signed_radius(B.W(mu), method=method, qp_solver=qp_solver, lp_solver=lp_solver, tol=tol,
                         wrench_space=B.convention.wrench_space, n_contacts=B.n_contacts,
                         expect_interior=expect_interior)


def eps(contacts: Any, mu: float, n_edges: int = 8, on_uncertain: str = "warn", **kwargs) -> float:
    """Signed Ferrari-Canny margin ``eps(mu)`` (see :func:`eps_result` for the options).

    A value the back end could not certify warns (:class:`UncertainValueWarning`), raises or passes
    quietly, as ``on_uncertain`` says (:data:`ON_UNCERTAIN`).
    """
    check_choice(on_uncertain, "on_uncertain", ON_UNCERTAIN)
    return _checked(eps_result(contacts, mu, n_edges, **kwargs), on_uncertain, f"eps({mu:g})")


def eps_curve(contacts: Any, mus: Sequence[float], n_edges: int = 8, on_uncertain: str = "warn",
              **kwargs) -> np.ndarray:
    """``eps(mu)`` on a grid of frictions (the wrench basis is built once; ``on_uncertain`` as in :func:`eps`)."""
    check_choice(on_uncertain, "on_uncertain", ON_UNCERTAIN)
    B = basis_of(contacts, n_edges, kwargs.pop("normalization", "unit_normal"), kwargs.pop("torque_scale", 1.0),
                 kwargs.pop("wrench_space", None))
    return np.array([_checked(eps_result(B, m, **kwargs), on_uncertain, f"eps({m:g})") for m in mus], dtype=float)


def eps_beta(contacts: Any, prior: Prior | str, beta: float = 0.9, n_edges: int = 8, **kwargs) -> float:
    """Risk-adjusted margin ``eps_beta = eps(v_beta)``, ``v_beta = prior.cvar(beta)`` (a prior or
    any spec of :func:`firmopt.prior_specs.parse_prior`; options as in :func:`eps`)."""
    return eps(contacts, parse_prior(prior).cvar(check_beta(beta)), n_edges, **kwargs)


def force_closed(contacts: Any, mu: float, n_edges: int = 8, qp_solver: str = DEFAULT_QP_SOLVER,
                 lp_solver: str | None = None, **basis_kw) -> bool:
    """Force closure at ``mu`` by the min-weight LP: ``l_star(mu) > 0`` and ``rank W(mu) = 6``
    (``l_star > 0`` alone only says the origin is in the *relative* interior)."""
    W = basis_of(contacts, n_edges, **basis_kw).W(mu)
    if np.linalg.svd(W, compute_uv=False)[-1] <= DEFAULT_TOL:
        return False
    return min_weight(W, _lp(qp_solver, lp_solver)).value > DEFAULT_TOL


def _lp(qp_solver: str, lp_solver: str | None) -> str:
    return default_lp_solver(qp_solver) if lp_solver is None else lp_solver


def q_beta(
    contacts: Any,
    prior: Prior | str,
    beta: float = 0.9,
    method: str = "exact",
    n_edges: int = 8,
    n_samples: int = 200_000,
    rng: Any = None,
    mu_star_value: float | None = None,
    on_uncertain: str = "warn",
    **kwargs,
) -> float:
    """CVaR margin ``Q_beta = CVaR_beta(eps(mu))``.

    ``method="exact"`` uses that ``eps(., mu)`` is non-decreasing (the wrench spaces nest), so the
    worst tail of ``eps`` is ``eps`` of the worst tail of ``mu``: a 1-D integral over the prior's
    lower tail (adaptive quadrature split at ``mu_star``, atoms summed exactly; see
    :meth:`Prior.tail_mean`). Above ``mu_star`` (L1 space, ``radius_method="qhull"``) the
    integrand is the piecewise-smooth ``eps`` of :class:`firmopt.eps_pieces.PiecewiseEps` (a few
    hulls at its kinks, which become breakpoints); below ``mu_star``, in the L-infinity space and
    with ``radius_method="lp"`` every quadrature node is a signed radius. ``method="mc"`` is the paper's estimator: sort ``eps`` over
    ``n_samples`` friction draws and average the worst ``ceil((1-beta) n)``. Options of each
    ``eps`` evaluation (``radius_method``, ``qp_solver``, ``lp_solver``, ``tol``) pass through.
    ``mu_star_value``, the grasp's critical friction when already known, spares ``"exact"`` its LPs.
    An ``eps`` value that is not certified warns or raises as ``on_uncertain`` says (:func:`eps`).
    """
    b = check_beta(beta)
    check_choice(on_uncertain, "on_uncertain", ON_UNCERTAIN)
    prior = parse_prior(prior)
    check_choice(method, "method", Q_BETA_METHODS)
    basis_kw = {k: kwargs.pop(k) for k in ("normalization", "torque_scale", "wrench_space") if k in kwargs}
    if "radius_method" in kwargs:  # the inscribed-radius method ("qhull"/"lp") of each eps
        kwargs["method"] = kwargs.pop("radius_method")
    B = basis_of(contacts, n_edges, **basis_kw)
    if method == "exact":
        if mu_star_value is None:
            ms = mu_star(B, lp_solver=kwargs.get("lp_solver"), qp_solver=kwargs.get("qp_solver", DEFAULT_QP_SOLVER))
        else:
            ms = float(mu_star_value)
        kinks = [ms] if math.isfinite(ms) else []
        exact = lambda m: _checked(eps_result(B, m, **kwargs), on_uncertain, f"eps({m:g})")
        if B.convention.wrench_space == "l1" and kwargs.get("method", "qhull") == "qhull":
            # above mu_star: eps piecewise smooth between a few hulls (firmopt.eps_pieces)
            g = PiecewiseEps(B, max(prior.tail_lower, ms), prior.var(b), exact, kwargs.get("tol", DEFAULT_TOL),
                             prior, 1.0 - b)
            return prior.tail_mean(g, b, [*kinks, *g.breakpoints])
        return prior.tail_mean(exact, b, kinks)
    samples = np.sort(prior.sample(check_int(n_samples, "n_samples", low=1, high=MAX_SAMPLES), rng))
    k = int(math.ceil((1.0 - b) * samples.size))
    # eps is non-decreasing in mu: the worst k margins are those of the k lowest frictions
    tail, counts = np.unique(samples[:k], return_counts=True)
    values = np.array([_checked(eps_result(B, m, **kwargs), on_uncertain, f"eps({m:g})") for m in tail])
    return float(np.sum(values * counts) / k)


def l_star(contacts: Any, mu: float, n_edges: int = 8, qp_solver: str = DEFAULT_QP_SOLVER,
           lp_solver: str | None = None, **basis_kw) -> float:
    """FRoGGeR's min-weight metric ``l_star(mu)`` (signed: negative when the origin is outside the
    hull, ``-inf`` when it is outside its affine hull, e.g. one contact; ``nan`` if the LP failed).

    Multiply by ``m = n_c n_s`` for FRoGGeR's normalized value in [0, 1] (when positive).
    """
    B = basis_of(contacts, n_edges, **basis_kw)
    return min_weight(B.W(mu), _lp(qp_solver, lp_solver)).value


def l_star_beta(contacts: Any, prior: Prior | str, beta: float = 0.9, n_edges: int = 8, **kwargs) -> float:
    """Risk-adjusted min-weight ``l_star(v_beta)`` (``prior`` as in :func:`eps_beta`)."""
    return l_star(contacts, parse_prior(prior).cvar(check_beta(beta)), n_edges, **kwargs)


#: Smallest ``l_star`` of the row-orthonormalized min-weight LP that counts as force-closed in
#: :func:`mu_star` (and at least 100 times the LP's residual, so the weights certify closure: a
#: correction of the residual's size keeps them positive). On a boundary plateau (the origin on the
#: hull's boundary over a range of friction) the exact value is 0 and the back ends return
#: round-off of either sign (~1e-17); just past the critical friction it grows like
#: ``c (mu - mu_star)`` (DAQP's proximal LP underestimates small values, its weights stay valid).
CLOSURE_TOL = 1e-14


def _closure_margin(B: WrenchBasis, mu: float, lp: str, qp: str) -> float:
    """``l_star(mu)`` minus its certification threshold (positive: certified force-closed).

    The min-weight LP is posed on an orthonormal basis of W(mu)'s rows (the same feasible set:
    ``W a = 0`` iff ``V' a = 0`` for ``W = U S V'`` of rank 6, so the same value), whose residuals
    are then in the units of the weights. -1 outside the affine hull. (Near ``mu = 0``, where
    ``W`` is nearly rank-deficient, the LP is posed on ``W`` itself.)"""
    W = B.W(mu)
    _, sv, Vt = np.linalg.svd(W, full_matrices=False)
    # whitened unless W is nearly rank-deficient (mu ~ 0), where V' would amplify round-off
    r = min_weight(Vt if sv[-1] > 1e-6 * sv[0] else W, lp, fallback=False, refine=False)
    if r.status == "infeasible":
        return -1.0  # outside the affine hull: certainly not closed
    if r.status == "failed":  # the LP engine did not answer: the (exact) signed radius decides
        return signed_radius(W, qp_solver=qp, lp_solver=lp).value - DEFAULT_TOL
    return r.value - max(CLOSURE_TOL, 100.0 * r.residual)


def mu_star(
    contacts: Any,
    n_edges: int = 8,
    lp_solver: str | None = None,
    qp_solver: str = DEFAULT_QP_SOLVER,
    xtol: float = 1e-10,
    bracket: tuple[float, float] | None = None,
    **basis_kw,
) -> float:
    """Critical friction ``mu_star = inf{mu : eps(mu) > 0}`` (``inf`` if never force-closed).

    Force closure is monotone in ``mu`` (the wrench spaces nest) and, the rank of ``W(mu)`` being
    6, it holds exactly when the min-weight LP value ``l_star(mu)`` is positive, so ``mu_star`` is
    found on LPs alone (no convex hulls): a friction is closed when the LP's weights certify
    ``l_star > 0`` (above :data:`CLOSURE_TOL` and its residual).
    ``l_star`` is exactly 0 over a *boundary plateau* (the origin on the hull's boundary for a range
    of friction before it enters the interior), so the sign change searched is that of the
    *certified* margin (``l_star`` minus its certification threshold): flat and negative across a
    plateau, positive past ``mu_star``. Brent's method finds it to ``xtol`` (its bisection safeguard
    crosses a plateau, its interpolation converges superlinearly elsewhere); a grasp closed at
    :data:`ZERO_RESOLUTION` is reported as 0. ``bracket=(lo, hi)``, ``lo`` open and ``hi`` closed,
    skips the bracketing LPs
    (a wrong bracket is ignored). The same for both wrench spaces (``wrench_space`` is accepted and
    ignored): the origin is interior to the L-infinity sum exactly when it is interior to the hull.
    """
    xtol = check_number(xtol, "xtol", low=0.0, high=1.0, low_open=True)
    if bracket is not None:
        if not isinstance(bracket, (tuple, list)) or len(bracket) != 2:
            raise ValueError(f"bracket must be a pair (lo, hi) of frictions, got {bracket!r}")
        bracket = (check_friction(bracket[0], "bracket[0]"), check_friction(bracket[1], "bracket[1]"))
    lp = _lp(qp_solver, lp_solver)
    B = basis_of(contacts, n_edges, **basis_kw)
    # rank(W(mu)) is the same for every mu > 0 (the +-t_ij pairs span n_i and t_ij): check once
    if np.linalg.svd(B.W(1.0), compute_uv=False)[-1] <= DEFAULT_TOL:
        return math.inf

    seen: dict[float, float] = {}  # brentq re-evaluates the bracket's ends

    def f(m: float) -> float:
        if m not in seen:
            seen[m] = _closure_margin(B, m, lp, qp_solver)
        return seen[m]

    if bracket is not None:
        lo, hi = map(float, bracket)
        f_lo, f_hi = f(lo), f(hi)
        if not (0.0 <= lo < hi and f_lo <= 0.0 < f_hi):
            return mu_star(B, lp_solver=lp, qp_solver=qp_solver, xtol=xtol)
    else:
        f_zero = f(ZERO_RESOLUTION)
        if f_zero > 0.0:
            # closed at the resolution of the LPs' round-off: reported as 0. E.g. the origin a
            # strictly positive combination of the normal wrenches: with the symmetric cone edges
            # (sum_j t_ij = 0) the same weights balance W(mu) for every mu, so, rank W(mu) being 6
            # for mu > 0, closed for every mu > 0 (opposed normals; l_star saturates); or the
            # origin on the boundary of the normals' hull and closed for every mu > 0. One LP (the
            # degenerate LP at mu = 0 itself, every edge of a contact equal, is never posed).
            return 0.0
        lo, f_lo, hi = ZERO_RESOLUTION, f_zero, 1.0
        f_hi = f(hi)
        while f_hi <= 0.0:
            if hi >= MU_MAX:
                return math.inf
            lo, f_lo, hi = hi, f_hi, min(hi * 8.0, MU_MAX)
            f_hi = f(hi)
    # Brent's method on the certified margin: flat (-CLOSURE_TOL) across a boundary plateau,
    # growing past mu_star; its bisection safeguard crosses the plateau, its interpolation the rest
    from scipy.optimize import brentq

    hi = float(brentq(f, lo, hi, xtol=xtol, rtol=4.0 * np.finfo(float).eps))
    return 0.0 if hi <= ZERO_RESOLUTION else float(hi)  # near 0 the LPs' round-off (~1e-10) decides


def beta_c(contacts: Any, prior: Prior | str, n_edges: int = 8, mu_star_value: float | None = None, **kwargs) -> float:
    """Critical confidence: the largest ``beta`` with ``eps_beta > 0``, i.e. ``v_beta > mu_star``.

    ``v_beta`` falls continuously from ``E[mu]`` (beta -> 0) to ``ess inf mu`` (beta -> 1), so
    ``beta_c`` solves ``v_beta = mu_star``; it is 1.0 when ``mu_star`` is below the essential
    infimum and 0.0 when ``mu_star`` is at or above the mean.
    """
    ms = mu_star(contacts, n_edges, **kwargs) if mu_star_value is None else float(mu_star_value)
    return beta_c_from_mu_star(parse_prior(prior), ms)


def beta_c_from_mu_star(prior: Prior, ms: float) -> float:
    """``beta_c`` of a grasp with critical friction ``ms`` under ``prior``."""
    if ms < prior.ess_inf:
        return 1.0
    if not ms < prior.mean:
        return 0.0
    from scipy.optimize import brentq

    lo, hi = 1e-12, 1.0 - 1e-12
    g = lambda b: prior.cvar(b) - ms  # noqa: E731  (non-increasing in b)
    if g(hi) > 0.0:
        return 1.0
    if g(lo) <= 0.0:
        return 0.0
    return float(brentq(g, lo, hi, xtol=1e-12, rtol=1e-12))
