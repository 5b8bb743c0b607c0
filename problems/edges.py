"""Contacts off edges and rims, as smooth NLP rows for the primitives that have them.

A fingertip sphere of radius ``r`` centred at ``c`` touching a box (half extents ``h``, object
axes) with unit normal ``n`` keeps its contact at least ``margin`` from every edge when, for each
axis ``j``,

    |c_j| <= h_j + r n_j^2 - margin (1 - n_j^2)

On a face (``n = +-e_k``) this is ``|c_j| <= h_j - margin`` for the two other axes (the centre sits
over the contact) and ``|c_k| <= h_k + r`` (it holds with contact); where the sphere rolls round an
edge (``n`` between two face normals, ``c`` = the edge point + ``r n``) no row of the two axes can
hold, so no edge contact is feasible. The cylinder (radius ``R``, height ``H``, axis z) has the same
two rows for its rims: ``|c_z| <= H/2 + r n_z^2 - margin (1 - n_z^2)`` and
``rho(c) <= R + r (1 - n_z^2) - margin n_z^2``. The rows read the sphere centre, not the contact
point: the projection onto a box is only Lipschitz at the edges (a row on it has no gradient where
the centre is past an edge, and Ipopt stopped there as locally infeasible), the centre and the
SDF's gradient are C1. Squared and divided by the size, each row is about a distance in metres
near its bound; the independent check's condition (``problems.checks.check_grasp``'s
``edge_margin``: the point ``margin`` under the contact is ``margin`` deep) is the same set on
faces. Spheres and capsules have no edges (no rows); a mesh has no such closed form (None: the check
alone filters, then the attempt resamples).
"""

from __future__ import annotations

import casadi as ca

__all__ = ["edge_rows"]


def edge_rows(obj, centres: ca.SX, normals: ca.SX, radii, margin: float) -> ca.SX | None:
    """Rows ``>= 0`` keeping every contact ``margin`` (m) off the object's edges and rims.

    Parameters
    ----------
    obj : firmopt.objects.Object
    centres, normals : casadi.SX
        Fingertip sphere centres and the unit normals of their contacts (3 x n_tips, object frame;
        either sign of the normal).
    radii : sequence of float
        The spheres' radii (m).
    margin : float
        Smaller than every half extent (box) or than the radius and the half height (cylinder).

    Returns
    -------
    casadi.SX or None
        The rows (empty for a sphere or a capsule), None for an object without a closed form.

    Raises
    ------
    ValueError
        When ``margin`` leaves no face: it must be smaller than the half extents.
    """
    import firmopt.objects as objects

    if isinstance(obj, (objects.Sphere, objects.Capsule)):
        return ca.SX(0, 1)
    rows = []
    if isinstance(obj, objects.Box):
        half = [float(h) for h in obj.half_extents]
        _check_margin(margin, min(half), obj)
        for i, r in enumerate(radii):
            for j, h in enumerate(half):
                n2 = normals[j, i] ** 2
                a = h + r * n2 - margin * (1.0 - n2)
                rows.append((a * a - centres[j, i] ** 2) / (2.0 * h))
        return ca.vertcat(*rows)
    if isinstance(obj, objects.Cylinder):
        half, radius = 0.5 * float(obj.height), float(obj.radius)
        _check_margin(margin, min(half, radius), obj)
        for i, r in enumerate(radii):
            nz2 = normals[2, i] ** 2
            a = half + r * nz2 - margin * (1.0 - nz2)
            b = radius + r * (1.0 - nz2) - margin * nz2
            rows.append((a * a - centres[2, i] ** 2) / (2.0 * half))
            rows.append((b * b - centres[0, i] ** 2 - centres[1, i] ** 2) / (2.0 * radius))
        return ca.vertcat(*rows)
    return None


def _check_margin(margin: float, room: float, obj) -> None:
    if not margin < room:
        raise ValueError(f"edge_margin must be smaller than {1000 * room:.1f} mm for object {obj.id!r} (its "
                         f"smallest half extent), got {1000 * margin:.1f} mm")
