"""Grasp pools: many seeds of one synthesis problem, in parallel, written as they finish.

:func:`synthesize_pool` solves seeds ``0..n-1`` (or the seeds given) of a :class:`GraspSynthesis`
in worker processes (each builds the problem once), shows a progress bar and appends every
result as it arrives: accepted grasps to ``out`` (a JSONL pool of :class:`~firmopt.grasp.Grasp`
records, certificate and synthesis statistics in ``meta``) and one line per seed to
``<out>.runs.jsonl`` (status, attempts, iterations, wall time). An interrupted run resumes where
it stopped: seeds already in the runs file are not solved again (seeds that ended in ``error``
are). Every run records a fingerprint of the problem and budget settings; resuming a file written
with other settings is refused rather than mixing two pools in one file.
"""

from __future__ import annotations

import hashlib
import json
import os
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Sequence

from tqdm import tqdm

from firmopt.grasp import Grasp
from firmopt.records import append_jsonl, read_jsonl

__all__ = ["synthesize_pool", "PoolResult", "runs_path", "read_runs"]

RUNS_SCHEMA = "firmopt.synthesis-run/1"


def runs_path(out: str | os.PathLike) -> Path:
    """The per-seed log that goes with a pool file: ``pool.jsonl`` -> ``pool.runs.jsonl``."""
    out = Path(out)
    return out.with_name(out.stem + ".runs.jsonl")


def read_runs(out: str | os.PathLike) -> list[dict]:
    """The per-seed records of a pool (empty if none yet)."""
    path = runs_path(out)
    return list(read_jsonl(path)) if path.exists() else []


@dataclass(frozen=True)
class PoolResult:
    """What a pool run produced (including seeds finished by earlier, interrupted runs)."""

    grasps: list[Grasp]
    runs: list[dict]
    out: Path | None

    @property
    def acceptance(self) -> float:
        return sum(r["status"] == "converged" for r in self.runs) / max(len(self.runs), 1)


def _problem_spec(hand, obj, prior, objective, problem_kw) -> dict:
    return {"hand": hand, "obj": obj.to_dict() if hasattr(obj, "to_dict") else obj,
            "prior": prior.to_dict() if hasattr(prior, "to_dict") else prior,
            "objective": objective, "kw": dict(problem_kw)}


