"""Stage 3 of the studies, simulation: MuJoCo trials of grasps over frictions (resumable).

:func:`simulate` runs :func:`firmopt.validate.sweep` into ``OUT/records/trials.jsonl`` on the
study's executor; a rerun (or another study into the same folder) runs only the missing trials.
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

from firmopt.grasp import Grasp
from firmopt.runs import Executor

from .config import StudyConfig

__all__ = ["simulate"]


def simulate(cfg: StudyConfig, grasps: Sequence[Grasp], objects: Mapping[str, Any], protocols: Sequence[str],
             mus: Sequence[float] | None = None, executor: Executor | None = None) -> dict[tuple, Any]:
    """Stage 3: trials of every grasp at every friction under every protocol (resumable).

    ``objects`` maps object ids (``grasp.object``) to objects. Returns ``{(grasp id, protocol, mu):
    TrialRecord}``.
    """
    from firmopt.validate import sweep

    mus = tuple(cfg.mus if mus is None else mus)
    trials = sweep(list(grasps), dict(objects), mus=mus, protocols=tuple(protocols), out=cfg.records_dir / "trials.jsonl",
                   resume=True, executor=executor or cfg.executor_(), progress=cfg.progress)
    return {r.key: r for r in trials}
