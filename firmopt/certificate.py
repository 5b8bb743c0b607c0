"""Friction-risk certificates of grasps: :func:`certify` and the :class:`Certificate` record.

A certificate gathers every metric of :mod:`firmopt.metrics` for one grasp and one prior, and
records how each number was produced (wrench convention, method, back ends, tolerance), so a
stored certificate can be audited and reproduced. ``certified`` is the paper's certificate
``eps_beta > 0`` (classified with an explicit tolerance): force closure with probability at
least ``beta`` under the prior (paper Cor. 1).
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from typing import Any

from . import metrics
from .friction import Prior, check_beta
from .prior_specs import parse_prior
from .records import from_json_float
from .inscribed import DEFAULT_TOL, METHODS, check_generator_count
from .solvers import DEFAULT_QP_SOLVER, check_solver, default_lp_solver
from .validation import check_choice
from .wrench import check_mu

__all__ = ["Certificate", "certify", "CERTIFICATE_FIELDS", "CERTIFICATE_STATUSES"]

#: ``Certificate.status``: ``"ok"`` (every sign certified), or ``"uncertain"`` when a back end could
#: not certify the sign of ``eps_nom`` or ``eps_beta`` (their radius status was ``"uncertain"``,
#: see :data:`firmopt.inscribed.RADIUS_STATUSES`; ``notes`` say which and why).
CERTIFICATE_STATUSES = ("ok", "uncertain")


@dataclass(frozen=True)
class Certificate:
    """The friction-risk certificate of one grasp under one prior.

    Attributes
    ----------
    eps_nom : float
        Signed Ferrari-Canny margin at the nominal friction ``mu_nom``.
    eps_beta : float
        Risk-adjusted margin ``eps(v_beta)``.
    q_beta : float
        CVaR margin ``CVaR_beta(eps(mu))`` (``nan`` when not computed).
    l_star, l_star_beta : float
        FRoGGeR's min-weight at ``mu_nom`` and at ``v_beta``.
    mu_star : float
        Critical friction (``inf`` if never force-closed).
    beta_c : float
        Largest confidence with ``eps_beta > 0``.
    v_beta : float
        Risk-adjusted friction ``CVaR_beta(mu)`` of the prior.
    certified : bool
        ``eps_beta > tol`` (interior at ``v_beta``): force-closed with probability >= beta.
    status : str
        One of :data:`CERTIFICATE_STATUSES` (``"uncertain"``: a back end could not certify a sign,
        see ``notes``).
    radii : bool
        False for a sign-only certificate (``certify(..., radii=False)``): the margins are ``nan``
        (not computed) and ``certified`` is ``mu_star < v_beta``.
    convention : dict
        The wrench convention (:meth:`firmopt.wrench.Convention.to_dict`), its ``wrench_space``
        included (a record written before it existed loads as ``"l1"``; see :attr:`wrench_space`).
    """

    eps_nom: float
    eps_beta: float
    q_beta: float
    l_star: float
    l_star_beta: float
    mu_star: float
    beta_c: float
    v_beta: float
    certified: bool
    beta: float
    mu_nom: float
    prior: dict
    n_contacts: int
    convention: dict
    method: str
    qp_solver: str
    lp_solver: str
    tol: float
    q_beta_method: str | None
    status: str = "ok"
    notes: tuple[str, ...] = ()
    radii: bool = True
    grasp_id: str | None = None
    object: str | None = None
    hand: str | None = None
    elapsed: float = field(default=0.0, compare=False)

    @property
    def wrench_space(self) -> str:
        """The wrench space of the margins, ``"l1"`` or ``"linf"`` (from :attr:`convention`)."""
        return self.convention.get("wrench_space", "l1")

    @property
    def force_closed_nominal(self) -> bool:
        """``eps_nom > tol``: force-closed at the nominal friction."""
        return self.eps_nom > self.tol

    @property
    def friction_sensitive(self) -> bool:
        """Force-closed at ``mu_nom`` but not certified at ``v_beta`` (paper: loses closure in the
        adverse tail)."""
        return self.force_closed_nominal and not self.certified

    def to_dict(self) -> dict:
        d = asdict(self)
        d["notes"] = list(self.notes)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "Certificate":
        names = {f for f in cls.__dataclass_fields__}
        kw = {k: v for k, v in d.items() if k in names}
        for k in ("eps_nom", "eps_beta", "q_beta", "l_star", "l_star_beta", "mu_star", "beta_c", "v_beta"):
            kw[k] = from_json_float(kw.get(k))
        kw["notes"] = tuple(kw.get("notes", ()))
        if isinstance(kw.get("convention"), dict):  # records written before the wrench space was recorded: L1
            kw["convention"] = {**kw["convention"], "wrench_space": kw["convention"].get("wrench_space", "l1")}
        return cls(**kw)

    def __str__(self) -> str:
        def f(x: float) -> str:
            if not self.radii and math.isnan(x):
                return "not computed (sign-only certificate: certify(..., radii=True) computes it)"
            return f"{x:+.6g}" if math.isfinite(x) else str(x)

        lines = [
            f"Certificate (prior {parse_prior(self.prior).describe()}, beta={self.beta:g}, mu_nom={self.mu_nom:g}, "
            f"{self.n_contacts} contacts, {self.convention['n_edges']} edges, {self.convention['normalization']}, "
            f"{self.wrench_space})",
            f"  v_beta      {self.v_beta:.6g}",
            f"  eps_nom     {f(self.eps_nom)}",
            f"  eps_beta    {f(self.eps_beta)}",
            f"  q_beta      {f(self.q_beta)}" if self.q_beta_method is not None or not self.radii else
            "  q_beta      not computed (q_beta_method=None); certify(..., q_beta_method='exact'), or "
            "`firmopt certify --q-beta exact FILE` on the stored records",
            f"  l_star      {f(self.l_star)}",
            f"  l_star_beta {f(self.l_star_beta)}",
            f"  mu_star     {f(self.mu_star)}",
            f"  beta_c      {self.beta_c:.6g}",
            f"  certified   {'yes' if self.certified else 'no'}"
            + (f"  (status {self.status}: {'; '.join(self.notes)})" if self.status != "ok" else ""),
            f"  [{self.method}/{self.qp_solver}/{self.lp_solver}, tol {self.tol:g}]",
        ]
        return "\n".join(lines)


#: Column order of certificate tables.
CERTIFICATE_FIELDS = (
    "eps_nom", "eps_beta", "q_beta", "l_star", "l_star_beta", "mu_star", "beta_c", "v_beta", "certified",
)


def certify(
    contacts_or_grasp: Any,
    prior: Prior | str,
    beta: float = 0.9,
    mu_nom: float = 0.7,
    n_edges: int = 8,
    qp_solver: str = DEFAULT_QP_SOLVER,
    lp_solver: str | None = None,
    method: str = "qhull",
    normalization: str = "unit_normal",
    torque_scale: float = 1.0,
    q_beta_method: str | None = "exact",
    tol: float = DEFAULT_TOL,
    radii: bool = True,
    wrench_space: str | None = None,
) -> Certificate:
    """Certify a grasp against friction uncertainty.

    Parameters
    ----------
    contacts_or_grasp : ContactSet or Grasp
        The contacts (object frame, inward normals, torques about ``center``).
    prior : Prior or str
        Friction prior (or a spec accepted by :func:`firmopt.prior_specs.parse_prior`).
    beta : float
        Confidence level in (0, 1).
    mu_nom : float
        Nominal friction of ``eps_nom`` and ``l_star``.
    n_edges, normalization, torque_scale
        Wrench convention (recorded).
    wrench_space : {"l1", "linf"}, optional
        None: a WrenchBasis's own, else ``"l1"``. The space of the margins ``eps_nom``, ``eps_beta``, ``q_beta`` (recorded in the convention):
        ``"l1"``, the hull of the primitive wrenches (one budget of normal force shared by the
        contacts), or ``"linf"``, their Minkowski sum (each contact limited on its own; 0 outside
        force closure, see :mod:`firmopt.inscribed`). ``certified``, ``mu_star`` and ``beta_c``
        are the same in both (force closure is), and ``l_star`` is the L1 min-weight metric.
    qp_solver, lp_solver : str
        QP back end (outside distances) and LP back end (min-weight, ``mu_star``); ``lp_solver``
        defaults to ``qp_solver`` when it solves LPs, else HiGHS.
    method : {"qhull", "lp"}
        Inscribed-radius method.
    q_beta_method : {"exact", "mc", None}
        How to compute ``q_beta`` (None skips it: ``q_beta = nan``).
    tol : float
        Sign tolerance of every classification.
    radii : bool
        False gives the *sign-only* certificate for pool screening: ``certified`` (as
        ``mu_star < v_beta``), ``mu_star`` and ``beta_c`` from LPs alone, no hull; the margins
        (``eps_nom``, ``eps_beta``, ``l_star``, ``l_star_beta``, ``q_beta``) are ``nan`` and said
        not computed (``q_beta_method`` is then ignored).

    Returns
    -------
    Certificate
    """
    t0 = time.perf_counter()
    prior = parse_prior(prior)
    beta = check_beta(beta)
    mu_nom = check_mu(mu_nom, "mu_nom")
    check_choice(method, "method", METHODS)
    check_choice(q_beta_method, "q_beta_method", (*metrics.Q_BETA_METHODS, None))
    check_choice(radii, "radii", (True, False))
    qp = check_solver(qp_solver)
    lp = default_lp_solver(qp) if lp_solver is None else check_solver(lp_solver)
    B = metrics.basis_of(contacts_or_grasp, n_edges, normalization, torque_scale, wrench_space)
    radius_kw = dict(method=method, qp_solver=qp, lp_solver=lp, tol=tol)

    # before any LP: dense programs over thousands of generators would exhaust memory, not refuse
    check_generator_count(B.W(mu_nom).shape[1])
    v_beta = prior.cvar(beta)
    if not radii:
        return _sign_only(contacts_or_grasp, B, prior, beta, mu_nom, v_beta, method, qp, lp, tol, t0)
    l_nom = metrics.l_star(B, mu_nom, lp_solver=lp)
    l_beta = metrics.l_star(B, v_beta, lp_solver=lp)
    # a positive min-weight LP says the origin is very likely inside: build the hull first
    r_nom = metrics.eps_result(B, mu_nom, expect_interior=bool(l_nom > 0.0), **radius_kw)
    r_beta = metrics.eps_result(B, v_beta, expect_interior=bool(l_beta > 0.0), **radius_kw)
    # the one mu_star code path (metrics.mu_star, on LPs alone): the same answer as a direct call
    ms = metrics.mu_star(B, lp_solver=lp, qp_solver=qp)
    bc = metrics.beta_c_from_mu_star(prior, ms)
    qb = math.nan
    if q_beta_method is not None:
        qb = metrics.q_beta(B, prior, beta, method=q_beta_method, mu_star_value=ms, qp_solver=qp, lp_solver=lp,
                            on_uncertain="ignore",  # a certificate reports through its status
                            tol=tol, radius_method=method)

    notes = []
    for name, r in (("eps_nom", r_nom), ("eps_beta", r_beta)):
        if r.status == "uncertain":
            notes.append(f"{name}: back end {r.qp_solver} could not certify the sign (interval [{r.lower:.3g}, {r.upper:.3g}])")
        elif not r.accurate:
            notes.append(f"{name}: value accurate only to {r.upper - r.lower:.2g} ({r.qp_solver})")
    status = "uncertain" if any(r.status == "uncertain" for r in (r_nom, r_beta)) else "ok"
    g = contacts_or_grasp
    return Certificate(
        eps_nom=r_nom.value,
        eps_beta=r_beta.value,
        q_beta=qb,
        l_star=l_nom,
        l_star_beta=l_beta,
        mu_star=ms,
        beta_c=bc,
        v_beta=v_beta,
        certified=r_beta.status == "interior",
        beta=beta,
        mu_nom=mu_nom,
        prior=prior.to_dict(),
        n_contacts=B.n_contacts,
        convention=B.convention.to_dict(),
        method=method,
        qp_solver=qp,
        lp_solver=lp,
        tol=tol,
        q_beta_method=q_beta_method,
        status=status,
        notes=tuple(notes),
        grasp_id=getattr(g, "id", None),
        object=getattr(g, "object", None),
        hand=getattr(g, "hand", None),
        elapsed=time.perf_counter() - t0,
    )


def _sign_only(g: Any, B: Any, prior: Prior, beta: float, mu_nom: float, v_beta: float, method: str, qp: str,
               lp: str, tol: float, t0: float) -> Certificate:
    """The sign-only certificate of :func:`certify` (``radii=False``): mu_star on LPs, no hull."""
    ms = metrics.mu_star(B, lp_solver=lp, qp_solver=qp)
    nan = math.nan
    return Certificate(
        eps_nom=nan, eps_beta=nan, q_beta=nan, l_star=nan, l_star_beta=nan, mu_star=ms,
        beta_c=metrics.beta_c_from_mu_star(prior, ms), v_beta=v_beta, certified=bool(v_beta > ms), beta=beta,
        mu_nom=mu_nom, prior=prior.to_dict(), n_contacts=B.n_contacts, convention=B.convention.to_dict(),
        method=method, qp_solver=qp, lp_solver=lp, tol=tol, q_beta_method=None, radii=False,
        grasp_id=getattr(g, "id", None), object=getattr(g, "object", None), hand=getattr(g, "hand", None),
        elapsed=time.perf_counter() - t0,
    )
