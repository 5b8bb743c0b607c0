"""Score a grasp pool under several friction priors: the numbers of the cross-dataset study.

For every grasp the signed margin ``eps_nom = eps(mu_nom)`` and, per prior, the risk-adjusted margin
``eps_beta = eps(v_beta)`` with ``v_beta = CVaR_beta(mu)`` of that prior (paper ``ssec:crosscorpus``,
``tab:crosscorpus``); a grasp is *certified* under a prior when ``eps_beta`` is interior
(``> tol``), exactly :func:`firmopt.certify`'s ``certified`` (same :func:`firmopt.metrics.eps_result`,
same convention and tolerance), without the metrics the study does not need (``l_star``,
``mu_star``, ``q_beta``). :class:`PoolScore` gives the certified fractions per object and overall,
and the per-grasp ``eps_beta`` values for histograms (``fig:crosscorpus_hist``).

Scoring is resumable: with ``out=`` every grasp's record is appended to a JSONL file as soon as it
is computed, and a rerun reuses the records already there (scored with the same settings).
"""

from __future__ import annotations

import os
from collections import Counter
from dataclasses import dataclass
from typing import Callable, Iterable, Mapping, Sequence

import numpy as np

from .. import metrics
from ..friction import ADVERSE, NOMINAL, Prior, check_beta
from ..prior_specs import parse_prior
from ..grasp import Grasp
from ..runs import Executor, Progress, RunLog, WorkerSetup, execute, fingerprint, make_executor
from ..inscribed import DEFAULT_TOL, METHODS
from ..solvers import DEFAULT_QP_SOLVER, check_solver
from ..validation import check_choice, check_positive
from ..wrench import Convention, check_mu

__all__ = ["score_pool", "score_grasp", "GraspScore", "PoolScore", "ScoreSettings", "DEFAULT_PRIORS"]

#: The paper's two priors (``ssec:friction``): N(0.7, 0.1^2) and 0.5 U(0.7, 1) + 0.5 U(0.1, 0.3).
DEFAULT_PRIORS: dict[str, Prior] = {"nominal": NOMINAL, "adverse": ADVERSE}


@dataclass(frozen=True)
class ScoreSettings:
    """How a pool was scored (recorded with every score; a resumed run must match it).

    Attributes
    ----------
    priors : dict
        Prior name -> prior description (:meth:`Prior.to_dict`).
    beta : float
        Confidence level of ``eps_beta``.
    mu_nom : float
        Nominal friction of ``eps_nom``.
    convention : dict
        Wrench convention (:class:`firmopt.wrench.Convention`).
    method, qp_solver : str
        Inscribed-radius method and QP back end (:func:`firmopt.metrics.eps_result`).
    tol : float
        Sign tolerance of the classification.
    """

    priors: dict
    beta: float
    mu_nom: float
    convention: dict
    method: str
    qp_solver: str
    tol: float

    def key(self) -> str:
        """The fingerprint of these settings (:func:`firmopt.runs.fingerprint`)."""
        return fingerprint(self.to_dict())

    def to_dict(self) -> dict:
        return {"priors": self.priors, "beta": self.beta, "mu_nom": self.mu_nom, "convention": self.convention,
                "method": self.method, "qp_solver": self.qp_solver, "tol": self.tol}


@dataclass(frozen=True)
class GraspScore:
    """One grasp's margins under every prior.

    Attributes
    ----------
    id, object : str
        The grasp's id and object id.
    n_contacts : int
        Number of contacts.
    flags : tuple of str
        The grasp's ``meta["flags"]`` (importer warnings such as ``"fingertip off the surface"``).
    eps_nom : float
        ``eps(mu_nom)``.
    v_beta, eps_beta : dict
        Per prior name: the risk-adjusted friction and ``eps(v_beta)``.
    certified : dict
        Per prior name: ``eps_beta`` interior (``> tol``).
    status : str
        ``"ok"``, or ``"uncertain"`` when a back end could not certify a sign (counted as not
        certified, and counted separately).
    """

    id: str
    object: str | None
    n_contacts: int
    flags: tuple[str, ...]
    eps_nom: float
    v_beta: dict
    eps_beta: dict
    certified: dict
    status: str = "ok"

    def to_dict(self) -> dict:
        return {"id": self.id, "object": self.object, "n_contacts": self.n_contacts, "flags": list(self.flags),
                "eps_nom": self.eps_nom, "v_beta": self.v_beta, "eps_beta": self.eps_beta,
                "certified": self.certified, "status": self.status}

    @classmethod
    def from_dict(cls, d: Mapping) -> "GraspScore":
        return cls(id=d["id"], object=d.get("object"), n_contacts=int(d["n_contacts"]), flags=tuple(d.get("flags", ())),
                   eps_nom=float(d["eps_nom"]), v_beta={k: float(v) for k, v in d["v_beta"].items()},
                   eps_beta={k: float(v) for k, v in d["eps_beta"].items()},
                   certified={k: bool(v) for k, v in d["certified"].items()}, status=str(d.get("status", "ok")))


