"""The Coal signed-distance settings every distance query of the project uses."""

from __future__ import annotations

import numpy as np

__all__ = ["distance_request", "GJK_TOLERANCE", "EPA_TOLERANCE", "bounding_sphere"]

#: GJK tolerance (m): tight, because the witness points and normals feed Jacobians and linearized rows.
GJK_TOLERANCE = 1e-9
#: EPA tolerance (m of penetration depth): on random overlaps of Allegro shapes with a cylinder, EPA
#: at GJK's tolerance sometimes did not converge and returned ``-DBL_MAX``; at 1 um it always did.
EPA_TOLERANCE = 1e-6


def distance_request():
    """A ``coal.DistanceRequest`` for signed distances with :data:`GJK_TOLERANCE` and :data:`EPA_TOLERANCE`."""
    import coal

    request = coal.DistanceRequest()
    request.enable_signed_distance = True
    request.gjk_tolerance = GJK_TOLERANCE
    request.epa_tolerance = EPA_TOLERANCE
    return request


def bounding_sphere(geometry) -> tuple[np.ndarray, float]:
    """Centre (3,) and radius of the bounding sphere of a ``coal.CollisionGeometry``'s local AABB."""
    geometry.computeLocalAABB()
    return np.array(geometry.aabb_center, dtype=float), float(geometry.aabb_radius)
