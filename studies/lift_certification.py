"""Lift-certification study (paper ``apx:drkexec``): lift success by certificate at each friction.

The lift subset of the evaluated pools (first ``lift_per_object`` grasps by seed per hand x
object) is lifted with the graded lateral pull at every trial friction. Among the lifts
*established* at ``mu_nom`` (the raise holds there) that are force-closed at ``mu_nom``, the
certified-robust set (``eps_beta > 0`` under the stress prior at ``beta``) is compared with the
nominal-only set (``eps_beta <= 0``): success rate at each friction (``tab:drkcert``, with a
one-sided Fisher exact test of "certified succeed more often") and per object (``tab:drkexec``).
"""

from __future__ import annotations

import numpy as np
from scipy.stats import fisher_exact

from . import paper
from .analysis import timed
from .config import QUICK_TIME_LIMIT, StudyConfig, StudyError
from .output import Headline, StudyOutput, StudyResult, fmt, new_figure
from .pools import evaluated_pools, pool_rows
from .predictive import PAPER_OBJECTS, adverse_mus, grasp_table, lift_subset, rate_row
from .scores import ScoreRequest, score
from .simulation import simulate

__all__ = ["TITLE", "SIZES", "run", "certification_rows", "object_rows"]

TITLE = "Lift success by certification (tab:drkcert, tab:drkexec)"
SIZES = {
    "quick": {"objects": ("cube", "cylinder"), "n": 4, "lift_per_object": None, "time_limit": QUICK_TIME_LIMIT},
    "full": {"objects": PAPER_OBJECTS, "n": 100, "lift_per_object": 15},
}


def _mus_desc(cfg: StudyConfig) -> list[float]:
    return sorted(cfg.mus, reverse=True)


def certification_rows(cfg: StudyConfig, rows: list[dict]) -> list[dict]:
    """``tab:drkcert``: certified-robust vs nominal-only established lifts."""
    est = [r for r in rows if r["established"] and r["eps_nom"] > 0]
    sets = {"certified": [r for r in est if r["certified"]], "nominal_only": [r for r in est if not r["certified"]]}
    labels = {"certified": "certified-robust (eps_beta > 0)", "nominal_only": "nominal only (eps_beta <= 0)"}
    out = [rate_row({"set": labels[name]}, rs, _mus_desc(cfg), "success", paper.DRKCERT[name]) for name, rs in sets.items()]
    test = {"set": "one-sided Fisher exact p (certified > nominal only)", "n": len(est)}
    for m in _mus_desc(cfg):
        a = [sum(r["success_rate"][m] for r in rs) for rs in sets.values()]
        n = [len(rs) for rs in sets.values()]
        test[f"success@{m:g}"] = (float(fisher_exact([[a[0], n[0] - a[0]], [a[1], n[1] - a[1]]], alternative="greater")[1])
                                  if all(n) else np.nan)
    out.append(test)
    return out


def object_rows(cfg: StudyConfig, rows: list[dict]) -> list[dict]:
    """``tab:drkexec``: lifted grasps and success rates of the established ones, per hand x object and total."""
    keys = sorted({(r["hand"], r["object"]) for r in rows}, key=lambda k: (k[0], cfg.objects.index(k[1])))
    out = []
    for key in [*keys, ("all", "total")]:
        rs = [r for r in rows if key[0] == "all" or (r["hand"], r["object"]) == key]
        est = [r for r in rs if r["established"]]
        row = {"hand": key[0], "object": key[1], "grasps": len(rs), "lifted": len(est)}
        for m in _mus_desc(cfg):
            row[f"success@{m:g}"] = float(np.mean([r["success_rate"][m] for r in est])) if est else np.nan
        ref = paper.DRKEXEC.get(paper.paper_object(key[1]))
        if ref:
            row["paper_grasps"], row["paper_lifted"] = ref[0], ref[1]
            for m, v in zip((0.7, 0.4, 0.3, 0.2), ref[2:]):
                row[f"paper@{m:g}"] = v
        out.append(row)
    return out


