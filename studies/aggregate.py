"""Aggregate study (paper ``ssec:divergence``): how the risk margin relates to the friction-unaware ones.

On every force-closed grasp of the evaluated pools: Pearson correlations of ``eps_beta`` (each
prior) with ``eps_nom`` and ``l_star`` (``tab:aggregate``, Spearman alongside), the
friction-sensitive fraction (force-closed at ``mu_nom`` but ``eps_beta <= 0`` under the stress
prior) overall and per object, the divergence scatter (``fig:divergence``), the correlation with
``eps_nom`` against beta for every prior and the per-object loss-of-closure bars
(``fig:corrdegrade``).
"""

from __future__ import annotations

import numpy as np

from . import paper
from .analysis import force_closed, hand_groups, timed, v_beta
from .config import QUICK_TIME_LIMIT, StudyConfig, StudyError
from .output import Headline, StudyOutput, StudyResult, fmt, new_figure
from .pools import evaluated_pools, pool_rows
from .scores import ScoreRequest, score
from .stats import pearson, spearman

__all__ = ["TITLE", "SIZES", "run", "grasp_rows", "correlation_rows", "sensitivity_rows"]

TITLE = "Aggregate metric relationships (tab:aggregate, fig:divergence, fig:corrdegrade)"
#: The paper's eight objects (``ssec:objects``); the mustard bottle is a YCB mesh.
PAPER_OBJECTS = ("sphere", "cube", "box", "cylinder", "tennis_ball", "master_chef_can", "potted_meat_can",
                 "mustard_bottle")
SIZES = {
    "quick": {"objects": ("cube", "cylinder", "tennis_ball"), "n": 4, "time_limit": QUICK_TIME_LIMIT},
    "full": {"objects": PAPER_OBJECTS, "n": 100},
}


def grasp_rows(cfg: StudyConfig, pools, scores) -> list[dict]:
    """One row per grasp: hand, object, eps_nom, l_star, eps_beta per prior (at ``cfg.beta`` and on
    the beta grid), force closure and friction sensitivity under the stress prior."""
    grid = {(p, b): v_beta(p, b) for p in cfg.priors for b in cfg.beta_grid}  # once, not per grasp
    rows = []
    for ps in pools.values():
        for name, grasps in ps.grasps.items():
            for g in grasps:
                ref = scores.certificate(ps.tag, g.id, cfg.reference_prior, cfg.beta)
                row = {"hand": ps.hand, "object": name, "grasp": g.id, "n_c": g.n_contacts,
                       "eps_nom": float(ref["eps_nom"]), "l_star": float(ref["l_star"]), "force_closed": force_closed(ref)}
                for p in cfg.priors:
                    c = scores.certificate(ps.tag, g.id, p, cfg.beta)
                    row[f"eps_beta[{p}]"] = float(c["eps_beta"])
                    row[f"certified[{p}]"] = bool(c["certified"])
                    for b in cfg.beta_grid:
                        row[f"eps[{p}]@{b:g}"] = scores.eps(ps.tag, g.id, grid[p, b])
                row["friction_sensitive"] = row["force_closed"] and not row[f"certified[{cfg.stress_prior}]"]
                rows.append(row)
    return rows


def _pairs(cfg: StudyConfig) -> list[tuple[str, str, str]]:
    pairs = [("eps_nom vs l_star", "eps_nom", "l_star")]
    for p in cfg.priors:
        pairs += [(f"eps_beta[{p}] vs eps_nom", f"eps_beta[{p}]", "eps_nom"),
                  (f"eps_beta[{p}] vs l_star", f"eps_beta[{p}]", "l_star")]
    return pairs


