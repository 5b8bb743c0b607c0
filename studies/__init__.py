"""The paper's studies as runnable, resumable scripts per hand (``firmopt study NAME --hand H``).

>>> from firmopt.studies import run_study
>>> result = run_study("aggregate", hands=("realhand_l6",), mode="quick", out="study_out")
>>> print(result.summary.read_text())

Studies (paper labels in parentheses):

``aggregate``            metric correlations and friction sensitivity (``tab:aggregate``, ``fig:divergence``, ``fig:corrdegrade``)
``per-object``           one representative grasp per object (``tab:main_results``, ``fig:beta_sensitivity``, ``fig:epsmu``)
``synthesis``            risk objectives vs min-weight at matched budget (``tab:synthesis``, ``fig:synthesis``)
``predictive``           MuJoCo shake and lift vs the predictors (``tab:predictive``, ``tab:sim_exec``, ``tab:hw_2x2``)
``lift-certification``   lift success by certification (``tab:drkcert``, ``tab:drkexec``)
``cross-dataset``        certified fractions of any pools (``tab:crosscorpus``, ``fig:crosscorpus_hist``)

Each writes pools (``OUT/pools``), raw records (``OUT/records``) and, under ``OUT/<study>/``,
tables (Markdown + CSV), figures (PNG + SVG) and ``summary.md``. ``mode="quick"`` is a small run
(minutes per hand, what CI runs); ``mode="full"`` the paper's sizes (100 seeds per object).
"""

from __future__ import annotations

import importlib
from pathlib import Path
from types import ModuleType
from typing import Any

__all__ = ["STUDIES", "MODES", "study_module", "config_for", "run_study"]

#: Study name -> module (``firmopt.studies.<module>``).
STUDIES: dict[str, str] = {
    "aggregate": "aggregate",
    "per-object": "per_object",
    "synthesis": "synthesis",
    "predictive": "predictive",
    "lift-certification": "lift_certification",
    "cross-dataset": "cross_dataset",
}
MODES = ("quick", "full")


def study_module(name: str) -> ModuleType:
    """The module of study ``name`` (exposes ``TITLE``, ``SIZES`` and ``run(cfg)``)."""
    if name not in STUDIES:
        raise ValueError(f"unknown study {name!r}; choose from {', '.join(STUDIES)}")
    return importlib.import_module(f"{__name__}.{STUDIES[name]}")


def config_for(name: str, hands: Any, mode: str = "quick", **overrides):
    """The :class:`~firmopt.studies.config.StudyConfig` of study ``name``: the size preset of
    ``mode`` (``SIZES[mode]`` of the study module: objects, seeds, ...) updated by ``overrides``
    (``None`` values are ignored); ``mode`` is recorded as ``"custom"`` if a preset size is overridden."""
    from .config import StudyConfig

    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    preset = dict(study_module(name).SIZES[mode])
    given = {k: v for k, v in overrides.items() if v is not None}
    changed = any(k in preset and given[k] != preset[k] for k in given)
    kw = {**preset, **given}
    kw.setdefault("out", Path("firmopt_studies") / "+".join([hands] if isinstance(hands, str) else hands))
    return StudyConfig(study=name, hands=hands, mode="custom" if changed else mode, **kw)


def run_study(name: str, hands: Any, mode: str = "quick", **overrides):
    """Run study ``name`` (see :func:`config_for`); returns its :class:`~firmopt.studies.output.StudyResult`."""
    cfg = config_for(name, hands, mode, **overrides)
    return study_module(name).run(cfg)