@dataclass(frozen=True)
class PoolScore:
    """Scores of a pool: per-grasp records and their certified fractions.

    Attributes
    ----------
    records : tuple of GraspScore
        One per grasp, in pool order.
    settings : ScoreSettings
        How they were computed.
    """

    records: tuple[GraspScore, ...]
    settings: ScoreSettings

    @property
    def prior_names(self) -> tuple[str, ...]:
        return tuple(self.settings.priors)

    def eps_beta_values(self, prior: str, object: str | None = None) -> np.ndarray:
        """``eps_beta`` of every grasp (of one object, if given) under ``prior`` (for histograms)."""
        if prior not in self.settings.priors:
            raise ValueError(f"prior must be one of {list(self.settings.priors)}, got {prior!r}")
        return np.array([r.eps_beta[prior] for r in self.records if object is None or r.object == object], dtype=float)

    def fraction_rows(self, by: Callable[[GraspScore], str] | None = None) -> list[dict]:
        """Certified fractions per group (default: per object) and overall (last row, group ``"all"``).

        Columns: ``group``, ``n``, ``flagged`` (grasps with importer flags), ``fc_nominal``
        (fraction force-closed at ``mu_nom``), ``certified_<prior>`` (fraction with
        ``eps_beta > tol``) and ``median_eps_beta_<prior>`` for every prior, ``uncertain``.
        """
        key = by or (lambda r: r.object or "")
        groups: dict[str, list[GraspScore]] = {}
        for r in self.records:
            groups.setdefault(key(r), []).append(r)
        rows = [self._row(name, rs) for name, rs in groups.items()]
        rows.append(self._row("all", list(self.records)))
        return rows

    def _row(self, name: str, rs: Sequence[GraspScore]) -> dict:
        n = len(rs)
        row = {"group": name, "n": n, "flagged": sum(bool(r.flags) for r in rs),
               "fc_nominal": float(np.mean([r.eps_nom > self.settings.tol for r in rs])) if n else float("nan")}
        for p in self.prior_names:
            row[f"certified_{p}"] = float(np.mean([r.certified[p] for r in rs])) if n else float("nan")
            row[f"median_eps_beta_{p}"] = float(np.median([r.eps_beta[p] for r in rs])) if n else float("nan")
        row["uncertain"] = sum(r.status != "ok" for r in rs)
        return row

    def overall(self) -> dict:
        """The ``"all"`` row of :meth:`fraction_rows`."""
        return self._row("all", list(self.records))


def _settings(priors, beta, mu_nom, n_edges, normalization, torque_scale, method, qp_solver, tol) -> tuple[ScoreSettings, dict]:
    if priors is None:
        priors = DEFAULT_PRIORS
    if not isinstance(priors, Mapping) or not priors:
        raise ValueError(f"priors must be a non-empty mapping of name -> prior, got {priors!r}")
    parsed = {str(k): parse_prior(v) for k, v in priors.items()}
    conv = Convention(n_edges, normalization, torque_scale)
    check_solver(qp_solver)  # validated here; recorded as given (the settings fingerprint)
    s = ScoreSettings(priors={k: p.to_dict() for k, p in parsed.items()}, beta=check_beta(beta),
                      mu_nom=check_mu(mu_nom, "mu_nom"), convention=conv.to_dict(),
                      method=check_choice(method, "method", METHODS), qp_solver=str(qp_solver),
                      tol=check_positive(tol, "tol"))
    return s, parsed


