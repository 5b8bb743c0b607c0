"""Assemble a :class:`~firmopt.robots.hand.Hand` from a Pinocchio model and its description data.

``build_hand`` validates everything a user can get wrong (frame names, joint names, limits,
preshapes) and derives the coupling matrix, the narrowed actuated limits, the fingertip spheres
among the collision shapes, the self-collision pairs and the rough aperture. ``load_description``
reads a built-in hand's ``hand.toml`` (format documented in ``robots/README.md``).
"""

from __future__ import annotations

import dataclasses
import sys
from importlib import metadata
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
import pinocchio as pin

from . import collision
from .hand import (
    CollisionShape,
    Fingertip,
    Hand,
    _frame_id,
    _placements_in_root,
    as_se3,
)
from .urdf import Mimic, se3_from_xyz_rpy

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

_JOINT_KINDS = {
    "JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned",
    "JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned",
}
"""Pinocchio joint models a Hand supports (one coordinate each; see casadi_fk._joint_axis)."""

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
    if isinstance(spec, CollisionShape):
        shape = spec
    else:
        spec = dict(spec)
        frame = spec.get("frame", spec.get("link"))
        placement = se3_from_xyz_rpy(spec.get("xyz", (0, 0, 0)), spec.get("rpy", (0, 0, 0)))
        shape = CollisionShape.primitive(spec.get("name", frame), frame, spec["kind"], spec["size"], placement)
    _frame_id(model, shape.frame, f"collision shape {shape.name!r}")
    return shape


def _with_fingertip_spheres(shapes: list[CollisionShape], tips: Sequence[Fingertip]) -> list[CollisionShape]:
    shapes = list(shapes)
    for i, tip in enumerate(tips):
        same = [
            k for k, s in enumerate(shapes)
            if s.kind == "sphere" and s.frame == tip.frame and abs(s.size[0] - tip.radius) < 1e-9
            and np.allclose(s.placement.translation, tip.offset, atol=1e-9)
        ]
        if same:
            s = shapes[same[0]]
            shapes[same[0]] = CollisionShape(s.name, s.frame, s.placement, s.kind, s.size, s.geometry, i)
        else:
            shapes.append(
                CollisionShape.primitive(f"{tip.name}_tip", tip.frame, "sphere", (tip.radius,),
                                         pin.SE3(np.eye(3), tip.offset), fingertip_index=i)
            )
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
        tips = _placements_in_root(hand, data, hand.q_full(q))[0]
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
    """Validate the parts of a hand description and assemble the :class:`Hand` (see ``Hand.from_urdf``)."""
    for j in range(1, model.njoints):
        kind = model.joints[j].shortname()
        if kind not in _JOINT_KINDS:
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
        _frame_id(model, t.frame, f"fingertip {t.name!r}")
    if len({t.name for t in tips}) != len(tips):
        raise ValueError(f"fingertip names must be unique, got {[t.name for t in tips]}")

    if isinstance(palm_frame, str):
        fid = _frame_id(model, palm_frame, "palm_frame")
        data = model.createData()
        pin.framesForwardKinematics(model, data, np.zeros(model.nq))
        palm = pin.SE3(data.oMf[fid])
    else:
        palm = as_se3(palm_frame, "palm_frame")

    shapes = _with_fingertip_spheres([_shape(s, model) for s in collision_shapes], tips)
    for pair in exclude_pairs:
        for frame in pair:
            _frame_id(model, frame, "exclude_pairs")
    pairs = collision.self_collision_pairs(model, shapes, exclude_pairs)

    hand = Hand(
        name=name, model=model, actuated_joint_names=actuated, coupling=A, coupling_offset=b,
        lower=lower, upper=upper, q_open=q_open, q_closed=q_closed, fingertips=tips,
        palm_frame=palm, collision_shapes=tuple(shapes), self_collision_pairs=pairs,
        max_aperture=0.0, source=source,
    )
    return dataclasses.replace(hand, max_aperture=_max_aperture(hand))


# ---------------------------------------------------------------------- built-in descriptions
def package_file(distribution: str, relative: str) -> Path:
    """A data file installed by a PyPI distribution (e.g. example-robot-data's cmeel prefix)."""
    try:
        files = metadata.distribution(distribution).files or []
    except metadata.PackageNotFoundError as exc:
        raise ValueError(f"the {distribution!r} package is not installed (pip install {distribution})") from exc
    for f in files:
        if str(f).replace("\\", "/").endswith(relative):
            return Path(f.locate()).resolve()
    raise ValueError(f"{relative!r} not found in the installed {distribution!r} package")


def palm_from_axes(origin, x_axis, z_axis) -> pin.SE3:
    """Canonical palm frame from its origin and its x (to the middle finger) and z (out of the palm)
    axes, all in the root frame; the axes are orthonormalised (z kept, x made orthogonal)."""
    z = np.asarray(z_axis, dtype=float)
    z = z / np.linalg.norm(z)
    x = np.asarray(x_axis, dtype=float)
    x = x - z * (x @ z)
    x = x / np.linalg.norm(x)
    return pin.SE3(np.column_stack([x, np.cross(z, x), z]), np.asarray(origin, dtype=float))


def load_description(path: Path) -> Hand:
    """The Hand described by a built-in ``hand.toml``."""
    with open(path, "rb") as fh:
        spec = tomllib.load(fh)
    if "urdf" in spec:
        urdf = path.parent / spec["urdf"]
    else:
        urdf = package_file(spec["urdf_package"], spec["urdf_package_path"])
    palm = spec["palm"]
    shapes = spec.get("collision")
    return Hand.from_urdf(
        urdf,
        fingertips=spec["fingertips"],
        palm_frame=palm_from_axes(palm["origin"], palm["x_axis"], palm["z_axis"]),
        name=spec["name"],
        actuated=spec["actuated"],
        q_open=spec["preshapes"]["open"],
        q_closed=spec["preshapes"]["closed"],
        collision_shapes=shapes,
        exclude_pairs=[tuple(p) for p in spec.get("exclude_pairs", [])],
    )
