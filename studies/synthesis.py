"""Synthesis study (paper ``ssec:synth_objective``): risk objectives against min-weight at matched budget.

Every arm (objective and the prior it optimizes for) solves the same seeds with the same attempt
budget and time limit; a seed's initial conditions depend only on the seed, so the arms start
from the same samples. Every accepted grasp is scored under the stress prior at ``beta``. Per arm
(per hand and combined): the friction-sensitive fraction (accepted grasps that are force-closed
at ``mu_nom`` but ``eps_beta <= 0``), the certified fraction, the median ``eps_beta`` and the solve
time per seed, each with a percentile-bootstrap 95% interval (``tab:synthesis``), differences to
the baseline arm with bootstrap intervals, and ``fig:synthesis``.
"""

from __future__ import annotations

import numpy as np

from . import paper
from .analysis import force_closed, hand_groups, timed
from .config import QUICK_TIME_LIMIT, StudyConfig, resolve_objects
from .output import Headline, StudyOutput, StudyResult, fmt, new_figure
from .pools import build_pools, pool_notes, pool_rows, require_grasps
from .scores import ScoreRequest, score
from .stats import bootstrap_ci

__all__ = ["TITLE", "SIZES", "run", "arm_rows", "difference_rows", "paper_arm"]

#: Seeds per hand x object of ``--full``: the paper's matched-budget comparison (``tab:synthesis``,
#: 72/125 and 86/127 grasps over LEAP and Allegro x 8 objects) is about 8 accepted grasps per hand x object.
PAPER_SEEDS = 8
TITLE = "Synthesis under the risk objectives vs min-weight (tab:synthesis, fig:synthesis)"
SIZES = {
    "quick": {"objects": ("cube", "cylinder"), "n": 3, "time_limit": QUICK_TIME_LIMIT},
    # tab:synthesis holds 125 and 127 grasps per arm over 2 hands x 8 objects: about 8 seeds per hand x object
    # (the min-weight arm's seeds 0..7 are the evaluated pool's, shared with the other studies)
    "full": {"objects": ("sphere", "cube", "box", "cylinder", "tennis_ball", "master_chef_can", "potted_meat_can",
                         "mustard_bottle"), "n": PAPER_SEEDS},
}


def paper_arm(tag: str) -> str | None:
    """The paper's arm our arm corresponds to: min-weight (any prior: it ignores it) and the risk
    min-weight under the Gaussian (nominal) prior, which is what the paper's risk objective used."""
    if tag.startswith("min_weight@"):
        return "min_weight"
    return "risk_min_weight" if tag == "risk_min_weight@nominal" else None


def _grasp_rows(cfg: StudyConfig, arm_pools: dict, scores) -> list[dict]:
    rows = []
    for tag, pools in arm_pools.items():
        for ps in pools.values():
            for name, grasps in ps.grasps.items():
                for g in grasps:
                    c = scores.certificate(ps.tag, g.id, cfg.stress_prior, cfg.beta)
                    rows.append({"arm": tag, "hand": ps.hand, "object": name, "seed": int(g.provenance.get("seed", -1)),
                                 "grasp": g.id, "eps_nom": float(c["eps_nom"]), "eps_beta": float(c["eps_beta"]),
                                 "certified": bool(c["certified"]), "force_closed": force_closed(c),
                                 "sensitive": force_closed(c) and not c["certified"],
                                 "wall_time": float(g.meta.get("synthesis", {}).get("wall_time", np.nan))})
    return rows


def _run_rows(arm_pools: dict) -> list[dict]:
    return [{"arm": tag, "hand": ps.hand, "object": name, "seed": r["seed"], "status": r["status"],
             "wall_time": float(r["wall_time"])}
            for tag, pools in arm_pools.items() for ps in pools.values() for name, runs in ps.runs.items() for r in runs]


