"""Built-in example grasps with known geometry (contacts only, object frame at the centre of mass).

They exercise the certificate across its regimes without any hand model or download:

``sphere_tripod``
    three contacts on the equator of a 3.3 cm sphere, 120 degrees apart: normals balance, so the
    grasp is force-closed for any friction ``mu > 0`` (``mu_star = 0``) and certified under both priors.
``sphere_ring_above``
    three contacts 30 degrees above the equator: the normals push the sphere down and friction
    must hold it up. A circular cone needs ``mu >= tan(30 deg)``; the inscribed 8-edge cone needs a
    little more (how much depends on the tangent frames). Force-closed at ``mu_nom = 0.7`` but
    friction-sensitive: not certified under either prior.
``sphere_ring_low``
    the same ring 15 degrees above the equator (``mu_star`` a little above ``tan(15 deg)``):
    certified under the nominal prior, not under the adverse one (``mu_star`` lies between their
    ``v_0.9``).
``cylinder_opposed``
    four contacts in two opposed pairs on a 3.4 cm cylinder, one pair off the mid-plane: the normals
    balance, so it is force-closed for every ``mu > 0`` (``mu_star = 0``) and certified under both
    priors, with a much smaller margin under the adverse one.
``box_pinch``
    two antipodal contacts on a box: the hull is flat (no resistance to rotation about the pinch
    axis), ``eps = 0`` at every friction, never certified.
``cube_five``
    a five-finger grasp of a 5 cm cube (thumb opposing four fingers with offsets): robust.
"""

from __future__ import annotations

import numpy as np

from .grasp import Grasp
from .wrench import ContactSet

__all__ = ["example_grasps", "example_names", "example"]


def _sphere(points_dir: np.ndarray, radius: float) -> ContactSet:
    d = points_dir / np.linalg.norm(points_dir, axis=1, keepdims=True)
    return ContactSet(radius * d, -d)


def _ring(elevation_deg: float, n: int = 3) -> np.ndarray:
    el = np.deg2rad(elevation_deg)
    az = 2 * np.pi * np.arange(n) / n
    return np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.full(n, np.sin(el))], axis=1)


def _examples() -> dict[str, tuple[str, ContactSet]]:
    r_s, r_c, h_box = 0.033, 0.034, 0.03
    cyl_pts = np.array([[r_c, 0.0, 0.02], [-r_c, 0.0, 0.02], [0.0, r_c, -0.025], [0.0, -r_c, -0.01]])
    cyl_nrm = -cyl_pts * np.array([1.0, 1.0, 0.0])
    half = 0.025
    cube_pts = np.array(
        [[-half, 0.0, 0.0], [half, 0.018, 0.012], [half, 0.006, -0.012], [half, -0.008, 0.010], [half, -0.018, -0.006]]
    )
    cube_nrm = np.array([[1.0, 0, 0], [-1.0, 0, 0], [-1.0, 0, 0], [-1.0, 0, 0], [-1.0, 0, 0]])
    return {
        "sphere_tripod": ("sphere", _sphere(_ring(0.0), r_s)),
        "sphere_ring_above": ("sphere", _sphere(_ring(30.0), r_s)),
        "sphere_ring_low": ("sphere", _sphere(_ring(15.0), r_s)),
        "cylinder_opposed": ("cylinder", ContactSet(cyl_pts, cyl_nrm)),
        "box_pinch": ("box", ContactSet([[h_box, 0, 0], [-h_box, 0, 0]], [[-1.0, 0, 0], [1.0, 0, 0]])),
        "cube_five": ("cube", ContactSet(cube_pts, cube_nrm)),
    }


def example_names() -> tuple[str, ...]:
    """Names of the built-in example grasps."""
    return tuple(_examples())


def example(name: str) -> Grasp:
    """One built-in example grasp as a :class:`Grasp` record."""
    table = _examples()
    if name not in table:
        raise ValueError(f"unknown example {name!r}; available: {', '.join(table)}")
    obj, contacts = table[name]
    return Grasp(contacts, object=obj, provenance={"source": "firmopt.examples", "name": name}, id=f"example/{name}")


def example_grasps() -> list[Grasp]:
    """All built-in example grasps (see the module docstring)."""
    return [example(n) for n in _examples()]
