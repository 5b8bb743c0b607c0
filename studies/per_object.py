"""Per-object study (paper ``ssec:cvar_sensitivity``): one representative grasp per object.

The representative of a hand x object is the force-closed grasp that maximizes ``eps_beta``
under the reference prior at ``beta`` (paper: nominal, 0.9). For it: ``n_c``, ``eps_nom``,
``l_star``, ``eps_beta`` at beta in {0.5, 0.8, 0.9, 0.95} under the reference prior, ``eps_beta``
at ``beta`` under the stress prior and its ``beta_c`` (``tab:main_results``); the
beta-sensitivity band over the representatives (``fig:beta_sensitivity``); the per-object
quality comparison (``fig:quality_comparison``); the ``eps(mu)`` curve of two grasps with
``mu_star`` and ``v_beta`` marked (``fig:epsmu``).
"""

from __future__ import annotations

import numpy as np

from . import paper
from .analysis import force_closed, timed, v_beta
from .config import QUICK_TIME_LIMIT, StudyConfig, StudyError
from .output import Headline, StudyOutput, StudyResult, fmt, new_figure
from .pools import evaluated_pools, pool_rows
from .scores import ScoreRequest, score

__all__ = ["TITLE", "SIZES", "TABLE_BETAS", "run", "representatives", "curve_pair"]

TITLE = "Per-object analysis of representative grasps (tab:main_results, fig:beta_sensitivity, fig:epsmu)"
#: The paper's seven RealHand L6 objects (the tomato soup can replaces the master chef can).
PAPER_OBJECTS = ("cube", "box", "cylinder", "potted_meat_can", "mustard_bottle", "tomato_soup_can", "tennis_ball")
SIZES = {
    "quick": {"objects": ("cube", "cylinder", "tennis_ball"), "n": 3, "time_limit": QUICK_TIME_LIMIT},
    "full": {"objects": PAPER_OBJECTS, "n": 100},
}
#: Confidence levels of the reference-prior columns of ``tab:main_results``.
TABLE_BETAS = (0.5, 0.8, 0.9, 0.95)


def representatives(cfg: StudyConfig, pools, scores) -> list[tuple[str, str, object]]:
    """``(pool tag, object name, grasp)`` of the force-closed grasp maximizing the reference
    ``eps_beta`` for every hand x object with at least one force-closed grasp."""
    out = []
    for ps in pools.values():
        for name, grasps in ps.grasps.items():
            best, best_val = None, -np.inf
            for g in grasps:
                c = scores.certificate(ps.tag, g.id, cfg.reference_prior, cfg.beta)
                if force_closed(c) and float(c["eps_beta"]) > best_val:
                    best, best_val = g, float(c["eps_beta"])
            if best is not None:
                out.append((ps.tag, name, best))
    return out


def curve_pair(rows: list[dict]) -> list[dict]:
    """The two rows whose curves ``fig:epsmu`` draws: the paper's mustard bottle and tennis ball
    when both are there, else the lowest and the highest stress ``beta_c``."""
    by_obj = {paper.paper_object(r["object"]): r for r in rows}
    if "mustard_bottle" in by_obj and "tennis_ball" in by_obj:
        return [by_obj["mustard_bottle"], by_obj["tennis_ball"]]
    ranked = sorted(rows, key=lambda r: (r["beta_c"], r["eps_stress"]))
    return [ranked[0], ranked[-1]] if len(ranked) > 1 else ranked


def _row(cfg: StudyConfig, tag: str, name: str, g, scores) -> dict:
    ref, st = cfg.reference_prior, cfg.stress_prior
    c = scores.certificate(tag, g.id, ref, cfg.beta)
    cs = scores.certificate(tag, g.id, st, cfg.beta)
    row = {"hand": tag.split("/")[0], "object": name, "grasp": g.id, "n_c": g.n_contacts,
           "eps_nom": float(c["eps_nom"]),
           # the paper's tab:main_results eps_nom uses unit-edge generators: W scales by 1/sqrt(1 + mu^2), so does eps
           "eps_nom_unit_edge": float(c["eps_nom"]) / np.sqrt(1.0 + cfg.mu_nom**2) if cfg.normalization == "unit_normal"
           else float(c["eps_nom"]),
           "l_star": float(c["l_star"])}
    for b in TABLE_BETAS:
        row[f"eps[{ref}]@{b:g}"] = float(scores.certificate(tag, g.id, ref, b)["eps_beta"])
    row["eps_stress"] = float(cs["eps_beta"])
    row["certified_stress"] = bool(cs["certified"])
    row["beta_c"] = float(cs["beta_c"])
    row["mu_star"] = float(cs["mu_star"])
    row["_tag"] = tag
    return row


