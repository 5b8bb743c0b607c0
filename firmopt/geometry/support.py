"""Support functions of rounded boxes: the geometry of synthesis' smooth collision rows.

Every primitive is written as a *rounded box*: half extents ``h`` and a rounding radius ``r`` (a
box ``(h, 0)``, a sphere ``(0, r)``, a capsule ``((0, 0, L/2), r)``, a cylinder its circumscribed
box; see ``Primitive.rounded_box`` in :mod:`firmopt.geometry.shapes`). Its support half-width
along a unit axis ``a``, for a rotation ``R``, is

    s(a) = sum_k h_k |a . R e_k| + r,

so the shape occupies ``[a . p - s(a), a . p + s(a)]`` along ``a`` (``p`` its origin). Gaps
between such intervals are *separating-axis* bounds: along any axis they never exceed the true
distance of two convex shapes, and equal it along the witness direction. In the SX rows ``|u|``
is smoothed as ``sqrt(u^2 + eps^2)`` (never below ``|u|``, so a smoothed gap stays a lower bound).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from firmopt.validation import check_int

__all__ = ["SUPPORT_EPS", "support_points", "support_width", "support_width_numeric"]

#: Smoothing of ``|u|`` in the support half-widths, ``sqrt(u^2 + eps^2)``: the value that took the
#: fewest Ipopt iterations in synthesis' first solve with the same acceptance (compare others with
#: ``python -m firmopt.studies.bench_synthesis``).
SUPPORT_EPS = 0.05


def support_width(R, axis, h, r):
    """SX support half-width ``sum_k h_k |axis . R e_k| + r`` of a rounded box with rotation ``R``,
    ``|.|`` smoothed by :data:`SUPPORT_EPS` (never below the exact width). ``h`` and ``r`` may be
    numbers or SX."""
    u = ca.mtimes(R.T, axis)
    return ca.dot(ca.DM(h) if isinstance(h, np.ndarray) else h, ca.sqrt(u * u + SUPPORT_EPS**2)) + r


def support_width_numeric(R: np.ndarray, axis: np.ndarray, h: np.ndarray, r: float, smooth: bool = True) -> float:
    """:func:`support_width` in numpy (``smooth=False``: the exact width)."""
    u = np.asarray(R).T @ np.asarray(axis)
    return float(np.asarray(h) @ (np.sqrt(u * u + SUPPORT_EPS**2) if smooth else np.abs(u)) + r)


def support_points(vertices: np.ndarray, n_directions: int = 256) -> np.ndarray:
    """The vertices extreme along ``n_directions`` Fibonacci-sphere directions (unique rows).

    A small point set whose support function matches the vertices' to within the angular spacing
    (for a sphere of radius r about ``r (1 - cos(theta / 2))``, theta the spacing of the directions).
    """
    vertices = np.asarray(vertices, dtype=float)
    if vertices.ndim != 2 or vertices.shape[1] != 3 or not len(vertices):
        raise ValueError(f"vertices must be a non-empty (n, 3) array, got shape {vertices.shape}")
    n_directions = check_int(n_directions, "n_directions", low=1)
    k = np.arange(n_directions) + 0.5
    z = 1.0 - 2.0 * k / n_directions
    phi = np.pi * (1.0 + 5.0**0.5) * k
    rho = np.sqrt(1.0 - z * z)
    directions = np.column_stack([rho * np.cos(phi), rho * np.sin(phi), z])
    return vertices[np.unique(np.argmax(vertices @ directions.T, axis=0))]