def correlation_rows(cfg: StudyConfig, rows: list[dict]) -> list[dict]:
    """``tab:aggregate``: Pearson r (and Spearman rho) of each metric pair, per hand and combined."""
    out = []
    for label, x, y in _pairs(cfg):
        row = {"pair": label}
        for group, rs in hand_groups(cfg.hands, rows):
            row[f"r_{group}"] = pearson([r[x] for r in rs], [r[y] for r in rs])
            row[f"rho_{group}"] = spearman([r[x] for r in rs], [r[y] for r in rs])
            row[f"n_{group}"] = len(rs)
        ref = paper.AGGREGATE.get(label, {})
        for h in cfg.hands:
            if h in ref:
                row[f"paper_{h}"] = ref[h]
        row["paper_combined"] = ref.get("combined", float("nan"))
        out.append(row)
    return out


def sensitivity_rows(cfg: StudyConfig, rows: list[dict]) -> list[dict]:
    """Friction-sensitive fraction per hand x object, per hand and combined."""
    out = []

    def line(hand, obj, rs):
        fc = [r for r in rs if r["force_closed"]]
        k = sum(r["friction_sensitive"] for r in fc)
        pobj = paper.paper_object(obj) if obj != "all" else hand
        return {"hand": hand, "object": obj, "n": len(rs), "force_closed": len(fc), "friction_sensitive": k,
                "fraction": k / len(fc) if fc else float("nan"),
                "paper_fraction": paper.FRICTION_SENSITIVE.get(pobj, float("nan"))}

    for hand, rs in hand_groups(cfg.hands, rows):
        for obj in cfg.objects:
            sub = [r for r in rs if r["object"] == obj]
            if sub:
                out.append(line(hand, obj, sub))
        out.append(line(hand, "all", rs))
    return out


def _corr_vs_beta(cfg: StudyConfig, rows: list[dict]) -> list[dict]:
    out = []
    for p in cfg.priors:
        for b in cfg.beta_grid:
            row = {"prior": p, "beta": b, "v_beta": v_beta(p, b)}
            for group, rs in hand_groups(cfg.hands, rows):
                row[f"r_{group}"] = pearson([r[f"eps[{p}]@{b:g}"] for r in rs], [r["eps_nom"] for r in rs])
            out.append(row)
    return out


def _figures(cfg: StudyConfig, out: StudyOutput, rows: list[dict], corr_beta: list[dict], sens: list[dict]) -> None:
    s = cfg.stress_prior
    fig, (ax,) = new_figure()
    x = np.array([r["eps_nom"] for r in rows])
    y = np.array([r[f"eps_beta[{s}]"] for r in rows])
    bad = np.array([r["friction_sensitive"] for r in rows], dtype=bool)
    ax.scatter(x[~bad], y[~bad], s=12, color="tab:green", label="certified")
    ax.scatter(x[bad], y[bad], s=12, color="tab:red", label="friction-sensitive")
    ax.axhline(0.0, color="k", lw=0.8, ls="--")
    ax.set_xlabel(r"$\epsilon_\mathrm{nom}$ ($\mu$ = %g)" % cfg.mu_nom)
    ax.set_ylabel(r"$\epsilon^{(\beta)}$ under %s, $\beta$ = %g" % (s, cfg.beta))
    ax.set_title(f"Divergence ({len(rows)} force-closed grasps, {bad.sum()} lose closure)")
    ax.legend(fontsize=8)
    out.figure(fig, "divergence")

    fig, (left, right) = new_figure(2)
    group = cfg.main_group
    for p in cfg.priors:
        pts = [r for r in corr_beta if r["prior"] == p]
        left.plot([r["beta"] for r in pts], [r[f"r_{group}"] for r in pts], marker="o", label=p)
    left.set_xlabel(r"confidence $\beta$")
    left.set_ylabel(r"Pearson r($\epsilon^{(\beta)}$, $\epsilon_\mathrm{nom}$)")
    left.set_ylim(-1.05, 1.05)
    left.legend(fontsize=8)
    left.set_title(f"Correlation vs beta ({group})")
    per_obj = sorted((r for r in sens if r["hand"] == group and r["object"] != "all"), key=lambda r: r["fraction"])
    right.bar([r["object"] for r in per_obj], [r["fraction"] for r in per_obj], color="tab:red")
    right.set_ylim(0, 1)
    right.set_ylabel(f"fraction losing closure ({s}, beta={cfg.beta:g})")
    right.tick_params(axis="x", rotation=45)
    right.set_title("Loss of closure per object")
    out.figure(fig, "corrdegrade")