def _band(cfg: StudyConfig, reps, scores) -> tuple[dict, int]:
    """eps_beta on the beta grid per prior for every representative, and the count of grasps whose
    eps_beta rises anywhere with beta (the paper: none, eps_beta is non-increasing)."""
    band, violations = {}, 0
    for p in cfg.priors:
        mus = [v_beta(p, b) for b in cfg.beta_grid]
        vals = np.array([[scores.eps(tag, g.id, m) for m in mus] for tag, _, g in reps])
        band[p] = vals
        violations += int(np.sum(np.any(np.diff(vals, axis=1) > 1e-12, axis=1)))
    return band, violations


def _figures(cfg: StudyConfig, out: StudyOutput, rows, band, scores) -> None:
    fig, (ax,) = new_figure()
    grid = np.array(cfg.beta_grid)
    for p, color in zip(cfg.priors, ("tab:blue", "tab:green", "tab:orange", "tab:purple")):
        vals = band[p]
        ax.plot(grid, np.median(vals, axis=0), color=color, marker="o", label=f"{p} (median)")
        ax.fill_between(grid, vals.min(axis=0), vals.max(axis=0), color=color, alpha=0.2)
    ax.axhline(0.0, color="k", lw=0.8, ls="--")
    ax.set_xlabel(r"confidence $\beta$")
    ax.set_ylabel(r"$\epsilon^{(\beta)}$")
    ax.set_title(f"Beta sensitivity ({len(rows)} representative grasps; band: min-max)")
    ax.legend(fontsize=8)
    out.figure(fig, "beta_sensitivity")

    fig, (ax,) = new_figure(width=max(5.0, 0.9 * len(rows)))
    x = np.arange(len(rows))
    ref, st = cfg.reference_prior, cfg.stress_prior
    ax.bar(x - 0.27, [r["eps_nom"] for r in rows], 0.27, label=r"$\epsilon_\mathrm{nom}$")
    ax.bar(x, [r[f"eps[{ref}]@{cfg.beta:g}"] for r in rows], 0.27, label=f"eps_beta {ref}")
    ax.bar(x + 0.27, [r["eps_stress"] for r in rows], 0.27, label=f"eps_beta {st}")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xticks(x, [f"{r['object']}\n({r['hand']})" if len(cfg.hands) > 1 else r["object"] for r in rows],
                  rotation=45, ha="right")
    ax.set_ylabel("margin")
    ax.legend(fontsize=8)
    ax.set_title(f"Per-object quality (beta = {cfg.beta:g})")
    out.figure(fig, "quality_comparison")

    fig, (ax,) = new_figure()
    for r, color in zip(curve_pair(rows), ("tab:red", "tab:blue")):
        mus, eps = scores.curve(r["_tag"], r["grasp"])
        ax.plot(mus, eps, color=color, label=f"{r['object']} ({r['hand']})")
        if np.isfinite(r["mu_star"]):
            ax.axvline(r["mu_star"], color=color, ls=":", lw=1.0)
            ax.annotate(r"$\mu^*$", (r["mu_star"], 0.0), color=color, textcoords="offset points", xytext=(3, 5))
    v = v_beta(st, cfg.beta)
    ax.axvline(v, color="k", ls="--", lw=1.0)
    ax.annotate(f"v_{cfg.beta:g} ({st}) = {v:.3f}", (v, ax.get_ylim()[1]), textcoords="offset points", xytext=(3, -12),
                fontsize=8)
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xlabel(r"friction $\mu$")
    ax.set_ylabel(r"$\epsilon(\mu)$ (unit-normal generators)")
    ax.legend(fontsize=8)
    ax.set_title("Quality curves eps(mu)")
    out.figure(fig, "epsmu")


