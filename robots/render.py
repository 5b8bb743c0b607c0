"""Pictures of a hand: MuJoCo offscreen rendering, or a matplotlib drawing of its primitives."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .kinematics import forward_kinematics

if TYPE_CHECKING:  # pragma: no cover
    from .model import Hand

BACKENDS = ("auto", "mujoco", "matplotlib")
RENDER_TIMEOUT = 120  # s, for the MuJoCo child process


@dataclass(frozen=True)
class RenderResult:
    """Where the picture went and how it was made (``note`` explains a fallback)."""

    path: Path
    backend: str
    note: str = ""


def _view(hand: "Hand", q_act, palm_pose):
    P = forward_kinematics(hand, hand.data(), q_act, palm_pose)
    points = np.vstack([P.shape_positions, P.tips])
    centre = 0.5 * (points.min(0) + points.max(0))
    extent = float(np.linalg.norm(points.max(0) - points.min(0)))
    return P, centre, max(extent, 0.05)


def _mujoco(hand, q_act, palm_pose, path, width, height, visual=True) -> str:
    """Render with MuJoCo in a child process; returns "" on success, else why it failed.

    The child (``python -m firmopt.robots.render scene.xml view.json``) starts with ``MUJOCO_GL=egl``
    unless set: the GL backend is fixed when mujoco is imported, and a failed GL context creation
    can abort the process, so neither may depend on or endanger the caller's interpreter.
    """
    try:
        import mujoco
    except (ImportError, RuntimeError) as exc:  # e.g. an invalid MUJOCO_GL in this process
        return f"cannot import mujoco: {exc}"
    from .mjcf import mj_names, to_mjspec  # imports mujoco: only once that is known to work
    from .visuals import add_visual_geoms

    spec = to_mjspec(hand, base="fixed", palm_pose=palm_pose)
    if visual:
        add_visual_geoms(spec, hand, q_act, palm_pose)
    for pos, direction in (([0, 0, 1.5], [0, 0, -1]), ([1, -1, 1], [-1, 1, -1])):
        spec.worldbody.add_light(pos=pos, dir=direction, type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    spec.visual.global_.offwidth = max(width, 640)
    spec.visual.global_.offheight = max(height, 480)
    model = spec.compile()
    qpos = np.array(model.qpos0)
    for name, value in zip(mj_names(hand, base="fixed").joints, hand.q_full(q_act)):
        qpos[model.jnt_qposadr[model.joint(name).id]] = value
    _, centre, extent = _view(hand, q_act, palm_pose)
    view = {"qpos": qpos.tolist(), "lookat": centre.tolist(), "distance": 1.6 * extent, "azimuth": 135.0,
            "elevation": -25.0, "width": width, "height": height, "out": str(Path(path).resolve())}
    with tempfile.TemporaryDirectory() as tmp:
        scene, params = Path(tmp) / "scene.xml", Path(tmp) / "view.json"
        scene.write_text(spec.to_xml())
        params.write_text(json.dumps(view))
        env = dict(os.environ)
        env.setdefault("MUJOCO_GL", "egl")
        try:
            proc = subprocess.run([sys.executable, "-m", __name__, str(scene), str(params)], env=env,
                                  capture_output=True, text=True, timeout=RENDER_TIMEOUT)
        except subprocess.TimeoutExpired:
            return f"the renderer did not finish within {RENDER_TIMEOUT} s"
    if proc.returncode != 0:
        lines = [line for line in proc.stderr.strip().splitlines() if line.strip()]
        return lines[-1] if lines else f"the renderer exited with code {proc.returncode}"
    return ""


def _render_scene(scene: str, params: str) -> None:
    """Child-process entry point of :func:`_mujoco`."""
    import mujoco
    import matplotlib.image

    view = json.loads(Path(params).read_text())
    model = mujoco.MjModel.from_xml_path(scene)
    data = mujoco.MjData(model)
    data.qpos[:] = view["qpos"]
    mujoco.mj_forward(model, data)
    camera = mujoco.MjvCamera()
    camera.lookat[:] = view["lookat"]
    camera.distance, camera.azimuth, camera.elevation = view["distance"], view["azimuth"], view["elevation"]
    with mujoco.Renderer(model, view["height"], view["width"]) as renderer:
        renderer.update_scene(data, camera)
        matplotlib.image.imsave(view["out"], renderer.render())


def _matplotlib(hand, q_act, palm_pose, path, width, height):
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    P, centre, extent = _view(hand, q_act, palm_pose)
    fig = plt.figure(figsize=(width / 100, height / 100), dpi=100)
    ax = fig.add_subplot(projection="3d")
    for k, shape in enumerate(hand.collision_shapes):
        mesh = shape.shape.to_trimesh("coarse")
        vertices = mesh.vertices @ P.shape_rotations[k].T + P.shape_positions[k]
        color = (0.85, 0.55, 0.2) if shape.is_fingertip else (0.35, 0.4, 0.5)
        ax.add_collection3d(Poly3DCollection(vertices[mesh.faces], facecolors=color, shade=True))
    half = 0.55 * extent
    for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre):
        setter(c - half, c + half)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=25, azim=-45)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title(f"{hand.name}: collision primitives (fingertip spheres in orange)")
    fig.savefig(path)
    plt.close(fig)


def render(
    hand: "Hand",
    q_act=None,
    out: str | Path = "hand.png",
    *,
    palm_pose=None,
    width: int = 640,
    height: int = 480,
    backend: str = "auto",
    visual: bool = True,
) -> RenderResult:
    """Render the hand at ``q_act`` (default ``hand.q_open``) to a PNG file.

    Parameters
    ----------
    visual : bool
        MuJoCo pictures show the hand's visual meshes where its description has them (the Allegro's
        from example-robot-data), else its collision primitives; ``False`` always shows the primitives.
    backend : {"auto", "mujoco", "matplotlib"}
        ``"auto"`` tries MuJoCo offscreen rendering (in a child process, ``MUJOCO_GL=egl`` unless
        set) and falls back to a matplotlib drawing of the collision primitives, saying why in
        ``RenderResult.note``; ``"mujoco"`` raises RuntimeError when no GL backend works.
    """
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if width < 16 or height < 16:
        raise ValueError(f"width and height must be >= 16 pixels, got {width}x{height}")
    q = hand.q_open if q_act is None else hand.check_limits(q_act)
    path = Path(out)
    if path.suffix.lower() != ".png":
        raise ValueError(f"out must be a .png file, got {path}")
    path.parent.mkdir(parents=True, exist_ok=True)
    note = ""
    if backend in ("auto", "mujoco"):
        reason = _mujoco(hand, q, palm_pose, path, width, height, visual)
        if not reason:
            return RenderResult(path, "mujoco")
        if backend == "mujoco":
            raise RuntimeError(f"MuJoCo offscreen rendering is unavailable: {reason}")
        note = f"MuJoCo offscreen rendering unavailable ({reason}); drew the primitives with matplotlib"
    _matplotlib(hand, q, palm_pose, path, width, height)
    return RenderResult(path, "matplotlib", note)


if __name__ == "__main__":
    _render_scene(*sys.argv[1:3])
