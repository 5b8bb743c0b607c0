"""Claim-by-claim verdicts: the paper's numbers against ours, decided by one stated rule.

    python -m firmopt.studies.verdicts RUN_DIR [RUN_DIR ...] --out studies/results

Each ``RUN_DIR`` is the output folder of ``firmopt study all --hand H[,H2]`` (its tables are read,
never the raw records). For every claim of :func:`firmopt.studies.claims.claims_for` that the run's
tables can test: the paper's number, ours with a 95% percentile bootstrap interval (grasps
resampled) and the verdict of :func:`verdict`. Writes ``<out>/README.md`` and ``<out>/verdicts.csv``.

**The rule** (:func:`verdict`): a claim's *direction* is the side of its reference (0 for
correlations and differences, 0.5 for AUCs and fractions) that the paper's number lies on (or
that its text claims, where it gives no number). It is
*reproduced in direction* when our whole 95% interval lies strictly on that side, *contradicted*
when our whole interval lies strictly on the other side, and *inconclusive* otherwise (the interval
contains the reference, or it is undefined: too few grasps, one outcome class). A claim whose study
did not run is *not measured*. Whether the paper's number lies inside our interval is reported
beside the verdict (magnitude), but does not decide it.
"""

from __future__ import annotations

import argparse
import ast
import csv
import json
import math
from collections.abc import Sequence
from pathlib import Path

from firmopt.records import atomic_write_text, csv_table, markdown_table

from .claims import Claim, Outcome, claims_for

__all__ = ["VERDICTS", "evaluate", "load_tables", "main", "verdict", "write_results"]

VERDICTS = ("reproduced in direction", "contradicted", "inconclusive", "not measured")


def verdict(direction: int, reference: float, lo: float, hi: float) -> str:
    """The verdict of an interval ``[lo, hi]`` on a claim of ``direction`` (+1: above ``reference``,
    -1: below); see the module docstring."""
    if direction not in (1, -1):
        raise ValueError(f"direction must be +1 or -1, got {direction!r}")
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi:
        return "inconclusive"
    above, below = lo > reference, hi < reference
    if (above and direction == 1) or (below and direction == -1):
        return "reproduced in direction"
    if above or below:
        return "contradicted"
    return "inconclusive"


def _value(text: str):
    if text in ("True", "False"):
        return text == "True"
    if text.startswith("["):
        return ast.literal_eval(text.replace("nan", "None"))
    try:
        return float(text) if text != "" else float("nan")
    except ValueError:
        return text


def load_tables(run_dir: Path) -> dict[str, dict[str, list[dict]]]:
    """``{study: {table: rows}}`` of every ``<run_dir>/<study>/tables/*.csv`` (numbers, booleans and
    lists parsed)."""
    out: dict[str, dict[str, list[dict]]] = {}
    for path in sorted(Path(run_dir).glob("*/tables/*.csv")):
        with path.open(newline="") as fh:
            rows = [{k: _value(v) for k, v in r.items()} for r in csv.DictReader(fh)]
        out.setdefault(path.parent.parent.name, {})[path.stem] = rows
    return out


def _run_info(run_dir: Path) -> tuple[tuple[str, ...], dict[str, tuple[str, str, int]]]:
    """Hands of a run folder and ``{study: (mode, command, seeds per object)}`` from the ``config.json`` files."""
    studies = {}
    hands: tuple[str, ...] = ()
    for cfg in sorted(Path(run_dir).glob("*/config.json")):
        d = json.loads(cfg.read_text())
        hands = tuple(d["hands"])
        studies[d["study"]] = (d["mode"], d.get("command", ""), int(d["n"]))
    if not studies:
        raise ValueError(f"run_dir {run_dir} holds no study output (no <study>/config.json)")
    return hands, studies


def evaluate(claims: Sequence[Claim], tables) -> list[dict]:
    """One row per claim: the paper's number, ours, the interval, the verdict."""
    rows = []
    for c in claims:
        o: Outcome | None = c.compute(tables)
        if o is None:
            v, est, lo, hi, n = "not measured", math.nan, math.nan, math.nan, ""
        else:
            est, lo, hi, n = o.estimate, o.lo, o.hi, o.n
            v = verdict(c.direction, c.reference, lo, hi)
        inside = (lo <= c.paper <= hi) if all(map(math.isfinite, (lo, hi, c.paper))) else None
        rows.append({"claim": c.id, "source": c.source, "statement": c.statement, "paper": c.paper,
                     "direction": f"{'>' if c.direction > 0 else '<'} {c.reference:g}", "ours": est,
                     "ours_minus_paper": est - c.paper, "lo": lo, "hi": hi,
                     "n": n, "verdict": v, "paper_in_ci": inside, "how": c.how})
    return rows


