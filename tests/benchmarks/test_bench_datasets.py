"""DexGraspNet sample: import of all 1,141 grasps and scoring of the imported pool under both priors.

Medians: ``python -m pytest tests/benchmarks/test_bench_datasets.py --benchmark-enable``. The whole
-sample scoring runs once (it takes about a minute); ``extra_info`` keeps the certified fractions so
the benchmark report shows them next to the time. With ``--benchmark-disable`` (the normal suite)
every benchmark runs once as a smoke test.
"""

from __future__ import annotations


from conftest import SHARED_ASSETS
import pytest

from firmopt.datasets import load_dexgraspnet, score_pool

SAMPLE = SHARED_ASSETS / "dexgraspnet_sample"
pytestmark = pytest.mark.usefixtures("shared_assets")


@pytest.fixture(scope="module")
def pool():
    return load_dexgraspnet(SAMPLE)


def test_import_whole_sample(benchmark):
    result = benchmark.pedantic(load_dexgraspnet, args=(SAMPLE,), rounds=3, iterations=1)
    assert result.report.records == 1141
    assert result.report.imported + len(result.report.skips) == 1141
    benchmark.extra_info.update(imported=len(result), skipped=result.report.skipped_by_reason(),
                                flagged=dict(result.report.flags))


def test_score_per_grasp(benchmark):
    """Scoring cost of 20 grasps (eps at mu_nom and at both priors' v_beta)."""
    grasps = load_dexgraspnet(SAMPLE, objects=["sem-Bottle-437678d4bc6be981c8724d5673a063a6"], max_per_object=20)
    result = benchmark.pedantic(score_pool, args=(grasps,), rounds=3, iterations=1)
    assert len(result.records) == 20
    benchmark.extra_info["grasps_per_call"] = 20


@pytest.mark.slow
def test_score_whole_sample(benchmark, pool):
    result = benchmark.pedantic(score_pool, args=(pool,), rounds=1, iterations=1)
    overall = result.overall()
    assert overall["n"] == len(pool)
    assert 0.0 <= overall["certified_adverse"] <= overall["certified_nominal"] <= 1.0
    benchmark.extra_info.update({k: overall[k] for k in ("n", "fc_nominal", "certified_nominal", "certified_adverse")})