def settings_key(spec: dict, solve_kw: dict) -> str:
    """Fingerprint of what determines a seed's result: hand, object, prior, objective, options, budget."""
    hand = spec["hand"] if isinstance(spec["hand"], str) else spec["hand"].name
    text = json.dumps({**spec, "hand": hand, "budget": solve_kw}, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


_WORKER: dict[str, Any] = {}


def _build(spec: dict):
    import firmopt.objects as objects
    from firmopt.friction import parse_prior

    from .synthesis import GraspSynthesis

    obj = spec["obj"]
    obj = objects.from_dict(obj) if isinstance(obj, dict) else obj
    return GraspSynthesis(spec["hand"], obj, prior=parse_prior(spec["prior"]), objective=spec["objective"], **spec["kw"])


def _init_worker(spec: dict) -> None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    _WORKER["problem"] = _build(spec)


def _solve_seed(args: tuple[int, dict]) -> dict:
    seed, solve_kw = args
    return _record(_WORKER["problem"], seed, solve_kw)


def _record(problem, seed: int, solve_kw: dict) -> dict:
    result = problem.solve(seed=seed, **solve_kw)
    run = {
        "schema": RUNS_SCHEMA,
        "seed": seed,
        "status": result.status,
        "hand": problem.hand.name,
        "object": problem.obj.id,
        "objective": problem.objective,
        "attempts": result.attempts,
        "iterations": result.iterations,
        "rounds": sum(a.rounds for a in result.log),
        "wall_time": result.wall_time,
        "certify_time": result.certify_time,
        "message": result.message,
    }
    if result.grasp is not None:
        meta = dict(result.grasp.meta, certificate=result.certificate.to_dict(), synthesis={
            k: run[k] for k in ("attempts", "iterations", "wall_time")
        })
        run["grasp"] = Grasp.from_dict(dict(result.grasp.to_dict(), meta=meta)).to_dict()
        run["eps_nom"] = result.certificate.eps_nom
        run["eps_beta"] = result.certificate.eps_beta
        run["certified"] = result.certificate.certified
    return run


def _resumable_runs(out: Path, key: str) -> dict[int, dict]:
    """Finished seeds of an existing pool file (seeds that ended in ``error`` are solved again)."""
    runs = read_runs(out)
    other = {r.get("settings") for r in runs} - {key}
    if other:
        raise ValueError(f"{runs_path(out)} holds runs made with other settings (hand, object, prior, objective, "
                         f"options or budget): resuming would mix two pools; choose another `out` or delete "
                         f"{out} and {runs_path(out)}")
    return {r["seed"]: r for r in runs if r["status"] != "error"}


def synthesize_pool(
    hand: Any,
    obj: Any,
    prior: Any = "adverse",
    n: int = 10,
    objective: str = "risk_min_weight",
    workers: int = 1,
    out: str | os.PathLike | None = None,
    seeds: Iterable[int] | None = None,
    max_attempts: int = 10,
    time_limit: float | None = None,
    progress: bool = True,
    **problem_kw,
) -> PoolResult:
    """Synthesize a pool of grasps (one per seed) for one hand and one object.

    Parameters
    ----------
    hand : str or Hand
    obj : str or Object
    prior : Prior or str
    n : int
        Number of seeds (``0..n-1``) when ``seeds`` is not given.
    objective : str
        See :data:`firmopt.problems.OBJECTIVES`.
    workers : int
        Worker processes (1: in this process).
    out : path, optional
        Pool file (JSONL of accepted grasps); the per-seed log goes to :func:`runs_path`. With an
        existing log, finished seeds are skipped (resume).
    max_attempts, time_limit
        Per seed, see :meth:`GraspSynthesis.solve`.
    **problem_kw
        Further :class:`GraspSynthesis` options (beta, n_edges, d_min, ...).
    """
    import firmopt.objects as objects

    if int(workers) != workers or workers < 1:
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    seed_list: Sequence[int] = list(range(int(n))) if seeds is None else [int(s) for s in seeds]
    obj_ = objects.get(obj) if isinstance(obj, str) else obj
    spec = _problem_spec(hand, obj_, prior, objective, problem_kw)
    problem = _build(spec)  # validates every option here, before any worker starts
    solve_kw = {"max_attempts": max_attempts, "time_limit": time_limit}
    key = settings_key(spec, solve_kw)
    out_path = None if out is None else Path(out)
    done = _resumable_runs(out_path, key) if out_path is not None else {}
    todo = [s for s in seed_list if s not in done]
    bar = tqdm(total=len(seed_list), initial=len(seed_list) - len(todo), desc=f"{problem.hand.name}/{problem.obj.id}",
               unit="seed", disable=not progress)

    def keep(run: dict) -> None:
        run["settings"] = key
        done[run["seed"]] = run
        if out_path is not None:
            if "grasp" in run:
                append_jsonl(out_path, run["grasp"])
            append_jsonl(runs_path(out_path), {k: v for k, v in run.items() if k != "grasp"} | {"has_grasp": "grasp" in run})
        bar.update(1)
        bar.set_postfix(accepted=sum(r["status"] == "converged" for r in done.values()))

    try:
        if workers == 1 or len(todo) <= 1:
            for s in todo:
                keep(_record(problem, s, solve_kw))
        else:
            with ProcessPoolExecutor(max_workers=int(workers), initializer=_init_worker, initargs=(spec,)) as pool:
                pending = {pool.submit(_solve_seed, (s, solve_kw)) for s in todo}
                while pending:
                    finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                    for fut in finished:
                        keep(fut.result())
    finally:
        bar.close()
    runs = [done[s] for s in seed_list if s in done]
    if out_path is not None and out_path.exists():
        from firmopt.grasp import load_grasps

        wanted = {problem.grasp_id(s) for s in seed_list}
        # a seed interrupted between its grasp and its run line is solved again: keep one copy
        grasps = list({g.id: g for g in load_grasps(out_path) if g.id in wanted}.values())
    else:
        grasps = [Grasp.from_dict(r["grasp"]) for r in runs if "grasp" in r]
    return PoolResult(grasps, runs, out_path)
