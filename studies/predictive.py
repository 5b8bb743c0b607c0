"""Predictive-validity study (paper ``ssec:predictive``, ``ssec:simexec``): do the margins predict MuJoCo outcomes?

Every grasp of the evaluated pools is shaken (gravity off, six directions) and a per-object
subset lifted (gravity on, graded lateral pull) at every trial friction (``mus``: the adverse
sweep below ``mu_nom`` plus ``mu_nom`` itself). Definitions (ours, stated in the summary):

- *established* shake grasp: retains the object in at least one direction at ``mu_nom``;
  *established* lift: the raise holds at ``mu_nom`` (the paper analyses only these).
- adverse outcome of a trial at ``mu < mu_nom``: shake ``success`` (every direction held), lift
  ``success`` (the raise held, 3 cm / 30 deg).
- AUC: pooled over the established grasps' adverse trials (one sample per grasp x friction);
  predictors ``eps_beta`` (stress prior, ``beta``), ``l_star``, ``eps_nom`` — constant per grasp —
  and the *matched-friction oracle* ``eps(mu)`` at the trial's own friction.
- Spearman rho per grasp against the graded outcome averaged over the adverse frictions: the
  fraction of shake directions held; for the lift ``(raise held + pull stages held) / (1 + stages)``.
- Grasp-level paired bootstrap of the AUC differences (95% intervals, fraction of resamples in
  which ``eps_beta`` ranks above).
- ``tab:sim_exec`` executability at ``mu_nom``; ``tab:hw_2x2`` friction contrast: established
  grasps with ``eps_nom`` at or above their object's median, split at the object's median
  ``eps_beta`` (of that high-nominal set), shake success at every friction.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from . import paper
from .analysis import timed
from .config import QUICK_TIME_LIMIT, StudyConfig, StudyError
from .output import Headline, StudyOutput, StudyResult, fmt, new_figure
from .pools import evaluated_pools, pool_rows
from .scores import ScoreRequest, score
from .simulation import simulate
from .stats import paired_bootstrap_auc, quartile_bins, roc_auc, spearman

__all__ = [
    "TITLE", "SIZES", "run", "PREDICTORS", "adverse_mus", "lift_subset", "grasp_table", "shake_grade", "lift_grade",
    "predictive_rows", "executability_rows", "contrast_groups", "contrast_rows", "rate_row",
]

TITLE = "Predictive validity under dynamic perturbation (tab:predictive, tab:sim_exec, tab:hw_2x2)"
#: The paper's seven objects of the simulation studies (no sphere: its shake directions coincide).
PAPER_OBJECTS = ("cube", "box", "cylinder", "master_chef_can", "mustard_bottle", "potted_meat_can", "tennis_ball")
SIZES = {
    "quick": {"objects": ("cube", "cylinder"), "n": 4, "lift_per_object": None, "time_limit": QUICK_TIME_LIMIT},
    "full": {"objects": PAPER_OBJECTS, "n": 100, "lift_per_object": 15},
}
PREDICTORS = ("eps_beta", "l_star", "eps_nom")
_FAILED_GRIP = ("no_grip", "invalid")


def adverse_mus(cfg: StudyConfig) -> tuple[float, ...]:
    """Trial frictions below ``mu_nom`` (the adverse sweep); ``mu_nom`` must be a trial friction."""
    if not any(abs(m - cfg.mu_nom) < 1e-12 for m in cfg.mus):
        raise ValueError(f"mus must include mu_nom = {cfg.mu_nom:g} (the nominal check), got {cfg.mus}")
    adverse = tuple(m for m in cfg.mus if m < cfg.mu_nom - 1e-12)
    if not adverse:
        raise ValueError(f"mus must include frictions below mu_nom = {cfg.mu_nom:g}, got {cfg.mus}")
    return adverse


def lift_subset(cfg: StudyConfig, pools) -> list:
    """The first ``lift_per_object`` grasps (by seed) of every hand x object (all when None)."""
    k = cfg.lift_per_object
    return [g for ps in pools.values() for gs in ps.grasps.values() for g in (gs if k is None else gs[:k])]


def _trial(trials: dict, gid: str, protocol: str, mu: float):
    return trials.get((gid, protocol, round(float(mu), 12)))


def shake_grade(trial) -> float:
    """Fraction of the shake directions that held the object."""
    n = len(trial.settings.get("protocol", {}).get("directions", ())) or 6
    return (trial.directions_held or 0) / n


def lift_grade(trial) -> float:
    """``(raise held + pull stages held) / (1 + stages)`` of a lift trial (0 when the raise failed)."""
    stages = tuple(trial.settings.get("protocol", {}).get("pull_multiples", ()))
    if not trial.success:
        return 0.0
    held = sum(1 for k in stages if trial.pull_held is not None and k <= trial.pull_held + 1e-12)
    return (1 + held) / (1 + len(stages))


def grasp_table(cfg: StudyConfig, pools, scores, trials: dict, protocol: str, grasps) -> list[dict]:
    """Per grasp of ``grasps``: predictors, nominal outcome and the adverse trials of ``protocol``."""
    adverse = adverse_mus(cfg)
    obj_of = {gid: name for ps in pools.values() for gid, name in ps.object_of().items()}
    tag_of = {g.id: ps.tag for ps in pools.values() for g in ps.all_grasps()}
    grade = shake_grade if protocol == "shake" else lift_grade
    rows = []
    for g in grasps:
        tag = tag_of[g.id]
        c = scores.certificate(tag, g.id, cfg.stress_prior, cfg.beta)
        nom = _trial(trials, g.id, protocol, cfg.mu_nom)
        if nom is None:
            continue
        established = (nom.directions_held or 0) >= 1 if protocol == "shake" else bool(nom.success)
        adv = [_trial(trials, g.id, protocol, m) for m in adverse]
        grades = [grade(t) for t in adv]
        rows.append({
            "hand": tag.split("/")[0], "object": obj_of[g.id], "grasp": g.id,
            "eps_beta": float(c["eps_beta"]), "l_star": float(c["l_star"]), "eps_nom": float(c["eps_nom"]),
            "certified": bool(c["certified"]),
            "grip": nom.outcome not in _FAILED_GRIP, "nominal_success": bool(nom.success), "established": established,
            "adverse_success": [bool(t.success) for t in adv], "adverse_grade": grades,
            "oracle": [scores.eps(tag, g.id, m) for m in adverse], "realized": float(np.mean(grades)),
            "success_rate": {m: bool(_trial(trials, g.id, protocol, m).success) for m in cfg.mus},
        })
    return rows


def _trial_level(rows: list[dict]) -> dict[str, Any]:
    """Flatten the established grasps' adverse trials: labels, predictors per trial, clusters."""
    est = [r for r in rows if r["established"]]
    labels, clusters, scores = [], [], {p: [] for p in (*PREDICTORS, "oracle")}
    for r in est:
        for k, ok in enumerate(r["adverse_success"]):
            labels.append(ok)
            clusters.append(r["grasp"])
            for p in PREDICTORS:
                scores[p].append(r[p])
            scores["oracle"].append(r["oracle"][k])
    return {"labels": np.array(labels, dtype=bool), "clusters": np.array(clusters), "scores": scores, "grasps": est}


