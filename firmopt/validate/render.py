"""Pictures: a grasp (hand, object, contacts) and the frames of a trial, MuJoCo offscreen or matplotlib.

How a compiled scene becomes pixels (MuJoCo offscreen with EGL on a headless Linux, else matplotlib
with the same camera, saying why) is :mod:`firmopt.validate.draw`.

>>> picture = render_grasp(grasp, obj, "grasp.png")      # RenderResult(path, backend, note)
>>> result = render_trial(grasp, obj, mu=0.3, trial="lift", out="frames/")
>>> result.sheet, result.backend, result.note
"""

from __future__ import annotations

import io
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from ..grasp import Grasp
from ..records import atomic_write_bytes
from ..robots.mjcf import mj_names, to_mjspec
from ..robots.render import BACKENDS, RenderResult
from ..robots.visuals import add_visual_geoms
from ..wrench import ContactSet
from .draw import View, frame_scene, scene_images, write_png
from .hand_lift import hand_lift
from .hand_shake import hand_shake
from .pads import contacts_of, lift, shake
from .protocol import LiftProtocol, ShakeProtocol
from .records import TrialRecord
from .scene import OBJECT_RGBA, add_mesh_geom, add_shape_geom, sim_object

__all__ = ["render_grasp", "grasp_scene", "render_trial", "RenderResult", "TrialRender", "Frame", "View"]

CONTACT_RGBA = (0.85, 0.1, 0.1, 1.0)


@dataclass(frozen=True)
class Frame:
    """The simulation state at the last check of one graded phase."""

    phase: str
    time: float
    qpos: np.ndarray = field(repr=False)
    object_pos: np.ndarray = field(repr=False)


@dataclass(frozen=True)
class TrialRender:
    """What :func:`render_trial` wrote: the frame PNGs, the contact sheet, the backend and why it fell back."""

    trial: TrialRecord
    frames: tuple[Path, ...]
    sheet: Path
    backend: str  # "mujoco" or "matplotlib"
    note: str = ""


# -- a grasp ---------------------------------------------------------------------------------------------------
def _add_picture_object(spec: mujoco.MjSpec, body: mujoco.MjsBody, obj: Any, **geom) -> None:
    """The object as drawn: a mesh object's own surface (not its convex pieces), primitives as geoms."""
    if getattr(obj, "kind", None) == "mesh" and hasattr(obj, "mesh"):
        add_mesh_geom(spec, body, "object_0", obj.mesh.vertices, obj.mesh.faces, **geom)
        return
    for k, shape in enumerate(sim_object(obj).shapes):
        add_shape_geom(spec, body, f"object_{k}", shape, **geom)


def _drawn_hand(grasp: Grasp | ContactSet, hand: Any) -> tuple[Any, str]:
    """The hand to draw (or None) and a note when the record names a hand that cannot be drawn."""
    if not isinstance(grasp, Grasp) or (hand is None and not grasp.hand):
        return None, ""
    missing = [name for name, value in (("q", grasp.q), ("palm_pose", grasp.palm_pose)) if value is None]
    if missing:
        label = getattr(hand, "name", hand) or grasp.hand
        return None, f"hand {label!r} not drawn: the record has no {' or '.join(missing)}"
    if hand is None or isinstance(hand, str):
        from .. import robots

        hand = robots.load(hand or grasp.hand)
    if grasp.q.shape != (hand.n_act,):
        raise ValueError(f"grasp.q has {grasp.q.size} values; {hand.name} has {hand.n_act} actuated joints")
    return hand, ""


