"""``firmopt import dexgraspnet``: the sub-command module end to end."""

from __future__ import annotations

import argparse
import json

import pytest

from firmopt.datasets import cli
from firmopt.grasp import load_grasps

BOTTLE = "gen-blocks"  # an object of the sample the tests write (conftest.dexgraspnet_sample)


def _run(argv):
    parser = argparse.ArgumentParser(prog="firmopt import")
    cli.add_arguments(parser)
    return cli.run(parser.parse_args(argv))


def test_import_writes_pool_and_report(dexgraspnet_sample, tmp_path, capsys):
    SAMPLE = dexgraspnet_sample.root
    out = tmp_path / "pool.jsonl"
    rc = _run(["dexgraspnet", str(SAMPLE), "--out", str(out), "--objects", BOTTLE, "--max-per-object", "6",
               "--off-surface", "drop", "--quiet"])
    assert rc == 0
    grasps = load_grasps(out)
    report = json.loads((tmp_path / "pool.report.json").read_text())
    assert report["records"] == 6 and report["imported"] == len(grasps)
    assert report["settings"]["off_surface"] == "drop"
    assert len(grasps) + sum(report["skipped"].values()) == 6
    assert all(g.object == f"dexgraspnet:{BOTTLE}" and not g.meta["flags"] for g in grasps)
    assert f"wrote {len(grasps)} grasps (6 records" in capsys.readouterr().out


def test_summary_is_printed(dexgraspnet_sample, tmp_path, capsys):
    SAMPLE = dexgraspnet_sample.root
    rc = _run(["dexgraspnet", str(SAMPLE), "--out", str(tmp_path / "p.npz"), "--objects", BOTTLE,
               "--max-per-object", "2", "--report", str(tmp_path / "rep.json")])
    assert rc == 0 and (tmp_path / "rep.json").is_file() and len(load_grasps(tmp_path / "p.npz")) == 2
    assert f"| dexgraspnet:{BOTTLE} | 2 | 2 |" in capsys.readouterr().out


@pytest.mark.parametrize("argv,needle", [
    (["dexgraspnet", "/nonexistent/dgn", "--out", "X"], "DexGraspNet root not found: /nonexistent/dgn"),
    (["dexgraspnet", "SAMPLE", "--out", "X", "--objects", "nope"], "objects ['nope'] have no grasp file"),
    (["dexgraspnet", "SAMPLE", "--out", "X", "--contact-tol", "-1"], "contact_tol must be"),
])
def test_errors_are_one_line(dexgraspnet_sample, tmp_path, capsys, argv, needle):
    fill = {"X": str(tmp_path / "p.jsonl"), "SAMPLE": str(dexgraspnet_sample.root)}
    argv = [fill.get(a, a) for a in argv]
    assert _run(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("firmopt import dexgraspnet: error:") and needle in err
    assert not (tmp_path / "p.jsonl").exists()


def test_dispatcher_import_then_certify(dexgraspnet_sample, tmp_path, capsys):
    """Through the ``firmopt`` dispatcher: an imported pool is certified as it is."""
    SAMPLE = dexgraspnet_sample.root
    from firmopt.cli import main

    out = tmp_path / "dgn.jsonl"
    assert main(["import", "dexgraspnet", str(SAMPLE), "--out", str(out), "--objects", BOTTLE,
                 "--max-per-object", "3", "--quiet"]) == 0
    capsys.readouterr()
    assert main(["certify", str(out), "--q-beta", "none", "--out", str(tmp_path / "table")]) == 0
    text = capsys.readouterr().out
    assert "nominal" in text and "adverse" in text and f"dexgraspnet/{BOTTLE}/2" in text
    assert (tmp_path / "table.csv").read_text().count(f"dexgraspnet/{BOTTLE}/") == 6  # 3 grasps x 2 priors
