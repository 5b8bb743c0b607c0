"""``firmopt view`` / ``fo.view``: what the figure shows, checked against independent computations,
and the HTML file opened in a real browser (headless Chromium; skipped, saying so, where it is missing).
"""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

import firmopt as fo
from firmopt.cli import main
from firmopt.examples import example_grasps
from firmopt.grasp import Grasp, save_grasps
from firmopt.viewer import CONE_COLORS, grasp_figure
from firmopt.viewer.browser import dump_dom, find_chromium, screenshot

needs_chromium = pytest.mark.skipif(find_chromium() is None,
                                    reason="the browser test needs Chromium (Debian: apt-get install chromium)")


@pytest.fixture(scope="module")
def allegro():
    return fo.robots.load("allegro")


@pytest.fixture(scope="module")
def grasps(allegro):
    """The cylinder example grasp, once bare and once with an open Allegro hand above it."""
    bare = next(g for g in example_grasps() if g.id == "example/cylinder_opposed")
    T = np.eye(4)
    T[:3, 3] = [0.0, 0.0, 0.12]
    with_hand = Grasp(bare.contacts, hand="allegro", q=allegro.q_open, palm_pose=T, object=bare.object, id="allegro-open")
    return [with_hand, bare]


def _by_name(fig, prefix, visible_only=True):
    return [t for t in fig.data if (t.name or "").startswith(prefix) and (t.visible or not visible_only)]


def test_the_scene_shows_hand_object_contacts_cones_and_palm(grasps):
    fig = grasp_figure(grasps[0], "nominal", 0.9)
    names = [t.name for t in fig.data]
    assert "hand (visual meshes)" in names  # Allegro's description ships meshes
    assert "object" in names and "contacts" in names and "palm x" in names
    (obj,) = _by_name(fig, "object")
    assert obj.opacity < 1  # translucent, so the contacts show
    v_beta = fo.friction.NOMINAL.cvar(0.9)
    cones = {key: _by_name(fig, f"cones at {key}")[0] for key in CONE_COLORS}
    assert cones["v_beta"].name == f"cones at v_beta = {v_beta:.3g}"
    c = grasps[0].contacts
    for key, mu in (("mu_nom", 0.7), ("v_beta", v_beta)):
        V = np.column_stack([cones[key].x, cones[key].y, cones[key].z]).reshape(c.n, -1, 3)
        for i in range(c.n):  # apex at the contact, every rim point at atan(mu) from the inward normal
            np.testing.assert_allclose(V[i, 0], c.points[i], atol=1e-12)
            rim = V[i, 1:-1] - c.points[i]
            angle = np.arccos(rim @ c.normals[i] / np.linalg.norm(rim, axis=1))
            np.testing.assert_allclose(angle, math.atan(mu), atol=1e-9)
    (palm,) = _by_name(fig, "palm z")
    np.testing.assert_allclose([palm.x[0], palm.y[0], palm.z[0]], [0.0, 0.0, 0.12])


def test_the_side_panel_is_the_certificate_and_the_curve_is_eps(grasps):
    g = grasps[1]
    fig = grasp_figure(g, "adverse", 0.8)
    cert = fo.certify(g, fo.friction.ADVERSE, 0.8)
    (table,) = [t for t in fig.data if t.type == "table"]
    rows = dict(zip(*table.cells["values"]))
    assert rows["eps_beta = eps(v_beta)"] == f"{cert.eps_beta:.4g}" and rows["v_beta = CVaR_beta(mu)"] == f"{cert.v_beta:.4g}"
    assert rows["certified (eps_beta > 0)"] == ("yes" if cert.certified else "no")
    (curve,) = _by_name(fig, "eps(mu)")
    mus, eps = np.asarray(curve.x), np.asarray(curve.y)
    assert np.all(np.diff(eps) >= -1e-9)  # the wrench spaces nest: eps is non-decreasing in mu
    assert abs(fo.metrics.eps(g.contacts, mus[-1]) - eps[-1]) < 1e-9
    (density,) = _by_name(fig, "prior density")
    assert np.trapezoid(density.y, density.x) == pytest.approx(1.0, abs=0.05)  # the adverse prior's mass
    (mark,) = _by_name(fig, "v_beta = ")
    assert mark.x[0] == pytest.approx(cert.v_beta)
    assert not [t for t in fig.data if t.type == "mesh3d" and (t.name or "").startswith("hand")]  # no hand: none drawn


def test_a_pool_is_one_figure_with_a_dropdown(grasps):
    fig = fo.view(grasps)
    (menu,) = fig.layout.updatemenus
    masks = np.array([b.args[0]["visible"] for b in menu.buttons])
    assert [b.label for b in menu.buttons] == ["allegro-open", "example/cylinder_opposed"]
    assert np.all(masks.sum(axis=0) == 1)  # every trace belongs to exactly one grasp
    assert [bool(t.visible) for t in fig.data] == masks[0].tolist()
    titles = [b.args[1]["title.text"] for b in menu.buttons]  # each grasp brings its own title
    assert all(t.startswith(g.id) for t, g in zip(titles, grasps)) and len(set(titles)) == len(grasps)
    certs = [fo.certify(g, "nominal", 0.9) for g in grasps]
    assert [("not certified" not in t) for t in titles] == [c.certified for c in certs]
    assert fig.layout.title.text == titles[0]


