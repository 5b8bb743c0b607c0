"""Convex decomposition of a watertight mesh for collision (Coal GJK/EPA, MuJoCo hulls).

Uses CoACD (``coacd`` on PyPI: collision-aware approximate convex decomposition, maintained,
ships wheels, deterministic with a seed). trimesh's own ``convex_decomposition`` wraps V-HACD
through the ``vhacdx`` package, which is not a dependency here, and V-HACD's voxel
approximation fills concavities CoACD is designed to keep. Results are cached on disk
(:mod:`firmopt.objects.cache`), keyed by the mesh and the parameters.
"""

from __future__ import annotations

import numpy as np
import trimesh

from .cache import geometry_key, load_arrays, save_arrays

__all__ = ["convex_decomposition"]

#: CoACD parameters: a 16-piece budget like the YCB ``collisions/`` sets, concavity 0.05.
COACD_PARAMS = {
    "threshold": 0.05,
    "max_convex_hull": 16,
    "preprocess_resolution": 30,
    "resolution": 1000,
    "mcts_iterations": 60,
    "mcts_nodes": 10,
    "max_ch_vertex": 64,
    "seed": 0,
}


def convex_decomposition(mesh: trimesh.Trimesh, **params) -> list[trimesh.Trimesh]:
    """Convex pieces (convex hulls, same frame as ``mesh``) of a watertight mesh, via CoACD.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        Watertight surface.
    **params
        Overrides of :data:`COACD_PARAMS` (see ``coacd.run_coacd``).
    """
    from importlib.metadata import version

    import coacd

    options = {**COACD_PARAMS, **params}
    key = geometry_key(mesh.vertices, mesh.faces, method="coacd", version=version("coacd"), **options)
    cached = load_arrays("convex", key)
    if cached is None:
        coacd.set_log_level("error")
        parts = coacd.run_coacd(coacd.Mesh(np.asarray(mesh.vertices), np.asarray(mesh.faces)), **options)
        arrays = {}
        for i, (v, f) in enumerate(parts):
            arrays[f"v{i}"], arrays[f"f{i}"] = np.asarray(v, dtype=float), np.asarray(f, dtype=np.int64)
        save_arrays("convex", key, **arrays)
        cached = arrays
    count = len(cached) // 2
    return [trimesh.Trimesh(cached[f"v{i}"], cached[f"f{i}"]).convex_hull for i in range(count)]