def run(cfg: StudyConfig) -> StudyResult:
    """Run the aggregate study (stages: pools, scores, analysis)."""
    out = StudyOutput(cfg)
    objects, pools = evaluated_pools(cfg, out.timings, out.notes, "aggregate")
    mus = tuple(sorted({v_beta(p, b) for p in cfg.priors for b in cfg.beta_grid}))
    req = ScoreRequest(certificates=tuple((p, cfg.beta) for p in cfg.priors), mus=mus)
    with timed(out.timings, "scores"):
        scores = score(cfg, [(ps.tag, g, req) for ps in pools.values() for g in ps.all_grasps()])
    with timed(out.timings, "analysis"):
        all_rows = grasp_rows(cfg, pools, scores)
        rows = [r for r in all_rows if r["force_closed"]]
        if not rows:
            raise StudyError(f"aggregate: none of the {len(all_rows)} accepted grasps is force-closed at mu_nom by "
                             "its certificate; nothing to correlate")
        if len(rows) < len(all_rows):
            out.notes.append(f"{len(all_rows) - len(rows)} accepted grasps are not force-closed at mu_nom by the "
                             "certificate and are left out")
        out.table("pools", pool_rows(pools), title="Synthesis pools")
        out.table("grasps", all_rows, title="Per-grasp metrics")
        corr = correlation_rows(cfg, rows)
        out.table("aggregate", corr, title=f"Metric correlations (Pearson r, Spearman rho), {len(rows)} force-closed grasps")
        sens = sensitivity_rows(cfg, rows)
        out.table("friction_sensitive", sens,
                  title=f"Friction-sensitive fraction (force-closed at mu={cfg.mu_nom:g}, eps_beta <= 0 under "
                        f"{cfg.stress_prior} at beta={cfg.beta:g})")
        corr_beta = _corr_vs_beta(cfg, rows)
        out.table("corr_vs_beta", corr_beta, title="Pearson r(eps_beta, eps_nom) against beta")
        _figures(cfg, out, rows, corr_beta, sens)
    group = cfg.main_group
    source = f"tab:aggregate ({group})" if group in ("leap", "allegro", "combined") else "tab:aggregate (combined)"
    headline = [Headline(f"Pearson r, {c['pair']} ({group})", c[f"r_{group}"],
                         paper.AGGREGATE.get(c["pair"], {}).get(group, c["paper_combined"]), source) for c in corr]
    total = next(r for r in sens if r["hand"] == group and r["object"] == "all")
    headline.append(Headline(f"friction-sensitive fraction ({group}, {total['friction_sensitive']}/{total['force_closed']})",
                             total["fraction"], paper.FRICTION_SENSITIVE["combined"], "ssec:divergence (849/1,599)"))
    for r in sens:
        if r["hand"] == group and r["object"] != "all" and np.isfinite(r["paper_fraction"]):
            headline.append(Headline(f"friction-sensitive fraction, {r['object']}", r["fraction"], r["paper_fraction"],
                                     "ssec:divergence"))
    r_vs_nom = {c["pair"]: c[f"r_{group}"] for c in corr}
    sec = [f"## Reading\n\n{len(rows)} force-closed grasps over {len({r['object'] for r in rows})} objects. "
           f"Under the reference prior ({cfg.reference_prior}) eps_beta correlates with eps_nom at r = "
           f"{fmt(r_vs_nom[f'eps_beta[{cfg.reference_prior}] vs eps_nom'], '.2f')}; under the stress prior "
           f"({cfg.stress_prior}) at r = {fmt(r_vs_nom[f'eps_beta[{cfg.stress_prior}] vs eps_nom'], '.2f')}. "
           f"{total['friction_sensitive']} of {total['force_closed']} grasps "
           f"({fmt(100 * total['fraction'], '.1f')}%) lose closure in the stress tail."]
    return out.finish(TITLE, headline, sec)
