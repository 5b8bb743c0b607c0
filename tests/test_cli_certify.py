"""``firmopt certify``: built-in examples, pools, resumable records, table files, bad input."""

from __future__ import annotations

import csv
import io
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import solver_cases as sc
from firmopt import Certificate, certify
from firmopt import friction as F
from firmopt.cli.certify import TABLE_COLUMNS
from firmopt.cli import main
from firmopt.examples import example, example_grasps
from firmopt.grasp import Grasp, save_grasps
from firmopt.solvers import available_solvers

FAST = ["--q-beta", "none"]


def run(capsys, *argv) -> tuple[int, str, str]:
    """``firmopt certify ARGV`` in-process: (exit status, stdout, stderr); argparse exits are caught."""
    try:
        code = main(["certify", *map(str, argv)])
    except SystemExit as exc:
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def parse_markdown(out: str) -> list[dict]:
    lines = [ln for ln in out.splitlines() if ln.startswith("| ")]
    header = [c.strip() for c in lines[0].strip("|").split("|")]
    return [dict(zip(header, (c.strip() for c in ln.strip("|").split("|")))) for ln in lines[1:]]


@pytest.fixture(scope="module")
def default_run():
    """The README's main command on the built-in examples (both presets, exact Q_beta)."""
    import contextlib

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["certify"])
    return code, out.getvalue(), err.getvalue()


def test_builtin_examples(default_run):
    code, out, err = default_run
    assert code == 0 and err == ""
    rows = parse_markdown(out)
    assert list(rows[0]) == list(TABLE_COLUMNS)
    assert len(rows) == 2 * len(example_grasps())
    by_key = {(r["grasp"], r["prior"]): r for r in rows}
    for g in example_grasps():
        for pname in ("nominal", "adverse"):
            c = certify(g, F.PRESETS[pname], q_beta_method=None)
            r = by_key[(g.id, pname)]
            assert r["certified"] == ("yes" if c.certified else "no")
            assert r["n_c"] == str(g.n_contacts) and r["object"] == g.object and r["status"] == "ok"
            for col in ("eps_nom", "eps_beta", "l_star", "mu_star", "beta_c", "v_beta"):
                assert float(r[col]) == pytest.approx(getattr(c, col), rel=1e-3, abs=1e-12), col
            assert r["q_beta"] != "nan"  # exact Q_beta for small inputs ("auto")
    assert "Certified at beta = 0.9 (eps_beta > 0, l1 wrench space):" in out
    assert "nominal    4/6 certified (66.7%), 5/6 force-closed at mu_nom, 1 friction-sensitive" in out
    assert "adverse    3/6 certified (50.0%), 5/6 force-closed at mu_nom, 2 friction-sensitive" in out


