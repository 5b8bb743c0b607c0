"""Stage 1 of the studies, pools: every hand x object synthesized by one arm (resumable).

:func:`build_pools` runs :func:`firmopt.problems.synthesize_pool` (seeds ``0..n-1``) into
``OUT/pools/<hand>/<objective>@<prior>/<settings>/<object>.jsonl`` on the study's executor, so a
rerun continues the pool and a study rerun with other synthesis settings starts a new one.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from firmopt.grasp import Grasp
from firmopt.runs import Executor, fingerprint

from .analysis import timed
from .config import Arm, StudyConfig, StudyError, file_name, resolve_objects

__all__ = ["PoolSet", "pool_path", "build_pools", "require_grasps", "pool_rows", "pool_notes", "evaluated_pools"]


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
    settings = fingerprint({**cfg.synthesis_budget(), **cfg.problem_options()})
    return cfg.out / "pools" / hand / arm.folder / settings / f"{file_name(obj.name)}.jsonl"



def build_pools(cfg: StudyConfig, arm: Arm, objects: Mapping[str, Any], executor: Executor | None = None) -> dict[str, PoolSet]:
    """Stage 1: the pool of ``arm`` for every configured hand and object (resumable).

    Objects wider than a hand's aperture are skipped (named in ``PoolSet.skipped``); seeds that
    fail are logged in the runs (status) and produce no grasp.
    """
    from firmopt.problems import synthesize_pool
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
            res = synthesize_pool(hand, obj, prior=arm.prior, objective=arm.objective, seeds=cfg.seeds,
                                  out=pool_path(cfg, hand, arm, obj), executor=executor, progress=cfg.progress,
                                  **cfg.synthesis_budget(), **cfg.problem_options())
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