def predictive_rows(cfg: StudyConfig, shake: list[dict], pick: list[dict]) -> tuple[list[dict], list[dict], dict]:
    """``tab:predictive`` rows, the paired-bootstrap rows and the quartile bins of both axes."""
    axes = {"shake": _trial_level(shake), "pick": _trial_level(pick)}
    table = []
    for p in (*PREDICTORS, "oracle"):
        row = {"predictor": p if p != "oracle" else "matched oracle eps(mu)"}
        for axis, d in axes.items():
            row[f"{axis}_auc"] = roc_auc(d["scores"][p], d["labels"])
            row[f"{axis}_rho"] = (spearman([g[p] for g in d["grasps"]], [g["realized"] for g in d["grasps"]])
                                  if p != "oracle" else np.nan)
            row[f"{axis}_n_grasps"] = len(d["grasps"])
            row[f"{axis}_n_trials"] = int(d["labels"].size)
        ref = paper.PREDICTIVE.get(p, {})
        for key in ("shake_auc", "shake_rho", "pick_auc", "pick_rho"):
            row[f"paper_{key}"] = ref.get(key, np.nan)
        table.append(row)
    boot, bins = [], {}
    pairs = [("eps_beta", "l_star"), ("eps_beta", "eps_nom"), ("oracle", "eps_beta")]
    for k, (axis, d) in enumerate(axes.items()):
        if d["labels"].size:
            for diff in paired_bootstrap_auc(d["scores"], d["labels"], d["clusters"], pairs, cfg.n_boot,
                                             seed=cfg.seed + k):
                ref = paper.PREDICTIVE["bootstrap_above"].get(diff.b) if axis == "shake" and diff.a == "eps_beta" else None
                boot.append({"axis": axis, "a": diff.a, "b": diff.b, "auc_diff": diff.diff, "lo": diff.lo, "hi": diff.hi,
                             "frac_a_above": diff.frac_a_above, "excludes_zero": diff.excludes_zero,
                             "resamples": diff.n_boot, "paper_frac_a_above": np.nan if ref is None else ref})
        for p in PREDICTORS:
            ys = [g["realized"] if axis == "shake" else float(np.mean(g["adverse_success"])) for g in d["grasps"]]
            bins[(axis, p)] = quartile_bins([g[p] for g in d["grasps"]], ys)
    return table, boot, bins


