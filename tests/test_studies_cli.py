"""``firmopt study`` end to end: outputs, resumption, loud failures (through the firmopt dispatcher)."""

from __future__ import annotations

import csv
import json
from collections import Counter

import pytest

from firmopt.cli import main
from firmopt.datasets import score_pool
from firmopt.examples import example_grasps
from firmopt.grasp import load_grasps, save_grasps


def _files(root, study):
    d = root / study
    tables = sorted(p.stem for p in (d / "tables").glob("*.md"))
    figures = sorted(p.stem for p in (d / "figures").glob("*.png"))
    for t in tables:
        assert (d / "tables" / f"{t}.csv").is_file()
    for f in figures:
        assert (d / "figures" / f"{f}.svg").stat().st_size > 0
    return tables, figures


def test_cross_dataset_on_a_given_pool(tmp_path, capsys):
    pool = save_grasps(tmp_path / "examples.jsonl", example_grasps())
    out = tmp_path / "out"
    args = ["study", "cross-dataset", "--hand", "shadow", "--no-own-pool", "--pools", f"{pool}=examples",
            "--out", str(out), "--quiet"]
    assert main(args) == 0
    tables, figures = _files(out, "cross-dataset")
    assert tables == ["crosscorpus", "crosscorpus_objects", "crosscorpus_paper"] and figures == ["crosscorpus_hist"]
    ref = score_pool(load_grasps(pool)).overall()
    with open(out / "cross-dataset" / "tables" / "crosscorpus.csv") as fh:
        (row,) = list(csv.DictReader(fh))
    assert int(row["N"]) == 6
    assert float(row["certified[nominal]"]) == pytest.approx(ref["certified_nominal"])
    assert float(row["certified[adverse]"]) == pytest.approx(ref["certified_adverse"])
    summary = (out / "cross-dataset" / "summary.md").read_text()
    for text in ("Headline numbers", "N(0.7, 0.1^2)", "v_beta = 0.12000", "firmopt 0.1.0", "8-edge", "unit_normal"):
        assert text in summary
    assert "examples" in capsys.readouterr().out
    records = out / "records" / "crosscorpus" / "examples.jsonl"
    before = records.read_text()
    assert main(args) == 0  # resumed: no grasp scored twice
    assert records.read_text() == before


