"""firmopt: dexterous grasp synthesis and certification under friction uncertainty.

>>> import firmopt as fo
>>> hand = fo.robots.load("allegro")
>>> obj = fo.objects.get("cylinder")
>>> prob = fo.problems.GraspSynthesis(hand, obj, prior=fo.friction.ADVERSE, beta=0.9)
>>> result = prob.solve(seed=0)
>>> cert = fo.certify(result.grasp, fo.friction.ADVERSE, beta=0.9, qp_solver="proxsuite")

The core (friction priors, wrench spaces, metrics, certificates, grasp records, and the QP/LP
back ends of ``solvers`` that the metrics run on) is imported eagerly; the heavier layers
(``robots``, ``objects``, ``problems``, ``validate``, ``datasets``, ``studies``) load on first access,
as does ``view`` (:func:`firmopt.viewer.view`: a plotly figure of a grasp or a pool).
"""

from __future__ import annotations

import importlib
from typing import Any

from . import friction, metrics
from .certificate import Certificate, certify
from .grasp import Grasp, load_grasps, save_grasps
from .wrench import ContactSet, WrenchBasis

__version__ = "0.1.0"

__all__ = [
    "friction",
    "metrics",
    "certify",
    "Certificate",
    "ContactSet",
    "WrenchBasis",
    "Grasp",
    "load_grasps",
    "save_grasps",
    "robots",
    "objects",
    "problems",
    "validate",
    "datasets",
    "solvers",
    "studies",
    "view",
]

_LAZY = {"robots", "objects", "problems", "validate", "datasets", "solvers", "studies"}


def __getattr__(name: str) -> Any:
    if name == "view":  # the function (firmopt.viewer.view); the package is firmopt.viewer
        return importlib.import_module(f"{__name__}.viewer").view
    if name in _LAZY:
        module = importlib.import_module(f"{__name__}.{name}")
        globals()[name] = module
        return module
    raise AttributeError(f"module 'firmopt' has no attribute {name!r}")