def test_hands_without_meshes_show_their_collision_primitives():
    leap = fo.robots.load("leap")
    bare = next(g for g in example_grasps() if g.id == "example/cylinder_opposed")
    fig = grasp_figure(Grasp(bare.contacts, hand="leap", q=leap.q_open, object="cylinder"))
    assert "hand (collision primitives)" in [t.name for t in fig.data]


def test_visual_meshes_follow_the_kinematics(allegro):
    from firmopt.robots import forward_kinematics
    from firmopt.robots.visuals import visual_meshes

    q = 0.5 * (allegro.lower + allegro.upper)
    from scipy.spatial.transform import Rotation

    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec([0.3, -0.2, 0.7]).as_matrix()
    T[:3, 3] = [0.1, -0.2, 0.3]
    meshes = visual_meshes(allegro, q, T)
    assert len(meshes) > 10
    tips = forward_kinematics(allegro, allegro.data(), q, T).tips
    vertices = np.vstack([m.vertices for m in meshes])
    for tip, sphere in zip(tips, [s for s in allegro.collision_shapes if s.is_fingertip]):
        # every fingertip's contact sphere is drawn by a visual mesh around it (the URDF's tip meshes)
        assert np.linalg.norm(vertices - tip, axis=1).min() < sphere.shape.radius + 2e-3
    shifted = T.copy()
    shifted[0, 3] += 0.05  # the palm moved 5 cm along x: every visual vertex moves with it
    moved = visual_meshes(allegro, q, shifted)
    np.testing.assert_allclose(np.vstack([m.vertices for m in moved]), vertices + [0.05, 0.0, 0.0], atol=1e-12)


def test_cli_writes_one_self_contained_file(tmp_path, grasps, capsys):
    pool = save_grasps(tmp_path / "pool.jsonl", grasps)
    out = tmp_path / "grasps.html"
    assert main(["view", str(pool), "--grasp", "allegro-open", "--out", str(out)]) == 0
    assert "wrote" in capsys.readouterr().out
    html = out.read_text()
    assert not re.search(r"<script[^>]+src=", html)  # plotly.js is inline: no network needed to open it
    assert "Plotly.newPlot" in html and len(html) > 3_000_000 and "allegro-open" in html


@pytest.mark.parametrize("content,needle", [
    ("", "has no grasp records"),
    ("GOOD\nnot json\n", "line 2 is not valid JSON"),
    ('GOOD\n{"schema": "firmopt.grasp/1"}\n', "record 1: grasp record has no 'contacts' (line 2 of the file)"),
])
def test_bad_pools_say_which_line(tmp_path, grasps, capsys, content, needle):
    path = tmp_path / "pool.jsonl"
    path.write_text(content.replace("GOOD", grasps[1].to_json()))
    assert main(["view", str(path), "--out", str(tmp_path / "x.html")]) == 1
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1 and not (tmp_path / "x.html").exists()


def test_unknown_grasp_ids_are_listed(tmp_path, grasps, capsys):
    pool = save_grasps(tmp_path / "pool.jsonl", grasps)
    assert main(["view", str(pool), "--grasp", "nope", "--out", str(tmp_path / "x.html")]) == 1
    assert "no grasp with id 'nope'" in (err := capsys.readouterr().err) and "allegro-open" in err
    with pytest.raises(ValueError, match="empty"):
        grasp_figure([])
    with pytest.raises(TypeError, match="Grasp"):
        grasp_figure(["not a grasp"])


# -- in a real browser ---------------------------------------------------------------------------------------------

_PROBE = """<script>
window.__errors = [];
window.addEventListener('error', e => window.__errors.push(String(e.message)));
const _ce = console.error; console.error = (...a) => { window.__errors.push(a.join(' ')); _ce(...a); };
window.addEventListener('load', () => setTimeout(() => {
  const plot = document.querySelector('.js-plotly-plot');
  const gl = document.querySelectorAll('.gl-container canvas, canvas');
  document.body.setAttribute('data-probe', JSON.stringify({errors: window.__errors, plotted: !!(plot && plot._fullLayout),
                                                          canvases: gl.length}));
}, 3000));
</script>"""


@needs_chromium
@pytest.mark.slow
def test_the_html_opens_in_headless_chromium(tmp_path, grasps, record_property):
    from PIL import Image

    page = fo.viewer.write_html(fo.view(grasps), tmp_path / "grasps.html")
    probe = tmp_path / "probe.html"  # the same page with an error listener in front of every script
    probe.write_text(page.read_text().replace("<head>", "<head>" + _PROBE, 1))
    dom = dump_dom(probe)
    found = re.search(r'data-probe="([^"]*)"', dom)
    assert found, "the page never finished loading"
    state = json.loads(found.group(1).replace("&quot;", '"'))
    assert state["errors"] == [] and state["plotted"] and state["canvases"] >= 1, state

    shot = screenshot(page, tmp_path / "viewer.png", width=1400, height=850)
    record_property("screenshot", str(shot))
    print(f"screenshot: {shot}")
    pixels = np.asarray(Image.open(shot).convert("RGB"), dtype=int)
    scene = pixels[100:750, 50:750]  # the 3-D scene (WebGL canvas)
    background = np.median(scene.reshape(-1, 3), axis=0)
    drawn = np.abs(scene - background).sum(axis=2) > 60
    assert drawn.mean() > 0.05, f"the 3-D canvas looks blank ({drawn.mean():.3%} drawn)"
    hand = np.all(np.abs(scene - [0x7F, 0x8C, 0x9A]) < 50, axis=2) & (np.ptp(scene, axis=2) < 60)
    assert hand.mean() > 0.01  # the grey hand meshes are there
