"""Friction priors: the distributions of the Coulomb coefficient and the paper's presets.

Every prior implements the interface of :class:`firmopt.prior_base.Prior` (``cdf``, ``ppf``,
``sample``, ``mean``, ``ess_inf``, ``var(beta)``, ``cvar(beta)``, ``tail_mean``; conventions and the
closed-form CVaR there). :class:`Normal` (truncated), :class:`Uniform`, :class:`PointMass`,
:class:`Empirical` and :class:`Mixture` have closed forms; only :class:`FromScipy` integrates
numerically. :data:`NOMINAL` and :data:`ADVERSE` are the paper's two priors.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np
from scipy import integrate, special

from .prior_base import MAX_SAMPLES, MU_LIMIT, Prior, check_beta, check_friction, integrate_split
from .validation import check_positive

__all__ = [
    "Prior",
    "Normal",
    "Uniform",
    "PointMass",
    "Empirical",
    "Mixture",
    "FromScipy",
    "NOMINAL",
    "ADVERSE",
    "PRESETS",
    "check_beta",
    "check_friction",
    "MU_LIMIT",
    "MAX_SAMPLES",
]


@dataclass(frozen=True)
class Normal(Prior):
    """Normal prior ``N(mean, std^2)`` truncated to ``mu >= 0`` (exact, not clipped).

    Parameters
    ----------
    mean : float
        Location of the untruncated normal (>= 0).
    std : float
        Scale of the untruncated normal (> 0).

    Notes
    -----
    With ``a = -mean/std`` and ``Z = 1 - Phi(a)`` the truncated CDF is
    ``(Phi((x - mean)/std) - Phi(a)) / Z`` and ``E[mu; mu < q] = (mean (Phi(b) - Phi(a)) -
    std (phi(b) - phi(a))) / Z`` with ``b = (q - mean)/std``. The attributes ``mean``/``std``
    are the parameters; the truncated distribution's own mean is :attr:`mean_value`.
    """

    loc: float
    scale: float

    def __init__(self, mean: float, std: float):
        object.__setattr__(self, "loc", check_friction(mean, "mean"))
        s = check_friction(std, "std")
        if s == 0.0:
            raise ValueError("std must be > 0 (use PointMass(mean) for a degenerate prior), got 0")
        object.__setattr__(self, "scale", s)

    @property
    def _a(self) -> float:
        return -self.loc / self.scale

    @property
    def _z(self) -> float:
        return float(special.ndtr(-self._a))  # P[N >= 0] >= 0.5 since mean >= 0

    def _cdf(self, x: np.ndarray) -> np.ndarray:
        b = (np.maximum(x, 0.0) - self.loc) / self.scale
        # 1 - F(x) = (1 - Phi(b)) / Z is the well-conditioned form in the upper tail.
        return np.where(x < 0.0, 0.0, 1.0 - special.ndtr(-b) / self._z)

    def _ppf(self, u: np.ndarray) -> np.ndarray:
        z, pa = self._z, float(special.ndtr(self._a))
        lower = self.loc + self.scale * special.ndtri(np.minimum(pa + u * z, 1.0))
        upper = self.loc - self.scale * special.ndtri(np.maximum((1.0 - u) * z, 0.0))
        x = np.where(u <= 0.5, lower, upper)
        return np.maximum(x, 0.0)

    def _tail(self, q: float) -> tuple[float, float]:
        if q <= 0.0:
            return 0.0, 0.0
        a, b, z = self._a, (q - self.loc) / self.scale, self._z
        mass = float(special.ndtr(b) - special.ndtr(a))
        pdf = lambda t: math.exp(-0.5 * t * t) / math.sqrt(2.0 * math.pi)  # noqa: E731
        pe = self.loc * mass - self.scale * (pdf(b) - pdf(a))
        return mass / z, pe / z

    def _pdf(self, x: float) -> float:
        t = (x - self.loc) / self.scale
        return math.exp(-0.5 * t * t) / (math.sqrt(2.0 * math.pi) * self.scale * self._z) if x >= 0.0 else 0.0

    @property
    def tail_lower(self) -> float:
        """``max(0, mean - 9 std)``: the probability below it (< 2e-19) is neglected by :meth:`tail_mean`."""
        return max(0.0, self.loc - 9.0 * self.scale)

    def _expect_below(self, g, q, breakpoints):
        lo = self.tail_lower
        return integrate_split(lambda x: g(x) * self._pdf(x), lo, q, breakpoints) if q > lo else 0.0

    @property
    def mean(self) -> float:
        """Mean of the truncated normal ``E[mu]``."""
        a = self._a
        return float(self.loc + self.scale * math.exp(-0.5 * a * a) / math.sqrt(2 * math.pi) / self._z)

    @property
    def std(self) -> float:
        """The ``std`` parameter (scale of the untruncated normal)."""
        return self.scale

    @property
    def ess_inf(self) -> float:
        return 0.0

    def describe(self) -> str:
        return f"N({self.loc:g}, {self.scale:g}^2)"

    def __repr__(self) -> str:
        return f"Normal(mean={self.loc!r}, std={self.scale!r})"

    def to_dict(self) -> dict:
        return {"type": "normal", "mean": self.loc, "std": self.scale}


@dataclass(frozen=True)
class Uniform(Prior):
    """Uniform prior on ``[low, high]`` with ``0 <= low < high``."""

    low: float
    high: float

    def __post_init__(self):
        low = check_friction(self.low, "low")
        high = check_friction(self.high, "high")
        if not high > low:
            raise ValueError(f"high must be > low (use PointMass for a degenerate prior), got low={low}, high={high}")
        object.__setattr__(self, "low", low)
        object.__setattr__(self, "high", high)

    def _cdf(self, x: np.ndarray) -> np.ndarray:
        return np.clip((x - self.low) / (self.high - self.low), 0.0, 1.0)

    def _ppf(self, u: np.ndarray) -> np.ndarray:
        return self.low + u * (self.high - self.low)

    def _tail(self, q: float) -> tuple[float, float]:
        t = min(max(q, self.low), self.high)
        p = (t - self.low) / (self.high - self.low)
        return p, p * 0.5 * (self.low + t)

    def _expect_below(self, g, q, breakpoints):
        width = self.high - self.low
        return integrate_split(lambda x: g(x) / width, self.low, min(q, self.high), breakpoints)

    @property
    def mean(self) -> float:
        return 0.5 * (self.low + self.high)

    @property
    def ess_inf(self) -> float:
        return self.low

    def describe(self) -> str:
        return f"U({self.low:g}, {self.high:g})"

    def to_dict(self) -> dict:
        return {"type": "uniform", "low": self.low, "high": self.high}


@dataclass(frozen=True)
class PointMass(Prior):
    """Degenerate prior: friction known exactly (``mu = value``). Reduces every risk margin to
    the nominal one (``v_beta = value`` for every beta)."""

    value: float

    def __post_init__(self):
        object.__setattr__(self, "value", check_friction(self.value, "value"))

    def _cdf(self, x: np.ndarray) -> np.ndarray:
        return (x >= self.value).astype(float)

    def _ppf(self, u: np.ndarray) -> np.ndarray:
        return np.full_like(u, self.value, dtype=float)

    def _tail(self, q: float) -> tuple[float, float]:
        return (1.0, self.value) if self.value < q else (0.0, 0.0)

    def _expect_below(self, g, q, breakpoints):
        return float(g(self.value)) if self.value < q else 0.0

    @property
    def mean(self) -> float:
        return self.value

    @property
    def ess_inf(self) -> float:
        return self.value

    def describe(self) -> str:
        return f"delta({self.value:g})"

    def to_dict(self) -> dict:
        return {"type": "point", "value": self.value}


@dataclass(frozen=True)
class Empirical(Prior):
    """Empirical prior: the uniform distribution over measured friction ``samples``.

    Every risk measure is exact for the empirical distribution (no smoothing).
    """

    samples: tuple[float, ...]
    _sorted: np.ndarray = field(init=False, repr=False, compare=False)

    def __init__(self, samples: Sequence[float] | np.ndarray):
        arr = np.asarray(samples, dtype=float).ravel()
        if arr.size == 0:
            raise ValueError("samples must contain at least one value")
        if np.any(~np.isfinite(arr)) or np.any(arr < 0.0) or np.any(arr > MU_LIMIT):
            raise ValueError(f"samples must be finite and in [0, {MU_LIMIT:g}] (friction is non-negative)")
        srt = np.sort(arr)
        srt.setflags(write=False)
        object.__setattr__(self, "samples", tuple(float(v) for v in arr))
        object.__setattr__(self, "_sorted", srt)

    def _cdf(self, x: np.ndarray) -> np.ndarray:
        return np.searchsorted(self._sorted, x, side="right") / self._sorted.size

    def _ppf(self, u: np.ndarray) -> np.ndarray:
        n = self._sorted.size
        idx = np.clip(np.ceil(u * n - 1e-12).astype(int) - 1, 0, n - 1)
        return self._sorted[idx]

    def _tail(self, q: float) -> tuple[float, float]:
        k = int(np.searchsorted(self._sorted, q, side="left"))
        n = self._sorted.size
        return k / n, float(self._sorted[:k].sum()) / n

    def _expect_below(self, g, q, breakpoints):
        below = self._sorted[self._sorted < q]
        values, counts = np.unique(below, return_counts=True)
        return float(sum(c * g(float(v)) for v, c in zip(values, counts)) / self._sorted.size)

    @property
    def mean(self) -> float:
        return float(self._sorted.mean())

    @property
    def ess_inf(self) -> float:
        return float(self._sorted[0])

    def describe(self) -> str:
        return f"Empirical(n={self._sorted.size})"

    def __repr__(self) -> str:
        return f"Empirical(n={self._sorted.size}, min={self._sorted[0]:g}, max={self._sorted[-1]:g})"

    def to_dict(self) -> dict:
        return {"type": "empirical", "samples": list(self.samples)}


@dataclass(frozen=True)
class Mixture(Prior):
    """Finite mixture ``sum_k w_k p_k`` of priors.

    Parameters
    ----------
    components : sequence of (weight, Prior)
        Weights must be positive and sum to 1 (within 1e-9).

    Notes
    -----
    The CDF, mean and tail expectations are weighted sums of the components' closed forms. The
    quantile is inverted exactly: piecewise linearly when every component is uniform or a point
    mass (the CDF is then piecewise linear), and otherwise by bisection on the closed-form CDF to
    machine precision.
    """

    components: tuple[tuple[float, Prior], ...]

    def __init__(self, components: Sequence[tuple[float, Prior]]):
        comps = []
        try:
            items = list(components)
        except TypeError:
            raise ValueError("components must be a sequence of (weight, prior) pairs") from None
        if not items:
            raise ValueError("components must contain at least one (weight, prior) pair")
        for item in items:
            try:
                w, p = item
            except (TypeError, ValueError):
                raise ValueError(f"each component must be a (weight, prior) pair, got {item!r}") from None
            if not isinstance(p, Prior):
                raise ValueError(f"mixture component must be a Prior, got {type(p).__name__}")
            comps.append((check_positive(w, "mixture weights"), p))
        total = sum(w for w, _ in comps)
        if abs(total - 1.0) > 1e-9:
            raise ValueError(f"mixture weights must sum to 1, got {total!r}")
        object.__setattr__(self, "components", tuple((w / total, p) for w, p in comps))

    def _cdf(self, x: np.ndarray) -> np.ndarray:
        return sum(w * p._cdf(x) for w, p in self.components)

    def _piecewise_linear(self) -> bool:
        return all(isinstance(p, (Uniform, PointMass)) for _, p in self.components)

    def _ppf(self, u: np.ndarray) -> np.ndarray:
        if self._piecewise_linear():
            return self._ppf_piecewise_linear(u)
        return self._ppf_bisect(u)

    def _breakpoints(self) -> np.ndarray:
        pts = []
        for _, p in self.components:
            pts.extend([p.low, p.high] if isinstance(p, Uniform) else [p.value])
        return np.unique(pts)

    def _ppf_piecewise_linear(self, u: np.ndarray) -> np.ndarray:
        """Exact inverse of the piecewise-linear CDF (vectorized over ``u``)."""
        xs = self._breakpoints()
        f_right = self._cdf(xs)  # F at each breakpoint (right-continuous)
        f_left = np.array([self._tail(x)[0] for x in xs])  # F just below each breakpoint
        # smallest breakpoint whose right value reaches u
        j = np.minimum(np.searchsorted(f_right, u - 1e-15, side="left"), xs.size - 1)
        lo = xs[np.maximum(j - 1, 0)]
        f_lo = f_right[np.maximum(j - 1, 0)]
        f_hi = f_left[j]
        span = f_hi - f_lo
        with np.errstate(divide="ignore", invalid="ignore"):
            linear = lo + np.where(span > 0.0, (u - f_lo) / span, 0.0) * (xs[j] - lo)
        # an atom at xs[j] jumps over u; otherwise u is reached on the linear piece below xs[j]
        out = np.where(u > f_left[j], xs[j], linear)
        return np.where(j == 0, xs[0], out)

    def _ppf_bisect(self, u: np.ndarray) -> np.ndarray:
        lo_b = min(p.ess_inf for _, p in self.components)
        hi_b = max(float(p._ppf(np.asarray(1.0))) for _, p in self.components)
        hi_b = hi_b if math.isfinite(hi_b) else max(
            float(p._ppf(np.asarray(1.0 - 1e-16))) for _, p in self.components
        )
        lo = np.full(u.shape, lo_b, dtype=float)
        hi = np.full(u.shape, hi_b, dtype=float)
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            reach = self._cdf(mid) >= u
            hi = np.where(reach, mid, hi)
            lo = np.where(reach, lo, mid)
            if np.all(np.nextafter(lo, np.inf) >= hi):
                break
        return np.where(u <= 0.0, lo_b, hi)

    def _tail(self, q: float) -> tuple[float, float]:
        p_sum, e_sum = 0.0, 0.0
        for w, p in self.components:
            pk, ek = p._tail(q)
            p_sum += w * pk
            e_sum += w * ek
        return p_sum, e_sum

    def _expect_below(self, g, q, breakpoints):
        return float(sum(w * p._expect_below(g, q, breakpoints) for w, p in self.components))

    @property
    def mean(self) -> float:
        return float(sum(w * p.mean for w, p in self.components))

    @property
    def ess_inf(self) -> float:
        return float(min(p.ess_inf for _, p in self.components))

    @property
    def tail_lower(self) -> float:
        return float(min(p.tail_lower for _, p in self.components))

    def describe(self) -> str:
        return " + ".join(f"{w:g} {p.describe()}" for w, p in self.components)

    def to_dict(self) -> dict:
        return {"type": "mixture", "components": [[w, p.to_dict()] for w, p in self.components]}


@dataclass(frozen=True)
class FromScipy(Prior):
    """Wrap any frozen continuous ``scipy.stats`` distribution whose support is ``mu >= 0``.

    The CVaR has no closed form in general; it is computed as ``1/(1-beta) int_0^{1-beta} ppf``
    with adaptive quadrature (tolerances 1e-13 absolute, 1e-12 relative), i.e. numerically exact;
    for ``1 - beta > 1/2`` as the mean minus the upper tail ``int_q^inf x pdf(x) dx``, where ``ppf``
    is singular.

    Examples
    --------
    >>> from scipy import stats
    >>> prior = FromScipy(stats.gamma(a=20.0, scale=0.035))
    """

    dist: Any

    def __post_init__(self):
        d = self.dist
        if not all(hasattr(d, a) for a in ("cdf", "ppf", "mean", "support")):
            raise ValueError("dist must be a frozen scipy.stats continuous distribution")
        if not hasattr(d.dist, "_pdf") and not hasattr(d, "pdf"):
            raise ValueError("dist must be a continuous scipy.stats distribution (with a pdf)")
        lower, _ = d.support()
        if not (lower >= 0.0):
            raise ValueError(
                f"dist support must start at >= 0 (friction is non-negative), got lower bound {lower}; "
                "truncate it first, e.g. scipy.stats.truncnorm"
            )

    def _cdf(self, x: np.ndarray) -> np.ndarray:
        return np.asarray(self.dist.cdf(x), dtype=float)

    def _ppf(self, u: np.ndarray) -> np.ndarray:
        return np.asarray(self.dist.ppf(u), dtype=float)

    def _tail(self, q: float) -> tuple[float, float]:  # continuous: P[mu < q] = F(q)
        p = float(self.dist.cdf(q))
        if p <= 0.0:
            return 0.0, 0.0
        if p <= 0.5:
            val, _ = integrate.quad(lambda u: float(self.dist.ppf(u)), 0.0, p, epsabs=1e-13, epsrel=1e-12, limit=200)
            return p, val
        # near p = 1 the quantile function is singular: E[mu; mu < q] = E[mu] - E[mu; mu >= q], the
        # upper tail integrated in mu (x pdf(x) decays), which stays accurate as beta -> 0
        upper, _ = integrate.quad(lambda x: x * float(self.dist.pdf(x)), q, np.inf, epsabs=1e-13, epsrel=1e-12,
                                  limit=200)
        return p, float(self.dist.mean()) - upper

    def _expect_below(self, g, q, breakpoints):
        lo = float(self.dist.ppf(0.0))
        return integrate_split(lambda x: g(x) * float(self.dist.pdf(x)), lo, q, breakpoints)

    @property
    def mean(self) -> float:
        return float(self.dist.mean())

    @property
    def ess_inf(self) -> float:
        return float(self.dist.support()[0])

    def describe(self) -> str:
        args = ", ".join(f"{a:g}" for a in self.dist.args)
        kw = ", ".join(f"{k}={v:g}" for k, v in self.dist.kwds.items())
        return f"{self.dist.dist.name}({', '.join(s for s in (args, kw) if s)})"

    def to_dict(self) -> dict:
        return {"type": "scipy", "name": self.dist.dist.name, "args": list(self.dist.args), "kwds": dict(self.dist.kwds)}


#: The paper's nominal prior: a tight Gaussian around rubber-on-plastic friction.
NOMINAL = Normal(0.7, 0.1)
#: The paper's adverse prior: half the mass in a slippery tail.
ADVERSE = Mixture([(0.5, Uniform(0.7, 1.0)), (0.5, Uniform(0.1, 0.3))])
#: Named presets accepted by :func:`firmopt.prior_specs.parse_prior` and the CLI.
PRESETS: dict[str, Prior] = {"nominal": NOMINAL, "adverse": ADVERSE}
