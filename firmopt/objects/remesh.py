"""Watertight remeshing of open scans (YCB's Google scans of the mustard bottle and the soup can).

:func:`watertight_remesh` runs MeshFix (Attene's mesh repair, through ``pymeshfix``): it removes
small disconnected pieces, non-manifold and self-intersecting triangles, and fills the holes, keeping
the scan's own vertices everywhere else. The result is checked here (closed, consistently wound,
positive volume, bounding box within ``bounds_tol`` of the scan's) rather than trusted.
"""

from __future__ import annotations

import numpy as np
import trimesh

from ..validation import check_positive

__all__ = ["watertight_remesh", "RemeshError"]


class RemeshError(ValueError):
    """A scan that MeshFix could not turn into a closed surface close to the scan."""


def watertight_remesh(mesh: trimesh.Trimesh, bounds_tol: float | None = None) -> trimesh.Trimesh:
    """A closed, consistently wound remesh of a (possibly open) scan.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        The scan, in its own units and frame.
    bounds_tol : float, optional
        Largest change of any bounding-box coordinate allowed (default 1% of the largest extent):
        a repair that drops a large part of the scan is an error, not a remesh.

    Returns
    -------
    trimesh.Trimesh
        Watertight, positive volume, in the scan's frame.

    Raises
    ------
    RemeshError
        MeshFix's result is not closed or moved the bounds by more than ``bounds_tol``.
    """
    import pymeshfix

    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise ValueError(f"mesh must be a trimesh.Trimesh with faces, got {type(mesh).__name__}")
    tol = 0.01 * float(mesh.extents.max()) if bounds_tol is None else check_positive(bounds_tol, "bounds_tol")
    vertices, faces = pymeshfix.clean_from_arrays(np.ascontiguousarray(mesh.vertices, dtype=np.float64),
                                                  np.ascontiguousarray(mesh.faces, dtype=np.int32))
    out = trimesh.Trimesh(vertices, faces, process=True)
    if len(out.faces) and out.volume < 0:
        out.invert()
    if not (len(out.faces) and out.is_watertight and out.is_winding_consistent and out.volume > 0):
        raise RemeshError("MeshFix did not produce a closed surface from the scan; load it with repair='hull' instead")
    moved = float(np.abs(out.bounds - mesh.bounds).max())
    if moved > tol:
        raise RemeshError(f"the watertight remesh moved the scan's bounds by {moved:.3g} (> bounds_tol {tol:.3g}): "
                          "the repair dropped part of the scan")
    return out
