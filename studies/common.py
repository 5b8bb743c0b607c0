"""What every study shares: its configuration and the stages that produce its records.

Stages (each resumable, each writing as it goes, each usable by several studies when ``out`` is
reused):

1. **pools** — :func:`build_pools`: for every hand x object, :func:`firmopt.problems.synthesize_pool`
   into ``OUT/pools/<hand>/<objective>@<prior>/<settings>/<object>.jsonl`` (seeds ``0..n-1``).
2. **scores** — :func:`score`: certificates per grasp x prior x beta, margins ``eps(mu)`` at given
   frictions and ``eps(mu)`` curves, appended to ``OUT/records/scores.jsonl`` and keyed by
   (pool, grasp id, what, prior, beta, mu, settings): a rerun computes only the missing keys.
3. **simulation** — :func:`simulate`: :func:`firmopt.validate.sweep` into ``OUT/records/trials.jsonl``.
4. **analysis** — in each study module, from these records only.

Names: a *pool* is the grasps one synthesis *arm* (an objective and the prior it was run with)
produced for one hand; its tag ``"<hand>/<objective>@<prior>"`` qualifies grasp ids in the score
records (two arms give their grasps the same ids).
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import time
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from firmopt.friction import check_beta, parse_prior
from firmopt.grasp import Grasp
from firmopt.records import append_jsonl, read_jsonl, repair_torn_tail

from .executor import EXECUTORS, Executor, make_executor

__all__ = [
    "StudyError",
    "StudyConfig",
    "Arm",
    "PoolSet",
    "ScoreRequest",
    "Scores",
    "resolve_objects",
    "build_pools",
    "score",
    "simulate",
    "repair_torn_tail",
    "force_closed",
    "require_grasps",
    "evaluated_pools",
    "pool_path",
    "pool_rows",
    "pool_notes",
    "hand_groups",
    "timed",
    "v_beta",
    "CURVE_MUS",
    "QUICK_TIME_LIMIT",
    "SCORE_SCHEMA",
]

SCORE_SCHEMA = "firmopt.study-score/1"
#: Seconds per seed of the ``--quick`` presets: bounds a quick run when seeds keep failing
#: (:meth:`GraspSynthesis.solve` checks it between attempts). ``--full`` has no limit.
QUICK_TIME_LIMIT = 60.0
#: Frictions of the stored ``eps(mu)`` curves (``fig:epsmu``).
CURVE_MUS = tuple(float(m) for m in np.round(np.linspace(0.01, 1.0, 100), 4))


class StudyError(RuntimeError):
    """A study cannot produce its tables (e.g. a stage produced no usable grasps)."""


def _sanitize(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.@+-]+", "-", text).strip("-")


@dataclass(frozen=True)
class Arm:
    """One synthesis setting: an objective (:data:`firmopt.problems.OBJECTIVES`) and the prior it
    is run with (the risk objectives optimize at ``v_beta`` of that prior; ``min_weight`` ignores
    it except for the certificate stored with each grasp)."""

    objective: str
    prior: str

    def __post_init__(self):
        from firmopt.problems import OBJECTIVES

        if self.objective not in OBJECTIVES:
            raise ValueError(f"objective must be one of {OBJECTIVES}, got {self.objective!r}")
        parse_prior(self.prior)

    @classmethod
    def parse(cls, spec: str, default_prior: str) -> "Arm":
        """``"objective"`` or ``"objective@prior"``."""
        objective, _, prior = str(spec).partition("@")
        return cls(objective.strip(), prior.strip() or default_prior)

    @property
    def tag(self) -> str:
        return f"{self.objective}@{self.prior}"

    @property
    def folder(self) -> str:
        return _sanitize(self.tag)


def _tuple(value: Any, conv=lambda x: x) -> tuple:
    if isinstance(value, (str, bytes, Path)):
        value = [value]
    return tuple(conv(v) for v in value)


@dataclass(frozen=True)
class StudyConfig:
    """Settings of one study run (validated here; recorded in ``config.json`` and ``summary.md``).

    Parameters
    ----------
    study : str
        Study name (``firmopt.studies.STUDIES``).
    hands : tuple of str
        Hands (``firmopt.robots.available_hands()``); tables give each hand and, for several, the
        combination.
    objects : tuple of str
        Object names: presets (``firmopt.objects.available()``), YCB names (``mustard_bottle``,
        ``006_mustard_bottle``, ``ycb:...``; need ``ycb_root`` or ``$FIRMOPT_YCB_DIR``) or mesh files.
    n : int
        Synthesis seeds per hand x object (seeds ``0..n-1``).
    out : Path
        Output folder (pools and records shared by the studies run into it).
    priors : tuple of str
        Friction priors (:func:`firmopt.friction.parse_prior` specs). The first is the
        *reference* prior (the paper's nominal N(0.7, 0.1^2)), the last the *stress* prior of the
        friction-sensitivity, synthesis, predictive and certification analyses (the adverse mixture).
    beta : float
        Confidence level of ``eps_beta`` (paper: 0.9).
    beta_grid : tuple of float
        Confidence levels of the beta sweeps (``fig:corrdegrade``, ``fig:beta_sensitivity``).
    mu_nom : float
        Nominal friction of ``eps_nom`` and ``l_star``, and the nominal trial friction.
    mus : tuple of float
        Trial frictions of the simulation studies (must include ``mu_nom``).
    n_edges, normalization, qp_solver
        Wrench convention and QP back end of every certificate.
    objective, pool_prior : str
        The arm that synthesizes the evaluated pool (default FRoGGeR's ``min_weight``, as the
        paper's pools).
    arms : tuple of str
        Synthesis-study arms, ``"objective[@prior]"``; compared at matched budget (same seeds,
        attempts and time limit).
    max_attempts : int
        Sampled initial conditions per seed.
    time_limit : float or None
        Seconds per seed.
    lift_per_object : int or None
        Grasps per object in the lift subset (first by seed; None: all).
    pools : tuple of (label, path)
        External pool files for the cross-dataset study.
    own_pool : bool
        Cross-dataset: also score the pool synthesized here.
    n_boot : int
        Bootstrap resamples.
    seed : int
        Seed of the bootstrap resampling.
    workers : int
        Worker processes (local) or tasks in flight (ray, 0: unlimited).
    executor : {"local", "ray"}
    ray_address : str or None
    mode : {"quick", "full", "custom"}
        Which size preset produced the defaults (recorded).
    ycb_root : Path or None
    progress : bool
        Progress bars.
    command : str
        The command line that started the run (recorded in ``summary.md``).
    """

    study: str
    hands: tuple[str, ...]
    objects: tuple[str, ...]
    n: int
    out: Path
    priors: tuple[str, ...] = ("nominal", "adverse")
    beta: float = 0.9
    beta_grid: tuple[float, ...] = (0.1, 0.3, 0.5, 0.7, 0.8, 0.9, 0.95, 0.99)
    mu_nom: float = 0.7
    mus: tuple[float, ...] = (0.2, 0.3, 0.4, 0.7)
    n_edges: int = 8
    normalization: str = "unit_normal"
    qp_solver: str = "proxsuite"
    objective: str = "min_weight"
    pool_prior: str = "adverse"
    arms: tuple[str, ...] = ("min_weight", "risk_min_weight@nominal", "risk_min_weight@adverse", "risk_l1@adverse")
    max_attempts: int = 10
    time_limit: float | None = None
    lift_per_object: int | None = None
    pools: tuple[tuple[str, Path], ...] = ()
    own_pool: bool = True
    n_boot: int = 2000
    seed: int = 0
    workers: int = 1
    executor: str = "local"
    ray_address: str | None = None
    mode: str = "custom"
    ycb_root: Path | None = None
    progress: bool = True
    command: str = ""

    def __post_init__(self):
        from firmopt.robots import available_hands
        from firmopt.solvers import check_solver
        from firmopt.wrench import Convention, check_mu

        from . import STUDIES

        if self.study not in STUDIES:
            raise ValueError(f"study must be one of {', '.join(STUDIES)}, got {self.study!r}")
        hands = _tuple(self.hands, str)
        if not hands:
            raise ValueError("hands must name at least one hand")
        bad = [h for h in hands if h not in available_hands()]
        if bad:
            raise ValueError(f"unknown hand {bad[0]!r}; hands must be among {', '.join(available_hands())}")
        if len(set(hands)) != len(hands):
            raise ValueError(f"hands must be distinct, got {hands}")
        object.__setattr__(self, "hands", hands)
        objs = _tuple(self.objects, str)
        if len(set(objs)) != len(objs):
            raise ValueError(f"objects must be distinct, got {objs}")
        object.__setattr__(self, "objects", objs)
        if int(self.n) != self.n or self.n < 1:
            raise ValueError(f"n (seeds per object) must be an integer >= 1, got {self.n!r}")
        object.__setattr__(self, "n", int(self.n))
        object.__setattr__(self, "out", Path(self.out))
        priors = _tuple(self.priors, lambda p: str(p).strip())
        if not priors:
            raise ValueError("priors must name at least one prior")
        for p in priors:
            parse_prior(p)
        if len(set(priors)) != len(priors):
            raise ValueError(f"priors must be distinct, got {priors}")
        object.__setattr__(self, "priors", priors)
        object.__setattr__(self, "beta", check_beta(self.beta))
        grid = tuple(sorted({check_beta(b, "beta_grid") for b in _tuple(self.beta_grid, float)}))
        if not grid:
            raise ValueError("beta_grid must hold at least one confidence level")
        object.__setattr__(self, "beta_grid", grid)
        object.__setattr__(self, "mu_nom", check_mu(self.mu_nom, "mu_nom"))
        mus = tuple(sorted({float(m) for m in _tuple(self.mus, float)}))
        if not mus or any(not (math.isfinite(m) and m > 0) for m in mus):
            raise ValueError(f"mus must be trial frictions > 0, got {self.mus!r}")
        object.__setattr__(self, "mus", mus)
        Convention(self.n_edges, self.normalization)
        check_solver(self.qp_solver)
        Arm(self.objective, self.pool_prior)
        arms = tuple(Arm.parse(a, self.pool_prior).tag for a in _tuple(self.arms, str))
        if len(set(arms)) != len(arms):
            raise ValueError(f"arms must be distinct, got {arms}")
        object.__setattr__(self, "arms", arms)
        if int(self.max_attempts) != self.max_attempts or self.max_attempts < 1:
            raise ValueError(f"max_attempts must be an integer >= 1, got {self.max_attempts!r}")
        if self.time_limit is not None and not (math.isfinite(self.time_limit) and self.time_limit > 0):
            raise ValueError(f"time_limit must be > 0 seconds or None, got {self.time_limit!r}")
        if self.lift_per_object is not None and (int(self.lift_per_object) != self.lift_per_object
                                                 or self.lift_per_object < 1):
            raise ValueError(f"lift_per_object must be an integer >= 1 or None, got {self.lift_per_object!r}")
        pools = []
        for item in self.pools:
            label, path = item if isinstance(item, (tuple, list)) else (None, item)
            path = Path(path)
            pools.append((str(label or path.stem.split(".")[0]), path))
        labels = [label for label, _ in pools]
        if len(set(labels)) != len(labels):
            raise ValueError(f"pool labels must be distinct, got {labels}")
        object.__setattr__(self, "pools", tuple(pools))
        if int(self.n_boot) != self.n_boot or self.n_boot < 1:
            raise ValueError(f"n_boot must be an integer >= 1, got {self.n_boot!r}")
        if int(self.seed) != self.seed:
            raise ValueError(f"seed must be an integer, got {self.seed!r}")
        if self.executor not in EXECUTORS:
            raise ValueError(f"executor must be one of {EXECUTORS}, got {self.executor!r}")
        low = 0 if self.executor == "ray" else 1
        if int(self.workers) != self.workers or self.workers < low:
            raise ValueError(f"workers must be an integer >= {low} for the {self.executor} executor, got {self.workers!r}")
        if self.mode not in ("quick", "full", "custom"):
            raise ValueError(f"mode must be 'quick', 'full' or 'custom', got {self.mode!r}")
        if self.ycb_root is not None:
            object.__setattr__(self, "ycb_root", Path(self.ycb_root))

    # ------------------------------------------------------------------ derived settings
    @property
    def reference_prior(self) -> str:
        """The first prior (the paper's nominal)."""
        return self.priors[0]

    @property
    def stress_prior(self) -> str:
        """The last prior (the paper's adverse)."""
        return self.priors[-1]

    @property
    def main_group(self) -> str:
        """The hand group the headline numbers and figures report: the hand, or ``"combined"`` for
        several (:func:`hand_groups`)."""
        return "combined" if len(self.hands) > 1 else self.hands[0]

    @property
    def eval_arm(self) -> Arm:
        return Arm(self.objective, self.pool_prior)

    @property
    def synthesis_arms(self) -> tuple[Arm, ...]:
        return tuple(Arm.parse(a, self.pool_prior) for a in self.arms)

    @property
    def seeds(self) -> range:
        return range(self.n)

    @property
    def study_dir(self) -> Path:
        return self.out / self.study

    @property
    def records_dir(self) -> Path:
        return self.out / "records"

    def executor_(self) -> Executor:
        return make_executor(self.executor, self.workers, self.ray_address)

    def replace(self, **changes) -> "StudyConfig":
        return replace(self, **changes)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["out"] = str(self.out)
        d["ycb_root"] = None if self.ycb_root is None else str(self.ycb_root)
        d["pools"] = [[label, str(path)] for label, path in self.pools]
        return d

    def score_settings(self) -> dict:
        """What a score record depends on besides its key (a changed setting is a new key)."""
        from firmopt.inscribed import DEFAULT_TOL

        return {"mu_nom": self.mu_nom, "n_edges": self.n_edges, "normalization": self.normalization,
                "qp_solver": self.qp_solver, "tol": DEFAULT_TOL}


# ---------------------------------------------------------------------------------- objects
def resolve_objects(cfg: StudyConfig) -> dict[str, Any]:
    """The configured objects by their configured name (``firmopt.objects.Object``).

    Names: presets, YCB names (``mustard_bottle``, ``006_mustard_bottle``, ``ycb:...``), mesh files,
    and object ids as grasp records store them (``mesh:<path>``, ``box(extents=[...],mass=...)``).
    """
    import firmopt.objects as objects
    from firmopt.problems.cli import resolve_object

    root = cfg.ycb_root
    out = {}
    for name in cfg.objects:
        try:
            if name.startswith("ycb:"):
                out[name] = objects.ycb(name[4:], root=root)
            elif name.startswith("mesh:") or "(" in name:
                out[name] = objects.from_id(name)
            else:
                out[name] = resolve_object(name, root)
        except (ValueError, FileNotFoundError) as exc:
            raise ValueError(
                f"cannot load object {name!r} ({exc}); YCB meshes need --ycb-root or $FIRMOPT_YCB_DIR, "
                "or leave the object out with --objects"
            ) from None
    if not out:
        raise ValueError("objects must name at least one object")
    return out


def force_closed(cert: Mapping) -> bool:
    """``eps_nom > tol`` of a stored certificate."""
    return float(cert["eps_nom"]) > float(cert["tol"])


# ---------------------------------------------------------------------------------- 1. pools
@dataclass(frozen=True)
class PoolSet:
    """The pool one arm produced for one hand: accepted grasps and per-seed runs, per object.

    ``skipped`` names the objects the hand could not be set up for (e.g. wider than its aperture).
    """

    hand: str
    arm: Arm
    grasps: dict[str, list[Grasp]]
    runs: dict[str, list[dict]]
    skipped: dict[str, str] = field(default_factory=dict)
    wall_time: float = 0.0

    @property
    def tag(self) -> str:
        return f"{self.hand}/{self.arm.tag}"

    def all_grasps(self) -> list[Grasp]:
        return [g for gs in self.grasps.values() for g in gs]

    def object_of(self) -> dict[str, str]:
        """Grasp id -> configured object name."""
        return {g.id: name for name, gs in self.grasps.items() for g in gs}


def pool_path(cfg: StudyConfig, hand: str, arm: Arm, obj) -> Path:
    """``OUT/pools/<hand>/<objective>@<prior>/<settings>/<object>.jsonl``: ``<settings>`` fingerprints
    the options and budget a pool is synthesized with, so a study rerun with others starts a new pool."""
    settings = _settings_key({**_synth_kw(cfg), **_problem_kw(cfg)})
    return cfg.out / "pools" / hand / arm.folder / settings / f"{_sanitize(obj.name)}.jsonl"


def _pool_chunk(unit: dict) -> list[dict]:
    """Ray work unit: solve some seeds of one problem, return their run records (grasps inside)."""
    import firmopt.objects as objects
    from firmopt.problems import synthesize_pool

    result = synthesize_pool(unit["hand"], objects.from_dict(unit["obj"]), prior=unit["prior"], objective=unit["objective"],
                             seeds=unit["seeds"], out=None, workers=1, progress=False, **unit["kw"])
    return result.runs


def _synth_kw(cfg: StudyConfig) -> dict:
    return {"max_attempts": cfg.max_attempts, "time_limit": cfg.time_limit}


def _problem_kw(cfg: StudyConfig) -> dict:
    return {"beta": cfg.beta, "n_edges": cfg.n_edges, "mu_nom": cfg.mu_nom, "qp_solver": cfg.qp_solver}


def _ray_pool(cfg: StudyConfig, executor: Executor, hand: str, arm: Arm, obj, path: Path) -> None:
    from tqdm.auto import tqdm

    from firmopt.problems.pool import read_runs, runs_path

    done = {r["seed"] for r in read_runs(path) if r["status"] != "error"}  # as synthesize_pool resumes
    todo = [s for s in cfg.seeds if s not in done]
    if not todo:
        return
    size = max(1, math.ceil(len(todo) / max(4 * (executor.workers or 8), 1)))
    units = [{"hand": hand, "obj": obj.to_dict(), "prior": arm.prior, "objective": arm.objective,
              "seeds": todo[k:k + size], "kw": {**_synth_kw(cfg), **_problem_kw(cfg)}} for k in range(0, len(todo), size)]
    with tqdm(total=len(todo), desc=f"{hand}/{obj.name} (ray)", unit="seed", disable=not cfg.progress) as bar:
        for runs in executor.map_unordered(_pool_chunk, units):
            for run in runs:  # the same two files synthesize_pool writes, so it resumes them
                if "grasp" in run:
                    append_jsonl(path, run["grasp"])
                append_jsonl(runs_path(path), {k: v for k, v in run.items() if k != "grasp"} | {"has_grasp": "grasp" in run})
            bar.update(len(runs))


def build_pools(cfg: StudyConfig, arm: Arm, objects: Mapping[str, Any], executor: Executor | None = None) -> dict[str, PoolSet]:
    """Stage 1: the pool of ``arm`` for every configured hand and object (resumable).

    Objects wider than a hand's aperture are skipped (named in ``PoolSet.skipped``); seeds that
    fail are logged in the runs (status) and produce no grasp.
    """
    from firmopt.problems import synthesize_pool
    from firmopt.problems.pool import runs_path
    from firmopt.robots import load

    executor = executor or cfg.executor_()
    out = {}
    for hand in cfg.hands:
        t0 = time.perf_counter()
        aperture = load(hand).max_aperture
        grasps, runs, skipped = {}, {}, {}
        for name, obj in objects.items():
            width = float(np.min(obj.extents))
            if width > aperture:  # GraspSynthesis refuses such an object; skip it, say so
                skipped[name] = (f"{1000 * width:.0f} mm across at its narrowest, more than {hand} spans "
                                 f"({1000 * aperture:.0f} mm)")
                continue
            path = pool_path(cfg, hand, arm, obj)
            path.parent.mkdir(parents=True, exist_ok=True)
            for p in (path, runs_path(path)):
                repair_torn_tail(p)
            if executor.name == "ray":
                _ray_pool(cfg, executor, hand, arm, obj, path)
            res = synthesize_pool(hand, obj, prior=arm.prior, objective=arm.objective, seeds=cfg.seeds, out=path,
                                  workers=cfg.workers if executor.name == "local" else 1, progress=cfg.progress,
                                  **_synth_kw(cfg), **_problem_kw(cfg))
            grasps[name] = sorted(res.grasps, key=lambda g: int(g.provenance.get("seed", 0)))
            runs[name] = res.runs
        out[hand] = PoolSet(hand, arm, grasps, runs, skipped, time.perf_counter() - t0)
    return out


def require_grasps(pools: Mapping[str, PoolSet], what: str) -> None:
    """Raise :class:`StudyError` when no pool holds a grasp (no empty tables)."""
    if not any(ps.all_grasps() for ps in pools.values()):
        detail = "; ".join(
            f"{ps.tag}: " + (", ".join(f"{o} {sum(r['status'] == 'converged' for r in rs)}/{len(rs)} seeds accepted"
                                       for o, rs in ps.runs.items()) or "no object could be set up")
            + ("".join(f"; skipped {o} ({why})" for o, why in ps.skipped.items()))
            for ps in pools.values()
        )
        raise StudyError(f"{what}: the synthesis stage produced no usable grasps ({detail})")


# ---------------------------------------------------------------------------------- 2. scores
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


def _settings_key(settings: Mapping) -> str:
    return hashlib.sha1(json.dumps(dict(settings), sort_keys=True).encode()).hexdigest()[:12]


def _score_unit(unit: dict) -> list[dict]:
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
    from tqdm.auto import tqdm

    settings = cfg.score_settings()
    skey = _settings_key(settings)
    path = cfg.records_dir / "scores.jsonl"
    repair_torn_tail(path)
    have = {}
    if path.exists():
        for d in read_jsonl(path):
            if d.get("schema") == SCORE_SCHEMA:
                have[d["key"]] = d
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
            if j["key"] not in have and j["key"] not in wanted:
                todo.append(j)
                wanted.add(j["key"])
        if todo:
            units.append({"grasp": g.to_dict(), "jobs": todo, "settings": settings})
    executor = executor or cfg.executor_()
    total = sum(len(u["jobs"]) for u in units)
    with tqdm(total=total, desc="scores", unit="score", disable=not cfg.progress or total == 0) as bar:
        for recs in executor.map_unordered(_score_unit, units):
            append_jsonl(path, recs)
            for r in recs:
                have[r["key"]] = r
            bar.update(len(recs))
    return Scores(have, skey)


# ---------------------------------------------------------------------------------- 3. simulation
def _sweep_unit(unit: dict) -> list[dict]:
    """Ray work unit: the trials of a few grasps, returned as records."""
    import firmopt.objects as objects
    from firmopt.validate import sweep

    grasps = [Grasp.from_dict(d) for d in unit["grasps"]]
    objs = {k: objects.from_dict(v) for k, v in unit["objects"].items()}
    return [r.to_dict() for r in sweep(grasps, objs, mus=unit["mus"], protocols=unit["protocols"], workers=1, progress=False)]


def simulate(cfg: StudyConfig, grasps: Sequence[Grasp], objects: Mapping[str, Any], protocols: Sequence[str],
             mus: Sequence[float] | None = None, executor: Executor | None = None) -> dict[tuple, Any]:
    """Stage 3: trials of every grasp at every friction under every protocol (resumable).

    ``objects`` maps object ids (``grasp.object``) to objects. Returns ``{(grasp id, protocol, mu):
    TrialRecord}``.
    """
    from tqdm.auto import tqdm

    from firmopt.validate import sweep

    mus = tuple(cfg.mus if mus is None else mus)
    path = cfg.records_dir / "trials.jsonl"
    path.parent.mkdir(parents=True, exist_ok=True)
    repair_torn_tail(path)
    executor = executor or cfg.executor_()
    grasps = list(grasps)
    if executor.name == "ray" and grasps:
        done = {(d["grasp_id"], d["protocol"], round(float(d["mu"]), 12)) for d in read_jsonl(path)} if path.exists() else set()
        todo = [g for g in grasps if any((g.id, p, round(float(m), 12)) not in done for p in protocols for m in mus)]
        used = {g.object for g in todo}
        objs = {k: v.to_dict() for k, v in objects.items() if k in used}
        size = 4
        units = [{"grasps": [g.to_dict() for g in todo[k:k + size]], "objects": objs, "mus": mus, "protocols": tuple(protocols)}
                 for k in range(0, len(todo), size)]
        with tqdm(total=len(todo), desc="validate (ray)", unit="grasp", disable=not cfg.progress or not todo) as bar:
            for recs in executor.map_unordered(_sweep_unit, units):
                fresh = [r for r in recs if (r["grasp_id"], r["protocol"], round(float(r["mu"]), 12)) not in done]
                append_jsonl(path, fresh)
                bar.update(len({r["grasp_id"] for r in recs}))
    trials = sweep(grasps, dict(objects), mus=mus, protocols=tuple(protocols), out=path, resume=True,
                   workers=cfg.workers if executor.name == "local" else 1, progress=cfg.progress)
    return {r.key: r for r in trials}


# ---------------------------------------------------------------------------------- shared analysis helpers
@contextmanager
def timed(timings: dict, name: str):
    """Add the wall time of the ``with`` block to ``timings[name]``."""
    t0 = time.perf_counter()
    try:
        yield
    finally:
        timings[name] = timings.get(name, 0.0) + time.perf_counter() - t0


def hand_groups(hands: Sequence[str], rows: Sequence[Mapping]) -> list[tuple[str, list]]:
    """``[(hand, its rows), ...]`` plus ``("combined", all rows)`` when there are several hands."""
    groups = [(h, [r for r in rows if r["hand"] == h]) for h in hands]
    if len(hands) > 1:
        groups.append(("combined", list(rows)))
    return groups


def pool_rows(pools: Mapping[str, PoolSet]) -> list[dict]:
    """Per hand x object: seeds run, grasps accepted, acceptance and solve times (the pool table)."""
    rows = []
    for ps in pools.values():
        for name, runs in ps.runs.items():
            times = [float(r["wall_time"]) for r in runs]
            acc = sum(r["status"] == "converged" for r in runs)
            rows.append({"hand": ps.hand, "arm": ps.arm.tag, "object": name, "seeds": len(runs), "accepted": acc,
                         "acceptance": acc / max(len(runs), 1),
                         "median_wall_s": float(np.median(times)) if times else float("nan"),
                         "wall_s_per_accepted": sum(times) / acc if acc else float("nan")})
        for name, why in ps.skipped.items():
            rows.append({"hand": ps.hand, "arm": ps.arm.tag, "object": name, "seeds": 0, "accepted": 0,
                         "acceptance": float("nan"), "median_wall_s": float("nan"), "wall_s_per_accepted": float("nan"),
                         "skipped": why})
    return rows


def evaluated_pools(cfg: StudyConfig, timings: dict, notes: list, what: str) -> tuple[dict, dict[str, PoolSet]]:
    """The configured objects and the evaluated pools of every hand (stage 1 for the studies that
    analyse one pool), timed, with the skipped objects noted; fails loudly without any grasp."""
    objects = resolve_objects(cfg)
    with timed(timings, "pools"):
        pools = build_pools(cfg, cfg.eval_arm, objects)
    notes += pool_notes(pools)
    require_grasps(pools, what)
    return objects, pools


def pool_notes(pools: Mapping[str, PoolSet]) -> list[str]:
    """One line per object a hand could not be set up for."""
    return [f"{ps.tag}: object {name} skipped: {why}" for ps in pools.values() for name, why in ps.skipped.items()]


def v_beta(prior: str, beta: float) -> float:
    """The risk-adjusted friction ``CVaR_beta(mu)`` of a prior spec."""
    return float(parse_prior(prior).cvar(beta))