def score_grasp(grasp: Grasp, priors: Mapping[str, Prior], settings: ScoreSettings) -> GraspScore:
    """Margins of one grasp under ``priors`` (parsed, keyed as in ``settings.priors``)."""
    conv = settings.convention
    B = metrics.basis_of(grasp, conv["n_edges"], conv["normalization"], conv["torque_scale"])
    kw = dict(method=settings.method, qp_solver=settings.qp_solver, tol=settings.tol)
    results = {"nom": metrics.eps_result(B, settings.mu_nom, **kw)}
    v_beta = {name: float(p.cvar(settings.beta)) for name, p in priors.items()}
    for name, v in v_beta.items():
        results[name] = metrics.eps_result(B, v, **kw)
    status = "uncertain" if any(r.status == "uncertain" for r in results.values()) else "ok"
    return GraspScore(
        id=grasp.id,
        object=grasp.object,
        n_contacts=grasp.n_contacts,
        flags=tuple(grasp.meta.get("flags", ())),
        eps_nom=float(results["nom"].value),
        v_beta=v_beta,
        eps_beta={name: float(results[name].value) for name in priors},
        certified={name: results[name].status == "interior" for name in priors},
        status=status,
    )


def _score_unit(context: tuple[Mapping[str, Prior], ScoreSettings], grasp: Grasp) -> dict:
    """Work unit: the record of one grasp (priors and settings are sent once per process)."""
    priors, settings = context
    return dict(score_grasp(grasp, priors, settings).to_dict(), settings=settings.key())


def _context(priors: Mapping[str, Prior], settings: ScoreSettings) -> tuple[Mapping[str, Prior], ScoreSettings]:
    """A worker's context: the parsed priors and the settings, as sent (once per process)."""
    return priors, settings


def score_pool(
    grasps: Iterable[Grasp],
    priors: Mapping[str, Prior | str] | None = None,
    beta: float = 0.9,
    mu_nom: float = 0.7,
    n_edges: int = 8,
    normalization: str = "unit_normal",
    torque_scale: float = 1.0,
    method: str = "qhull",
    qp_solver: str = DEFAULT_QP_SOLVER,
    tol: float = DEFAULT_TOL,
    out: str | os.PathLike | None = None,
    workers: int = 1,
    progress: bool = False,
    executor: str | Executor = "local",
) -> PoolScore:
    """Score every grasp of a pool under several priors (default: the paper's nominal and adverse).

    Parameters
    ----------
    grasps : iterable of Grasp
        The pool (e.g. :func:`firmopt.grasp.load_grasps` or an importer's output). Ids must be unique.
    priors : mapping, optional
        Name -> prior (or a spec for :func:`firmopt.prior_specs.parse_prior`); default
        :data:`DEFAULT_PRIORS`.
    beta, mu_nom, n_edges, normalization, torque_scale, method, qp_solver, tol
        As for :func:`firmopt.certify` (same defaults).
    out : path, optional
        JSONL file of per-grasp records, appended as they are computed; records already there
        (same settings) are reused, so an interrupted run resumes.
    workers : int
        Processes scoring in parallel (1: in this process), or Ray tasks in flight (0: no limit).
    progress : bool
        Show a tqdm progress bar.
    executor : {"local", "ray"} or Executor
        Where the grasps are scored (:func:`firmopt.runs.make_executor`).

    Returns
    -------
    PoolScore

    Raises
    ------
    ValueError
        Invalid settings, duplicate grasp ids, or ``out`` holding records of other settings.
    """
    settings, parsed = _settings(priors, beta, mu_nom, n_edges, normalization, torque_scale, method, qp_solver, tol)
    runner = make_executor(executor, workers)
    grasps = list(grasps)
    counts = Counter(g.id for g in grasps)
    dup = [i for i, c in counts.items() if c > 1]
    if dup:
        raise ValueError(f"grasp ids must be unique to score a pool; {dup[0]!r} occurs {counts[dup[0]]} times")
    log = RunLog(out, key=lambda d: d["id"], settings=settings.key(), mismatch="records scored with other settings")
    with log:
        todo = [g for g in grasps if g.id not in log]
        execute(_score_unit, todo, log, executor=runner, setup=WorkerSetup(_context, (parsed, settings)),
                local=(parsed, settings), chunksize=8,
                progress=Progress(desc="scoring", unit="grasp", total=len(todo), enabled=progress))
    return PoolScore(records=tuple(GraspScore.from_dict(log.get(g.id)) for g in grasps), settings=settings)
