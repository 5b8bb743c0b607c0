"""Exact signed distances of the primitives as CasADi expressions (pure functions on SX, MX or DM).

Every primitive is centred at its origin with its symmetry axes on the frame axes; the axis of the
cylinder and the capsule is **z**. The distances are the exact Euclidean ones (> 0 outside).

Smoothness (what Ipopt sees)
----------------------------
- sphere: C-infinity except at the centre.
- capsule: C1 everywhere except on its axis segment; the Hessian jumps on the planes
  ``z = +-half_length`` (cylinder part / cap part).
- box, cylinder: outside the solid the exact distance to a convex set is C1 (its level sets at
  distance r > 0 are rounded, so a fingertip sphere centre at signed distance = radius moves on a
  C1 surface; the Hessian jumps where the closest feature changes from face to edge/vertex);
  inside, the gradient is discontinuous on the medial planes and on the surface edges the normal
  jumps.

No expression has a NaN derivative: norms are ``sqrt(fmax(|v|^2, TINY^2))``, whose gradient is
zero, not NaN, at ``v = 0``.
"""

from __future__ import annotations

import casadi as ca

__all__ = ["TINY", "safe_norm", "sphere_sdf", "box_sdf", "cylinder_sdf", "capsule_sdf"]

#: Floor of every norm (m): keeps derivatives finite at 0.
TINY = 1e-12


def safe_norm(v):
    """Euclidean norm floored at :data:`TINY` with a finite (zero) derivative at ``v = 0``."""
    return ca.sqrt(ca.fmax(ca.sumsqr(v), TINY**2))


def _box_sdf_from_offsets(q):
    """Exact box distance from the per-axis offsets ``q = |p| - half_extents`` (any dimension)."""
    return safe_norm(ca.fmax(q, 0)) + ca.fmin(ca.mmax(q), 0)


def sphere_sdf(p, radius: float):
    """Signed distance of a sphere of ``radius`` centred at the origin."""
    return safe_norm(p) - radius


def box_sdf(p, half_extents):
    """Signed distance of an axis-aligned box with ``half_extents`` (3,) centred at the origin."""
    return _box_sdf_from_offsets(ca.fabs(p) - ca.DM(half_extents))


def cylinder_sdf(p, radius: float, half_height: float):
    """Signed distance of a z-axis cylinder (``radius``, ``half_height``) centred at the origin."""
    q = ca.vertcat(safe_norm(p[:2]) - radius, ca.fabs(p[2]) - half_height)
    return _box_sdf_from_offsets(q)


def capsule_sdf(p, radius: float, half_length: float):
    """Signed distance of a z-axis capsule: segment ``[-half_length, half_length]`` swept by ``radius``."""
    z = ca.fmin(ca.fmax(p[2], -half_length), half_length)
    return safe_norm(p - ca.vertcat(0, 0, z)) - radius