def test_console_script(tmp_path):
    """The installed entry point, as a user runs it."""
    exe = shutil.which("firmopt", path=str(Path(sys.executable).parent)) or shutil.which("firmopt")
    assert exe is not None, "the firmopt console script is not installed"
    proc = subprocess.run([exe, "certify", "--prior", "adverse", *FAST], capture_output=True, text=True, cwd=tmp_path,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    rows = parse_markdown(proc.stdout)
    assert len(rows) == len(example_grasps()) and {r["prior"] for r in rows} == {"adverse"}
    assert "adverse    3/6 certified" in proc.stdout
    bad = subprocess.run([exe, "certify", "--beta", "1.5"], capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert bad.returncode == 1 and bad.stdout == ""
    assert bad.stderr.splitlines() == ["firmopt certify: error: beta must be a finite number in (0, 1), got 1.5"]


def _pool(tmp_path: Path, n_random: int = 0) -> tuple[Path, list[Grasp]]:
    grasps = example_grasps()[:3] + [Grasp(sc.random_sphere_grasp(100 + k, n=4), hand="test", object="sphere",
                                           id=f"random/{k}") for k in range(n_random)]
    path = tmp_path / "pool.jsonl"
    save_grasps(path, grasps)
    return path, grasps


def test_jsonl_pool_and_options(tmp_path, capsys):
    path, grasps = _pool(tmp_path)
    code, out, err = run(capsys, path, "--prior", "nominal,point:0.3", "--beta", "0.8", "--mu-nom", "0.5",
                         "--n-edges", "6", *FAST)
    assert code == 0 and err == ""
    rows = parse_markdown(out)
    assert [(r["grasp"], r["prior"]) for r in rows] == [(g.id, p) for g in grasps for p in ("nominal", "point:0.3")]
    for g, r in zip(grasps, rows[1::2]):
        c = certify(g, F.PointMass(0.3), beta=0.8, mu_nom=0.5, n_edges=6, q_beta_method=None)
        assert float(r["eps_beta"]) == pytest.approx(c.eps_beta, rel=1e-3, abs=1e-12)
        assert float(r["v_beta"]) == 0.3 and float(r["eps_nom"]) == pytest.approx(c.eps_nom, rel=1e-3, abs=1e-12)
    assert "Certified at beta = 0.8" in out


def test_parametric_prior_specs(tmp_path, capsys):
    path, grasps = _pool(tmp_path)
    code, out, err = run(capsys, path, "--prior", "uniform:0.2,0.6,normal:0.7,0.1", *FAST)
    assert code == 0, err
    assert {r["prior"] for r in parse_markdown(out)} == {"uniform:0.2,0.6", "normal:0.7,0.1"}


def test_json_mixture_priors_reach_the_table(tmp_path, capsys):
    """A JSON mixture (commas and braces inside) is one prior, beside names and compact specs, and
    certifies exactly as the preset it describes."""
    path, grasps = _pool(tmp_path)
    mixture = json.dumps(F.ADVERSE.to_dict())
    code, out, err = run(capsys, path, "--prior", f"adverse,{mixture},point:0.3", *FAST)
    assert code == 0, err
    rows = parse_markdown(out)
    assert [r["prior"] for r in rows[:3]] == ["adverse", mixture, "point:0.3"]
    for a, b in zip(rows[0::3], rows[1::3]):
        assert a["eps_beta"] == b["eps_beta"] and a["v_beta"] == b["v_beta"] == "0.12"
    code, out2, err = run(capsys, path, "--prior", f'[{mixture}, "point:0.3"]', *FAST)
    assert code == 0, err
    assert [r["eps_beta"] for r in parse_markdown(out2)] == [r["eps_beta"] for r in rows if r["prior"] != "adverse"]


def test_progress_bar_on_long_inputs(tmp_path, capsys):
    path, grasps = _pool(tmp_path, n_random=17)  # 20 grasps: the bar shows from 20 certificates on
    code, out, err = run(capsys, path, "--prior", "adverse", *FAST)
    assert code == 0 and len(parse_markdown(out)) == 20
    assert "certify" in err and "20/20" in err


def test_out_writes_markdown_and_csv(tmp_path, capsys):
    path, grasps = _pool(tmp_path)
    stem = tmp_path / "tables" / "certs"
    code, out, err = run(capsys, path, "--prior", "adverse", "--out", stem, *FAST)
    assert code == 0
    md, csv_path = stem.with_suffix(".md"), stem.with_suffix(".csv")
    assert err.strip() == f"wrote {md} and {csv_path}"
    assert md.read_text().startswith("**firmopt certificates (beta = 0.9, l1 wrench space)**")
    rows = list(csv.DictReader(io.StringIO(csv_path.read_text())))
    assert list(rows[0]) == list(TABLE_COLUMNS) and len(rows) == len(grasps)
    for r, g in zip(rows, grasps):  # the CSV keeps full precision
        c = certify(g, F.ADVERSE, q_beta_method=None)
        assert float(r["eps_beta"]) == pytest.approx(c.eps_beta, abs=1e-12)
        assert float(r["mu_star"]) == pytest.approx(c.mu_star, abs=1e-9) or r["mu_star"] == "inf" == str(c.mu_star)
        assert r["certified"] == str(c.certified)


def test_records_resume(tmp_path, capsys):
    path, grasps = _pool(tmp_path)
    records = tmp_path / "certs.jsonl"
    code, first, _ = run(capsys, path, "--records", records, *FAST)
    assert code == 0
    lines = records.read_text().splitlines()
    assert len(lines) == 2 * len(grasps)
    recs = [json.loads(ln) for ln in lines]
    expected = {(g.id, p) for g in grasps for p in ("nominal", "adverse")}
    assert {(r["grasp_id"], r["prior_name"]) for r in recs} == expected
    assert Certificate.from_dict(recs[0]).grasp_id == grasps[0].id
    # second run: nothing new is computed, the table is the same
    code, second, _ = run(capsys, path, "--records", records, *FAST)
    assert code == 0 and second == first
    assert records.read_text().splitlines() == lines
    # an interrupted run that lost the last records: only the missing ones are computed
    records.write_text("\n".join(lines[:2]) + "\n")
    code, third, _ = run(capsys, path, "--records", records, *FAST)
    assert code == 0 and third == first
    done = [json.loads(ln) for ln in records.read_text().splitlines()]
    assert len(done) == len(lines)
    assert sorted((r["grasp_id"], r["prior_name"]) for r in done) == sorted(
        (r["grasp_id"], r["prior_name"]) for r in recs)


def test_records_resume_after_a_torn_line(tmp_path, capsys):
    path, grasps = _pool(tmp_path)
    records = tmp_path / "certs.jsonl"
    code, first, _ = run(capsys, path, "--records", records, *FAST)
    lines = records.read_text().splitlines()
    records.write_text("\n".join(lines[:2]) + "\n" + lines[2][:25])  # killed while writing record 3
    code, second, _ = run(capsys, path, "--records", records, *FAST)
    assert code == 0 and second == first
    code, third, err = run(capsys, path, "--records", records, *FAST)  # and once more: nothing new
    assert code == 0 and third == first, err
    assert len([ln for ln in records.read_text().splitlines() if ln.strip()]) == len(lines)


def test_records_are_not_reused_across_options(tmp_path, capsys):
    path, grasps = _pool(tmp_path)
    records = tmp_path / "certs.jsonl"
    run(capsys, path, "--prior", "adverse", "--records", records, *FAST)
    code, out, _ = run(capsys, path, "--prior", "adverse", "--beta", "0.5", "--records", records, *FAST)
    assert code == 0
    assert {r["v_beta"] for r in parse_markdown(out)} == {"0.2"}  # v_0.5 of the adverse prior


def test_workers(tmp_path, capsys):
    path, grasps = _pool(tmp_path, n_random=3)
    code1, one, _ = run(capsys, path, "--prior", "adverse", *FAST)
    code2, two, _ = run(capsys, path, "--prior", "adverse", "--workers", "2", *FAST)
    assert code1 == code2 == 0 and one == two


@pytest.mark.parametrize("solver", available_solvers)
def test_back_end_option(tmp_path, capsys, solver):
    path, grasps = _pool(tmp_path)
    code, out, err = run(capsys, path, "--prior", "adverse", "--qp-solver", solver, *FAST)
    assert code == 0 and err == ""
    assert [r["certified"] for r in parse_markdown(out)] == ["yes", "no", "no"]


# -- bad input ---------------------------------------------------------------------------------

BAD_RECORD = {"schema": "firmopt.grasp/1", "contacts": {"points": [[0, 0, "nan"]], "normals": [[0, 0, 1]]}}
ZERO_NORMAL = {"schema": "firmopt.grasp/1", "contacts": {"points": [[0, 0, 0]], "normals": [[0, 0, 0]]}}


@pytest.mark.parametrize("argv, message", [
    (["--beta", "0"], "beta must be a finite number in (0, 1), got 0.0"),
    (["--beta", "1"], "beta must be a finite number in (0, 1)"),
    (["--beta", "-0.1"], "beta must be a finite number in (0, 1)"),
    (["--beta", "1.5"], "beta must be a finite number in (0, 1)"),
    (["--beta", "nan"], "beta must be a finite number in (0, 1)"),
    (["--mu-nom", "-1"], "--mu-nom must be a finite number in [0, 10000]"),
    (["--mu-nom", "inf"], "--mu-nom must be a finite number in [0, 10000]"),
    (["--qp-solver", "gurobi"], "installed back ends: " + ", ".join(available_solvers)),
    (["--lp-solver", "glpk"], "'glpk' is not available"),
    (["--prior", "slippery"], "cannot parse prior 'slippery'"),
    (["--prior", "point:-0.1"], "value must be a finite number in [0, 10000]"),
    (["--prior", "point:nan"], "value must be a finite number in [0, 10000]"),
    (["--prior", "uniform:0.5"], "cannot parse prior 'uniform:0.5'"),
    (["--prior", ","], "--prior must name at least one prior"),
    (["--prior", '{"type": "normal", "mean": 0.7}'], "prior of type 'normal' is missing the field 'std'"),
    (["--prior", 'nominal,{"type": "normal"'], "invalid JSON at character"),
    (["--n-edges", "2"], "n_edges must be an integer in [3, 64]"),
    (["--n-edges", "100000"], "n_edges must be an integer in [3, 64]"),
    (["--mu-nom", "1e200"], "--mu-nom must be a finite number in [0, 10000]"),
    (["--workers", "0"], "--workers must be >= 1"),
    (["missing.jsonl"], "grasp file not found: missing.jsonl"),
])
def test_bad_options_one_line_exit_1(capsys, argv, message, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, err = run(capsys, *argv, *FAST)
    assert code == 1 and out == ""
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("firmopt certify: error: "), err
    assert message in lines[0]


@pytest.mark.parametrize("content, message", [
    (json.dumps(BAD_RECORD) + "\n", "pool.jsonl: record 1: invalid grasp record: points must be finite"),
    (json.dumps(ZERO_NORMAL) + "\n", "pool.jsonl: record 1: invalid grasp record: normals must be non-zero"),
    ('{"schema": "firmopt.grasp/9", "contacts": {}}\n', "pool.jsonl: record 1: unsupported schema version"),
    ("{oops\n", "pool.jsonl: line 2 is not valid JSON"),
    ("", "no grasp records in"),
])
def test_bad_pool_one_line_exit_1(capsys, tmp_path, content, message):
    path = tmp_path / "pool.jsonl"
    path.write_text((example("cube_five").to_json() + "\n" if content else "") + content)
    code, out, err = run(capsys, path, *FAST)
    assert code == 1 and out == ""
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("firmopt certify: error: "), err
    assert message in lines[0] and "Traceback" not in err


@pytest.mark.parametrize("argv", [["--n-edges", "abc"], ["--method", "facets"], ["--normalization", "unit"],
                                  ["--q-beta", "always"], ["--frobnicate"]])
def test_argparse_errors_exit_2(capsys, argv):
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == ""
    assert err.splitlines()[-1].startswith("firmopt certify: error: ") and "Traceback" not in err


def test_empty_prior_list_is_an_error(capsys):
    code, out, err = run(capsys, "--prior", ",", *FAST)
    assert code == 1 and err.startswith("firmopt certify: error:")


def test_top_level_dispatch(capsys):
    assert main([]) == 2
    assert "certify" in capsys.readouterr().out
    with pytest.raises(SystemExit) as exc:
        main(["frobnicate"])
    assert exc.value.code == 2 and "unknown command 'frobnicate'" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0 and capsys.readouterr().out.startswith("firmopt ")


def test_solvers_subcommand(capsys):
    assert main(["solvers"]) == 0
    out = capsys.readouterr().out
    for name in available_solvers:
        assert f"| {name}" in out
    assert "proxsuite (default)" in out


def test_nan_free_jsonl_records_with_inf(tmp_path, capsys):
    """Records stay strict JSON when a certificate holds inf (mu_star of a pinch)."""
    path = tmp_path / "pinch.jsonl"
    save_grasps(path, [example("box_pinch")])
    records = tmp_path / "certs.jsonl"
    code, _, _ = run(capsys, path, "--prior", "adverse", "--records", records, *FAST)
    assert code == 0
    rec = json.loads(records.read_text(), parse_constant=lambda c: pytest.fail(f"non-strict JSON constant {c}"))
    assert rec["mu_star"] == "inf" and rec["q_beta"] == "nan"
    assert Certificate.from_dict(rec).mu_star == math.inf and np.isnan(Certificate.from_dict(rec).q_beta)


def test_wrench_space_option_is_recorded_and_keyed(tmp_path, capsys):
    """``--wrench-space linf``: the stored certificates carry it and equal the library's; an L1 run
    on the same records file is another setting (its certificates are not reused)."""
    from firmopt import certify

    path = tmp_path / "pool.jsonl"
    save_grasps(path, [example("sphere_ring_low"), example("cylinder_opposed")])
    records = tmp_path / "certs.jsonl"
    code, out, _ = run(capsys, path, "--records", records, "--prior", "nominal", "--wrench-space", "linf", *FAST)
    assert code == 0 and "(eps_beta > 0, linf wrench space):" in out
    stored = [json.loads(line) for line in records.read_text().splitlines()]
    assert [r["convention"]["wrench_space"] for r in stored] == ["linf", "linf"]
    ref = certify(example("cylinder_opposed"), "nominal", wrench_space="linf", q_beta_method=None)
    assert stored[1]["eps_nom"] == ref.eps_nom and stored[1]["eps_beta"] == ref.eps_beta
    code, _, _ = run(capsys, path, "--records", records, "--prior", "nominal", *FAST)
    assert code == 0
    stored = [json.loads(line) for line in records.read_text().splitlines()]
    assert [r["convention"]["wrench_space"] for r in stored] == ["linf", "linf", "l1", "l1"]
    code, _, err = run(capsys, path, "--wrench-space", "l2")
    assert code == 2 and "--wrench-space" in err and "'linf'" in err
