"""Profile of ``firmopt study all --hand H --full``: every stage timed on a sample at full settings, projected.

Runs every study of :data:`firmopt.studies.STUDIES` with the ``--full`` preset (its object sets,
priors, beta grid, friction sweep, lift subset) except the seeds per object (``--sample`` of them)
into ``--out``, then reads what the records measured, one work unit at a time:

- synthesis: the wall time of every seed (``<object>.runs.jsonl``) per arm x object, times the
  seeds ``--full`` runs for that arm x object;
- scores: the ``elapsed`` of every score record, per grasp of each pool x object (the
  representatives' extra scores of the per-object study are a fixed count and are not scaled),
  times the grasps the full run is projected to accept (the sample's acceptance x full seeds);
- MuJoCo: the wall time of every trial (inferred trials cost 0), per shaken / lifted grasp, times
  the projected shaken grasps (all of the evaluated pool on the simulation objects) and lifts
  (``min(lift_per_object, accepted)`` per object);
- the rest (cross-dataset scoring, tables, bootstraps, figures): the sample's stage wall times from
  the summaries as measured (the figures and the bootstrap loops hardly grow with the seeds), and
  scaled by full / sample seeds as an upper bound (not in the total);
- the pool stages' time besides the seeds (problem builds, reading pool files), measured, not scaled.

The projected wall time divides the core-seconds by ``--workers`` (ideal scaling: every stage is a
list of independent units on :func:`firmopt.runs.execute`). The table goes to stdout and
``<out>/profile.md``.

    FIRMOPT_YCB_DIR=DIR OMP_NUM_THREADS=1 python -m firmopt.studies.bench_study --hand allegro --sample 2 --out prof_allegro
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

__all__ = ["main", "projection", "sample_run", "stage_times"]


def _configs(hand: str, sample: int, out: Path, workers: int, ycb_root: Path | None) -> dict:
    from . import STUDIES, config_for, study_module

    cfgs = {}
    for name in STUDIES:
        full_n = study_module(name).SIZES["full"]["n"]
        cfgs[name] = config_for(name, (hand,), "full", n=min(sample, full_n), out=out, workers=workers,
                                ycb_root=ycb_root, progress=False)
    return cfgs


def sample_run(hand: str, sample: int, out: Path, workers: int = 1,
               ycb_root: Path | None = None) -> dict[str, tuple[float, float]]:
    """Run every study at the full preset with ``sample`` seeds per object; ``(wall, cpu)`` seconds per
    study (with one worker everything runs in this process, so ``cpu / wall`` is the share of a core
    the run got: the records' wall times over-count a loaded machine's work by ``wall / cpu``)."""
    from . import study_module
    from .config import StudyError

    walls = {}
    for name, cfg in _configs(hand, sample, out, workers, ycb_root).items():
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            study_module(name).run(cfg)
        except StudyError as exc:
            print(f"{name}: {exc}", file=sys.stderr)
        walls[name] = (time.perf_counter() - t0, time.process_time() - c0)
    return walls


def stage_times(summary: Path) -> dict[str, float]:
    """The ``## Stage wall times`` of a ``summary.md`` (stage -> seconds)."""
    if not summary.exists():
        return {}
    text = summary.read_text()
    block = text.split("## Stage wall times", 1)[1].split("##", 1)[0] if "## Stage wall times" in text else ""
    return {m.group(1): float(m.group(2)) for m in re.finditer(r"^- (\w+): ([0-9.]+) s", block, re.MULTILINE)}


def _jsonl(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()] if path.exists() else []