def executability_rows(cfg: StudyConfig, shake: list[dict], pick: list[dict]) -> list[dict]:
    """``tab:sim_exec``: per hand x object and in total, at ``mu_nom``."""
    out = []
    keys = sorted({(r["hand"], r["object"]) for r in shake}, key=lambda k: (k[0], cfg.objects.index(k[1])))
    for key in [*keys, ("all", "total")]:
        s = [r for r in shake if key[0] == "all" or (r["hand"], r["object"]) == key]
        p = [r for r in pick if key[0] == "all" or (r["hand"], r["object"]) == key]
        ref = paper.SIM_EXEC.get(paper.paper_object(key[1])) if key[0] != "all" else None
        out.append({"hand": key[0], "object": key[1], "attempted": len(s), "grip": sum(r["grip"] for r in s),
                    "established": sum(r["established"] for r in s), "shake_hold": sum(r["nominal_success"] for r in s),
                    "lift_attempted": len(p), "lift_grip": sum(r["grip"] for r in p),
                    "lift_held": sum(r["nominal_success"] for r in p),
                    **({f"paper_{k}": v for k, v in zip(("attempted", "grip", "shake_hold", "lift_grip", "lift_held"), ref)}
                       if ref else {})})
    return out


def contrast_groups(shake: list[dict]) -> dict[str, list[dict]]:
    """``tab:hw_2x2`` groups: per hand x object, the established grasps with ``eps_nom`` at or above
    the median, split at the median ``eps_beta`` of that set into ``"high"`` and ``"low"``."""
    est = [r for r in shake if r["established"]]
    groups = {"high": [], "low": []}
    for key in sorted({(r["hand"], r["object"]) for r in est}):
        rs = [r for r in est if (r["hand"], r["object"]) == key]
        nom_med = float(np.median([r["eps_nom"] for r in rs]))
        high_nom = [r for r in rs if r["eps_nom"] >= nom_med]
        beta_med = float(np.median([r["eps_beta"] for r in high_nom]))
        for r in high_nom:
            groups["high" if r["eps_beta"] >= beta_med else "low"].append(r)
    return groups


def contrast_rows(cfg: StudyConfig, shake: list[dict]) -> list[dict]:
    """``tab:hw_2x2``: high-``eps_nom`` established grasps split at the per-object ``eps_beta`` median."""
    groups = contrast_groups(shake)
    return [rate_row({"group": f"high eps_nom, {name} eps_beta"}, rs, cfg.mus, "retention", paper.HW_2X2[name])
            for name, rs in groups.items()]


def rate_row(label: dict, rows: list[dict], mus, prefix: str, ref: dict) -> dict:
    """``label`` + ``n`` + the success rate of ``rows`` at each friction (``<prefix>@<mu>``) + the
    paper's ``n`` and rates from ``ref`` (``{"n": ..., "rates": {mu: rate}}``)."""
    row = dict(label, n=len(rows))
    for m in mus:
        row[f"{prefix}@{m:g}"] = float(np.mean([r["success_rate"][m] for r in rows])) if rows else np.nan
    row["paper_n"] = ref["n"]
    row.update({f"paper@{m:g}": v for m, v in ref["rates"].items()})
    return row


def _axis_figure(out: StudyOutput, name: str, table: list[dict], bins: dict, axis: str, ylabel: str, title: str) -> None:
    fig, (left, right) = new_figure(2)
    for p, color in zip(PREDICTORS, ("tab:green", "tab:orange", "tab:gray")):
        b = bins.get((axis, p), [])
        left.plot([r["bin"] for r in b], [r["mean_y"] for r in b], marker="o", color=color, label=p)
    left.set_xticks([1, 2, 3, 4], ["Q1", "Q2", "Q3", "Q4"])
    left.set_xlabel("predictor quartile")
    left.set_ylabel(ylabel)
    left.set_ylim(0, 1)
    left.legend(fontsize=8)
    left.set_title(title)
    names = [r["predictor"] for r in table]
    aucs = [r[f"{axis}_auc"] for r in table]
    bars = right.bar(range(len(names)), np.nan_to_num(aucs, nan=0.0),
                     color=["tab:green", "tab:orange", "tab:gray", "white"], edgecolor="k")
    bars[-1].set_hatch("//")
    right.axhline(0.5, color="k", ls=":", lw=1.0)
    right.set_xticks(range(len(names)), [n.replace("matched oracle eps(mu)", "oracle") for n in names])
    right.set_ylim(0, 1)
    right.set_ylabel("ROC AUC (adverse outcome)")
    right.set_title(f"AUC, n = {table[0][f'{axis}_n_grasps']} grasps, {table[0][f'{axis}_n_trials']} trials")
    out.figure(fig, name)


