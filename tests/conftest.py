"""Shared pytest configuration.

Tests run single-threaded BLAS (timings and results independent of the machine's core count);
reference assets are read from ``../shared/assets`` (``FIRMOPT_SHARED_ASSETS`` overrides).
"""

from __future__ import annotations

import os
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import pytest  # noqa: E402

SHARED_ASSETS = Path(os.environ.get("FIRMOPT_SHARED_ASSETS", Path(__file__).resolve().parents[2] / "shared" / "assets"))


@pytest.fixture(scope="session")
def shared_assets() -> Path:
    """The read-only reference assets (hands, YCB meshes, DexGraspNet sample)."""
    if not SHARED_ASSETS.is_dir():
        pytest.fail(f"reference assets not found at {SHARED_ASSETS} (set FIRMOPT_SHARED_ASSETS)")
    return SHARED_ASSETS


@pytest.fixture(scope="module")
def local_ray():
    """A local Ray instance for one test module (skipped, saying why, without the ``[ray]`` extra)."""
    ray = pytest.importorskip("ray", reason="the Ray executor needs the optional extra: pip install 'firmopt[ray]'")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()
