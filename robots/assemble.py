"""The validating assembler: a :class:`~firmopt.robots.Hand` from a Pinocchio model and its description data.

:func:`build_hand` validates everything a user can get wrong (frame names, joint names, limits,
preshapes) and derives the coupling matrix, the narrowed actuated limits, the fingertip spheres
among the collision shapes, the self-collision pairs and the rough aperture. The parsers
(:func:`firmopt.robots.from_urdf`, :func:`firmopt.robots.from_mjcf`, the ``hand.toml`` reader)
build the model and hand their parts to it.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np
import pinocchio as pin

from firmopt import geometry

from .collision import self_collision_pairs
from .frames import JOINT_KINDS, as_se3, frame_id
from .kinematics import placements_in_root
from .model import CollisionShape, Fingertip, Hand

__all__ = ["Mimic", "N_APERTURE_SAMPLES", "build_hand", "pinocchio_model", "se3_from_xyz_rpy"]


@dataclass(frozen=True)
class Mimic:
    """A coupled joint: ``q[joint] = multiplier * q[master] + offset`` (rad or m; URDF ``<mimic>``)."""

    joint: str
    master: str
    multiplier: float
    offset: float


def se3_from_xyz_rpy(xyz=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0)) -> pin.SE3:
    """URDF-convention placement: rotation ``Rz(yaw) Ry(pitch) Rx(roll)`` then translation ``xyz``."""
    rotation = pin.rpy.rpyToMatrix(*(float(a) for a in rpy))
    return pin.SE3(rotation, np.asarray(xyz, dtype=float))


def pinocchio_model(path: str | Path, parse: Callable[[str], pin.Model], fmt: str) -> pin.Model:
    """``parse(path)`` (a Pinocchio parser such as ``pin.buildModelFromUrdf``) with errors naming the
    ``fmt`` file: a ValueError when it is missing or the parser refuses it."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{fmt} file not found: {path}")
    try:
        return parse(str(path))
    except Exception as exc:  # pinocchio raises RuntimeError/ValueError with a message
        raise ValueError(f"cannot build a Pinocchio model from {path}: {exc}") from exc


N_APERTURE_SAMPLES = 256
"""Random configurations (fixed seed) used to estimate ``Hand.max_aperture``."""


def _coupling(model, mimics: Sequence[Mimic], actuated: Sequence[str] | None):
    names = list(model.names[1:])
    index = {n: k for k, n in enumerate(names)}
    by_joint = {}
    for m in mimics:
        for joint in (m.joint, m.master):
            if joint not in index:
                raise ValueError(f"mimic: joint {joint!r} is not in the model (joints: {', '.join(names)})")
        by_joint[m.joint] = m
    free = [n for n in names if n not in by_joint]
    actuated = list(free if actuated is None else actuated)
    unknown = [n for n in actuated if n not in index]
    if unknown:
        raise ValueError(f"actuated: unknown joint(s) {unknown}; joints: {', '.join(names)}")
    if len(set(actuated)) != len(actuated) or set(actuated) != set(free):
        raise ValueError(
            f"actuated must list each non-mimic joint exactly once: expected {sorted(free)}, got {actuated}"
        )
    A, b = np.zeros((len(names), len(actuated))), np.zeros(len(names))

    def resolve(joint: str, depth: int = 0):  # (actuated index, ratio, offset)
        if joint not in by_joint:
            return actuated.index(joint), 1.0, 0.0
        if depth > len(names):
            raise ValueError(f"mimic: cyclic mimic chain through joint {joint!r}")
        m = by_joint[joint]
        k, ratio, offset = resolve(m.master, depth + 1)
        return k, m.multiplier * ratio, m.multiplier * offset + m.offset

    for joint in names:
        k, ratio, offset = resolve(joint)
        A[index[joint], k], b[index[joint]] = ratio, offset
    return tuple(actuated), A, b


def _actuated_limits(model, A: np.ndarray, b: np.ndarray, actuated: Sequence[str]):
    lo_q, hi_q = np.asarray(model.lowerPositionLimit), np.asarray(model.upperPositionLimit)
    lower, upper = np.full(A.shape[1], -np.inf), np.full(A.shape[1], np.inf)
    for j, k in zip(*np.nonzero(A)):  # q_j = A[j,k] q_k + b_j must stay in [lo_j, hi_j]
        bounds = sorted(((lo_q[j] - b[j]) / A[j, k], (hi_q[j] - b[j]) / A[j, k]))
        lower[k], upper[k] = max(lower[k], bounds[0]), min(upper[k], bounds[1])
    for k, joint in enumerate(actuated):
        if not (np.isfinite(lower[k]) and np.isfinite(upper[k]) and lower[k] <= upper[k]):
            raise ValueError(
                f"joint {joint!r}: no finite feasible range (limits with its mimic joints: "
                f"[{lower[k]}, {upper[k]}]); give every joint finite <limit lower upper>"
            )
    return lower, upper


def _preshape(value, actuated: Sequence[str], lower, upper, default, which: str) -> np.ndarray:
    if value is None:
        q = default
    elif isinstance(value, Mapping):
        unknown = sorted(set(value) - set(actuated))
        if unknown:
            raise ValueError(f"q_{which}: unknown actuated joint(s) {unknown}; actuated: {', '.join(actuated)}")
        q = np.array([float(value.get(n, np.clip(0.0, lower[k], upper[k]))) for k, n in enumerate(actuated)])
    else:
        q = np.asarray(value, dtype=float).reshape(-1)
        if q.shape != (len(actuated),):
            raise ValueError(f"q_{which} must have length {len(actuated)}, got {np.shape(value)}")
    bad = np.flatnonzero((q < lower - 1e-12) | (q > upper + 1e-12))
    if bad.size:
        k = bad[0]
        raise ValueError(
            f"q_{which}: {actuated[k]} = {q[k]} is outside its limits [{lower[k]:.6g}, {upper[k]:.6g}]"
        )
    return q


