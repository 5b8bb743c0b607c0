"""The paper's quantitative claims that the studies measure, each with how ours is computed.

A :class:`Claim` names the paper's number (from :mod:`firmopt.studies.paper`), the *reference* its
direction is read against (0 for a correlation or a difference, 0.5 for an AUC or a "majority"
fraction) and a function computing ours, with a 95% bootstrap interval, from the tables a study
run wrote (``OUT/<study>/tables/*.csv``, read by :func:`firmopt.studies.verdicts.load_tables`).
Resampling units are grasps: every bootstrap resamples grasps with replacement (a grasp's trials
stay together; two arms or two certificate sets are resampled independently).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from . import paper
from .predictive import contrast_groups
from .stats import bootstrap_groups, pearson, roc_auc, spearman

__all__ = ["Claim", "Outcome", "claims_for"]

Tables = Mapping[str, Mapping[str, list[dict]]]


@dataclass(frozen=True)
class Outcome:
    """Ours: the estimate, its 95% bootstrap interval and the sample it came from."""

    estimate: float
    lo: float
    hi: float
    n: str


@dataclass(frozen=True)
class Claim:
    """One quantitative claim of the paper.

    ``side`` is the direction the paper claims relative to ``reference`` (+1 above, -1 below); by
    default the side of ``reference`` the paper's number is on.
    """

    id: str
    source: str
    statement: str
    paper: float
    reference: float
    how: str
    compute: Callable[[Tables], Outcome | None]
    side: int = 0

    @property
    def direction(self) -> int:
        if self.side:
            return int(np.sign(self.side))
        return int(np.sign(self.paper - self.reference)) if np.isfinite(self.paper) else 0


def _rows(t: Tables, study: str, table: str) -> list[dict] | None:
    return t.get(study, {}).get(table)


def _group(rows: list[dict], hand: str) -> list[dict]:
    return rows if hand == "combined" else [r for r in rows if r["hand"] == hand]


def _boot(groups: Sequence, stat, n_boot: int, seed: int, n: str) -> Outcome:
    est, lo, hi = bootstrap_groups(groups, stat, n_boot=n_boot, seed=seed)
    return Outcome(est, lo, hi, n)


def _aggregate(hands: Sequence[str], n_boot: int) -> list[Claim]:
    out = []
    pairs = {"eps_nom vs l_star": ("eps_nom", "l_star"), "eps_beta[nominal] vs eps_nom": ("eps_beta[nominal]", "eps_nom"),
             "eps_beta[nominal] vs l_star": ("eps_beta[nominal]", "l_star"),
             "eps_beta[adverse] vs eps_nom": ("eps_beta[adverse]", "eps_nom"),
             "eps_beta[adverse] vs l_star": ("eps_beta[adverse]", "l_star")}

    def fc(t, hand):
        rows = _rows(t, "aggregate", "grasps")
        return None if rows is None else [r for r in _group(rows, hand) if r["force_closed"]]

    def corr(x, y, hand):
        def f(t):
            rows = fc(t, hand)
            if rows is None:
                return None
            xy = np.array([[r[x], r[y]] for r in rows], dtype=float).reshape(-1, 2)
            return _boot([xy], lambda a: pearson(a[:, 0], a[:, 1]), n_boot, 1, f"{len(rows)} force-closed grasps")
        return f

    def drop(hand):
        def f(t):
            rows = fc(t, hand)
            if rows is None:
                return None
            a = np.array([[r["eps_beta[adverse]"], r["eps_beta[nominal]"], r["eps_nom"]] for r in rows], dtype=float)
            a = a.reshape(-1, 3)
            return _boot([a], lambda m: pearson(m[:, 0], m[:, 2]) - pearson(m[:, 1], m[:, 2]), n_boot, 2,
                         f"{len(rows)} force-closed grasps")
        return f

    def beta_drop(hand):
        def f(t):
            rows = fc(t, hand)
            if rows is None or not rows:
                return None
            cols = sorted((k for k in rows[0] if k.startswith("eps[adverse]@")), key=lambda k: float(k.split("@")[1]))
            a = np.array([[r[cols[-1]], r[cols[0]], r["eps_nom"]] for r in rows], dtype=float).reshape(-1, 3)
            return _boot([a], lambda m: pearson(m[:, 0], m[:, 2]) - pearson(m[:, 1], m[:, 2]), n_boot, 3,
                         f"{len(rows)} force-closed grasps, beta {cols[-1].split('@')[1]} vs {cols[0].split('@')[1]}")
        return f

    def sensitive(hand, obj=None):
        def f(t):
            rows = fc(t, hand)
            if rows is None:
                return None
            rows = [r for r in rows if obj is None or paper.paper_object(r["object"]) == obj]
            if not rows:
                return None  # the object was not in the run
            v = np.array([float(r["friction_sensitive"]) for r in rows])
            return _boot([v], np.mean, n_boot, 4, f"{int(v.sum())}/{v.size} force-closed grasps")
        return f

    groups = [h for h in hands if h in ("leap", "allegro")] + (["combined"] if len(hands) > 1 else [])
    for hand in groups:
        for label, (x, y) in pairs.items():
            out.append(Claim(f"aggregate.r[{label}].{hand}", f"tab:aggregate ({hand})", f"Pearson r, {label}",
                             paper.AGGREGATE[label][hand], 0.0, "Pearson r over the force-closed grasps of the "
                             "evaluated pool (aggregate/tables/grasps.csv)", corr(x, y, hand)))
        ref = paper.AGGREGATE
        out.append(Claim(f"aggregate.r_drop.{hand}", f"ssec:divergence ({hand})",
                         "r(eps_beta, eps_nom) is lower under the adverse prior than under the nominal one",
                         ref["eps_beta[adverse] vs eps_nom"][hand] - ref["eps_beta[nominal] vs eps_nom"][hand], 0.0,
                         "r(eps_beta[adverse], eps_nom) - r(eps_beta[nominal], eps_nom), same grasps", drop(hand)))
        out.append(Claim(f"aggregate.fs.{hand}", f"ssec:divergence ({hand})",
                         "friction-sensitive fraction (a majority combined)", paper.FRICTION_SENSITIVE[hand], 0.5,
                         "force-closed at mu_nom with eps_beta <= tol under the adverse prior, over the force-closed grasps",
                         sensitive(hand)))
    main = "combined" if len(hands) > 1 else hands[0]
    out.append(Claim(f"aggregate.r_vs_beta.{main}", "fig:corrdegrade",
                     "r(eps_beta[adverse], eps_nom) falls as beta rises", float("nan"), 0.0,
                     "r at the largest beta of the grid minus r at the smallest (aggregate/tables/grasps.csv)",
                     beta_drop(main), side=-1))
    for obj in ("sphere", "tennis_ball", "mustard_bottle", "potted_meat_can"):
        out.append(Claim(f"aggregate.fs.{obj}.{main}", "ssec:divergence", f"friction-sensitive fraction, {obj}",
                         paper.FRICTION_SENSITIVE[obj], 0.5, "as aggregate.fs, on that object's grasps",
                         sensitive(main, obj)))
    return out


def _synthesis(hands: Sequence[str], n_boot: int) -> list[Claim]:
    risk, base = "risk_min_weight@nominal", "min_weight@"

    def arms(t, hand):
        rows = _rows(t, "synthesis", "grasps")
        if rows is None:
            return None
        rows = _group(rows, hand)
        a = [r for r in rows if r["arm"] == risk]
        b = [r for r in rows if r["arm"].startswith(base)]
        return (a, b) if a and b else None

    def d_fraction(hand):
        def f(t):
            ab = arms(t, hand)
            if ab is None:
                return None
            a, b = ([float(r["sensitive"]) for r in rs if r["force_closed"]] for rs in ab)
            return _boot([a, b], lambda x, y: np.mean(x) - np.mean(y), n_boot, 5,
                         f"{int(sum(a))}/{len(a)} vs {int(sum(b))}/{len(b)}")
        return f

    def d_median(hand):
        def f(t):
            ab = arms(t, hand)
            if ab is None:
                return None
            a, b = ([float(r["eps_beta"]) for r in rs] for rs in ab)
            return _boot([a, b], lambda x, y: np.median(x) - np.median(y), n_boot, 6, f"{len(a)} vs {len(b)} grasps")
        return f

    s = paper.SYNTHESIS
    out = []
    for hand in (["combined"] if len(hands) > 1 else []) + [h for h in hands if h == "leap"]:
        p_fs = (s["risk_min_weight"]["fraction"] - s["min_weight"]["fraction"]) if hand == "combined" else \
            (s["risk_min_weight"]["fraction_leap"] - s["min_weight"]["fraction_leap"])
        out.append(Claim(f"synthesis.d_fs.{hand}", f"tab:synthesis ({hand})",
                         "the risk objective lowers the friction-sensitive fraction at matched budget", p_fs, 0.0,
                         f"fraction({risk}) - fraction(min_weight), force-closed grasps, arms resampled apart",
                         d_fraction(hand)))
        if hand == "combined":
            out.append(Claim(f"synthesis.d_median.{hand}", "tab:synthesis",
                             "the risk objective raises the median adverse eps_beta",
                             s["risk_min_weight"]["median_eps_beta"] - s["min_weight"]["median_eps_beta"], 0.0,
                             f"median eps_beta({risk}) - median eps_beta(min_weight), adverse prior", d_median(hand)))
    return out


def _established(t: Tables, table: str) -> list[dict] | None:
    rows = _rows(t, "predictive", table)
    return None if rows is None else [r for r in rows if r["established"]]


def _auc_of(rows, key: str) -> float:
    s = [r[key] if key != "oracle" else r["oracle"][k] for r in rows for k in range(len(r["adverse_success"]))]
    y = [ok for r in rows for ok in r["adverse_success"]]
    return roc_auc(s, y)


def _predictive(n_boot: int) -> list[Claim]:
    out = []
    table = {"shake": "shake_grasps", "pick": "lift_grasps"}

    def auc(axis, key):
        def f(t):
            rows = _established(t, table[axis])
            if rows is None:
                return None
            return _boot([rows], lambda g: _auc_of(g, key), n_boot, 7,
                         f"{len(rows)} established grasps, {sum(len(r['adverse_success']) for r in rows)} trials")
        return f

    def d_auc(axis, other):
        def f(t):
            rows = _established(t, table[axis])
            if rows is None:
                return None
            return _boot([rows], lambda g: _auc_of(g, "eps_beta") - _auc_of(g, other), n_boot, 8,
                         f"{len(rows)} established grasps (paired)")
        return f

    def rho(axis, key):
        def f(t):
            rows = _established(t, table[axis])
            if rows is None:
                return None
            a = np.array([[r[key], r["realized"]] for r in rows], dtype=float).reshape(-1, 2)
            return _boot([a], lambda m: spearman(m[:, 0], m[:, 1]), n_boot, 9, f"{len(rows)} established grasps")
        return f

    p = paper.PREDICTIVE
    for axis in ("shake", "pick"):
        for key in ("eps_beta", "l_star", "eps_nom"):
            out.append(Claim(f"predictive.auc.{axis}.{key}", "tab:predictive", f"{axis}: ROC AUC of {key} above chance",
                             p[key][f"{axis}_auc"], 0.5, "AUC pooled over the established grasps' adverse trials "
                             f"(predictive/tables/{table[axis]}.csv), grasps resampled", auc(axis, key)))
            out.append(Claim(f"predictive.rho.{axis}.{key}", "tab:predictive", f"{axis}: Spearman rho of {key}",
                             p[key][f"{axis}_rho"], 0.0, "Spearman rho of the predictor against the mean graded "
                             "adverse outcome per established grasp", rho(axis, key)))
        for other in ("l_star", "eps_nom"):
            out.append(Claim(f"predictive.d_auc.{axis}.{other}", "tab:predictive, sssec:realizedrobust",
                             f"{axis}: AUC(eps_beta) above AUC({other})",
                             p["eps_beta"][f"{axis}_auc"] - p[other][f"{axis}_auc"], 0.0,
                             "grasp-level paired bootstrap of the AUC difference", d_auc(axis, other)))
    out.append(Claim("predictive.auc.shake.oracle", "tab:predictive", "shake: AUC of the matched-friction oracle eps(mu)",
                     p["oracle"]["shake_auc"], 0.5, "as predictive.auc, scored by eps at each trial's friction",
                     auc("shake", "oracle")))

    def contrast(mu):
        def f(t):
            rows = _established(t, "shake_grasps")
            if rows is None:
                return None

            def stat(g):
                groups = contrast_groups(list(g))
                if not groups["high"] or not groups["low"]:
                    return float("nan")
                return (np.mean([r[f"success@{mu:g}"] for r in groups["high"]])
                        - np.mean([r[f"success@{mu:g}"] for r in groups["low"]]))
            return _boot([rows], stat, n_boot, 10, f"{len(rows)} established shaken grasps")
        return f

    for mu in (0.2, 0.3, 0.4):
        hw = paper.HW_2X2
        out.append(Claim(f"predictive.hw_2x2.{mu:g}", "tab:hw_2x2",
                         f"high-eps_beta group retains more than low-eps_beta at mu={mu:g} (high eps_nom)",
                         hw["high"]["rates"][mu] - hw["low"]["rates"][mu], 0.0,
                         "retention(high) - retention(low); groups re-split on every resample", contrast(mu)))
    return out


def _lift(n_boot: int) -> list[Claim]:
    def d(mu):
        def f(t):
            rows = _established(t, "lift_grasps")
            if rows is None:
                return None
            rows = [r for r in rows if r["eps_nom"] > 0]
            a = [float(r[f"success@{mu:g}"]) for r in rows if r["certified"]]
            b = [float(r[f"success@{mu:g}"]) for r in rows if not r["certified"]]
            return _boot([a, b], lambda x, y: np.mean(x) - np.mean(y), n_boot, 11,
                         f"{int(sum(a))}/{len(a)} vs {int(sum(b))}/{len(b)} established lifts")
        return f

    c, n = paper.DRKCERT["certified"]["rates"], paper.DRKCERT["nominal_only"]["rates"]
    return [Claim(f"lift.d_success.{mu:g}", "tab:drkcert", f"certified-robust lifts succeed more than nominal-only at mu={mu:g}",
                  c[mu] - n[mu], 0.0, "success(certified) - success(nominal only) among established, force-closed lifts "
                  "(predictive/tables/lift_grasps.csv), sets resampled apart", d(mu)) for mu in (0.2, 0.3, 0.4)]


def _cross(hands: Sequence[str], n_boot: int) -> list[Claim]:
    def frac(match, prior):
        def f(t):
            rows = _rows(t, "cross-dataset", "crosscorpus")
            row = None if rows is None else next((r for r in rows if match(r)), None)
            if row is None:
                return None
            n = int(row["N"])
            k = round(float(row[f"certified[{prior}]"]) * n)
            return _boot([np.r_[np.ones(k), np.zeros(n - k)]], np.mean, n_boot, 12, f"{k}/{n} grasps of {row['dataset']}")
        return f

    out = []
    for dataset, hand, _, p_nom, p_adv in paper.CROSSCORPUS:
        if dataset == "DexGraspNet":
            match = (lambda r: "dexgraspnet" in str(r["dataset"]).lower())
        elif hand in hands:
            match = (lambda r, h=hand: str(r["dataset"]).startswith("firmopt-") and r["hand"] == h)
        else:
            continue
        for prior, value in (("nominal", p_nom), ("adverse", p_adv)):
            out.append(Claim(f"cross.certified.{dataset}.{hand}.{prior}", "tab:crosscorpus",
                             f"{dataset} {hand}: certified fraction under {prior}", value, 0.5,
                             "eps_beta > tol at beta (cross-dataset/tables/crosscorpus.csv; ours: the pool synthesized "
                             "here, theirs: a FRoGGeR pool)" if dataset != "DexGraspNet" else
                             "eps_beta > tol of an imported DexGraspNet pool (its objects may differ from the paper's 400 "
                             "core-bottle grasps)", frac(match, prior)))
    return out


def _per_object(hands: Sequence[str]) -> list[Claim]:
    if "realhand_l6" not in hands:
        return []
    from firmopt.inscribed import DEFAULT_TOL

    def f_obj(obj):
        def f(t):
            rows = _rows(t, "per-object", "main_results")
            row = None if rows is None else next((r for r in rows if paper.paper_object(r["object"]) == obj
                                                  and r["hand"] == "realhand_l6"), None)
            if row is None:
                return None
            e = float(row["eps_stress"])
            return Outcome(e, e - DEFAULT_TOL, e + DEFAULT_TOL, "1 representative grasp (interval: the sign tolerance)")
        return f

    return [Claim(f"per_object.eps_adv.{obj}", "tab:main_results (RealHand L6)",
                  f"{obj}: the representative grasp's adverse eps_beta sign", vals["eps_adv_0.9"], 0.0,
                  "eps_beta under the adverse prior of the grasp maximizing nominal eps_beta (per-object/tables/"
                  "main_results.csv)", f_obj(obj)) for obj, vals in paper.MAIN_RESULTS.items()]


def claims_for(hands: Sequence[str], n_boot: int = 2000) -> list[Claim]:
    """Every claim the tables of a run over ``hands`` can test."""
    hands = tuple(hands)
    return [*_aggregate(hands, n_boot), *_synthesis(hands, n_boot), *_predictive(n_boot), *_lift(n_boot),
            *_cross(hands, n_boot), *_per_object(hands)]
