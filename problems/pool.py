"""Grasp pools: many seeds of one synthesis problem, in parallel, written as they finish.

:func:`synthesize_pool` solves seeds ``0..n-1`` (or the seeds given) of a :class:`GraspSynthesis`
in worker processes (each builds the problem once), shows a progress bar and appends every
result as it arrives, in one write per seed: a line of ``<out>.runs.jsonl`` (status, attempts,
iterations, wall time, and the accepted grasp). The pool file ``out`` (a JSONL pool of
:class:`~firmopt.grasp.Grasp` records, certificate and synthesis statistics in ``meta``) is that
log's view (:class:`firmopt.runs.LogView`): appended after each run line and rebuilt from the log
when a run starts, so a kill at any point neither loses nor duplicates a grasp. An interrupted run
resumes where it stopped: seeds already in the runs file are not solved again (seeds that ended
in ``error`` are). Every run records a fingerprint of the problem and budget settings; resuming a
file written with other settings is refused rather than mixing two pools in one file, and a
second run on the same file while the first is writing is refused (:class:`firmopt.runs.RunLocked`).
"""

from __future__ import annotations

import os
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Sequence

from firmopt.grasp import Grasp
from firmopt.records import read_jsonl
from firmopt.runs import Executor, LogView, Progress, RunLog, WorkerSetup, execute, fingerprint, make_executor
from firmopt.validation import check_int, check_positive

__all__ = ["synthesize_pool", "PoolResult", "runs_path", "read_runs", "check_seeds", "MAX_SEEDS", "MAX_SEED"]

#: Most seeds one pool call takes (``n`` or ``len(seeds)``): larger pools are run in parts.
MAX_SEEDS = 1_000_000
#: Seeds are ``0 <= seed <= MAX_SEED`` (numpy's seed words are unsigned 32-bit integers).
MAX_SEED = 2**32 - 1

RUNS_SCHEMA = "firmopt.synthesis-run/2"  # /2: the line carries the grasp (the pool file is its view)


def runs_path(out: str | os.PathLike) -> Path:
    """The per-seed log that goes with a pool file: ``pool.jsonl`` -> ``pool.runs.jsonl``."""
    out = Path(out)
    return out.with_name(out.stem + ".runs.jsonl")


def read_runs(out: str | os.PathLike) -> list[dict]:
    """The per-seed records of a pool, as committed (empty if none yet; a line a kill cut is not one)."""
    path = runs_path(out)
    return list(read_jsonl(path, committed_only=True)) if path.exists() else []


@dataclass(frozen=True)
class PoolResult:
    """What a pool run produced (including seeds finished by earlier, interrupted runs)."""

    grasps: list[Grasp]
    runs: list[dict]
    out: Path | None

    @property
    def acceptance(self) -> float:
        return sum(r["status"] == "converged" for r in self.runs) / max(len(self.runs), 1)


def check_seeds(n: Any = None, seeds: Iterable[int] | None = None) -> list[int]:
    """The seeds of a pool: ``0..n-1``, or ``seeds`` (distinct integers in ``[0, MAX_SEED]``), at most
    :data:`MAX_SEEDS` of them; a ``ValueError`` names ``n`` or ``seeds`` and the limit otherwise."""
    if seeds is None:
        return list(range(check_int(n, "n (number of seeds)", low=1, high=MAX_SEEDS)))
    if isinstance(seeds, (str, bytes)) or not hasattr(seeds, "__iter__"):
        raise ValueError(f"seeds must be an iterable of integers, got {seeds!r}")
    if hasattr(seeds, "__len__") and len(seeds) > MAX_SEEDS:
        raise ValueError(f"seeds must hold at most MAX_SEEDS = {MAX_SEEDS} seeds, got {len(seeds)}")
    out: list[int] = []
    for s in seeds:
        out.append(check_int(s, "seeds", low=0, high=MAX_SEED))
        if len(out) > MAX_SEEDS:
            raise ValueError(f"seeds must hold at most MAX_SEEDS = {MAX_SEEDS} seeds")
    if not out:
        raise ValueError("seeds must name at least one seed")
    if len(set(out)) != len(out):
        raise ValueError("seeds must be distinct")
    return out


def _problem_spec(hand, obj, prior, objective, problem_kw) -> dict:
    return {"hand": hand, "obj": obj.to_dict() if hasattr(obj, "to_dict") else obj,
            "prior": prior.to_dict() if hasattr(prior, "to_dict") else prior,
            "objective": objective, "kw": dict(problem_kw)}


