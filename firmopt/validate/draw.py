"""Drawing a compiled MuJoCo scene: offscreen MuJoCo images, or matplotlib with the same camera.

Offscreen MuJoCo rendering needs an OpenGL backend. On a machine without a display use EGL
(``MUJOCO_GL=egl``, Debian packages ``libegl1 libgl1 libegl-mesa0 libgl1-mesa-dri``); when no
backend was chosen and Linux has no display, the first MuJoCo picture selects EGL itself
(:func:`select_headless_gl`: it sets ``MUJOCO_GL=egl`` for this process and its children).
Without any GL backend the same compiled scene is drawn with matplotlib instead (every
visible geom as a shaded triangle mesh, the same camera) and the result says why.
"""

from __future__ import annotations

import functools
import importlib
import io
import os
import sys
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from ..records import atomic_write_bytes
from ..robots.render import BACKENDS

__all__ = ["View", "write_png", "select_headless_gl", "mujoco_images", "matplotlib_images", "scene_images",
           "frame_scene", "geom_triangles", "geom_rgba", "visible_geoms"]

_FIT = 1.1  # camera distance per unit of the scene's bounding-box diagonal
_NO_GL = (mujoco.FatalError, ImportError, RuntimeError, OSError, AttributeError)  # what a missing GL backend raises


@dataclass(frozen=True)
class View:
    """A camera looking at ``lookat`` from ``distance`` (m) at ``azimuth`` / ``elevation`` (degrees, MuJoCo's
    convention: elevation < 0 looks down)."""

    lookat: np.ndarray
    distance: float
    azimuth: float = 135.0
    elevation: float = -25.0



def write_png(image: np.ndarray, path: Path) -> Path:
    import matplotlib.image as mpimg

    buf = io.BytesIO()
    mpimg.imsave(buf, image, format="png")
    return atomic_write_bytes(path, buf.getvalue())


@functools.cache
def select_headless_gl() -> None:
    """EGL for MuJoCo's offscreen rendering on a headless Linux where the user chose no backend.

    MuJoCo reads ``MUJOCO_GL`` when it is imported (GLFW by default, which needs a display) and
    its renderer asks its GL-context module for the context class at each construction; so on the
    first picture this sets ``MUJOCO_GL=egl`` and reloads that module. It runs once per process,
    before any GL context exists; a missing EGL library leaves the default (the picture then falls
    back to matplotlib with a note).
    """
    headless = not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    if not sys.platform.startswith("linux") or "MUJOCO_GL" in os.environ or not headless:
        return
    os.environ["MUJOCO_GL"] = "egl"
    gl_context = getattr(sys.modules[mujoco.Renderer.__module__], "gl_context", None)
    if gl_context is not None:
        try:
            importlib.reload(gl_context)
        except ImportError:
            pass


def mujoco_images(model: mujoco.MjModel, states: list[tuple[np.ndarray, View]], width: int,
                   height: int) -> list[np.ndarray]:
    select_headless_gl()
    renderer = mujoco.Renderer(model, height, width)
    try:
        data = mujoco.MjData(model)
        camera = mujoco.MjvCamera()
        images = []
        for qpos, view in states:
            data.qpos[:] = qpos
            mujoco.mj_forward(model, data)
            camera.lookat[:] = view.lookat
            camera.distance, camera.azimuth, camera.elevation = view.distance, view.azimuth, view.elevation
            renderer.update_scene(data, camera)
            images.append(renderer.render().copy())
        return images
    finally:
        renderer.close()


def geom_triangles(model: mujoco.MjModel, g: int) -> tuple[np.ndarray, np.ndarray] | None:
    """Vertices (geom frame) and faces of geom ``g``; ``None`` for kinds not drawn (planes, height fields)."""
    import trimesh.creation as tc

    G = mujoco.mjtGeom
    kind, size = G(int(model.geom_type[g])), model.geom_size[g]
    if kind == G.mjGEOM_MESH:
        m = model.geom_dataid[g]
        v0, nv, f0, nf = model.mesh_vertadr[m], model.mesh_vertnum[m], model.mesh_faceadr[m], model.mesh_facenum[m]
        return model.mesh_vert[v0:v0 + nv], model.mesh_face[f0:f0 + nf]
    shapes = {
        G.mjGEOM_SPHERE: lambda: tc.icosphere(subdivisions=2, radius=size[0]),
        G.mjGEOM_ELLIPSOID: lambda: tc.icosphere(subdivisions=2).apply_scale(size),
        G.mjGEOM_CAPSULE: lambda: tc.capsule(height=2 * size[1], radius=size[0], count=[12, 12]),
        G.mjGEOM_CYLINDER: lambda: tc.cylinder(radius=size[0], height=2 * size[1], sections=24),
        G.mjGEOM_BOX: lambda: tc.box(extents=2 * size),
    }
    if kind not in shapes:
        return None
    mesh = shapes[kind]()
    return mesh.vertices, mesh.faces


