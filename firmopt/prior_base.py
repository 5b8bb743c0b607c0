"""The friction-prior interface and its lower-tail risk measures (the distributions: :mod:`firmopt.friction`).

A friction prior is a small immutable object describing the distribution of the Coulomb
coefficient ``mu >= 0``. Every prior offers the same interface:

``cdf(x)``, ``ppf(u)``, ``sample(n, rng)``, ``mean``, ``ess_inf``, ``var(beta)``, ``cvar(beta)``.

Conventions (paper eq. ``eq:cvardef``):

- ``ppf(u) = inf{x : F(x) >= u}`` (the left-continuous generalized inverse).
- ``var(beta)`` is the *lower* (1 - beta)-quantile, ``VaR_beta(mu) = F^-1(1 - beta)``.
- ``cvar(beta)`` is the lower-tail Conditional Value-at-Risk,
  ``CVaR_beta(mu) = 1/(1-beta) * int_0^{1-beta} F^-1(u) du``: the mean of the worst (lowest)
  (1 - beta)-fraction of friction outcomes. The paper calls it the *risk-adjusted friction*
  ``v_beta``; ``cvar(beta) <= var(beta)`` and both decrease as ``beta`` grows.

Closed forms are used for the truncated normal, the uniform, point masses, empirical samples and
mixtures of these: given the quantile ``q = var(beta)`` the CVaR is
``(E[mu; mu < q] + q * (1 - beta - P[mu < q])) / (1 - beta)``, which is exact for atoms too.
Only :class:`FromScipy` (an arbitrary continuous distribution) integrates its quantile function
numerically.
"""

from __future__ import annotations

from typing import Any, Callable, Sequence

import numpy as np
from scipy import integrate

from .validation import check_int, check_number

__all__ = ["Prior", "check_beta", "check_friction", "integrate_split", "MU_LIMIT", "MAX_SAMPLES",
           "QUAD_EPSABS", "QUAD_EPSREL"]


def check_beta(beta: float, name: str = "beta") -> float:
    """Return ``beta`` as a float after checking ``0 < beta < 1``.

    Raises
    ------
    ValueError
        If ``beta`` is not a finite number strictly between 0 and 1 (the message names ``name``).
    """
    return check_number(beta, name, low=0.0, high=1.0, low_open=True, high_open=True)


def _check_unit_interval(u: Any) -> np.ndarray:
    arr = np.asarray(u, dtype=float)
    if np.any(~np.isfinite(arr)) or np.any(arr < 0.0) or np.any(arr > 1.0):
        raise ValueError(f"u must lie in [0, 1], got {u!r}")
    return arr


#: Largest friction coefficient (and prior parameter) accepted: the documented range is
#: ``0 <= mu <= MU_LIMIT``. Real friction is below 10; the limit keeps every wrench matrix far from
#: overflow (``W'W`` of the distance QP) and the back ends well conditioned.
MU_LIMIT = 1e4
#: Most friction samples one call draws (:meth:`Prior.sample`, the Monte Carlo ``Q_beta``).
MAX_SAMPLES = 100_000_000
#: Values of :meth:`Prior.cvar` kept on a prior (the most recent betas).
CVAR_MEMO = 8


def check_friction(value: Any, name: str) -> float:
    """Return ``value`` as a float after checking it is a finite friction value in
    ``[0, MU_LIMIT]`` (friction is non-negative; the error names ``name`` and the range)."""
    return check_number(value, name, low=0.0, high=MU_LIMIT)


def _scalar_or_array(x: np.ndarray) -> float | np.ndarray:
    return float(x) if np.ndim(x) == 0 else x


