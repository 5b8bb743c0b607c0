"""Pictures of a trial: PNG frames and a contact sheet (MuJoCo offscreen, or a matplotlib drawing).

Offscreen MuJoCo rendering needs an OpenGL backend. On a machine without a display use EGL
(``MUJOCO_GL=egl``, Debian packages ``libegl1 libgl1 libegl-mesa0 libgl1-mesa-dri``);
``firmopt.validate`` selects it by default when no display is set and it is imported before
``mujoco``. Without any GL backend the frames are drawn with matplotlib instead (pads, the object's
centre-of-mass path and the hand mount, in 3-D) and the result says why.

>>> result = render_trial(grasp, obj, mu=0.3, trial="lift", out="frames/")
>>> result.sheet, result.backend, result.message
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from ..records import atomic_write_bytes
from .hand_lift import HAND_PREFIX, hand_lift
from .pads import lift, shake
from .protocol import LiftProtocol, ShakeProtocol
from .records import TrialRecord

__all__ = ["render_trial", "RenderResult", "Frame"]


@dataclass(frozen=True)
class Frame:
    """The simulation state at the last check of one graded phase."""

    phase: str
    time: float
    qpos: np.ndarray = field(repr=False)
    object_pos: np.ndarray = field(repr=False)
    finger_pos: np.ndarray = field(repr=False)
    mount_pos: np.ndarray = field(repr=False)


@dataclass(frozen=True)
class RenderResult:
    """What :func:`render_trial` wrote: the frame PNGs, the contact sheet, the backend and any message."""

    trial: TrialRecord
    frames: tuple[Path, ...]
    sheet: Path
    backend: str  # "mujoco" or "matplotlib"
    message: str = ""


class _Recorder:
    """Observer keeping the first state seen and the last state of every phase."""

    def __init__(self):
        self.frames: list[Frame] = []
        self.model: mujoco.MjModel | None = None
        self._phase: str | None = None
        self._fingers: list[int] = []

    def __call__(self, phase: str, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        if self.model is None:
            self.model = model
            self._fingers = [g for g in range(model.ngeom) if model.geom(g).name.startswith(("pad_", HAND_PREFIX))]
        frame = Frame(phase, float(data.time), data.qpos.copy(), data.xpos[model.body("object").id].copy(),
                      data.geom_xpos[self._fingers].copy(), data.xpos[model.body("mount").id].copy())
        if not self.frames:
            self.frames.append(replace(frame, phase="start"))
        if phase == self._phase:
            self.frames[-1] = frame
        else:
            self.frames.append(frame)
            self._phase = phase


def _png(image: np.ndarray, path: Path) -> Path:
    import io

    import matplotlib.image as mpimg

    buf = io.BytesIO()
    mpimg.imsave(buf, image, format="png")
    return atomic_write_bytes(path, buf.getvalue())


def _mujoco_images(model: mujoco.MjModel, frames: list[Frame], width: int, height: int) -> list[np.ndarray]:
    renderer = mujoco.Renderer(model, height, width)
    try:
        data = mujoco.MjData(model)
        camera = mujoco.MjvCamera()
        camera.distance = max(0.2, 1.5 * float(model.stat.extent))
        camera.azimuth, camera.elevation = 135.0, -20.0
        images = []
        for f in frames:
            data.qpos[:] = f.qpos
            mujoco.mj_forward(model, data)
            camera.lookat[:] = f.object_pos
            renderer.update_scene(data, camera)
            images.append(renderer.render().copy())
        return images
    finally:
        renderer.close()


def _matplotlib_images(frames: list[Frame], width: int, height: int) -> list[np.ndarray]:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    path = np.array([f.object_pos for f in frames])
    images = []
    for f in frames:
        fig = plt.figure(figsize=(width / 100, height / 100), dpi=100)
        ax = fig.add_subplot(projection="3d")
        ax.plot(*path.T, color="0.6", lw=1)
        ax.scatter(*f.object_pos, color="tab:orange", s=60, label="object COM")
        if len(f.finger_pos):
            ax.scatter(*f.finger_pos.T, color="tab:blue", s=25, label="pads / hand geoms")
        ax.scatter(*f.mount_pos, color="0.3", marker="s", s=30, label="mount")
        ax.tick_params(labelsize=5)
        fig.canvas.draw()
        images.append(np.asarray(fig.canvas.buffer_rgba())[..., :3].copy())
        plt.close(fig)
    return images


def _sheet(images: list[np.ndarray], frames: list[Frame], title: str, path: Path) -> Path:
    import io

    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    cols = min(4, len(images))
    rows = -(-len(images) // cols)
    h, w = images[0].shape[:2]
    fig, axes = plt.subplots(rows, cols, figsize=(cols * w / 100, rows * h / 100 + 0.4), dpi=100, squeeze=False)
    for ax in axes.ravel():
        ax.axis("off")
    for ax, img, f in zip(axes.ravel(), images, frames):
        ax.imshow(img)
        ax.set_title(f"{f.phase}  t={f.time:.2f}s", fontsize=7)
    fig.suptitle(title, fontsize=8)
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return atomic_write_bytes(path, buf.getvalue())


def render_trial(grasp: Any, obj: Any, mu: float, trial: str | LiftProtocol | ShakeProtocol = "lift",
                 out: str | Path = ".", *, width: int = 320, height: int = 240, backend: str = "auto",
                 **trial_kwargs) -> RenderResult:
    """Run one trial and write a PNG per graded phase (its last state, plus the start) and a contact sheet.

    Parameters
    ----------
    grasp, obj, mu
        As for :func:`firmopt.validate.lift`.
    trial : "lift", "shake", "hand_lift", LiftProtocol or ShakeProtocol
        Which trial (a protocol object runs that pad protocol with its parameters).
    out : path
        Folder for ``<grasp>_<trial>_mu<mu>_<k>.png`` and ``..._sheet.png``.
    backend : {"auto", "mujoco", "matplotlib"}
        ``"auto"`` tries MuJoCo offscreen rendering and falls back to matplotlib with a message.
    **trial_kwargs
        Passed on to the trial function (``protocol=``, ``physics=``, ``grip=``, ``hand=`` ...).
    """
    if isinstance(trial, (LiftProtocol, ShakeProtocol)):
        trial_kwargs["protocol"], trial = trial, trial.name
    runs = {"lift": lift, "shake": shake, "hand_lift": hand_lift}
    if trial not in runs:
        raise ValueError(f"trial must be one of {sorted(runs)} or a pad protocol, got {trial!r}")
    if backend not in ("auto", "mujoco", "matplotlib"):
        raise ValueError(f"backend must be 'auto', 'mujoco' or 'matplotlib', got {backend!r}")
    recorder = _Recorder()
    record = runs[trial](grasp, obj, mu, observer=recorder, **trial_kwargs)
    if not recorder.frames:
        raise ValueError(f"nothing to render: the trial ended before any graded phase ({record.outcome}: {record.reason})")
    out = Path(out)
    stem = f"{record.grasp_id}_{trial}_mu{mu:g}"
    message, used = "", "matplotlib"
    images = None
    if backend in ("auto", "mujoco"):
        try:
            images = _mujoco_images(recorder.model, recorder.frames, width, height)
            used = "mujoco"
        except (mujoco.FatalError, ImportError, RuntimeError, OSError, AttributeError) as exc:  # no GL backend
            if backend == "mujoco":
                raise RuntimeError(f"MuJoCo offscreen rendering is unavailable ({exc}); try MUJOCO_GL=egl") from None
            message = f"no OpenGL backend for MuJoCo ({str(exc).splitlines()[0]}); drew the trial with matplotlib (set MUJOCO_GL=egl)"
    if images is None:
        images = _matplotlib_images(recorder.frames, width, height)
    paths = tuple(_png(img, out / f"{stem}_{k}.png") for k, img in enumerate(images))
    sheet = _sheet(images, recorder.frames, record.summary(), out / f"{stem}_sheet.png")
    return RenderResult(record, paths, sheet, used, message)