def geom_rgba(model: mujoco.MjModel, g: int) -> np.ndarray:
    mat = model.geom_matid[g]
    return model.mat_rgba[mat] if mat >= 0 else model.geom_rgba[g]


def visible_geoms(model: mujoco.MjModel) -> list[int]:
    """Geoms MuJoCo's default scene shows: groups 0-2, not fully transparent."""
    return [g for g in range(model.ngeom) if model.geom_group[g] <= 2 and geom_rgba(model, g)[3] > 0]


def matplotlib_images(model: mujoco.MjModel, states: list[tuple[np.ndarray, View]], width: int,
                       height: int) -> list[np.ndarray]:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    data = mujoco.MjData(model)
    triangles = {g: t for g in visible_geoms(model) if (t := geom_triangles(model, g)) is not None}
    images = []
    for qpos, view in states:
        data.qpos[:] = qpos
        mujoco.mj_forward(model, data)
        fig = plt.figure(figsize=(width / 100, height / 100), dpi=100)
        ax = fig.add_axes((0, 0, 1, 1), projection="3d")
        for g, (v, f) in triangles.items():
            world = v @ data.geom_xmat[g].reshape(3, 3).T + data.geom_xpos[g]
            ax.add_collection3d(Poly3DCollection(world[f], facecolors=tuple(geom_rgba(model, g)), shade=True,
                                                 linewidths=0))
        half = 0.32 * view.distance / _FIT  # about MuJoCo's framing: the scene's box diagonal is distance / _FIT
        for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), view.lookat):
            setter(c - half, c + half)
        ax.set_box_aspect((1, 1, 1), zoom=1.25)
        ax.view_init(elev=-view.elevation, azim=view.azimuth + 180.0)  # camera position vs viewing direction
        ax.set_axis_off()
        fig.canvas.draw()
        images.append(np.asarray(fig.canvas.buffer_rgba())[..., :3].copy())
        plt.close(fig)
    return images


def scene_images(model: mujoco.MjModel, states: list[tuple[np.ndarray, View]], width: int, height: int,
            backend: str) -> tuple[list[np.ndarray], str, str]:
    """Images of the states, the backend used and why it fell back to matplotlib ('' if it did not)."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if int(width) != width or int(height) != height or width < 16 or height < 16:
        raise ValueError(f"width and height must be whole numbers of pixels >= 16, got {width}x{height}")
    width, height = int(width), int(height)
    note = ""
    if backend in ("auto", "mujoco"):
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, height)
        try:
            return mujoco_images(model, states, width, height), "mujoco", ""
        except _NO_GL as exc:
            reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            if backend == "mujoco":
                raise RuntimeError(f"MuJoCo offscreen rendering is unavailable ({reason}); try MUJOCO_GL=egl") from None
            note = f"no OpenGL backend for MuJoCo ({reason}); drew the scene with matplotlib (set MUJOCO_GL=egl)"
    return matplotlib_images(model, states, width, height), "matplotlib", note


def frame_scene(model: mujoco.MjModel, qpos: np.ndarray, azimuth: float, elevation: float) -> View:
    """A view of every visible geom: aimed at their bounding box, far enough for its diagonal to fit."""
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_forward(model, data)
    geoms = visible_geoms(model)
    r = model.geom_rbound[geoms][:, None]
    lo, hi = (data.geom_xpos[geoms] - r).min(axis=0), (data.geom_xpos[geoms] + r).max(axis=0)
    extent = max(float(np.linalg.norm(hi - lo)), 0.02)
    # the box's bounding sphere (diameter `extent`, a generous bound) fits MuJoCo's default 45-degree
    # field of view from 1.31 x extent; the scene itself fills it from about 1.1 x
    return View(0.5 * (lo + hi), _FIT * extent, float(azimuth), float(elevation))
