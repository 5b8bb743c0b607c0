"""Sweeps (order, resume, parallel = serial), the ``firmopt validate`` command and ``--render``."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import firmopt.validate as fv
from _validate_cases import BOX, HALF, pinch
from firmopt.grasp import Grasp, save_grasps
from firmopt.cli import main as firmopt_main
from firmopt.validate.render import render_trial
from firmopt.wrench import ContactSet

FAST_LIFT = fv.LiftProtocol(pull_multiples=(1.0, 3.0), pull_hold=0.3, raise_time=0.5, dwell=0.1)
FAST_SHAKE = fv.ShakeProtocol(hold=0.2, directions=("+x", "+y"))
MUS = (0.3, 0.7)


def pool() -> list[Grasp]:
    offset = ContactSet([[HALF, 0, 0.01], [-HALF, 0, 0.01]], [[-1, 0, 0], [1, 0, 0]])
    single = ContactSet([[HALF, 0, 0]], [[-1, 0, 0]])
    return [Grasp(pinch(), object="cube", id="pinch"), Grasp(offset, object="cube", id="offset"),
            Grasp(single, object="cube", id="single")]


def run_sweep(**kw):
    return fv.sweep(pool(), BOX, MUS, lift_protocol=FAST_LIFT, shake_protocol=FAST_SHAKE, progress=False, **kw)


def test_sweep_runs_every_trial_in_order_and_matches_single_trials():
    records = run_sweep()
    assert [(r.grasp_id, r.protocol, r.mu) for r in records] == [
        (g, p, m) for g in ("pinch", "offset", "single") for p in ("lift", "shake") for m in MUS
    ]
    direct = fv.lift(pool()[0], BOX, 0.3, protocol=FAST_LIFT)
    assert records[0].outcome == direct.outcome and records[0].phases == direct.phases  # deterministic
    assert all(r.outcome == "invalid" for r in records if r.grasp_id == "single")
    assert {r.outcome for r in records if r.grasp_id == "pinch" and r.protocol == "lift"} == {"held"}


def test_sweep_resumes_without_rerunning_and_survives_a_torn_line(tmp_path):
    out = tmp_path / "trials.jsonl"
    first = run_sweep(out=out)
    lines = out.read_text().splitlines()
    assert len(lines) == len(first) == 12
    again = run_sweep(out=out)
    assert out.read_text().splitlines() == lines  # nothing re-ran
    assert [r.to_dict() for r in again] == [r.to_dict() for r in first]
    # a kill while writing the last record: drop it, leave half a line
    out.write_text("\n".join(lines[:-1]) + "\n" + lines[-1][: len(lines[-1]) // 2])
    resumed = run_sweep(out=out)
    assert len(resumed) == 12 and resumed[-1].key == first[-1].key
    with pytest.raises(ValueError, match="exists"):
        run_sweep(out=out, resume=False)
    with pytest.raises(ValueError, match="other protocol or physics settings"):
        fv.sweep(pool(), BOX, MUS, out=out, lift_protocol=FAST_LIFT, shake_protocol=fv.ShakeProtocol(), progress=False)


def test_two_workers_give_the_same_records_as_one():
    serial = run_sweep(workers=1)
    parallel = run_sweep(workers=2)
    strip = lambda rs: [{k: v for k, v in r.to_dict().items() if k != "wall_time"} for r in rs]  # noqa: E731
    assert strip(parallel) == strip(serial)


def test_sweep_bad_input():
    no_object = [Grasp(pinch(), id="x")]
    with pytest.raises(ValueError, match="has no object id"):
        fv.sweep(no_object, progress=False)
    with pytest.raises(ValueError, match="not in objects"):
        fv.sweep(pool(), {"sphere": BOX}, progress=False)
    with pytest.raises(ValueError, match="protocols"):
        fv.sweep(pool(), BOX, protocols=("walk",), progress=False)
    with pytest.raises(ValueError, match="mu must be"):
        fv.sweep(pool(), BOX, mus=(0.0,), progress=False)
    with pytest.raises(ValueError, match="unique"):
        fv.sweep(pool() + pool()[:1], BOX, progress=False)


def test_objects_resolve_from_the_record_ids():
    records = fv.sweep(pool()[:1], None, (0.7,), ("lift",), lift_protocol=FAST_LIFT, progress=False)
    assert records[0].object_id == "cube" and records[0].outcome == "held"


# -- CLI ------------------------------------------------------------------------------------------------
def main(argv: list[str]) -> int:
    return firmopt_main(["validate", *argv])


def test_cli_writes_records_and_tables(tmp_path, capsys):
    pool_file = save_grasps(tmp_path / "pool.jsonl", pool()[:2])
    out = tmp_path / "res"
    assert main([str(pool_file), "--mus", "0.3,0.7", "--protocol", "lift", "--out", str(out), "--quiet"]) == 0
    rows = list(csv.DictReader((out / "summary.csv").open()))
    assert [(r["protocol"], float(r["mu"])) for r in rows] == [("lift", 0.3), ("lift", 0.7)]
    assert all(int(r["trials"]) == 2 and int(r["invalid"]) == 0 for r in rows)
    trials = [json.loads(line) for line in (out / "trials.jsonl").read_text().splitlines()]
    assert len(trials) == 4 and all(t["schema"] == "firmopt.trial/1" for t in trials)
    assert (out / "summary.md").read_text().startswith("**firmopt validate pool.jsonl: 2 grasps**")
    assert len(list(csv.DictReader((out / "trials.csv").open()))) == 4


@pytest.mark.parametrize(
    "argv, message",
    [
        (["missing.jsonl"], "grasp file not found"),
        (["{pool}", "--mus", "0,0.5"], "mu must be a finite friction coefficient > 0"),
        (["{pool}", "--mus", "-1"], "mu must be a finite friction coefficient > 0 for a trial, got -1.0"),
        (["{pool}", "--object", "teapot"], "unknown object id 'teapot'"),
    ],
)
def test_cli_errors_are_one_line(tmp_path, capsys, argv, message):
    pool_file = save_grasps(tmp_path / "pool.jsonl", pool()[:1])
    argv = [a.replace("{pool}", str(pool_file)) for a in argv]
    assert main(argv + ["--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("firmopt validate: error:") and message in err[0]


def test_cli_rejects_unknown_protocol_names(tmp_path):
    with pytest.raises(SystemExit):
        main([str(tmp_path / "p.jsonl"), "--protocol", "spin"])


# -- render -----------------------------------------------------------------------------------------------
def _png_size(path: Path) -> tuple[int, int]:
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")


def test_render_with_matplotlib_writes_a_frame_per_phase_and_a_sheet(tmp_path):
    res = render_trial(pinch(), BOX, 0.7, FAST_LIFT, tmp_path, backend="matplotlib")
    assert res.backend == "matplotlib" and res.trial.outcome == "held"
    assert len(res.frames) == 1 + len(res.trial.phases)  # the start, then the end of every phase
    assert all(_png_size(p) == (320, 240) for p in res.frames)
    assert _png_size(res.sheet)[0] > 320


def _render_in_subprocess(tmp_path: Path, mujoco_gl: str, backend: str) -> list[str]:
    """Render a short lift in a fresh interpreter (the GL backend is chosen when mujoco is imported)."""
    code = (
        "import sys; sys.path.insert(0, %r)\n"
        "from _validate_cases import BOX, pinch\n"
        "import firmopt.validate as fv\n"
        "from firmopt.validate.render import render_trial\n"
        "p = fv.LiftProtocol(pull_multiples=(), raise_time=0.3, dwell=0.0)\n"
        "r = render_trial(pinch(), BOX, 0.7, p, %r, backend=%r)\n"
        "print(r.backend); print(len(r.frames)); print(r.message)\n"
    ) % (str(Path(__file__).parent), str(tmp_path), backend)
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=dict(os.environ, MUJOCO_GL=mujoco_gl), timeout=120)
    assert res.returncode == 0, res.stderr
    return res.stdout.strip().splitlines()


def test_render_without_any_gl_backend_degrades_with_a_message(tmp_path):
    backend, n_frames, message = _render_in_subprocess(tmp_path, "disable", "auto")[:3]
    assert backend == "matplotlib" and n_frames == "2"
    assert "no OpenGL backend" in message and "MUJOCO_GL=egl" in message


def _egl_available() -> bool:
    code = "import mujoco; m = mujoco.MjModel.from_xml_string('<mujoco/>'); mujoco.Renderer(m, 8, 8)"
    env = dict(os.environ, MUJOCO_GL="egl")
    return subprocess.run([sys.executable, "-c", code], capture_output=True, env=env, timeout=60).returncode == 0


@pytest.mark.skipif(not _egl_available(), reason="no EGL: install libegl1 libgl1 libegl-mesa0 libgl1-mesa-dri")
def test_render_with_mujoco_offscreen(tmp_path):
    assert _render_in_subprocess(tmp_path, "egl", "mujoco")[:2] == ["mujoco", "2"]
    frames = sorted(tmp_path.glob("*_lift_mu0.7_[0-9].png"))
    assert [_png_size(f) for f in frames] == [(320, 240)] * 2
    import matplotlib.image as mpimg

    img = mpimg.imread(frames[0])
    assert img[..., :3].std() > 0.01  # not a blank frame
    assert np.any(img[..., 0] > img[..., 2] + 0.1)  # the orange object is in view
