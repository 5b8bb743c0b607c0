"""Transitional alias of :mod:`firmopt.programs` for ``problems/synthesis.py`` only.

The wrench-space programs moved beside :mod:`firmopt.metrics` (they are domain algorithms, not
back ends). The synthesis module is being rewritten on its own branch and still imports them from
here; delete this module when that rewrite imports :mod:`firmopt.programs`.
"""

from ..programs import min_weight, ray_shoot, simplex_distance

__all__ = ["min_weight", "ray_shoot", "simplex_distance"]
