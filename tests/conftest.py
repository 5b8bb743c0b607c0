"""Shared pytest configuration.

Tests run single-threaded BLAS (timings and results independent of the machine's core count).

Reference assets (hand descriptions, YCB scans, the DexGraspNet sample) are read from
``../shared/assets`` (``FIRMOPT_SHARED_ASSETS`` overrides) through ONE fixture, ``shared_assets``.
Where they are absent, every test that asked for them is skipped with one reason, and the run ends
with one line saying how many were skipped, from which files, and why; nothing fails. CI sets
``FIRMOPT_REQUIRE_ASSETS=1``, which turns that skip into a failure (CI has the assets and must run
the real-data tests). Everything else runs on data the tests write themselves (the generated
DexGraspNet sample below, generated YCB folders in the official layout).
"""

from __future__ import annotations

import os
from collections import Counter
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import pytest  # noqa: E402

SHARED_ASSETS = Path(os.environ.get("FIRMOPT_SHARED_ASSETS", Path(__file__).resolve().parents[2] / "shared" / "assets"))
#: The one skip reason of every test that needs the reference assets (the end-of-run line counts it).
ASSETS_MISSING = f"reference assets not found at {SHARED_ASSETS} (set FIRMOPT_SHARED_ASSETS)"


@pytest.fixture(scope="session")
def shared_assets() -> Path:
    """The read-only reference assets (hands, YCB meshes, DexGraspNet sample): skip loudly without them."""
    if not SHARED_ASSETS.is_dir():
        if os.environ.get("FIRMOPT_REQUIRE_ASSETS", "") not in ("", "0"):
            pytest.fail(f"{ASSETS_MISSING}; FIRMOPT_REQUIRE_ASSETS is set, so this is an error")
        pytest.skip(ASSETS_MISSING)
    return SHARED_ASSETS


#: Where the folded skip line points: the fixture (0-based, as pytest's report locations are).
_SKIP_LINE = next(k for k, line in enumerate(Path(__file__).read_text().splitlines()) if line.startswith("def shared_assets"))


@pytest.fixture(scope="session")
def dexgraspnet_sample(tmp_path_factory):
    """A small DexGraspNet sample in DexGraspNet's own layout, written by the tests (``_dexgraspnet_sample``)."""
    from _dexgraspnet_sample import write_sample

    return write_sample(tmp_path_factory.mktemp("dexgraspnet_sample"))


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """Every asset skip reported at the fixture, so ``-ra`` folds them all into one line."""
    outcome = yield
    report = outcome.get_result()
    if report.skipped and ASSETS_MISSING in _skip_reason(report) and isinstance(report.longrepr, tuple):
        report.longrepr = (__file__, _SKIP_LINE, report.longrepr[2])


def _skip_reason(report) -> str:
    longrepr = report.longrepr
    return str(longrepr[2]) if isinstance(longrepr, tuple) and len(longrepr) == 3 else str(longrepr)


def pytest_terminal_summary(terminalreporter) -> None:
    """One line for every test skipped because the reference assets are absent."""
    skipped = [r for r in terminalreporter.stats.get("skipped", []) if ASSETS_MISSING in _skip_reason(r)]
    if not skipped:
        return
    files = Counter(r.nodeid.split("::")[0].rsplit("/", 1)[-1] for r in skipped)
    listing = ", ".join(f"{name} ({n})" for name, n in sorted(files.items()))
    terminalreporter.write_line(f"firmopt: {len(skipped)} tests skipped, {ASSETS_MISSING}: {listing}", yellow=True, bold=True)


@pytest.fixture(scope="module")
def local_ray():
    """A local Ray instance for one test module (skipped, saying why, without the ``[ray]`` extra)."""
    ray = pytest.importorskip("ray", reason="the Ray executor needs the optional extra: pip install 'firmopt[ray]'")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()
