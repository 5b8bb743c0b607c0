"""Declarative grasp-synthesis problems (CasADi + Ipopt) and their samplers.

>>> import firmopt as fo
>>> prob = fo.problems.GraspSynthesis("allegro", "cylinder", prior=fo.friction.ADVERSE, beta=0.9)
>>> result = prob.solve(seed=0)
>>> result.status, result.certificate.eps_beta
"""

from .checks import FeasibilityReport, check_grasp
from .pool import PoolResult, synthesize_pool
from .program import palm_pose_guess
from .samplers import HAND_SAMPLERS, InitialGuess, SamplerConfig, sample_initial, sampler_for
from .result import STATUSES, AttemptRecord, DebugReport, SynthesisResult
from .synthesis import DEFAULT_PAD_ANGLE, OBJECTIVES, GraspSynthesis

__all__ = [
    "GraspSynthesis",
    "SynthesisResult",
    "synthesize_pool",
    "PoolResult",
    "AttemptRecord",
    "DebugReport",
    "palm_pose_guess",
    "OBJECTIVES",
    "DEFAULT_PAD_ANGLE",
    "STATUSES",
    "FeasibilityReport",
    "check_grasp",
    "SamplerConfig",
    "HAND_SAMPLERS",
    "InitialGuess",
    "sample_initial",
    "sampler_for",
]
