"""Stage 2 of the studies, scores: certificates, margins and ``eps(mu)`` curves per grasp (resumable).

:func:`score` appends every record to ``OUT/records/scores.jsonl`` as soon as its grasp is done,
keyed by (pool, grasp id, what, prior, beta, mu, settings fingerprint): a rerun computes only the
missing keys, and another convention is another key, never a silent reuse.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Iterable, Mapping

import numpy as np

from firmopt.grasp import Grasp
from firmopt.runs import Executor, Progress, RunLog, execute, fingerprint

from .config import StudyConfig

__all__ = ["ScoreRequest", "Scores", "score", "score_unit", "CURVE_MUS", "SCORE_SCHEMA"]

SCORE_SCHEMA = "firmopt.study-score/1"
#: Frictions of the stored ``eps(mu)`` curves (``fig:epsmu``).
CURVE_MUS = tuple(float(m) for m in np.round(np.linspace(0.01, 1.0, 100), 4))


@dataclass(frozen=True)
class ScoreRequest:
    """What to compute for one grasp.

    ``certificates``: (prior spec, beta) pairs -> :func:`firmopt.certify` (without ``Q_beta``);
    ``mus``: frictions -> ``eps(mu)``; ``curve``: also ``eps`` on :data:`CURVE_MUS`.
    """

    certificates: tuple[tuple[str, float], ...] = ()
    mus: tuple[float, ...] = ()
    curve: bool = False


def _key(pool: str, gid: str, what: str, prior: str | None, beta: float | None, mu: float | None, settings: str) -> str:
    b = "" if beta is None else f"{beta:.12g}"
    m = "" if mu is None else f"{mu:.12g}"
    return "|".join((pool, gid, what, prior or "", b, m, settings))



def score_unit(unit: dict) -> list[dict]:
    """Work unit: every pending score of one grasp (its wrench basis is built once)."""
    from firmopt import metrics
    from firmopt.certificate import certify

    g = Grasp.from_dict(unit["grasp"])
    s = unit["settings"]
    B = metrics.basis_of(g, s["n_edges"], s["normalization"])
    kw = dict(qp_solver=s["qp_solver"], tol=s["tol"])
    out = []
    for job in unit["jobs"]:
        t0 = time.perf_counter()
        if job["what"] == "certificate":
            cert = certify(g, job["prior"], beta=job["beta"], mu_nom=s["mu_nom"], n_edges=s["n_edges"],
                           normalization=s["normalization"], qp_solver=s["qp_solver"], q_beta_method=None, tol=s["tol"])
            result = cert.to_dict()
        elif job["what"] == "eps":
            r = metrics.eps_result(B, job["mu"], **kw)
            result = {"eps": r.value, "status": r.status}
        else:
            result = {"mus": list(CURVE_MUS), "eps": metrics.eps_curve(B, CURVE_MUS, **kw).tolist()}
        out.append(dict(job, schema=SCORE_SCHEMA, result=result, elapsed=time.perf_counter() - t0))
    return out


class Scores:
    """The score records of a study, looked up by what they measure."""

    def __init__(self, records: Mapping[str, dict], settings: str):
        self._records = dict(records)
        self.settings = settings

    def __len__(self) -> int:
        return len(self._records)

    def certificate(self, pool: str, gid: str, prior: str, beta: float) -> dict:
        return self._records[_key(pool, gid, "certificate", prior, beta, None, self.settings)]["result"]

    def eps(self, pool: str, gid: str, mu: float) -> float:
        return float(self._records[_key(pool, gid, "eps", None, None, mu, self.settings)]["result"]["eps"])

    def curve(self, pool: str, gid: str) -> tuple[np.ndarray, np.ndarray]:
        r = self._records[_key(pool, gid, "curve", None, None, None, self.settings)]["result"]
        return np.asarray(r["mus"], dtype=float), np.asarray(r["eps"], dtype=float)



def score(cfg: StudyConfig, requests: Iterable[tuple[str, Grasp, ScoreRequest]], executor: Executor | None = None) -> Scores:
    """Stage 2: compute (or reuse) the requested scores; records go to ``OUT/records/scores.jsonl``.

    ``requests`` holds ``(pool tag, grasp, ScoreRequest)``. Every record is appended as soon as its
    grasp is done, so a killed run loses at most the grasp in flight.
    """
    settings = cfg.score_settings()
    skey = fingerprint(settings)
    # records of several conventions share the file: the fingerprint is part of every key
    log = RunLog(cfg.records_dir / "scores.jsonl", key=lambda d: d["key"], schema=SCORE_SCHEMA)
    with log:
        _run(cfg, log, requests, skey, settings, executor)
    return Scores({d["key"]: d for d in log.records()}, skey)


def _run(cfg: StudyConfig, log: RunLog, requests, skey: str, settings: dict, executor: Executor | None) -> None:
    """The missing scores of ``requests``, appended to ``log`` grasp by grasp."""
    units = []
    wanted = set()
    for pool, g, req in requests:
        jobs = []
        base = {"pool": pool, "grasp_id": g.id, "object": g.object, "hand": g.hand, "settings": skey}
        for prior, beta in req.certificates:
            jobs.append(dict(base, what="certificate", prior=prior, beta=float(beta), mu=None))
        for mu in req.mus:
            jobs.append(dict(base, what="eps", prior=None, beta=None, mu=float(mu)))
        if req.curve:
            jobs.append(dict(base, what="curve", prior=None, beta=None, mu=None))
        todo = []
        for j in jobs:
            j["key"] = _key(pool, g.id, j["what"], j["prior"], j["beta"], j["mu"], skey)
            if j["key"] not in log and j["key"] not in wanted:
                todo.append(j)
                wanted.add(j["key"])
        if todo:
            units.append({"grasp": g.to_dict(), "jobs": todo, "settings": settings})
    total = sum(len(u["jobs"]) for u in units)
    execute(score_unit, units, log, executor=executor or cfg.executor_(),
            progress=Progress(desc="scores", unit="score", total=total, enabled=cfg.progress and total > 0))
