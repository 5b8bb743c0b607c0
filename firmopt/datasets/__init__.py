"""External grasp pools: importers that turn other synthesizers' grasps into firmopt Grasp records.

- :func:`load_dexgraspnet` imports DexGraspNet's Shadow-Hand grasps (forward kinematics, fingertips
  projected onto the scaled object mesh, object frame at the centre of mass).
- Any planner can export the neutral pool format, :mod:`firmopt.grasp` records (the README section "Grasp pools").
- :class:`ImportReport` / :class:`ImportedPool` say what an importer kept, flagged and skipped.
- :func:`score_pool` scores any pool under several friction priors (certified fractions at beta).
"""

from .dexgraspnet import DexGraspNetError, DexGraspNetHand, load_dexgraspnet
from .pool import ImportedPool, ImportReport, Skip, write_report
from .score import DEFAULT_PRIORS, GraspScore, PoolScore, score_pool

__all__ = [
    "load_dexgraspnet",
    "DexGraspNetHand",
    "DexGraspNetError",
    "ImportReport",
    "ImportedPool",
    "Skip",
    "write_report",
    "score_pool",
    "PoolScore",
    "GraspScore",
    "DEFAULT_PRIORS",
]