def projection(hand: str, sample: int, out: Path, workers: int = 2, ycb_root: Path | None = None) -> list[dict]:
    """Rows ``stage, units_sample, s_per_unit, units_full, core_s_full, wall_min_full`` from the records in ``out``."""
    from . import study_module
    from .config import file_name, resolve_objects

    cfgs = _configs(hand, sample, out, workers, ycb_root)
    full_n = {name: study_module(name).SIZES["full"]["n"] for name in cfgs}
    # full seeds per (arm folder, object file): the evaluated pool for every study that uses it,
    # the extra synthesis arms for the synthesis study
    seeds_full: dict[tuple[str, str], int] = {}
    sim_objects, lift_k = set(), cfgs["predictive"].lift_per_object
    for name, cfg in cfgs.items():
        files = {file_name(o.name) for o in resolve_objects(cfg).values()}
        arms = cfg.synthesis_arms if name == "synthesis" else (cfg.eval_arm,)
        for arm in arms:
            for f in files:
                seeds_full[arm.folder, f] = max(seeds_full.get((arm.folder, f), 0), full_n[name])
        if name in ("predictive", "lift-certification"):
            sim_objects |= files
    eval_folder = cfgs["aggregate"].eval_arm.folder
    tag_of = {a.folder: a.tag for a in (*cfgs["synthesis"].synthesis_arms, cfgs["aggregate"].eval_arm)}

    rows = []
    pool_of, grasps_full, n_sample = {}, {}, {}
    syn_s, syn_units, syn_full, syn_core = [], 0, 0, 0.0
    for runs_file in sorted((out / "pools" / hand).glob("*/*/*.runs.jsonl")):
        arm, obj = runs_file.parent.parent.name, runs_file.name[: -len(".runs.jsonl")]
        recs = _jsonl(runs_file)
        if not recs or (arm, obj) not in seeds_full:
            continue
        walls = [float(r["wall_time"]) for r in recs]
        acc = [r for r in recs if r["status"] == "converged"]
        nf = seeds_full[arm, obj]
        syn_units += len(recs)
        syn_full += nf
        syn_core += float(np.mean(walls)) * nf
        syn_s += walls
        n_sample[arm, obj] = len(acc)
        grasps_full[arm, obj] = len(acc) / len(recs) * nf
        for r in acc:
            pool_of[f"{hand}/{tag_of[arm]}", r["grasp"]["id"]] = (arm, obj)
    rows.append(_row("synthesis (seeds)", syn_units, syn_s, syn_full, syn_core, workers))

    # scores: per grasp of each (arm, object); the per-object representatives' extra jobs are fixed
    per_grasp, fixed = defaultdict(float), 0.0
    units, n_jobs = 0, 0
    for r in _jsonl(out / "records" / "scores.jsonl"):
        key = pool_of.get((r["pool"], r["grasp_id"]))
        if key is None:
            continue
        n_jobs += 1
        rep = r["what"] == "curve" or (r["what"] == "certificate" and abs(float(r["beta"]) - cfgs["aggregate"].beta) > 1e-12)
        if rep:
            fixed += float(r["elapsed"])
        else:
            per_grasp[key] += float(r["elapsed"])
    sc_core = fixed + sum(t / max(n_sample[k], 1) * grasps_full[k] for k, t in per_grasp.items())
    units = sum(n_sample[k] for k in per_grasp)
    rows.append(_row(f"scores ({n_jobs} records)", units, [t / max(n_sample[k], 1) for k, t in per_grasp.items()],
                     sum(grasps_full[k] for k in per_grasp), sc_core, workers))

    # MuJoCo trials, per grasp and protocol
    per = defaultdict(lambda: defaultdict(float))
    for r in _jsonl(out / "records" / "trials.jsonl"):
        g_hand, obj = r["grasp_id"].split("/")[:2]
        if g_hand != hand:
            continue
        per[r["protocol"]][r["grasp_id"], obj] += float(r.get("wall_time", 0.0))
    for protocol, costs in sorted(per.items()):
        by_obj = defaultdict(list)
        for (_, obj), t in costs.items():
            by_obj[obj].append(t)
        core, full_units = 0.0, 0.0
        for obj, ts in by_obj.items():
            g = next((v for (a, o), v in grasps_full.items() if a == eval_folder and o == obj), 0.0)
            n = g if protocol == "shake" else min(float(lift_k or g), g)
            core += float(np.mean(ts)) * n
            full_units += n
        rows.append(_row(f"MuJoCo {protocol} (grasps x {len(cfgs['predictive'].mus)} frictions)",
                         sum(map(len, by_obj.values())), [t for ts in by_obj.values() for t in ts], full_units, core,
                         workers))

    rest, scale, pool_stage = 0.0, 0.0, 0.0
    for name, cfg in cfgs.items():
        t = stage_times(cfg.study_dir / "summary.md")
        rest += t.get("analysis", 0.0) + (t.get("scores", 0.0) if name == "cross-dataset" else 0.0)
        pool_stage += t.get("pools", 0.0)
        scale = max(scale, full_n[name] / cfg.n)
    # the pool stages' time besides the seeds: problem builds and pool files, a fixed cost per pool and study
    overhead = max(pool_stage - sum(syn_s), 0.0)
    rows.append(_row("pool stages besides the seeds (problem builds, files; not scaled)", len(cfgs), [overhead],
                     len(cfgs), overhead, 1))
    rows.append(_row("analysis + cross-dataset scores (sample stage times, not scaled)", len(cfgs), [rest], len(cfgs),
                     rest, 1))
    rows.append(_row("  the same scaled by full / sample seeds (upper bound)", len(cfgs), [rest], len(cfgs), rest * scale, 1))
    serial = rows[-3]["core_s_full"] + rows[-2]["core_s_full"]
    total = sum(r["core_s_full"] for r in rows[:-3]) / workers + serial
    rows.append({"stage": "total (analysis not scaled)", "units_sample": "", "s_per_unit": "", "units_full": "", "core_s_full": "",
                 "wall_min_full": total / 60.0})
    return rows


def _row(stage: str, units: int, costs, units_full: float, core: float, workers: int) -> dict:
    return {"stage": stage, "units_sample": units, "s_per_unit": float(np.mean(costs)) if len(costs) else float("nan"),
            "units_full": round(float(units_full)), "core_s_full": core, "wall_min_full": core / workers / 60.0}


def main(argv=None) -> int:
    from firmopt.records import markdown_table

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--hand", required=True)
    ap.add_argument("--sample", type=int, default=2, help="seeds per object of the sample run")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--workers", type=int, default=1, help="workers of the sample run")
    ap.add_argument("--project-workers", type=int, default=2, help="workers the projection divides by")
    ap.add_argument("--ycb-root", type=Path, default=None)
    ap.add_argument("--no-run", action="store_true", help="project from the records already in --out")
    args = ap.parse_args(argv)
    walls = {} if args.no_run else sample_run(args.hand, args.sample, args.out, args.workers, args.ycb_root)
    rows = projection(args.hand, args.sample, args.out, args.project_workers, args.ycb_root)
    text = (f"# Projected `firmopt study all --hand {args.hand} --full` on {args.project_workers} workers\n\n"
            f"Sample: {args.sample} seeds per object at the full preset (`python -m firmopt.studies.bench_study "
            f"{' '.join(sys.argv[1:] if argv is None else argv)}`).\n\n"
            + markdown_table(rows, list(rows[0]), floatfmt=".3g")
            + ("\n\nSample wall / CPU time per study (s): " + ", ".join(f"{k} {w:.0f} / {c:.0f}" for k, (w, c) in walls.items())
               + f"; CPU / wall {sum(c for _, c in walls.values()) / max(sum(w for w, _ in walls.values()), 1e-9):.2f} "
               "(below 1: the machine was shared, and the projection above, made of wall times, over-counts by its inverse)"
               if walls else ""))
    print(text)
    (args.out / "profile.md").write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
