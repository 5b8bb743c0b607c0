"""What a study writes under ``OUT/<study>/``: tables (Markdown + CSV), figures (PNG + SVG), ``config.json``
and ``summary.md`` (settings, versions, stage times, headline numbers next to the paper's).

Every file is written atomically (temporary file, then rename), so a killed run never leaves a
half-written table or figure behind.
"""

from __future__ import annotations

import io
import json
import math
import platform
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any, Mapping, Sequence

from firmopt.prior_specs import parse_prior
from firmopt.records import atomic_write_bytes, atomic_write_text, markdown_table, to_jsonable
from firmopt.records import write_table as _write_table

from .config import StudyConfig

__all__ = ["StudyOutput", "StudyResult", "Headline", "versions", "fmt", "new_figure"]

#: Distributions whose versions every summary records.
KEY_PACKAGES = ("firmopt", "numpy", "scipy", "casadi", "pin", "coal", "qpsolvers", "proxsuite", "daqp", "highspy",
                "mujoco", "trimesh", "matplotlib")


def versions(extra: Sequence[str] = ()) -> dict[str, str]:
    """Installed versions of firmopt and its key dependencies (``"not installed"`` when absent), and
    the git commit of a firmopt checkout (``+dirty`` with uncommitted changes)."""
    out = {"python": platform.python_version()}
    for name in (*KEY_PACKAGES, *extra):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    commit = _git_commit()
    if commit:
        out["firmopt commit"] = commit
    return out


def _git_commit() -> str | None:
    import subprocess

    here = Path(__file__).resolve().parent
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=here, capture_output=True, text=True,
                              timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=here, capture_output=True,
                               text=True, timeout=10, check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return head + ("+dirty" if dirty else "")


def fmt(value: Any, spec: str = ".3g") -> str:
    """A number for a summary line (``n/a`` for None/nan)."""
    if value is None:
        return "n/a"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, (int,)) and not isinstance(value, bool):
        return str(value)
    try:
        v = float(value)
    except (TypeError, ValueError):
        return str(value)
    if math.isnan(v):
        return "n/a"
    return format(v, spec)


