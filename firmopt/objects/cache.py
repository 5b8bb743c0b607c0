"""On-disk cache for derived geometry (convex decompositions, SDF grids).

Location: ``$FIRMOPT_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/firmopt`` or ``~/.cache/firmopt``;
never inside the package. Entries are keyed by a hash of the input geometry and the parameters,
written atomically (a killed run leaves no torn file), and safe to delete at any time.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
from pathlib import Path

import numpy as np

from firmopt.records import atomic_write_bytes

__all__ = ["cache_dir", "geometry_key", "load_arrays", "save_arrays"]


def cache_dir() -> Path:
    """The cache root (created on first write)."""
    if os.environ.get("FIRMOPT_CACHE_DIR"):
        return Path(os.environ["FIRMOPT_CACHE_DIR"]).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base).expanduser() / "firmopt"


def geometry_key(vertices: np.ndarray, faces: np.ndarray, **params) -> str:
    """Hex digest of a mesh's vertices and faces plus JSON-serializable parameters."""
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(vertices, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(faces, dtype=np.int64).tobytes())
    h.update(json.dumps(params, sort_keys=True).encode())
    return h.hexdigest()[:32]


def load_arrays(kind: str, key: str) -> dict[str, np.ndarray] | None:
    """Arrays stored under ``kind/key.npz``, or None when absent or unreadable."""
    path = cache_dir() / kind / f"{key}.npz"
    try:
        with np.load(path, allow_pickle=False) as data:
            return {name: data[name] for name in data.files}
    except (OSError, ValueError):
        return None


def save_arrays(kind: str, key: str, **arrays: np.ndarray) -> Path:
    """Store arrays atomically under ``kind/key.npz``."""
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    return atomic_write_bytes(cache_dir() / kind / f"{key}.npz", buffer.getvalue())