class Prior:
    """Base class of friction priors (a distribution of the friction coefficient ``mu >= 0``).

    Subclasses implement ``_cdf``, ``_ppf``, ``mean``, ``ess_inf`` and ``_tail``; the base class
    provides validation, sampling by inversion and the VaR/CVaR formulas.
    """

    # -- to be provided by subclasses -------------------------------------------------------
    def _cdf(self, x: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def _ppf(self, u: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def _tail(self, q: float) -> tuple[float, float]:
        """Return ``(P[mu < q], E[mu; mu < q])`` (strict inequality, so atoms at ``q`` excluded)."""
        raise NotImplementedError  # pragma: no cover - abstract

    @property
    def mean(self) -> float:  # pragma: no cover - abstract
        """Expected friction ``E[mu]``."""
        raise NotImplementedError

    @property
    def ess_inf(self) -> float:  # pragma: no cover - abstract
        """Essential infimum of ``mu`` (the limit of ``cvar(beta)`` as ``beta -> 1``)."""
        raise NotImplementedError

    def to_dict(self) -> dict:  # pragma: no cover - abstract
        """JSON-serializable description (inverse of :func:`firmopt.prior_specs.prior_from_dict`)."""
        raise NotImplementedError

    # -- shared interface --------------------------------------------------------------------
    def cdf(self, x: Any) -> float | np.ndarray:
        """Cumulative distribution ``F(x) = P[mu <= x]``."""
        arr = np.asarray(x, dtype=float)
        if np.any(np.isnan(arr)):
            raise ValueError("x must not contain NaN")
        return _scalar_or_array(self._cdf(arr))

    def ppf(self, u: Any) -> float | np.ndarray:
        """Quantile function ``F^-1(u) = inf{x : F(x) >= u}`` for ``u`` in [0, 1]."""
        return _scalar_or_array(self._ppf(_check_unit_interval(u)))

    def sample(self, n: int, rng: Any = None) -> np.ndarray:
        """Draw ``n`` independent friction samples (by inversion of uniform variates).

        Parameters
        ----------
        n : int
            Number of samples (>= 0).
        rng : numpy.random.Generator or int or None
            Random generator or seed.
        """
        n = check_int(n, "n", low=0, high=MAX_SAMPLES)
        return np.asarray(self._ppf(np.random.default_rng(rng).random(n)), dtype=float)

    def var(self, beta: float) -> float:
        """Lower Value-at-Risk: the (1 - beta)-quantile ``F^-1(1 - beta)``."""
        b = check_beta(beta)
        return float(self._ppf(np.asarray(1.0 - b)))

    def cvar(self, beta: float) -> float:
        """Lower-tail CVaR at confidence ``beta``: the risk-adjusted friction ``v_beta``.

        ``v_beta = 1/(1-beta) int_0^{1-beta} F^-1(u) du``, evaluated in closed form from the
        quantile ``q = var(beta)`` as ``(E[mu; mu < q] + q (1 - beta - P[mu < q])) / (1 - beta)``.
        """
        b = check_beta(beta)
        # a prior is immutable: the last few values are kept on it (a pool certifies every grasp
        # at the same beta; beta_c's root search asks for many once each, hence the bound)
        memo = self.__dict__.setdefault("_cvar_memo", {}) if hasattr(self, "__dict__") else {}
        if b in memo:
            return memo[b]
        alpha = 1.0 - b
        q = self.var(b)
        p_below, pe_below = self._tail(q)
        value = (pe_below + q * (alpha - p_below)) / alpha
        # The tail mean lies between the infimum and the quantile; clip round-off only.
        value = float(min(max(value, self.ess_inf), q))
        if len(memo) >= CVAR_MEMO:
            del memo[next(iter(memo))]
        memo[b] = value
        return value

    @property
    def tail_lower(self) -> float:
        """Lowest friction at which :meth:`tail_mean` evaluates its function (its quadrature's
        lower end, atoms included): the essential infimum unless a subclass cuts a negligible tail."""
        return self.ess_inf

    def tail_mean(self, g: Callable[[float], float], beta: float, breakpoints: Sequence[float] = ()) -> float:
        """Lower-tail CVaR of ``g(mu)`` for a **non-decreasing** function ``g``.

        Because ``g`` preserves the order of outcomes, the worst (1 - beta)-fraction of ``g(mu)`` is
        ``g`` of the worst fraction of ``mu``:
        ``CVaR_beta(g(mu)) = (E[g(mu); mu < q] + g(q) (1 - beta - P[mu < q])) / (1 - beta)`` with
        ``q = var(beta)``. The tail expectation is a sum over atoms and adaptive quadrature over
        densities, split at ``breakpoints`` (kinks of ``g``), so no sampling is involved. With
        ``g(mu) = eps(mu)`` this is the paper's CVaR margin ``Q_beta``.
        """
        b = check_beta(beta)
        alpha = 1.0 - b
        q = self.var(b)
        p_below, _ = self._tail(q)
        below = self._expect_below(g, q, tuple(sorted(float(x) for x in breakpoints)))
        return float((below + g(q) * (alpha - p_below)) / alpha)

    def _expect_below(self, g: Callable[[float], float], q: float, breakpoints: tuple[float, ...]) -> float:
        """``E[g(mu); mu < q]``."""
        raise NotImplementedError  # pragma: no cover - abstract

    def describe(self) -> str:
        """Short human-readable description, e.g. ``N(0.7, 0.1^2)``."""
        return repr(self)

    def __str__(self) -> str:
        return self.describe()


#: Tolerances of the adaptive quadrature behind :meth:`Prior.tail_mean` (absolute, relative).
QUAD_EPSABS, QUAD_EPSREL = 1e-9, 1e-6


def integrate_split(f: Callable[[float], float], lo: float, hi: float, breakpoints: tuple[float, ...]) -> float:
    """Adaptive Gauss-Kronrod quadrature of ``f`` on [lo, hi], split at interior breakpoints."""
    if not hi > lo:
        return 0.0
    pts = [x for x in breakpoints if lo < x < hi]
    value, _ = integrate.quad(f, lo, hi, points=pts or None, epsabs=QUAD_EPSABS, epsrel=QUAD_EPSREL, limit=200)
    return float(value)