def _figure(cfg: StudyConfig, out: StudyOutput, cert: list[dict]) -> None:
    fig, (ax,) = new_figure()
    mus = _mus_desc(cfg)
    for row, color in zip(cert[:2], ("tab:green", "tab:red")):
        ax.plot(mus, [row[f"success@{m:g}"] for m in mus], marker="o", color=color, label=f"{row['set']}, n={row['n']}")
    ax.set_xlabel(r"trial friction $\mu$")
    ax.set_ylabel("lift success rate")
    ax.set_ylim(0, 1.05)
    ax.invert_xaxis()
    ax.legend(fontsize=8)
    ax.set_title(f"Lift success by certificate ({cfg.stress_prior}, beta={cfg.beta:g})")
    out.figure(fig, "drkcert")


def run(cfg: StudyConfig) -> StudyResult:
    """Run the lift-certification study (stages: pools, scores, MuJoCo lifts, analysis)."""
    adverse = adverse_mus(cfg)  # validates the trial frictions before any stage runs
    out = StudyOutput(cfg)
    objects, pools = evaluated_pools(cfg, out.timings, out.notes, "lift-certification")
    lifts = lift_subset(cfg, pools)
    tag_of = {g.id: ps.tag for ps in pools.values() for g in ps.all_grasps()}
    req = ScoreRequest(certificates=((cfg.stress_prior, cfg.beta),), mus=adverse)
    with timed(out.timings, "scores"):
        scores = score(cfg, [(tag_of[g.id], g, req) for g in lifts])
    with timed(out.timings, "simulation"):
        trials = simulate(cfg, lifts, {obj.id: obj for obj in objects.values()}, ("lift",))
    with timed(out.timings, "analysis"):
        rows = grasp_table(cfg, pools, scores, trials, "lift", lifts)
        est = [r for r in rows if r["established"]]
        if not est:
            raise StudyError(f"lift-certification: none of the {len(rows)} lifts held the object at mu_nom = "
                             f"{cfg.mu_nom:g}; there is no established lift to grade")
        not_fc = sum(r["eps_nom"] <= 0 for r in est)
        if not_fc:
            out.notes.append(f"{not_fc} established lifts are not force-closed at mu_nom by their certificate and are "
                             "left out of tab:drkcert")
        out.table("pools", pool_rows(pools), title="Synthesis pools")
        cert = certification_rows(cfg, rows)
        out.table("drkcert", cert, title=f"Lift success of the {len(est)} established lifts by certification "
                                         f"({cfg.stress_prior}, beta={cfg.beta:g})")
        per_obj = object_rows(cfg, rows)
        out.table("drkexec", per_obj, title="Lift success per object (success rates among the established lifts)")
        _figure(cfg, out, cert)
    lo = min(cfg.mus)
    headline = [Headline("established lifts / lifted", f"{len(est)}/{len(rows)}", "51/105", "apx:drkexec")]
    for row, key in zip(cert[:2], ("certified", "nominal_only")):
        ref = paper.DRKCERT[key]
        headline.append(Headline(f"{row['set']}: n", row["n"], ref["n"], "tab:drkcert"))
        for m in _mus_desc(cfg):
            headline.append(Headline(f"{row['set']}: success at mu={m:g}", row[f"success@{m:g}"], ref["rates"].get(m),
                                     "tab:drkcert"))
    headline.append(Headline(f"Fisher p (certified > nominal only) at mu={lo:g}", cert[2][f"success@{lo:g}"], None, ""))
    total = per_obj[-1]
    for m in _mus_desc(cfg):
        ref = dict(zip((0.7, 0.4, 0.3, 0.2), paper.DRKEXEC["total"][2:]))
        headline.append(Headline(f"all established lifts: success at mu={m:g}", total[f"success@{m:g}"], ref.get(m),
                                 "tab:drkexec (total)"))
    sec = ["## Definitions\n\nEstablished lift: the raise holds at mu_nom = " + f"{cfg.mu_nom:g} (3 cm / 30 deg, at least "
           "two pads in contact). Success at a friction: the raise holds at that friction (the pull stages grade it "
           "further; see the per-grasp records). Certified: eps_beta > 0 under " + f"{cfg.stress_prior} at beta = "
           f"{cfg.beta:g}. Lift subset: the first {cfg.lift_per_object or 'all'} grasps by seed per hand x object."
           f" Lowest trial friction {fmt(lo)}."]
    return out.finish(TITLE, headline, sec)
