"""Cross-dataset study (paper ``ssec:crosscorpus``): certified fractions of any grasp pools under every prior.

Pools: the files given (any :func:`firmopt.grasp.load_grasps` format, e.g. a DexGraspNet import
written by ``firmopt import dexgraspnet``) and, unless disabled, the pool synthesized here for
every hand. Each is scored with :func:`firmopt.datasets.score_pool` (resumable, one record file per
pool under ``OUT/records/crosscorpus/``): a grasp is certified under a prior when ``eps_beta > 0``
at ``beta`` (``tab:crosscorpus``); the per-grasp ``eps_beta`` histograms are ``fig:crosscorpus_hist``.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np

from firmopt.datasets import score_pool
from firmopt.grasp import load_grasps

from . import paper
from .analysis import timed
from .config import QUICK_TIME_LIMIT, StudyConfig, StudyError, resolve_objects
from .output import Headline, StudyOutput, StudyResult, fmt, new_figure
from .pools import build_pools, pool_notes, pool_rows

__all__ = ["TITLE", "SIZES", "run", "paper_row"]

TITLE = "Cross-dataset certified fractions (tab:crosscorpus, fig:crosscorpus_hist)"
SIZES = {
    "quick": {"objects": ("cube", "cylinder"), "n": 3, "time_limit": QUICK_TIME_LIMIT},
    "full": {"objects": ("sphere", "cube", "box", "cylinder", "tennis_ball", "master_chef_can", "potted_meat_can",
                         "mustard_bottle"), "n": 100},
}


def paper_row(label: str, hand: str) -> tuple | None:
    """The ``tab:crosscorpus`` row a pool compares with: DexGraspNet imports with the paper's
    DexGraspNet subset, a LEAP or Allegro pool with the paper's FRoGGeR pool of that hand."""
    if "dexgraspnet" in f"{label} {hand}".lower():
        return paper.CROSSCORPUS[2]
    return next((r for r in paper.CROSSCORPUS[:2] if r[1] == hand), None)


def _score(cfg: StudyConfig, label: str, grasps: list, path: Path):
    return score_pool(grasps, priors={p: p for p in cfg.priors}, beta=cfg.beta, mu_nom=cfg.mu_nom, n_edges=cfg.n_edges,
                      normalization=cfg.normalization, qp_solver=cfg.qp_solver, out=path, executor=cfg.executor_(),
                      progress=cfg.progress)


def _figure(cfg: StudyConfig, out: StudyOutput, results: list[tuple[str, str, object]]) -> None:
    fig, axes = new_figure(len(results), width=4.6, height=3.6)
    for ax, (label, hand, res) in zip(axes, results):
        vals = {p: res.eps_beta_values(p) for p in cfg.priors}
        allv = np.concatenate(list(vals.values()))
        bins = np.linspace(np.nanmin(allv), np.nanmax(allv), 31) if allv.size and np.ptp(allv) > 0 else 10
        for p, color in zip(cfg.priors, ("tab:blue", "tab:green", "tab:orange", "tab:purple")):
            ax.hist(vals[p], bins=bins, alpha=0.55, color=color, label=p)
        ax.axvline(0.0, color="k", ls="--", lw=0.8)
        o = res.overall()
        ax.set_title(f"{label}\n{hand}, N={o['n']}: " + ", ".join(
            f"{p} {100 * o[f'certified_{p}']:.1f}%" for p in cfg.priors), fontsize=9)
        ax.set_xlabel(r"$\epsilon^{(\beta)}$, $\beta$ = %g" % cfg.beta)
        ax.legend(fontsize=7)
    out.figure(fig, "crosscorpus_hist")


def run(cfg: StudyConfig) -> StudyResult:
    """Run the cross-dataset study (stages: own pools, scoring of every pool, analysis)."""
    out = StudyOutput(cfg)
    pools: list[tuple[str, list]] = []
    if cfg.own_pool:
        objects = resolve_objects(cfg)
        with timed(out.timings, "pools"):
            own = build_pools(cfg, cfg.eval_arm, objects)
        out.notes += pool_notes(own)
        out.table("pools", pool_rows(own), title="Synthesis pools")
        for hand, ps in own.items():
            pools.append((f"firmopt-{hand}-{cfg.eval_arm.folder}", ps.all_grasps()))
    for label, path in cfg.pools:
        pools.append((label, load_grasps(path)))
    if not pools:
        raise StudyError("cross-dataset: no pool to score (give --pools FILE ... or keep the own pool)")
    empty = [label for label, gs in pools if not gs]
    if empty:
        raise StudyError(f"cross-dataset: pool(s) {', '.join(empty)} hold no usable grasps")
    results = []
    with timed(out.timings, "scores"):
        for label, grasps in pools:
            hand = Counter(g.hand or "?" for g in grasps).most_common(1)[0][0]
            res = _score(cfg, label, grasps, cfg.records_dir / "crosscorpus" / f"{label}.jsonl")
            results.append((label, hand, res))
    with timed(out.timings, "analysis"):
        rows, per_obj = [], []
        for label, hand, res in results:
            o = res.overall()
            ref = paper_row(label, hand)
            row = {"dataset": label, "hand": hand, "N": o["n"], "flagged": o["flagged"], "fc_nominal": o["fc_nominal"]}
            for p in cfg.priors:
                row[f"certified[{p}]"] = o[f"certified_{p}"]
                row[f"median_eps_beta[{p}]"] = o[f"median_eps_beta_{p}"]
            row["uncertain"] = o["uncertain"]
            if ref:
                row.update({"paper_dataset": f"{ref[0]} {ref[1]}", "paper_N": ref[2], "paper_certified[nominal]": ref[3],
                            "paper_certified[adverse]": ref[4]})
            rows.append(row)
            per_obj += [{"dataset": label, **r} for r in res.fraction_rows()]
        out.table("crosscorpus", rows, title=f"Fraction certified (eps_beta > 0 at beta={cfg.beta:g}) per pool and prior")
        out.table("crosscorpus_objects", per_obj, title="Certified fractions per object")
        out.table("crosscorpus_paper", [{"dataset": d, "hand": h, "N": n, "certified[nominal]": a, "certified[adverse]": b}
                                        for d, h, n, a, b in paper.CROSSCORPUS], title="The paper's tab:crosscorpus")
        _figure(cfg, out, results)
    headline = []
    for row in rows:
        for p in cfg.priors:
            ref_key = f"paper_certified[{p}]"
            headline.append(Headline(f"{row['dataset']} ({row['hand']}, N={row['N']}): certified under {p}",
                                     row[f"certified[{p}]"], row.get(ref_key),
                                     f"tab:crosscorpus ({row['paper_dataset']})" if ref_key in row else ""))
    sec = ["## Pools\n\n" + "\n".join(
        f"- `{label}`: {res.overall()['n']} grasps, {res.overall()['flagged']} flagged by their importer, "
        f"force-closed at mu_nom {fmt(100 * res.overall()['fc_nominal'], '.1f')}%" for label, _, res in results)]
    return out.finish(TITLE, headline, sec)