def run(cfg: StudyConfig) -> StudyResult:
    """Run the predictive study (stages: pools, scores, MuJoCo trials, analysis)."""
    adverse = adverse_mus(cfg)
    out = StudyOutput(cfg)
    objects, pools = evaluated_pools(cfg, out.timings, out.notes, "predictive")
    grasps = [g for ps in pools.values() for g in ps.all_grasps()]
    lifts = lift_subset(cfg, pools)
    req = ScoreRequest(certificates=((cfg.stress_prior, cfg.beta),), mus=adverse)
    with timed(out.timings, "scores"):
        scores = score(cfg, [(ps.tag, g, req) for ps in pools.values() for g in ps.all_grasps()])
    by_id = {obj.id: obj for obj in objects.values()}
    with timed(out.timings, "simulation"):
        trials = simulate(cfg, grasps, by_id, ("shake",))
        trials.update(simulate(cfg, lifts, by_id, ("lift",)))
    with timed(out.timings, "analysis"):
        shake = grasp_table(cfg, pools, scores, trials, "shake", grasps)
        pick = grasp_table(cfg, pools, scores, trials, "lift", lifts)
        if not any(r["established"] for r in shake) and not any(r["established"] for r in pick):
            raise StudyError(f"predictive: none of {len(shake)} shaken and {len(pick)} lifted grasps held the object at "
                             f"mu_nom = {cfg.mu_nom:g}; there is nothing to rank")
        out.table("pools", pool_rows(pools), title="Synthesis pools")
        flat = lambda rs: [{k: v for k, v in r.items() if k != "success_rate"}  # noqa: E731
                           | {f"success@{m:g}": r["success_rate"][m] for m in cfg.mus} for r in rs]
        out.table("shake_grasps", flat(shake), title="Shaken grasps: predictors and outcomes")
        out.table("lift_grasps", flat(pick), title="Lifted grasps: predictors and outcomes")
        table, boot, bins = predictive_rows(cfg, shake, pick)
        out.table("predictive", table, title=f"ROC AUC and Spearman rho vs the adverse outcome (mu in "
                                             f"{', '.join(f'{m:g}' for m in adverse)}), established grasps")
        out.table("bootstrap", boot, title=f"Grasp-level paired bootstrap of AUC differences ({cfg.n_boot} resamples, 95%)")
        out.table("quartiles", [dict(axis=a, predictor=p, **b) for (a, p), bs in bins.items() for b in bs],
                  title="Realized robustness by predictor quartile")
        exe = executability_rows(cfg, shake, pick)
        out.table("sim_exec", exe, title=f"Executability at mu = {cfg.mu_nom:g}")
        contrast = contrast_rows(cfg, shake)
        out.table("hw_2x2", contrast, title="Friction contrast: shake success of high-eps_nom grasps split by eps_beta")
        _axis_figure(out, "predictive_validity", table, bins, "shake", "mean fraction of directions held",
                     "Shake: realized robustness by quartile")
        _axis_figure(out, "pick_companion", table, bins, "pick", "lift success rate", "Lift: success by quartile")
    tot = exe[-1]
    headline = [
        Headline("shake: established / attempted", f"{tot['established']}/{tot['attempted']}", "302/641", "sssec:gagraspsimtest"),
        Headline("lift: established / attempted", f"{tot['lift_held']}/{tot['lift_attempted']}", "51/105", "sssec:pickcompanion"),
    ]
    for r in table:
        key = "oracle" if r["predictor"].startswith("matched") else r["predictor"]
        ref = paper.PREDICTIVE.get(key, {})
        for col in ("shake_auc", "shake_rho", "pick_auc", "pick_rho"):
            if key == "oracle" and col != "shake_auc":
                continue
            headline.append(Headline(f"{col.replace('_', ' ')}, {key}", r[col], ref.get(col), "tab:predictive"))
    for b in boot:
        if b["a"] == "eps_beta":
            headline.append(Headline(f"{b['axis']}: AUC(eps_beta) - AUC({b['b']}) [95% CI]",
                                     f"{fmt(b['auc_diff'])} [{fmt(b['lo'])}, {fmt(b['hi'])}]", None, "",
                                     f"eps_beta above in {fmt(100 * b['frac_a_above'], '.1f')}% of resamples"
                                     + (f" (paper {100 * b['paper_frac_a_above']:.1f}%)"
                                        if np.isfinite(b["paper_frac_a_above"]) else "")))
    sec = ["## Definitions\n\n" + __doc__.split("Definitions (ours, stated in the summary):", 1)[1].strip()]
    return out.finish(TITLE, headline, sec)
