"""Objects and geometry: primitives, meshes, YCB objects; signed distances for CasADi; Coal distances.

>>> import firmopt as fo
>>> obj = fo.objects.get("cylinder")               # presets (YCB stand-ins have stand_in=True)
>>> obj = fo.objects.Cylinder(0.034, 0.102, mass=0.35)
>>> d = obj.signed_distance([[0.05, 0.0, 0.0]])    # > 0 outside, metres
>>> sdf = obj.casadi_sdf()                         # casadi.Function p[3] -> signed distance
>>> mustard = fo.objects.ycb("006_mustard_bottle")  # after `firmopt data fetch ycb`; root= or $FIRMOPT_YCB_DIR

Conventions: SI units, object frame at the centre of mass, outward normals = SDF gradients
(grasp contacts use the inward normal ``-normal``). An object's geometry is made of
:mod:`firmopt.geometry` shapes: a primitive object holds one (``obj.shape``), every object lists
its convex collision pieces as ``obj.collision_shapes``.
"""

from .base import Object
from .distance import DistanceQuery, HandObjectDistance
from .mesh import Mesh, MeshError
from .presets import YCB_MASSES, available, get
from .primitives import Box, Capsule, Cylinder, Primitive, Sphere
from .registry import from_dict, from_id
from .union import ConvexUnion
from .ycb import YCBDataMissing, available_ycb, default_ycb_dir, ycb, ycb_surface_file

__all__ = [
    "Object",
    "Primitive",
    "Sphere",
    "Box",
    "Cylinder",
    "Capsule",
    "Mesh",
    "MeshError",
    "ConvexUnion",
    "ycb",
    "ycb_surface_file",
    "available_ycb",
    "default_ycb_dir",
    "YCBDataMissing",
    "HandObjectDistance",
    "DistanceQuery",
    "get",
    "available",
    "from_dict",
    "from_id",
    "YCB_MASSES",
]
