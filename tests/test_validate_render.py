"""Pictures: grasp scenes (hand at q and palm pose, object, contact arrows) and trial frames, both backends."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest

import firmopt.validate as fv
from _validate_cases import BALL, BOX, HALF, allegro_pinch, pinch
from firmopt.grasp import Grasp
from firmopt.robots import forward_kinematics
from firmopt.robots.mjcf import mj_names
from firmopt.validate.render import grasp_scene, render_grasp, render_trial
from firmopt.wrench import ContactSet

FAST_LIFT = fv.LiftProtocol(pull_multiples=(1.0, 3.0), pull_hold=0.3, raise_time=0.5, dwell=0.1)
HERE = Path(__file__).parent


@pytest.fixture(scope="module")
def allegro():
    hand, grasp, _ = allegro_pinch()
    return hand, grasp


def _png_size(path: Path) -> tuple[int, int]:
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")


def _pixels(path: Path) -> dict[str, int]:
    """How many pixels look like the contact markers (red), the object (orange) and the hand (blue-grey)."""
    img = mpimg.imread(path)[..., :3]
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return {
        "red": int(np.sum((r > 0.5) & (g < 0.25) & (b < 0.25))),
        "orange": int(np.sum((r > 0.6) & (g > 0.35) & (g < 0.75) & (b < 0.55) & (r - b > 0.25))),
        "hand": int(np.sum((b > r + 0.06) & (b < 0.75) & (r < 0.55))),
    }


# -- the scene ------------------------------------------------------------------------------------------------
def test_grasp_scene_puts_the_hand_at_q_and_the_palm_pose_and_an_arrow_at_every_contact(allegro):
    hand, grasp = allegro
    model, qpos, note = grasp_scene(grasp, BALL, hand)
    assert note == ""
    import mujoco

    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_forward(model, data)
    # the fingertip spheres sit where Pinocchio's forward kinematics puts them (object frame)
    tips = forward_kinematics(hand, hand.data(), grasp.q, grasp.palm_pose).tips
    tip_geoms = [model.geom(n).id for n in mj_names(hand, base="fixed").fingertip_geoms]
    np.testing.assert_allclose(data.geom_xpos[tip_geoms], tips, atol=1e-9)
    # markers: a sphere on each contact and a shaft from it along the inward normal (into the ball)
    c = grasp.contacts
    for i, (p, n) in enumerate(zip(c.points, c.normals)):
        np.testing.assert_allclose(data.geom_xpos[model.geom(f"contact_{i}").id], p, atol=1e-12)
        shaft = model.geom(f"contact_{i}_normal").id
        axis = data.geom_xmat[shaft].reshape(3, 3)[:, 2]
        assert abs(axis @ n) == pytest.approx(1.0)
        np.testing.assert_allclose(data.geom_xpos[shaft], p + model.geom_size[shaft][1] * n, atol=1e-9)
    # nothing in the picture collides, and the object is a sphere of the ball's radius at the origin
    assert not np.any(model.geom_contype[[model.geom(f"contact_{i}").id for i in range(c.n)]])
    ball = model.geom("object_0").id
    assert model.geom_size[ball][0] == HALF and np.allclose(data.geom_xpos[ball], 0.0)


def test_hands_with_visual_meshes_are_drawn_with_them(allegro):
    """Allegro's description ships meshes: the picture draws them where the kinematics put the links,
    and keeps the primitives (hidden) in the model; visual=False draws the primitives."""
    import mujoco

    from firmopt.robots.visuals import HIDDEN_GROUP, visual_meshes

    hand, grasp = allegro
    model, qpos, _ = grasp_scene(grasp, BALL, hand)
    names = [model.geom(g).name for g in range(model.ngeom)]
    visual = [g for g, n in enumerate(names) if n.startswith("hand_visual_")]
    assert len(visual) == len(visual_meshes(hand, grasp.q, grasp.palm_pose)) > 10
    assert set(model.geom_group[visual]) == {0}
    tip_geoms = [model.geom(n).id for n in mj_names(hand, base="fixed").fingertip_geoms]
    assert set(model.geom_group[tip_geoms]) == {HIDDEN_GROUP}
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_forward(model, data)
    world = np.vstack([model.mesh_vert[model.mesh_vertadr[model.geom_dataid[g]]:][:model.mesh_vertnum[model.geom_dataid[g]]]
                       @ data.geom_xmat[g].reshape(3, 3).T + data.geom_xpos[g] for g in visual])
    tips = forward_kinematics(hand, hand.data(), grasp.q, grasp.palm_pose).tips
    radius = [s.shape.radius for s in hand.collision_shapes if s.is_fingertip]
    for tip, r in zip(tips, radius):  # a visual fingertip mesh around every contact sphere
        assert np.linalg.norm(world - tip, axis=1).min() < r + 2e-3
    prims, _, _ = grasp_scene(grasp, BALL, hand, visual=False)
    assert not any(prims.geom(g).name.startswith("hand_visual_") for g in range(prims.ngeom))
    assert HIDDEN_GROUP not in set(prims.geom_group)


def test_a_record_without_a_hand_draws_object_and_contacts_only(allegro):
    hand, grasp = allegro
    model, _, note = grasp_scene(pinch(), BOX)
    assert note == "" and model.njnt == 0
    assert sorted(model.geom(g).name for g in range(model.ngeom)) == [
        "contact_0", "contact_0_normal", "contact_1", "contact_1_normal", "object_0"]
    no_q = Grasp(grasp.contacts, hand="allegro", palm_pose=grasp.palm_pose)
    model, _, note = grasp_scene(no_q, BALL)
    assert model.njnt == 0 and note == "hand 'allegro' not drawn: the record has no q"


def test_mesh_objects_are_drawn_with_their_own_surface(shared_assets):
    import firmopt.objects as fo

    can = fo.ycb("005_tomato_soup_can", root=shared_assets / "ycb")
    points = can.closest_point(np.array([[0.1, 0.0, 0.0], [-0.1, 0.0, 0.0]]))
    model, _, _ = grasp_scene(ContactSet(points, -can.normal(points)), can)
    assert model.nmesh == 1 and model.mesh_facenum[0] == len(can.mesh.faces)


# -- pictures ------------------------------------------------------------------------------------------------
def test_matplotlib_picture_shows_hand_object_and_contacts(tmp_path, allegro):
    hand, grasp = allegro
    with_hand = render_grasp(grasp, BALL, tmp_path / "hand.png", width=320, height=240, backend="matplotlib", hand=hand)
    bare = render_grasp(grasp.contacts, BALL, tmp_path / "bare.png", width=320, height=240, backend="matplotlib")
    assert with_hand.backend == bare.backend == "matplotlib" and with_hand.note == bare.note == ""
    assert _png_size(with_hand.path) == _png_size(bare.path) == (320, 240)
    a, b = _pixels(with_hand.path), _pixels(bare.path)
    assert a["hand"] > 500 and b["hand"] < 50  # the hand is drawn only when the record has one
    assert a["orange"] > 200 and b["orange"] > 500
    assert b["red"] > 20  # the contact markers (with a hand they sit inside the fingertip spheres)


def test_render_grasp_bad_input(tmp_path, allegro):
    hand, grasp = allegro
    with pytest.raises(ValueError, match=r"\.png"):
        render_grasp(grasp, BALL, tmp_path / "x.jpg")
    with pytest.raises(ValueError, match="backend must be one of"):
        render_grasp(grasp.contacts, BALL, tmp_path / "x.png", backend="povray")
    with pytest.raises(ValueError, match="width and height"):
        render_grasp(grasp.contacts, BALL, tmp_path / "x.png", width=8)
    short = Grasp(grasp.contacts, hand="allegro", q=grasp.q[:4], palm_pose=grasp.palm_pose)
    with pytest.raises(ValueError, match="16 actuated joints"):
        render_grasp(short, BALL, tmp_path / "x.png", hand=hand)
    with pytest.raises(ValueError, match="Grasp or a ContactSet"):
        render_grasp([[0, 0, 0]], BALL, tmp_path / "x.png")


def test_trial_frames_with_matplotlib(tmp_path):
    res = render_trial(pinch(), BOX, 0.7, FAST_LIFT, tmp_path, backend="matplotlib")
    assert res.backend == "matplotlib" and res.trial.outcome == "held"
    assert len(res.frames) == 1 + len(res.trial.phases)  # the start, then the end of every phase
    assert all(_png_size(p) == (320, 240) for p in res.frames)
    assert _pixels(res.frames[0])["orange"] > 100  # the box is drawn, not just axes
    assert _png_size(res.sheet)[0] > 320


def _in_subprocess(tmp_path: Path, mujoco_gl: str, call: str) -> list[str]:
    """Run a render call in a fresh interpreter (the GL backend is chosen when mujoco is imported)."""
    code = (
        "import sys; sys.path.insert(0, %r)\n"
        "from _validate_cases import BALL, BOX, allegro_pinch, pinch\n"
        "import firmopt.validate as fv\n"
        "from firmopt.validate.render import render_grasp, render_trial\n"
        "p = fv.LiftProtocol(pull_multiples=(), raise_time=0.3, dwell=0.0)\n"
        "out = %r\n"
        "r = %s\n"
        "print(r.backend); print(r.note)\n"
    ) % (str(HERE), str(tmp_path), call)
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=dict(os.environ, MUJOCO_GL=mujoco_gl), timeout=120)
    assert res.returncode == 0, res.stderr
    return (res.stdout.rstrip("\n") + "\n").split("\n")[:2]


TRIAL = "render_trial(pinch(), BOX, 0.7, p, out, backend=%r)"
GRASP = "render_grasp(allegro_pinch()[1], BALL, out + '/grasp.png', width=320, height=240, backend=%r)"
BARE = "render_grasp(allegro_pinch()[1].contacts, BALL, out + '/grasp.png', width=320, height=240, backend=%r)"


@pytest.mark.parametrize("call", [TRIAL, GRASP], ids=["trial", "grasp"])
def test_without_any_gl_backend_pictures_degrade_with_a_note(tmp_path, call):
    backend, note = _in_subprocess(tmp_path, "disable", call % "auto")
    assert backend == "matplotlib"
    assert "no OpenGL backend" in note and "MUJOCO_GL=egl" in note
    assert list(tmp_path.glob("*.png"))


def test_asking_for_mujoco_without_gl_is_an_error(tmp_path):
    code = ("import firmopt.validate as fv\nfrom firmopt.validate.render import render_grasp\n"
            "import sys; sys.path.insert(0, %r)\nfrom _validate_cases import BOX, pinch\n"
            "try:\n    render_grasp(pinch(), BOX, %r, backend='mujoco')\n"
            "except RuntimeError as e:\n    print(e)\n") % (str(HERE), str(tmp_path / "x.png"))
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=dict(os.environ, MUJOCO_GL="disable"), timeout=120)
    assert "MuJoCo offscreen rendering is unavailable" in res.stdout, res.stderr


def _egl_available() -> bool:
    code = "import mujoco; m = mujoco.MjModel.from_xml_string('<mujoco/>'); mujoco.Renderer(m, 8, 8)"
    env = dict(os.environ, MUJOCO_GL="egl")
    return subprocess.run([sys.executable, "-c", code], capture_output=True, env=env, timeout=60).returncode == 0


needs_egl = pytest.mark.skipif(not _egl_available(), reason="no EGL: install libegl1 libgl1 libegl-mesa0 libgl1-mesa-dri")


@needs_egl
def test_trial_frames_with_mujoco_offscreen(tmp_path):
    assert _in_subprocess(tmp_path, "egl", TRIAL % "mujoco") == ["mujoco", ""]
    frames = sorted(tmp_path.glob("*_lift_mu0.7_[0-9].png"))
    assert [_png_size(f) for f in frames] == [(320, 240)] * 2
    img = mpimg.imread(frames[0])
    assert img[..., :3].std() > 0.01  # not a blank frame
    assert _pixels(frames[0])["orange"] > 100  # the box is in view


@needs_egl
def test_grasp_pictures_with_mujoco_offscreen(tmp_path):
    assert _in_subprocess(tmp_path, "egl", GRASP % "mujoco") == ["mujoco", ""]
    counts = _pixels(tmp_path / "grasp.png")
    assert counts["hand"] > 500 and counts["orange"] > 200, counts
    assert _in_subprocess(tmp_path, "egl", BARE % "mujoco") == ["mujoco", ""]
    counts = _pixels(tmp_path / "grasp.png")
    assert counts["hand"] < 50 and counts["orange"] > 500 and counts["red"] > 20, counts


def test_importing_validate_leaves_the_gl_backend_alone_and_the_first_picture_chooses_egl(tmp_path):
    """No import-time side effect: ``import firmopt.validate`` does not touch ``MUJOCO_GL``. On a
    headless Linux with no backend chosen, the first MuJoCo picture selects EGL itself, even when
    mujoco was imported first (its default GLFW needs a display)."""
    code = ("import os, sys; sys.path.insert(0, %r)\n"
            "import mujoco\nimport firmopt.validate\nprint(os.environ.get('MUJOCO_GL'))\n"
            "from _validate_cases import BOX, pinch\nfrom firmopt.validate.render import render_grasp\n"
            "r = render_grasp(pinch(), BOX, %r, width=64, height=64)\n"
            "print(r.backend, os.environ.get('MUJOCO_GL'))\n") % (str(HERE), str(tmp_path / "x.png"))
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY", "WAYLAND_DISPLAY")}
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert res.returncode == 0, res.stderr
    imported, drawn = res.stdout.splitlines()[:2]
    assert imported == "None"
    if sys.platform.startswith("linux"):
        assert drawn == ("mujoco egl" if _egl_available() else "matplotlib egl")


def test_cli_render_writes_the_grasp_picture_and_the_trial_sheet(tmp_path, capsys):
    from firmopt.cli import main
    from firmopt.grasp import save_grasps

    pool = save_grasps(tmp_path / "pool.jsonl", [Grasp(pinch(), object=BOX.id, id="pinch/0")])
    out = tmp_path / "res"
    assert main(["validate", str(pool), "--mus", "0.7", "--protocol", "lift", "--out", str(out), "--render"]) == 0
    lines = [line for line in capsys.readouterr().out.splitlines() if line.startswith("render: ")]
    assert len(lines) == 2 and "pinch_0_grasp.png" in lines[0] and "_sheet.png" in lines[1]
    assert _pixels(out / "render" / "pinch_0_grasp.png")["orange"] > 500
    assert len(list((out / "render").glob("pinch_0_lift_mu0.7_*.png"))) == 1 + 4 + 1  # start, 4 phases, sheet