def settings_key(spec: dict, solve_kw: dict) -> str:
    """Fingerprint (:func:`firmopt.runs.fingerprint`) of what determines a seed's result: hand, object,
    prior, objective, options, budget."""
    hand = spec["hand"] if isinstance(spec["hand"], str) else spec["hand"].name
    return fingerprint({**spec, "hand": hand, "budget": solve_kw})


def _build(spec: dict):
    import firmopt.objects as objects
    from firmopt.prior_specs import parse_prior

    from .synthesis import GraspSynthesis

    obj = spec["obj"]
    obj = objects.from_dict(obj) if isinstance(obj, dict) else obj
    return GraspSynthesis(spec["hand"], obj, prior=parse_prior(spec["prior"]), objective=spec["objective"], **spec["kw"])


def _solve_seed(problem, unit: tuple[int, dict]) -> dict:
    seed, solve_kw = unit
    return _record(problem, seed, solve_kw)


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


def _run_log(out: Path | None, key: str) -> RunLog:
    """The per-seed log of a pool, ``out`` its view (seeds that ended in ``error`` are solved again)."""
    if out is None:
        return RunLog(None, key=lambda r: r["seed"], finished=lambda r: r["status"] != "error")
    return RunLog(runs_path(out), key=lambda r: r["seed"], settings=key, finished=lambda r: r["status"] != "error",
                  schema=RUNS_SCHEMA, view=LogView(out, lambda r: r.get("grasp")),
                  mismatch=f"runs made with other settings (hand, object, prior, objective, options or budget); or "
                           f"delete {out} and {runs_path(out)}")


def synthesize_pool(
    hand: Any,
    obj: Any,
    prior: Any = "adverse",
    n: int = 10,
    objective: str = "risk_min_weight",
    workers: int = 1,
    out: str | os.PathLike | None = None,
    executor: str | Executor = "local",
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
        Worker processes (1: in this process), or Ray tasks in flight (0: no limit).
    out : path, optional
        Pool file (JSONL of accepted grasps); the per-seed log goes to :func:`runs_path`. With an
        existing log, finished seeds are skipped (resume).
    executor : {"local", "ray"} or Executor
        Where the seeds are solved (:func:`firmopt.runs.make_executor`; an executor built with
        ``make_executor("ray", workers, address)`` reaches a given cluster).
    max_attempts, time_limit
        Per seed, see :meth:`GraspSynthesis.solve`.
    **problem_kw
        Further :class:`GraspSynthesis` options (beta, n_edges, d_min, ...).
    """
    import firmopt.objects as objects

    seed_list: Sequence[int] = check_seeds(n, seeds)
    check_int(max_attempts, "max_attempts", low=1)  # the budget, checked before any worker starts
    if time_limit is not None:  # (values kept as given: they are part of the settings fingerprint)
        check_positive(time_limit, "time_limit", "s")
    runner = make_executor(executor, workers)
    obj_ = objects.get(obj) if isinstance(obj, str) else obj
    spec = _problem_spec(hand, obj_, prior, objective, problem_kw)
    solve_kw = {"max_attempts": max_attempts, "time_limit": time_limit}
    key = settings_key(spec, solve_kw)
    out_path = None if out is None else Path(out)
    problem = None
    if out_path is None or not runs_path(out_path).exists():
        problem = _build(spec)  # a new pool: every option is validated here, before the log is opened or a worker starts
    with _run_log(out_path, key) as log:
        todo = [s for s in seed_list if s not in log]

        accepted = Counter()  # the bar's count, kept as records come (the log streams them from its file)

        def record(run: dict) -> dict:
            accepted.update(converged=run["status"] == "converged")
            return dict(run, settings=key, has_grasp="grasp" in run)

        if todo:  # a finished pool (same settings fingerprint, so options once validated) builds no problem
            problem = problem or _build(spec)
            accepted.update(converged=sum(r["status"] == "converged" for r in log.records()))
            bar = Progress(desc=f"{problem.hand.name}/{problem.obj.id}", unit="seed", total=len(seed_list),
                           initial=len(seed_list) - len(todo), enabled=progress,
                           postfix=lambda log: {"accepted": accepted["converged"]})
            execute(_solve_seed, [(s, solve_kw) for s in todo], log, executor=runner, record=record,
                    setup=WorkerSetup(_build, (spec,)), local=problem, progress=bar)
    wanted = set(seed_list)
    runs = [log.get(s) for s in seed_list if s in log]
    grasps = [Grasp.from_dict(r["grasp"]) for r in log.records() if "grasp" in r and r["seed"] in wanted]
    return PoolResult(grasps, runs, out_path)
