"""The geometry substrate every layer builds on: shapes, placements, Coal settings, rotations.

- :mod:`~firmopt.geometry.shapes`: primitives with one size convention (full lengths) and convex
  mesh pieces, with the methods every layer needs (Coal geometry, bounding radius, analytic SDF,
  support function, tessellation, MuJoCo geom, lowest point, volume and inertia);
- :mod:`~firmopt.geometry.sdf`, :mod:`~firmopt.geometry.support`: the pure formulas behind them;
- :mod:`~firmopt.geometry.placements`: layouts of k rigid placements and their converters;
- :mod:`~firmopt.geometry.distance`: the Coal signed-distance request;
- :mod:`~firmopt.geometry.rotations`: unit quaternions.

``robots``, ``objects``, ``problems`` and ``validate`` import this package; it imports none of them.
"""

from .distance import bounding_sphere, distance_request
from .placements import (
    coal_transform,
    from_fk_layout,
    from_homogeneous,
    placement_gradients,
    positions_rotations,
    to_fk_layout,
)
from .rotations import quat_to_rot, quat_to_rot_numeric, rot_to_quat
from .shapes import PRIMITIVES, Box, Capsule, ConvexMesh, Cylinder, Primitive, Shape, Sphere, primitive

__all__ = [
    "Shape",
    "Primitive",
    "Sphere",
    "Box",
    "Cylinder",
    "Capsule",
    "ConvexMesh",
    "PRIMITIVES",
    "primitive",
    "from_fk_layout",
    "to_fk_layout",
    "from_homogeneous",
    "positions_rotations",
    "placement_gradients",
    "coal_transform",
    "distance_request",
    "bounding_sphere",
    "quat_to_rot",
    "quat_to_rot_numeric",
    "rot_to_quat",
]