def test_a_study_fails_loudly_without_grasps(tmp_path, capsys):
    empty = tmp_path / "empty.jsonl"
    empty.write_text("")
    assert main(["study", "cross-dataset", "--hand", "shadow", "--no-own-pool", "--pools", str(empty),
                 "--out", str(tmp_path / "a"), "--quiet"]) == 1
    assert "hold no usable grasps" in capsys.readouterr().err
    # a synthesis budget too small for any attempt: no pool, no table
    assert main(["study", "aggregate", "--hand", "realhand_l6", "--objects", "cube", "--n", "1", "--time-limit", "1e-9",
                 "--out", str(tmp_path / "b"), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert "produced no usable grasps" in err and "cube 0/1 seeds accepted" in err
    assert not (tmp_path / "b" / "aggregate" / "tables").exists()
    # an object wider than the hand spans is skipped and named; with nothing else, the study fails
    wide = "box(extents=[0.3,0.25,0.2],mass=0.5)"
    assert main(["study", "per-object", "--hand", "realhand_l6", "--objects", wide, "--out", str(tmp_path / "c"),
                 "--quiet"]) == 1
    assert "skipped box(extents=[0.3,0.25,0.2],mass=0.5) (200 mm across at its narrowest" in capsys.readouterr().err


def test_bad_options_are_one_line_errors(tmp_path, capsys):
    assert main(["study", "aggregate", "--hand", "robotiq", "--out", str(tmp_path)]) == 1
    assert "unknown hand 'robotiq'" in capsys.readouterr().err
    assert main(["study", "predictive", "--hand", "leap", "--mus", "0.2,0.3", "--objects", "cube", "--out",
                 str(tmp_path)]) == 1
    assert "mus must include mu_nom" in capsys.readouterr().err


def test_priors_option_parses_like_every_other_prior_option(tmp_path):
    """``--priors`` takes parametrized and JSON priors; a Python string is split the same way."""
    from firmopt.friction import ADVERSE, Normal
    from firmopt.prior_specs import parse_prior
    from firmopt.studies import config_for
    from firmopt.studies.cli import add_arguments

    import argparse

    mixture = json.dumps(ADVERSE.to_dict())
    text = f"normal:0.7,0.1,{mixture},adverse"
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    args = parser.parse_args(["aggregate", "--hand", "leap", "--priors", text])
    from firmopt.studies.cli import split_prior_specs

    assert tuple(split_prior_specs(args.priors)) == ("normal:0.7,0.1", mixture, "adverse")
    cfg = config_for("aggregate", "leap", priors=text, out=tmp_path)
    assert cfg.priors == ("normal:0.7,0.1", mixture, "adverse")
    assert [parse_prior(p) for p in cfg.priors] == [Normal(0.7, 0.1), ADVERSE, ADVERSE]
    assert cfg.reference_prior == "normal:0.7,0.1" and cfg.stress_prior == "adverse"


@pytest.mark.slow
def test_aggregate_quick_end_to_end_and_resume(tmp_path):
    """The CI run: a --quick aggregate study on RealHand L6 (2 objects x 3 seeds), then grown by a seed."""
    out = tmp_path / "out"
    base = ["study", "aggregate", "--hand", "realhand_l6", "--quick", "--objects", "cube", "cylinder", "--out", str(out),
            "--quiet"]
    assert main([*base, "--n", "2"]) == 0
    (runs,) = (out / "pools" / "realhand_l6" / "min_weight@adverse").glob("*/cube.runs.jsonl")
    assert len(runs.read_text().splitlines()) == 2
    scores = out / "records" / "scores.jsonl"
    first = scores.read_text()
    assert main([*base, "--n", "3"]) == 0  # resumes: one more seed per object, only its scores computed
    assert len(runs.read_text().splitlines()) == 3
    grown = scores.read_text()
    assert grown.startswith(first) and len(grown) > len(first)
    per_grasp = Counter(json.loads(x)["grasp_id"] for x in grown.splitlines())
    pool_ids = {g.id for o in ("cube", "cylinder") for g in load_grasps(runs.parent / f"{o}.jsonl")}
    assert set(per_grasp) == pool_ids and len(set(per_grasp.values())) == 1  # each grasp scored once, completely
    tables, figures = _files(out, "aggregate")
    assert tables == ["aggregate", "corr_vs_beta", "friction_sensitive", "grasps", "pools"]
    assert figures == ["corrdegrade", "divergence"]
    head = json.loads((out / "aggregate" / "headline.json").read_text())["headline"]
    pair = next(h for h in head if h["quantity"].startswith("Pearson r, eps_beta[adverse] vs eps_nom"))
    assert pair["paper"] == 0.32 and -1.0 <= pair["ours"] <= 1.0
    with open(out / "aggregate" / "tables" / "grasps.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == sum(1 for o in ("cube", "cylinder") for _ in open(runs.parent / f"{o}.jsonl"))
    summary = (out / "aggregate" / "summary.md").read_text()
    assert "tab:aggregate" in summary and "seeds 0..2" in summary and "Stage wall times" in summary


@pytest.mark.slow
def test_every_study_on_one_small_shared_pool(tmp_path):
    """All six studies into one folder: the pool is synthesized once and shared, trials are shared
    by the predictive and lift-certification studies."""
    out = tmp_path / "out"
    assert main(["study", "all", "--hand", "realhand_l6", "--objects", "cube", "--n", "2", "--arms", "min_weight",
                 "risk_l1@adverse", "--n-boot", "50", "--out", str(out), "--quiet"]) == 0
    expected = {
        "aggregate": (["aggregate", "corr_vs_beta", "friction_sensitive", "grasps", "pools"], ["corrdegrade", "divergence"]),
        "per-object": (["beta_sensitivity", "main_results", "main_results_paper", "pools"],
                       ["beta_sensitivity", "epsmu", "quality_comparison"]),
        "synthesis": (["differences", "grasps", "pools", "synthesis"], ["synthesis"]),
        "predictive": (["bootstrap", "hw_2x2", "lift_grasps", "pools", "predictive", "quartiles", "shake_grasps",
                        "sim_exec"], ["pick_companion", "predictive_validity"]),
        "lift-certification": (["drkcert", "drkexec", "pools"], ["drkcert"]),
        "cross-dataset": (["crosscorpus", "crosscorpus_objects", "crosscorpus_paper", "pools"], ["crosscorpus_hist"]),
    }
    for study, files in expected.items():
        assert _files(out, study) == files, study
        assert (out / study / "summary.md").is_file()
    trials = [json.loads(x) for x in (out / "records" / "trials.jsonl").read_text().splitlines()]
    keys = [(t["grasp_id"], t["protocol"], t["mu"]) for t in trials]
    assert len(keys) == len(set(keys)) == 2 * 2 * 4  # 2 grasps x (shake, lift) x 4 frictions, each run once
    with open(out / "predictive" / "tables" / "sim_exec.csv") as fh:
        total = list(csv.DictReader(fh))[-1]
    assert total["object"] == "total" and int(total["attempted"]) == 2


@pytest.mark.slow
def test_two_hands_report_each_hand_and_their_union(tmp_path):
    """With several hands every table has a row per hand and a "combined" row over their union."""
    out = tmp_path / "two"
    assert main(["study", "synthesis", "--hand", "realhand_l6,allegro", "--quick", "--objects", "cube", "--n", "2",
                 "--out", str(out), "--quiet"]) == 0

    def rows(name):
        with open(out / "synthesis" / "tables" / f"{name}.csv") as fh:
            return list(csv.DictReader(fh))

    synthesis, differences = rows("synthesis"), rows("differences")
    arms = {r["arm"] for r in synthesis}
    assert len(arms) >= 2
    for arm in arms:
        by_hand = {r["hand"]: r for r in synthesis if r["arm"] == arm}
        assert set(by_hand) == {"realhand_l6", "allegro", "combined"}
        for col in ("seeds", "accepted"):
            assert int(by_hand["combined"][col]) == int(by_hand["realhand_l6"][col]) + int(by_hand["allegro"][col])
        sens = [by_hand[h]["friction_sensitive"].split("/") for h in ("realhand_l6", "allegro")]
        assert by_hand["combined"]["friction_sensitive"] == f"{sum(int(a) for a, _ in sens)}/{sum(int(b) for _, b in sens)}"
    for arm in {r["arm"] for r in differences}:
        paired = {r["hand"]: int(r["paired_seeds"]) for r in differences if r["arm"] == arm}
        assert paired["combined"] == paired["realhand_l6"] + paired["allegro"]
    head = json.loads((out / "synthesis" / "headline.json").read_text())["headline"]
    assert any("friction-sensitive" in h["quantity"] for h in head)