def arm_rows(cfg: StudyConfig, grasps: list[dict], runs: list[dict]) -> list[dict]:
    """``tab:synthesis``: one row per arm x hand group."""
    out = []
    for k, tag in enumerate(cfg.arms):
        g_arm = [r for r in grasps if r["arm"] == tag]
        r_arm = [r for r in runs if r["arm"] == tag]
        for (group, gs), (_, rs) in zip(hand_groups(cfg.hands, g_arm), hand_groups(cfg.hands, r_arm)):
            fc = [r for r in gs if r["force_closed"]]
            sens = np.array([r["sensitive"] for r in fc], dtype=float)
            cert = np.array([r["certified"] for r in gs], dtype=float)
            eb = np.array([r["eps_beta"] for r in gs])
            wall = np.array([r["wall_time"] for r in rs])
            acc = sum(r["status"] == "converged" for r in rs)
            seed = cfg.seed + 7 * k
            ci = lambda v, f=np.mean: bootstrap_ci(v, f, cfg.n_boot, seed=seed)  # noqa: E731
            s_lo, s_hi = ci(sens)
            c_lo, c_hi = ci(cert)
            m_lo, m_hi = ci(eb, np.median)
            t_lo, t_hi = ci(wall)
            ref = paper.SYNTHESIS.get(paper_arm(tag) or "", {})
            out.append({
                "arm": tag, "hand": group, "seeds": len(rs), "accepted": acc,
                "friction_sensitive": f"{int(sens.sum())}/{len(fc)}",
                "sensitive_fraction": float(sens.mean()) if sens.size else np.nan, "sensitive_lo": s_lo, "sensitive_hi": s_hi,
                "certified_fraction": float(cert.mean()) if cert.size else np.nan, "certified_lo": c_lo, "certified_hi": c_hi,
                "median_eps_beta": float(np.median(eb)) if eb.size else np.nan, "median_lo": m_lo, "median_hi": m_hi,
                "mean_solve_s_per_seed": float(wall.mean()) if wall.size else np.nan, "solve_lo": t_lo, "solve_hi": t_hi,
                "solve_s_per_accepted": float(wall.sum() / acc) if acc else np.nan,
                "paper_sensitive_fraction": ref.get("fraction", np.nan),
                "paper_median_eps_beta": ref.get("median_eps_beta", np.nan),
                "paper_solve_s": ref.get("solve_s", np.nan),
            })
    return out


def _baseline(cfg: StudyConfig) -> str:
    return next((a for a in cfg.arms if a.startswith("min_weight@")), cfg.arms[0])


def difference_rows(cfg: StudyConfig, grasps: list[dict]) -> list[dict]:
    """Each arm minus the baseline (the min-weight arm): sensitive fraction and median eps_beta with
    bootstrap intervals (arms resampled independently), and the seeds on which the arm's grasp
    has the larger eps_beta (same hand, object and seed accepted in both arms)."""
    base = _baseline(cfg)
    rng = np.random.default_rng(cfg.seed)
    out = []
    for tag in cfg.arms:
        if tag == base:
            continue
        for group, rs in hand_groups(cfg.hands, grasps):
            a, b = [r for r in rs if r["arm"] == tag], [r for r in rs if r["arm"] == base]
            sa = np.array([r["sensitive"] for r in a if r["force_closed"]], dtype=float)
            sb = np.array([r["sensitive"] for r in b if r["force_closed"]], dtype=float)
            ea, eb = np.array([r["eps_beta"] for r in a]), np.array([r["eps_beta"] for r in b])
            d_s, d_m = [], []
            if sa.size and sb.size:
                for _ in range(cfg.n_boot):
                    ia, ib = rng.integers(0, sa.size, sa.size), rng.integers(0, sb.size, sb.size)
                    d_s.append(sa[ia].mean() - sb[ib].mean())
                    ja, jb = rng.integers(0, ea.size, ea.size), rng.integers(0, eb.size, eb.size)
                    d_m.append(np.median(ea[ja]) - np.median(eb[jb]))
            q = lambda d, p: float(np.quantile(d, p)) if len(d) else np.nan  # noqa: E731
            by_seed = {(r["hand"], r["object"], r["seed"]): r["eps_beta"] for r in b}
            paired = [(r["eps_beta"], by_seed[(r["hand"], r["object"], r["seed"])]) for r in a
                      if (r["hand"], r["object"], r["seed"]) in by_seed]
            out.append({"arm": tag, "baseline": base, "hand": group,
                        "d_sensitive_fraction": float(sa.mean() - sb.mean()) if sa.size and sb.size else np.nan,
                        "d_sensitive_lo": q(d_s, 0.025), "d_sensitive_hi": q(d_s, 0.975),
                        "d_median_eps_beta": float(np.median(ea) - np.median(eb)) if ea.size and eb.size else np.nan,
                        "d_median_lo": q(d_m, 0.025), "d_median_hi": q(d_m, 0.975),
                        "paired_seeds": len(paired), "arm_higher_eps_beta": sum(x > y for x, y in paired)})
    return out