def write_results(runs: Sequence[Path], out: Path, n_boot: int = 2000) -> list[dict]:
    """Evaluate every run folder and write ``out/README.md`` and ``out/verdicts.csv``."""
    all_rows, sections = [], []
    for run in runs:
        hands, studies = _run_info(run)
        rows = evaluate(claims_for(hands, n_boot), load_tables(run))
        label = "+".join(hands)
        modes = sorted({m for m, _, _ in studies.values()})
        for r in rows:
            r["run"], r["mode"] = label, "/".join(modes)
        all_rows += rows
        counts = {v: sum(r["verdict"] == v for r in rows) for v in VERDICTS}
        small = [f"`{k}` ({m}, {n} seeds per object)" for k, (m, _, n) in studies.items() if m != "full"]
        scale = "" if not small else (" **Not the paper's scale**: " + ", ".join(small) + ". The intervals are "
                                      "wider than the paper's sample would give; an inconclusive verdict says the "
                                      "sample is too small, not that the claim fails.")
        command = "`; `".join(dict.fromkeys(c for _, c, _ in studies.values()))
        cols = ["claim", "source", "paper", "direction", "ours", "lo", "hi", "ours_minus_paper", "n", "verdict",
                "paper_in_ci"]
        links = ", ".join(f"[{p.parent.name}]({_relative(p, out)})" for p in sorted(Path(run).glob("*/summary.md")))
        sections.append(f"## {label} (`{Path(run).name}`)\n\nCommands: `{command}`.{scale}\n\n"
                        f"Study summaries (tables and figures beside each): {links}.\n\n"
                        + ", ".join(f"{k} {v}" for k, v in counts.items()) + ".\n\n"
                        + markdown_table([r for r in rows if r["verdict"] != "not measured"], cols, floatfmt=".3g")
                        + _not_measured(rows, studies))
    cols = ["run", "mode", *[k for k in all_rows[0] if k not in ("run", "mode")]] if all_rows else []
    atomic_write_text(out / "verdicts.csv", csv_table(all_rows, cols))
    doc = __doc__.split("**The rule**", 1)[1].strip()
    text = ("# The paper's claims against our studies\n\nRegenerate: `python -m firmopt.studies.verdicts "
            + " ".join(str(r) for r in runs) + f" --out {out}` (after the `firmopt study all` commands below). "
            "Every verdict is computed by `studies/verdicts.py` from the study tables; none is set by hand. "
            "Claims and how ours is computed: `studies/claims.py` (column `how` of `verdicts.csv`).\n\n"
            "**The rule**" + doc.split("\n\n")[0].replace("(:func:`verdict`)", "") + "\n\n" + "\n\n".join(sections))
    runs_md = out / "RUNS.md"
    if runs_md.exists():  # the commands that made the run folders, kept by hand beside the generated README
        text += "\n\n" + runs_md.read_text().strip()
    factors = out / "factors" / "factors.md"
    if factors.exists():
        text += ("\n\n## Why are our pools less friction-sensitive? (one factor at a time)\n\n"
                 "Generated by `python -m firmopt.studies.sensitivity_factors` (`studies/sensitivity_factors.py`"
                 " names the arms and their settings).\n\n" + factors.read_text())
    atomic_write_text(out / "README.md", text)
    return all_rows


#: Claim id prefix -> the study whose tables it reads.
_CLAIM_STUDY = {"aggregate": "aggregate", "synthesis": "synthesis", "predictive": "predictive", "lift": "predictive",
                "cross": "cross-dataset", "per_object": "per-object"}


def _not_measured(rows: list[dict], studies: dict) -> str:
    """The not-measured claims of the studies that ran (named) and of those that did not (counted)."""
    missing = [r for r in rows if r["verdict"] == "not measured"]
    ran = [r["claim"] for r in missing if _CLAIM_STUDY[r["claim"].split(".")[0]] in studies]
    text = ("\nNot measured although their study ran (e.g. an object outside the run): "
            + ", ".join(f"`{c}`" for c in ran) + ".\n") if ran else ""
    absent = sorted({_CLAIM_STUDY[r["claim"].split(".")[0]] for r in missing} - set(studies))
    if absent:
        text += (f"\n{len(missing) - len(ran)} further claims need studies this run did not make "
                 f"({', '.join(absent)}).\n")
    return text


def _relative(path: Path, start: Path) -> str:
    try:
        return str(Path(path).resolve().relative_to(Path(start).resolve()))
    except ValueError:
        return str(path)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="the paper's claims against study runs, one verdict per claim")
    ap.add_argument("runs", nargs="+", type=Path, help="output folders of 'firmopt study all'")
    ap.add_argument("--out", type=Path, required=True, help="folder of README.md and verdicts.csv")
    ap.add_argument("--n-boot", type=int, default=2000, help="bootstrap resamples (default 2000)")
    args = ap.parse_args(argv)
    rows = write_results(args.runs, args.out, args.n_boot)
    for r in rows:
        print(f"{r['run']:>16} {r['claim']:<48} {r['verdict']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
