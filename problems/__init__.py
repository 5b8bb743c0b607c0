"""Declarative grasp-synthesis problems (CasADi + Ipopt) and their samplers.

>>> import firmopt as fo
>>> prob = fo.problems.GraspSynthesis("allegro", "cylinder", prior=fo.friction.ADVERSE, beta=0.9)
>>> result = prob.solve(seed=0)
>>> result.status, result.certificate.eps_beta
"""

from .checks import FeasibilityReport, check_grasp
from .pool import PoolResult, synthesize_pool
from .samplers import HAND_SAMPLERS, InitialGuess, SamplerConfig, sample_initial, sampler_for
from .synthesis import OBJECTIVES, STATUSES, AttemptRecord, GraspSynthesis, SynthesisResult

__all__ = [
    "GraspSynthesis",
    "SynthesisResult",
    "synthesize_pool",
    "PoolResult",
    "AttemptRecord",
    "OBJECTIVES",
    "STATUSES",
    "FeasibilityReport",
    "check_grasp",
    "SamplerConfig",
    "HAND_SAMPLERS",
    "InitialGuess",
    "sample_initial",
    "sampler_for",
]