def run(cfg: StudyConfig) -> StudyResult:
    """Run the per-object study (stages: pools, scores, analysis)."""
    out = StudyOutput(cfg)
    objects, pools = evaluated_pools(cfg, out.timings, out.notes, "per-object")
    with timed(out.timings, "scores"):
        sel = ScoreRequest(certificates=((cfg.reference_prior, cfg.beta),))
        scores = score(cfg, [(ps.tag, g, sel) for ps in pools.values() for g in ps.all_grasps()])
        reps = representatives(cfg, pools, scores)
        if not reps:
            raise StudyError("per-object: no synthesized grasp is force-closed at mu_nom by its certificate")
        betas = sorted({*TABLE_BETAS, cfg.beta})
        req = ScoreRequest(
            certificates=tuple((cfg.reference_prior, b) for b in betas) + ((cfg.stress_prior, cfg.beta),),
            mus=tuple(sorted({v_beta(p, b) for p in cfg.priors for b in cfg.beta_grid})), curve=True)
        scores = score(cfg, [(tag, g, req) for tag, _, g in reps])
    with timed(out.timings, "analysis"):
        rows = [_row(cfg, tag, name, g, scores) for tag, name, g in reps]
        band, violations = _band(cfg, reps, scores)
        cols = [k for k in rows[0] if not k.startswith("_")]
        out.table("pools", pool_rows(pools), title="Synthesis pools")
        out.table("main_results", rows, cols,
                  title=f"Representative grasp per object (max eps_beta under {cfg.reference_prior} at beta={cfg.beta:g}); "
                        f"eps_stress, beta_c: {cfg.stress_prior} prior")
        ref_rows = [{"object": o, **vals} for o, vals in paper.MAIN_RESULTS.items()
                    if o in {paper.paper_object(r["object"]) for r in rows}]
        if ref_rows:
            out.table("main_results_paper", ref_rows,
                      title="The paper's tab:main_results rows for the same objects (RealHand L6)")
        out.table("beta_sensitivity", [
            {"prior": p, "beta": b, "v_beta": v_beta(p, b), "median": float(np.median(band[p][:, k])),
             "min": float(band[p][:, k].min()), "max": float(band[p][:, k].max())}
            for p in cfg.priors for k, b in enumerate(cfg.beta_grid)], title="eps_beta over the representatives")
        _figures(cfg, out, rows, band, scores)
    headline = []
    n_cert = sum(r["certified_stress"] for r in rows)
    headline.append(Headline(f"representatives certified under {cfg.stress_prior} at beta={cfg.beta:g}",
                             f"{n_cert}/{len(rows)}", "4/7", "tab:main_results"))
    headline.append(Headline("representatives whose eps_beta rises with beta (either prior)", violations, 0,
                             "ssec:cvar_sensitivity (non-increasing for every grasp)"))
    for r in rows:
        ref = paper.MAIN_RESULTS.get(paper.paper_object(r["object"]))
        label = f"{r['object']}" + (f" ({r['hand']})" if len(cfg.hands) > 1 else "")
        headline.append(Headline(f"{label}: eps_stress / beta_c", f"{fmt(r['eps_stress'], '.2g')} / {fmt(r['beta_c'], '.2f')}",
                                 None if ref is None else f"{ref['eps_adv_0.9']:.2g} / {ref['beta_c']:.2f}",
                                 "tab:main_results" if ref else ""))
    sec = ["## Reading\n\n" + " ".join(
        f"{r['object']}: eps_nom {fmt(r['eps_nom'])}, eps_beta {fmt(r[f'eps[{cfg.reference_prior}]@{cfg.beta:g}'])} "
        f"({cfg.reference_prior}), {fmt(r['eps_stress'])} ({cfg.stress_prior}), beta_c {fmt(r['beta_c'], '.2f')}."
        for r in rows)]
    return out.finish(TITLE, headline, sec, data={"representatives": [r["grasp"] for r in rows]})