def _figure(cfg: StudyConfig, out: StudyOutput, rows: list[dict], grasps: list[dict]) -> None:
    group = cfg.main_group
    sel = [r for r in rows if r["hand"] == group]
    fig, (left, right) = new_figure(2)
    x = np.arange(len(sel))
    frac = np.nan_to_num([r["sensitive_fraction"] for r in sel])  # an arm without grasps draws no bar
    err = np.nan_to_num([[f - r["sensitive_lo"], r["sensitive_hi"] - f] for f, r in zip(frac, sel)]).T
    left.bar(x, frac, yerr=err, capsize=4, color=["tab:gray" if r["arm"].startswith("min_weight") else "tab:green" for r in sel])
    left.set_xticks(x, [r["arm"] for r in sel], rotation=30, ha="right")
    left.set_ylim(0, 1)
    left.set_ylabel("friction-sensitive fraction")
    left.set_title(f"{group}: {cfg.stress_prior}, beta={cfg.beta:g} (95% CI)")
    shown = dict(hand_groups(cfg.hands, grasps))[group]
    data = [[r["eps_beta"] for r in shown if r["arm"] == s["arm"]] for s in sel]
    right.boxplot([d if d else [np.nan] for d in data], tick_labels=[s["arm"] for s in sel])
    right.axhline(0.0, color="k", lw=0.8, ls="--")
    right.tick_params(axis="x", rotation=30)
    right.set_ylabel(r"$\epsilon^{(\beta)}$ under %s" % cfg.stress_prior)
    right.set_title("Distribution of eps_beta")
    out.figure(fig, "synthesis")


def run(cfg: StudyConfig) -> StudyResult:
    """Run the synthesis study (stages: one pool per arm, scores, analysis)."""
    out = StudyOutput(cfg)
    objects = resolve_objects(cfg)
    arm_pools = {}
    with timed(out.timings, "pools"):
        for arm in cfg.synthesis_arms:
            arm_pools[arm.tag] = build_pools(cfg, arm, objects)
    for tag, pools in arm_pools.items():
        out.notes += pool_notes(pools)
        if not any(ps.all_grasps() for ps in pools.values()):
            out.notes.append(f"arm {tag} accepted no grasp on any seed: its row has no margins (n/a)")
    require_grasps({f"{h}/{tag}": ps for tag, pools in arm_pools.items() for h, ps in pools.items()},
                   "synthesis (every arm)")
    req = ScoreRequest(certificates=tuple((p, cfg.beta) for p in cfg.priors))
    with timed(out.timings, "scores"):
        scores = score(cfg, [(ps.tag, g, req) for pools in arm_pools.values() for ps in pools.values()
                             for g in ps.all_grasps()])
    with timed(out.timings, "analysis"):
        grasps = _grasp_rows(cfg, arm_pools, scores)
        runs = _run_rows(arm_pools)
        out.table("pools", [r for pools in arm_pools.values() for r in pool_rows(pools)], title="Synthesis pools per arm")
        out.table("grasps", grasps, title=f"Accepted grasps scored under {cfg.stress_prior} at beta={cfg.beta:g}")
        rows = arm_rows(cfg, grasps, runs)
        out.table("synthesis", rows, title=f"Arms at matched budget ({cfg.n} seeds per object, {cfg.max_attempts} attempts "
                                           f"per seed), {cfg.stress_prior} prior, beta={cfg.beta:g}; 95% bootstrap CIs")
        diffs = difference_rows(cfg, grasps)
        out.table("differences", diffs, title="Arm minus baseline (95% bootstrap CIs; paired seeds)")
        _figure(cfg, out, rows, grasps)
    group = cfg.main_group
    headline = []
    for r in rows:
        if r["hand"] != group:
            continue
        headline.append(Headline(f"{r['arm']}: friction-sensitive {r['friction_sensitive']}", r["sensitive_fraction"],
                                 r["paper_sensitive_fraction"] if np.isfinite(r["paper_sensitive_fraction"]) else None,
                                 "tab:synthesis" if paper_arm(r["arm"]) else "",
                                 f"95% CI [{fmt(r['sensitive_lo'], '.2f')}, {fmt(r['sensitive_hi'], '.2f')}]"))
        headline.append(Headline(f"{r['arm']}: median eps_beta", r["median_eps_beta"],
                                 r["paper_median_eps_beta"] if np.isfinite(r["paper_median_eps_beta"]) else None,
                                 "tab:synthesis" if paper_arm(r["arm"]) else ""))
        headline.append(Headline(f"{r['arm']}: certified fraction", r["certified_fraction"], None, "",
                                 "project target for the risk objectives: >= 0.80"))
        headline.append(Headline(f"{r['arm']}: solve s per seed (mean)", r["mean_solve_s_per_seed"],
                                 r["paper_solve_s"] if np.isfinite(r["paper_solve_s"]) else None,
                                 "tab:synthesis (Drake FRoGGeR, other machine)" if paper_arm(r["arm"]) else ""))
    sec = ["## Matched budget\n\nEvery arm ran seeds 0.." + f"{cfg.n - 1} per hand x object with at most {cfg.max_attempts} "
           "sampled initial conditions per seed" + (f" and {cfg.time_limit:g} s per seed" if cfg.time_limit else "")
           + "; the initial conditions of a seed are the same for every arm. The paper's risk arm optimizes under the "
           "Gaussian prior and is evaluated under the adverse one (a transfer result): our `risk_min_weight@nominal` "
           "arm is that setting."]
    return out.finish(TITLE, headline, sec)
