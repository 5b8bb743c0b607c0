"""Pictures of a hand: MuJoCo offscreen rendering, or a matplotlib drawing of its primitives."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from .hand import Hand

BACKENDS = ("auto", "mujoco", "matplotlib")


@dataclass(frozen=True)
class RenderResult:
    """Where the picture went and how it was made (``note`` explains a fallback)."""

    path: Path
    backend: str
    note: str = ""


def _view(hand: "Hand", q_act, palm_pose):
    from .hand import forward_kinematics

    P = forward_kinematics(hand, hand.data(), q_act, palm_pose)
    points = np.vstack([P.shape_positions, P.tips])
    centre = 0.5 * (points.min(0) + points.max(0))
    extent = float(np.linalg.norm(points.max(0) - points.min(0)))
    return P, centre, max(extent, 0.05)


def _gl_renderer(model, width, height):
    """A MuJoCo offscreen renderer, or the reason there is none (no GL backend)."""
    try:
        import mujoco

        return mujoco.Renderer(model, height, width), ""
    except Exception as exc:  # EGL/OSMesa/GLFW missing or failing raise ImportError, RuntimeError, FatalError...
        return None, f"{type(exc).__name__}: {exc}"


def _mujoco(hand, q_act, palm_pose, path, width, height) -> str:
    """Render with MuJoCo; returns "" on success, else why no GL renderer could be created."""
    os.environ.setdefault("MUJOCO_GL", "egl")  # effective only if mujoco is not imported yet
    import mujoco

    from .mjcf import mj_names

    spec = hand.to_mjspec(base="fixed", palm_pose=palm_pose)
    for pos, direction in (([0, 0, 1.5], [0, 0, -1]), ([1, -1, 1], [-1, 1, -1])):
        spec.worldbody.add_light(pos=pos, dir=direction, type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    spec.visual.global_.offwidth = max(width, 640)
    spec.visual.global_.offheight = max(height, 480)
    model = spec.compile()
    data = mujoco.MjData(model)
    for name, value in zip(mj_names(hand, base="fixed").joints, hand.q_full(q_act)):
        data.qpos[model.jnt_qposadr[model.joint(name).id]] = value
    mujoco.mj_forward(model, data)
    renderer, reason = _gl_renderer(model, width, height)
    if renderer is None:
        return reason
    _, centre, extent = _view(hand, q_act, palm_pose)
    camera = mujoco.MjvCamera()
    camera.lookat[:], camera.distance, camera.azimuth, camera.elevation = centre, 1.6 * extent, 135.0, -25.0
    with renderer:
        renderer.update_scene(data, camera)
        image = renderer.render()
    import matplotlib.image

    matplotlib.image.imsave(path, image)
    return ""


def _primitive_mesh(shape):
    import trimesh

    if shape.kind == "box":
        return trimesh.creation.box(extents=shape.size)
    if shape.kind == "sphere":
        return trimesh.creation.icosphere(subdivisions=2, radius=shape.size[0])
    if shape.kind == "capsule":
        return trimesh.creation.capsule(height=shape.size[1], radius=shape.size[0], count=[12, 12])
    return trimesh.creation.cylinder(radius=shape.size[0], height=shape.size[1], sections=16)


def _matplotlib(hand, q_act, palm_pose, path, width, height):
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    P, centre, extent = _view(hand, q_act, palm_pose)
    fig = plt.figure(figsize=(width / 100, height / 100), dpi=100)
    ax = fig.add_subplot(projection="3d")
    for k, shape in enumerate(hand.collision_shapes):
        mesh = _primitive_mesh(shape)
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
) -> RenderResult:
    """Render the hand at ``q_act`` (default ``hand.q_open``) to a PNG file.

    Parameters
    ----------
    backend : {"auto", "mujoco", "matplotlib"}
        ``"auto"`` tries MuJoCo offscreen rendering (``MUJOCO_GL=egl`` unless set) and falls back
        to a matplotlib drawing of the collision primitives, saying why in ``RenderResult.note``;
        ``"mujoco"`` raises RuntimeError when no GL backend works.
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
        reason = _mujoco(hand, q, palm_pose, path, width, height)
        if not reason:
            return RenderResult(path, "mujoco")
        if backend == "mujoco":
            raise RuntimeError(f"MuJoCo offscreen rendering is unavailable: {reason}")
        note = f"MuJoCo offscreen rendering unavailable ({reason}); drew the primitives with matplotlib"
    _matplotlib(hand, q, palm_pose, path, width, height)
    return RenderResult(path, "matplotlib", note)