def new_figure(ncols: int = 1, width: float = 5.0, height: float = 3.6):
    """A matplotlib figure on the Agg back end (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, ncols, figsize=(width * ncols, height), squeeze=False)
    return fig, axes[0]


@dataclass(frozen=True)
class Headline:
    """One headline number: what we measured next to what the paper reports (with its label)."""

    quantity: str
    ours: Any
    paper: Any = None
    source: str = ""
    note: str = ""


@dataclass(frozen=True)
class StudyResult:
    """What a study run wrote: ``summary.md``, the tables and figures, and the headline numbers."""

    study: str
    summary: Path
    tables: tuple[Path, ...]
    figures: tuple[Path, ...]
    headline: tuple[Headline, ...]


@dataclass
class StudyOutput:
    """Collects a study's outputs and writes them under ``cfg.study_dir``."""

    cfg: StudyConfig
    tables: list[Path] = field(default_factory=list)
    figures: list[Path] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    @property
    def root(self) -> Path:
        return self.cfg.study_dir

    def table(self, name: str, rows: Sequence[Mapping], columns: Sequence[str] | None = None, title: str | None = None,
              floatfmt: str = ".4g") -> Path:
        """Write ``tables/<name>.md`` and ``.csv`` (columns: ``columns``, else every key of the rows in
        order of first appearance); returns the Markdown path."""
        if columns is None:
            columns = list(dict.fromkeys(k for r in rows for k in r))
        md, csv = _write_table(self.root / "tables" / name, rows, columns, floatfmt=floatfmt, title=title)
        self.tables += [md, csv]
        return md

    def figure(self, fig, name: str) -> tuple[Path, Path]:
        """Write ``figures/<name>.png`` and ``.svg`` and close the figure."""
        import matplotlib.pyplot as plt

        paths = []
        for ext in ("png", "svg"):
            buf = io.BytesIO()
            fig.savefig(buf, format=ext, dpi=150, bbox_inches="tight")
            paths.append(atomic_write_bytes(self.root / "figures" / f"{name}.{ext}", buf.getvalue()))
        plt.close(fig)
        self.figures += paths
        return paths[0], paths[1]

    def finish(self, title: str, headline: Sequence[Headline], sections: Sequence[str] = (),
               data: Mapping[str, Any] | None = None) -> StudyResult:
        """Write ``summary.md`` (and ``config.json``, ``headline.json``: the headline and ``data``)."""
        cfg = self.cfg
        extra = ("ray",) if cfg.executor == "ray" else ()
        vers = versions(extra)
        atomic_write_text(self.root / "config.json", json.dumps(to_jsonable(cfg.to_dict()), indent=1))
        atomic_write_text(self.root / "headline.json", json.dumps(to_jsonable({
            "headline": [h.__dict__ for h in headline], "data": dict(data or {})}), indent=1))
        priors = []
        for p in cfg.priors:
            pr = parse_prior(p)
            role = " (reference)" if p == cfg.reference_prior else ""
            role += " (stress)" if p == cfg.stress_prior and len(cfg.priors) > 1 else ""
            priors.append(f"`{p}` = {pr.describe()}{role}, v_beta = {pr.cvar(cfg.beta):.5f} at beta = {cfg.beta:g}")
        lines = [
            f"# {title}",
            "",
            f"Study `{cfg.study}`, hands {', '.join(cfg.hands)}, mode `{cfg.mode}`. "
            f"Command: `{cfg.command or 'python API (firmopt.studies.run_study)'}`.",
            "",
            "## Headline numbers (ours vs the paper's)",
            "",
            markdown_table([{"quantity": h.quantity, "ours": fmt(h.ours), "paper": fmt(h.paper), "paper source": h.source,
                             "note": h.note} for h in headline],
                           ["quantity", "ours", "paper", "paper source", "note"]).rstrip(),
            "",
            "The paper's numbers are quoted for comparison only; no setting was chosen from them. Its pools come "
            "from a Drake FRoGGeR pipeline with real YCB meshes; ours are synthesized here (objects below).",
            "",
        ]
        for s in sections:
            lines += [s.rstrip(), ""]
        if self.notes:
            lines += ["## Notes", ""] + [f"- {n}" for n in self.notes] + [""]
        lines += [
            "## Settings",
            "",
            f"- hands: {', '.join(cfg.hands)}",
            f"- objects: {', '.join(cfg.objects)}",
            f"- seeds per hand x object: {cfg.n} (seeds 0..{cfg.n - 1}), at most {cfg.max_attempts} attempts per seed"
            + (f", {cfg.time_limit:g} s per seed" if cfg.time_limit else ""),
            f"- evaluated pool: objective `{cfg.objective}` (synthesized with prior `{cfg.pool_prior}`)",
            "- priors: " + "; ".join(priors),
            f"- beta = {cfg.beta:g}; beta grid {', '.join(f'{b:g}' for b in cfg.beta_grid)}; mu_nom = {cfg.mu_nom:g}",
            f"- wrench convention: {cfg.n_edges}-edge linearized cones, `{cfg.normalization}` generators "
            "(f_ij = n_i + mu t_ij), torques about the centre of mass, unscaled; eps signed (negative outside)",
            f"- back ends: QP `{cfg.qp_solver}`, inscribed radius by qhull; certificates classify signs with "
            f"tolerance {cfg.score_settings()['tol']:g}",
            f"- trial frictions: {', '.join(f'{m:g}' for m in cfg.mus)}",
            f"- bootstrap: {cfg.n_boot} resamples, seed {cfg.seed}",
            f"- executor: {cfg.executor} ({cfg.workers} workers)",
            f"- output folder: `{cfg.out}` (pools in `pools/`, raw records in `records/`)",
            "- versions: " + ", ".join(f"{k} {v}" for k, v in vers.items()),
            "",
        ]
        if self.timings:
            lines += ["## Stage wall times", ""] + [f"- {k}: {v:.1f} s" for k, v in self.timings.items()] + [""]
        rel = [p.relative_to(self.root) for p in self.tables if p.suffix == ".md"]
        figs = sorted({p.relative_to(self.root).with_suffix("") for p in self.figures})
        lines += ["## Files", "", "Tables: " + ", ".join(f"`{p}`" for p in rel) + " (each also as `.csv`).",
                  "", "Figures: " + ", ".join(f"`{p}`" for p in figs) + " (`.png` and `.svg`).", ""]
        path = atomic_write_text(self.root / "summary.md", "\n".join(lines))
        return StudyResult(cfg.study, path, tuple(self.tables), tuple(self.figures), tuple(headline))