def grasp_scene(grasp: Grasp | ContactSet, obj: Any, hand: Any = None,
                visual: bool = True) -> tuple[mujoco.MjModel, np.ndarray, str]:
    """A MuJoCo model of a grasp for pictures: the object, the hand at ``q`` and the palm pose, the contacts.

    World frame = the object frame. The hand (``robots.to_mjspec(hand, base="fixed", palm_pose=...)``) is
    drawn when the record has a hand, ``q`` and ``palm_pose``: with its visual meshes where its
    description has them and ``visual`` is true (:func:`firmopt.robots.visuals.add_visual_geoms`; the
    primitives stay in the model, in a hidden group), else with its collision primitives; each contact is a red sphere at
    ``p_i`` with a shaft from it along its inward normal ``n_i`` into the object (length half the
    contacts' spread about the centre, 1 to 6 cm). The object is translucent so the shafts and
    the contacts behind it show. Nothing collides (``contype = conaffinity = 0``).

    Returns
    -------
    model : mujoco.MjModel
    qpos : ndarray
        The hand's joint angles (``qpos0`` without a hand).
    note : str
        Why a hand the record names was not drawn ('' otherwise).
    """
    contacts = contacts_of(grasp)[0]
    hand, note = _drawn_hand(grasp, hand)
    spec = to_mjspec(hand, base="fixed", palm_pose=grasp.palm_pose) if hand is not None else mujoco.MjSpec()
    if hand is not None and visual:
        add_visual_geoms(spec, hand, grasp.q, grasp.palm_pose)
    spec.modelname = "firmopt_grasp"
    spec.add_texture(name="sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX, builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
                     rgb1=[0.95, 0.95, 0.97], rgb2=[0.6, 0.65, 0.75], width=64, height=64)
    world = spec.worldbody
    for pos, direction in (([0, 0, 1.5], [0, 0, -1]), ([1, -1, 1], [-1, 1, -1])):
        world.add_light(pos=pos, dir=direction, type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    body = world.add_body(name="object")
    _add_picture_object(spec, body, obj, contype=0, conaffinity=0, rgba=[*OBJECT_RGBA[:3], 0.45])
    spread = float(np.max(np.linalg.norm(contacts.points - contacts.center, axis=1)))
    length = float(np.clip(0.5 * spread, 0.01, 0.06))
    radius = max(0.1 * length, 0.0015)
    for i, (p, n) in enumerate(zip(contacts.points, contacts.normals)):
        world.add_geom(name=f"contact_{i}", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[radius, 0, 0], pos=p.tolist(),
                       contype=0, conaffinity=0, rgba=list(CONTACT_RGBA))
        world.add_geom(name=f"contact_{i}_normal", type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[0.4 * radius, 0, 0],
                       fromto=[*p, *(p + length * n)], contype=0, conaffinity=0, rgba=list(CONTACT_RGBA))
    try:
        model = spec.compile()
    except ValueError as exc:
        raise ValueError(f"MuJoCo could not compile the grasp picture's scene: {exc}") from None
    qpos = np.array(model.qpos0)
    if hand is not None:
        for joint, value in zip(mj_names(hand, base="fixed").joints, hand.q_full(grasp.q)):
            qpos[model.jnt_qposadr[model.joint(joint).id]] = value
    return model, qpos, note


def render_grasp(grasp: Grasp | ContactSet, obj: Any, path: str | Path = "grasp.png", *, width: int = 640,
                 height: int = 480, backend: str = "auto", hand: Any = None, azimuth: float = 135.0,
                 elevation: float = -25.0, visual: bool = True) -> RenderResult:
    """Write a PNG of a grasp: the hand at the grasp's ``q`` and palm pose, the object, the contacts.

    Parameters
    ----------
    grasp : Grasp or ContactSet
        A record without a hand (or without ``q`` / ``palm_pose``) draws the object and the contacts.
    obj : firmopt.objects.Object or SimObject
        Mesh objects are drawn with their own surface, primitives exactly.
    path : path
        The ``.png`` file (folders are created).
    width, height : int
        Pixels (>= 16).
    backend : {"auto", "mujoco", "matplotlib"}
        ``"auto"`` tries MuJoCo offscreen rendering and falls back to a matplotlib drawing of the same
        scene, saying why in ``note``; ``"mujoco"`` raises RuntimeError without a GL backend.
    hand : firmopt.robots.Hand or str, optional
        Default: ``firmopt.robots.load(grasp.hand)``.
    azimuth, elevation : float
        Camera angles (degrees); the camera frames the whole scene.
    visual : bool
        Draw the hand's visual meshes where its description has them (else its collision primitives).

    Returns
    -------
    RenderResult
        ``path``, ``backend`` (``"mujoco"`` or ``"matplotlib"``) and ``note`` (a fallback, or a hand
        the record names but cannot be drawn).
    """
    path = Path(path)
    if path.suffix.lower() != ".png":
        raise ValueError(f"path must be a .png file, got {path}")
    model, qpos, note = grasp_scene(grasp, obj, hand, visual)
    view = frame_scene(model, qpos, azimuth, elevation)
    images, used, why = scene_images(model, [(qpos, view)], width, height, backend)
    write_png(images[0], path)
    return RenderResult(path, used, "; ".join(s for s in (why, note) if s))


# -- a trial ---------------------------------------------------------------------------------------------------
class _Recorder:
    """Observer keeping the first state seen and the last state of every phase."""

    def __init__(self):
        self.frames: list[Frame] = []
        self.model: mujoco.MjModel | None = None
        self._phase: str | None = None

    def __call__(self, phase: str, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        if self.model is None:
            self.model = model
        frame = Frame(phase, float(data.time), data.qpos.copy(), data.xpos[model.body("object").id].copy())
        if not self.frames:
            self.frames.append(replace(frame, phase="start"))
        if phase == self._phase:
            self.frames[-1] = frame
        else:
            self.frames.append(frame)
            self._phase = phase


def _sheet(images: list[np.ndarray], frames: list[Frame], title: str, path: Path) -> Path:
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
                 **trial_kwargs) -> TrialRender:
    """Run one trial and write a PNG per graded phase (its last state, plus the start) and a contact sheet.

    Parameters
    ----------
    grasp, obj, mu
        As for :func:`firmopt.validate.lift`.
    trial : "lift", "shake", "hand_lift", "hand_shake", LiftProtocol or ShakeProtocol
        Which trial (a protocol object runs that pad protocol with its parameters).
    out : path
        Folder for ``<grasp>_<trial>_mu<mu>_<k>.png`` and ``..._sheet.png``.
    backend : {"auto", "mujoco", "matplotlib"}
        ``"auto"`` tries MuJoCo offscreen rendering and falls back to matplotlib with a note.
    **trial_kwargs
        Passed on to the trial function (``protocol=``, ``physics=``, ``grip=``, ``hand=`` ...).
    """
    if isinstance(trial, (LiftProtocol, ShakeProtocol)):
        trial_kwargs["protocol"], trial = trial, trial.name
    runs = {"lift": lift, "shake": shake, "hand_lift": hand_lift, "hand_shake": hand_shake}
    if trial not in runs:
        raise ValueError(f"trial must be one of {sorted(runs)} or a pad protocol, got {trial!r}")
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    recorder = _Recorder()
    record = runs[trial](grasp, obj, mu, observer=recorder, **trial_kwargs)
    if not recorder.frames:
        raise ValueError(f"nothing to render: the trial ended before any graded phase ({record.outcome}: {record.reason})")
    model = recorder.model
    distance = max(0.2, 1.5 * float(model.stat.extent))
    states = [(f.qpos, View(f.object_pos, distance, 135.0, -20.0)) for f in recorder.frames]
    images, used, note = scene_images(model, states, width, height, backend)
    out = Path(out)
    stem = f"{record.grasp_id}_{trial}_mu{mu:g}".replace("/", "_")
    paths = tuple(write_png(img, out / f"{stem}_{k}.png") for k, img in enumerate(images))
    sheet = _sheet(images, recorder.frames, record.summary(), out / f"{stem}_sheet.png")
    return TrialRender(record, paths, sheet, used, note)