def _shape(spec: CollisionShape | Mapping, model) -> CollisionShape:
    """A collision shape, or one from its description ``{name, frame (or link), kind, size, xyz, rpy}``."""
    if isinstance(spec, CollisionShape):
        shape = spec
    else:
        spec = dict(spec)
        frame = spec.get("frame", spec.get("link"))
        placement = se3_from_xyz_rpy(spec.get("xyz", (0, 0, 0)), spec.get("rpy", (0, 0, 0)))
        shape = CollisionShape(spec.get("name", frame), frame, placement, geometry.primitive(spec["kind"], spec["size"]))
    frame_id(model, shape.frame, f"collision shape {shape.name!r}")
    return shape


def _is_tip_sphere(shape: CollisionShape, tip: Fingertip) -> bool:
    """True for a sphere of the fingertip's radius centred at its sphere centre (within 1 nm)."""
    return (isinstance(shape.shape, geometry.Sphere) and shape.frame == tip.frame
            and abs(shape.shape.radius - tip.radius) < 1e-9
            and np.allclose(shape.placement.translation, tip.offset, atol=1e-9))


def _with_fingertip_spheres(shapes: list[CollisionShape], tips: Sequence[Fingertip]) -> list[CollisionShape]:
    shapes = list(shapes)
    for i, tip in enumerate(tips):
        same = [k for k, s in enumerate(shapes) if _is_tip_sphere(s, tip)]
        if same:
            shapes[same[0]] = dataclasses.replace(shapes[same[0]], fingertip_index=i)
        else:
            shapes.append(CollisionShape(f"{tip.name}_tip", tip.frame, pin.SE3(np.eye(3), tip.offset),
                                         geometry.Sphere(tip.radius), fingertip_index=i))
    names = [s.name for s in shapes]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise ValueError(f"collision shape names must be unique, repeated: {duplicates}")
    return shapes


def _max_aperture(hand: Hand) -> float:
    rng = np.random.default_rng(0)
    samples = np.vstack([hand.q_open, hand.q_closed, hand.random_q(rng, N_APERTURE_SAMPLES)])
    names = hand.fingertip_names
    thumbs = [k for k, n in enumerate(names) if n == "thumb"] or range(len(names))
    radii = np.array([t.radius for t in hand.fingertips])
    data, best = hand.data(), 0.0
    for q in samples:
        tips = placements_in_root(hand, data, hand.q_full(q))[0]
        for i in thumbs:
            gaps = np.linalg.norm(tips - tips[i], axis=1) - radii - radii[i]
            gaps[i] = 0.0
            best = max(best, float(gaps.max()))
    return best


def build_hand(
    model: pin.Model,
    *,
    name: str,
    mimics: Sequence[Mimic],
    fingertips: Sequence[Fingertip | Mapping],
    palm_frame,
    actuated: Sequence[str] | None,
    q_open,
    q_closed,
    collision_shapes: Sequence[CollisionShape | Mapping],
    exclude_pairs: Sequence[tuple[str, str]],
    source: str,
) -> Hand:
    """Validate the parts of a hand description and assemble the :class:`Hand` (parameters: :func:`firmopt.robots.from_urdf`)."""
    for j in range(1, model.njoints):
        kind = model.joints[j].shortname()
        if kind not in JOINT_KINDS:
            raise ValueError(
                f"joint {model.names[j]!r} has unsupported type {kind} (supported: revolute and "
                "prismatic joints with limits; continuous, floating and planar joints are not)"
            )
    actuated, A, b = _coupling(model, mimics, actuated)
    lower, upper = _actuated_limits(model, A, b, actuated)
    open_default = np.clip(0.5 * (lower + upper), lower, upper)
    q_open = _preshape(q_open, actuated, lower, upper, open_default, "open")
    q_closed = _preshape(q_closed, actuated, lower, upper, lower + 0.7 * (upper - lower), "closed")

    tips = tuple(t if isinstance(t, Fingertip) else Fingertip(**t) for t in fingertips)
    if not tips:
        raise ValueError("fingertips: at least one fingertip is required")
    for t in tips:
        frame_id(model, t.frame, f"fingertip {t.name!r}")
    if len({t.name for t in tips}) != len(tips):
        raise ValueError(f"fingertip names must be unique, got {[t.name for t in tips]}")

    if isinstance(palm_frame, str):
        fid = frame_id(model, palm_frame, "palm_frame")
        data = model.createData()
        pin.framesForwardKinematics(model, data, np.zeros(model.nq))
        palm = pin.SE3(data.oMf[fid])
    else:
        palm = as_se3(palm_frame, "palm_frame")

    shapes = _with_fingertip_spheres([_shape(s, model) for s in collision_shapes], tips)
    for pair in exclude_pairs:
        for frame in pair:
            frame_id(model, frame, "exclude_pairs")
    pairs = self_collision_pairs(model, shapes, exclude_pairs)

    hand = Hand(
        name=name, model=model, actuated_joint_names=actuated, coupling=A, coupling_offset=b,
        lower=lower, upper=upper, q_open=q_open, q_closed=q_closed, fingertips=tips,
        palm_frame=palm, collision_shapes=tuple(shapes), self_collision_pairs=pairs,
        max_aperture=0.0, source=source,
    )
    return dataclasses.replace(hand, max_aperture=_max_aperture(hand))
