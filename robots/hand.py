"""The ``Hand`` description (Pinocchio ``Model`` + fingertips, palm frame, Coal shapes) and numeric FK.

Pinocchio style: a :class:`Hand` is an immutable description; :meth:`Hand.data` gives a scratch
``pinocchio.Data``; :func:`forward_kinematics` and :func:`fingertip_jacobians` are free functions
over both. Units are SI (m, rad). Frames:

* *root frame*: the root link of the description (Pinocchio's universe); ``hand.model`` placements
  and ``hand.palm_frame`` are expressed in it.
* *canonical palm frame* (``hand.palm_frame``): origin at the palm centre (on the palmar surface),
  z out of the palm towards the closing fingers, x towards the middle finger, y = z x x.
* *world frame*: where the caller puts the hand; ``palm_pose`` (4x4) is the pose of the canonical
  palm frame in it (identity when omitted).
* *fingertip frame* (``Fingertip.frame``): for the built-in hands its z axis points distally along
  the last phalanx and its x axis out of the pad (the palmar side); the contact sphere is centred at
  ``Fingertip.offset`` in it.
"""

from __future__ import annotations

import functools
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Mapping, Sequence
import warnings

import numpy as np
import pinocchio as pin

from . import collision
from .urdf import read_collision_primitives, read_mimics

if TYPE_CHECKING:  # pragma: no cover
    import casadi
    import coal
    import mujoco

__all__ = [
    "CollisionShape",
    "Fingertip",
    "Hand",
    "HandPlacements",
    "as_se3",
    "fingertip_jacobians",
    "forward_kinematics",
    "forward_kinematics_full",
]

@dataclass(frozen=True)
class Fingertip:
    """A fingertip contact sphere.

    Attributes
    ----------
    name : str
        Finger name ("index", "middle", "ring", "little", "thumb").
    frame : str
        Pinocchio frame (link or fixed-joint frame) the sphere is attached to.
    offset : (3,) ndarray
        Centre of the contact sphere in ``frame`` [m].
    radius : float
        Contact-sphere radius [m].
    """

    name: str
    frame: str
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    radius: float = 0.01

    def __post_init__(self):
        offset = np.asarray(self.offset, dtype=float).reshape(-1)
        if offset.shape != (3,) or not np.all(np.isfinite(offset)):
            raise ValueError(f"Fingertip {self.name!r}: offset must be 3 finite numbers, got {self.offset}")
        if not float(self.radius) > 0:
            raise ValueError(f"Fingertip {self.name!r}: radius must be > 0 m, got {self.radius}")
        object.__setattr__(self, "offset", offset)
        object.__setattr__(self, "radius", float(self.radius))


@dataclass(frozen=True, eq=False)
class CollisionShape:
    """A primitive collision shape rigidly attached to a frame of the hand.

    Attributes
    ----------
    name : str
    frame : str
        Pinocchio frame the shape is attached to.
    placement : pinocchio.SE3
        Shape frame in ``frame`` (capsules and cylinders extend along its z axis).
    kind : {"sphere", "capsule", "cylinder", "box"}
    size : tuple of float
        See :func:`firmopt.robots.collision.make_geometry` (m): sphere (r,), capsule/cylinder
        (r, length), box (lx, ly, lz).
    geometry : coal.CollisionGeometry
    fingertip_index : int or None
        Index into ``hand.fingertips`` when the shape is that fingertip's contact sphere.
    """

    name: str
    frame: str
    placement: pin.SE3
    kind: str
    size: tuple[float, ...]
    geometry: "coal.CollisionGeometry"
    fingertip_index: int | None = None

    @classmethod
    def primitive(cls, name, frame, kind, size, placement=None, fingertip_index=None) -> "CollisionShape":
        """Build the shape and its Coal geometry (``placement`` defaults to identity)."""
        size = tuple(float(s) for s in size)
        geometry = collision.make_geometry(kind, size)
        placement = pin.SE3.Identity() if placement is None else as_se3(placement, "placement")
        return cls(name, frame, placement, kind, size, geometry, fingertip_index)

    @property
    def is_fingertip(self) -> bool:
        return self.fingertip_index is not None


@dataclass(frozen=True)
class HandPlacements:
    """World-frame placements from :func:`forward_kinematics` (m; rotation matrices columns = axes).

    Attributes
    ----------
    tips : (n_tips, 3) ndarray
        Contact-sphere centres.
    tip_rotations : (n_tips, 3, 3) ndarray
        Fingertip frame orientations.
    shape_positions : (n_shapes, 3) ndarray
        Origins of the collision-shape frames.
    shape_rotations : (n_shapes, 3, 3) ndarray
    """

    tips: np.ndarray
    tip_rotations: np.ndarray
    shape_positions: np.ndarray
    shape_rotations: np.ndarray


def as_se3(value, name: str = "pose") -> pin.SE3:
    """A ``pinocchio.SE3`` from an SE3 or a 4x4 homogeneous matrix (rotation must be orthonormal)."""
    if isinstance(value, pin.SE3):
        return value
    matrix = np.asarray(value, dtype=float)
    if matrix.shape != (4, 4):
        raise ValueError(f"{name} must be a pinocchio.SE3 or a 4x4 matrix, got shape {matrix.shape}")
    rotation = matrix[:3, :3]
    if not np.allclose(rotation.T @ rotation, np.eye(3), atol=1e-8) or np.linalg.det(rotation) < 0:
        raise ValueError(f"{name}: the upper-left 3x3 block must be a rotation matrix")
    return pin.SE3(rotation, matrix[:3, 3].copy())


def _frame_id(model, frame: str, what: str) -> int:
    if not isinstance(frame, str) or not model.existFrame(frame):
        names = [f.name for f in model.frames]
        raise ValueError(
            f"{what}: frame {frame!r} is not in the model (frames: {', '.join(names[:12])}"
            f"{', ...' if len(names) > 12 else ''})"
        )
    return model.getFrameId(frame)


@dataclass(frozen=True, eq=False)
class Hand:
    """An immutable hand description.

    Attributes
    ----------
    name : str
    model : pinocchio.Model
        Kinematics and inertias; every joint (actuated or coupled) has its own coordinate, so
        ``model.nq == len(joint_names)``. Do not modify it.
    actuated_joint_names : tuple of str
        The actuated joints, in the order of ``q_act`` (the hand's hardware order for the
        built-in hands; it can differ from Pinocchio's q order, e.g. the Allegro thumb).
    coupling : (nq, n_act) ndarray
        ``q_full = coupling @ q_act + coupling_offset`` (mimic joints: ``ratio * q_master + offset``).
    coupling_offset : (nq,) ndarray
    lower, upper : (n_act,) ndarray
        Limits of the actuated joints (rad), narrowed so every coupled joint stays in its own range.
    q_open, q_closed : (n_act,) ndarray
        Preshapes (open hand, closed power grasp) in ``q_act`` order.
    fingertips : tuple of Fingertip
        Fixed order; the thumb is included.
    palm_frame : pinocchio.SE3
        Canonical palm frame in the root frame (see the module docstring).
    collision_shapes : tuple of CollisionShape
        Includes one sphere per fingertip (``fingertip_index`` set).
    self_collision_pairs : tuple of (int, int)
        Shape index pairs to check (same and adjacent bodies excluded).
    max_aperture : float
        Rough largest object size the hand can span (m): the largest gap between the thumb's
        contact sphere and another fingertip's sphere (centre distance minus both radii) over the
        preshapes and 256 random configurations; use it to reject hopeless objects early.
    source : str
        Where the description came from (a path).
    """

    name: str
    model: pin.Model
    actuated_joint_names: tuple[str, ...]
    coupling: np.ndarray
    coupling_offset: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    q_open: np.ndarray
    q_closed: np.ndarray
    fingertips: tuple[Fingertip, ...]
    palm_frame: pin.SE3
    collision_shapes: tuple[CollisionShape, ...]
    self_collision_pairs: tuple[tuple[int, int], ...]
    max_aperture: float
    source: str = ""

    def __post_init__(self):
        for name in ("coupling", "coupling_offset", "lower", "upper", "q_open", "q_closed"):
            array = np.array(getattr(self, name), dtype=float)
            array.flags.writeable = False  # the description is immutable; copy to modify
            object.__setattr__(self, name, array)

    # ------------------------------------------------------------------ sizes and names
    @property
    def joint_names(self) -> tuple[str, ...]:
        """All joints in Pinocchio q order."""
        return tuple(self.model.names[1:])

    @property
    def n_act(self) -> int:
        return len(self.actuated_joint_names)

    @property
    def n_tips(self) -> int:
        return len(self.fingertips)

    @property
    def fingertip_names(self) -> tuple[str, ...]:
        return tuple(t.name for t in self.fingertips)

    @property
    def fingertip_shape_indices(self) -> tuple[int, ...]:
        """Index into ``collision_shapes`` of each fingertip's contact sphere."""
        index = {s.fingertip_index: k for k, s in enumerate(self.collision_shapes) if s.is_fingertip}
        return tuple(index[i] for i in range(self.n_tips))

    def data(self) -> pin.Data:
        """A fresh Pinocchio workspace for ``model``."""
        return self.model.createData()

    # ------------------------------------------------------------------ configurations
    def _as_q_act(self, q_act, name: str = "q_act") -> np.ndarray:
        q = np.asarray(q_act, dtype=float).reshape(-1) if np.ndim(q_act) <= 1 else None
        if q is None or q.shape != (self.n_act,):
            raise ValueError(
                f"{name} must have length {self.n_act} (the actuated joints of {self.name!r}: "
                f"{', '.join(self.actuated_joint_names)}), got shape {np.shape(q_act)}"
            )
        if not np.all(np.isfinite(q)):
            raise ValueError(f"{name} must be finite, got {q}")
        return q

    def check_limits(self, q_act, tol: float = 1e-6, name: str = "q_act") -> np.ndarray:
        """Return ``q_act`` as an array; raise ValueError naming the first joint outside its limits.

        ``tol`` (rad) tolerates solver round-off; use :meth:`clip` to project explicitly.
        """
        q = self._as_q_act(q_act, name)
        bad = np.flatnonzero((q < self.lower - tol) | (q > self.upper + tol))
        if bad.size:
            k = bad[0]
            raise ValueError(
                f"{name}[{k}] ({self.actuated_joint_names[k]}) = {q[k]:.6g} rad is outside its limits "
                f"[{self.lower[k]:.6g}, {self.upper[k]:.6g}] for hand {self.name!r}"
            )
        return q

    def clip(self, q_act) -> np.ndarray:
        """``q_act`` projected onto the joint limits (explicit clipping)."""
        return np.clip(self._as_q_act(q_act), self.lower, self.upper)

    def q_full(self, q_act) -> np.ndarray:
        """All joint coordinates (Pinocchio q order) from the actuated ones (couplings applied)."""
        return self.coupling @ self._as_q_act(q_act) + self.coupling_offset

    def q_full_from_names(
        self, values: Mapping[str, float], prefix: str = "", default: float | None = None,
        check_limits: bool = True, tol: float = 1e-6,
    ) -> np.ndarray:
        """All joint coordinates (Pinocchio q order) from ``{joint name: value}``.

        Names may carry ``prefix`` (e.g. ``"robot0:"``); other keys are ignored. A joint missing
        from ``values`` takes ``default`` (e.g. 0.0 for a wrist a dataset does not move) or is an
        error when ``default`` is None. With ``check_limits`` values must lie within each joint's
        own limits (``tol`` rad); couplings are never enforced.
        """
        lo, hi = self.model.lowerPositionLimit, self.model.upperPositionLimit
        q = np.empty(self.model.nq)
        for k, name in enumerate(self.joint_names):
            if prefix + name not in values and default is None:
                raise ValueError(f"values: joint {prefix + name!r} of hand {self.name!r} is missing")
            q[k] = float(values.get(prefix + name, default))
            if check_limits and not lo[k] - tol <= q[k] <= hi[k] + tol:
                raise ValueError(f"values: {prefix + name} = {q[k]:.6g} is outside [{lo[k]:.6g}, {hi[k]:.6g}]")
        return q

    def preshape(self, which: str) -> np.ndarray:
        """``"open"`` or ``"closed"`` preshape (copy)."""
        if which not in ("open", "closed"):
            raise ValueError(f"preshape must be 'open' or 'closed', got {which!r}")
        return (self.q_open if which == "open" else self.q_closed).copy()

    def random_q(self, rng: np.random.Generator, n: int | None = None) -> np.ndarray:
        """Uniform random actuated configurations within the limits ((n_act,) or (n, n_act))."""
        size = (self.n_act,) if n is None else (n, self.n_act)
        return rng.uniform(self.lower, self.upper, size=size)

    def root_pose(self, palm_pose=None) -> pin.SE3:
        """Pose of the root frame in the world given the canonical palm pose (4x4 or SE3)."""
        palm = pin.SE3.Identity() if palm_pose is None else as_se3(palm_pose, "palm_pose")
        return palm * self.palm_frame.inverse()

    @functools.cached_property
    def _attachments(self):
        """Derived constants for numeric FK, ``casadi_fk`` and the MJCF export: (joint ids,
        rotations, offsets in the joint frame) of the fingertip frames / sphere centres and of the
        collision shapes."""
        frames = self.model.frames

        def on_joint(frame: str, M: pin.SE3):
            f = frames[self.model.getFrameId(frame)]
            return f.parentJoint, f.placement * M

        tips = [on_joint(t.frame, pin.SE3(np.eye(3), t.offset)) for t in self.fingertips]
        shapes = [on_joint(s.frame, s.placement) for s in self.collision_shapes]

        def stack(items):
            return (np.array([j for j, _ in items], dtype=int),
                    np.array([M.rotation for _, M in items]).reshape(-1, 3, 3),
                    np.array([M.translation for _, M in items]).reshape(-1, 3))

        return stack(tips), stack(shapes)

    # ------------------------------------------------------------------ symbolic / exports
    @functools.cached_property
    def _casadi_fk(self) -> "casadi.Function":
        from .casadi_fk import build_casadi_fk

        return build_casadi_fk(self)

    def casadi_fk(self) -> "casadi.Function":
        """Compiled CasADi forward kinematics (built once per Hand); see
        :func:`firmopt.robots.casadi_fk.build_casadi_fk` for inputs and outputs."""
        return self._casadi_fk

    def to_mjspec(self, base: str = "free", palm_pose=None, **options) -> "mujoco.MjSpec":
        """MuJoCo model of the hand; see :func:`firmopt.robots.mjcf.to_mjspec`."""
        from .mjcf import to_mjspec

        return to_mjspec(self, base=base, palm_pose=palm_pose, **options)

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_urdf(
        cls,
        path: str | Path,
        fingertips: Sequence[Fingertip | dict],
        palm_frame,
        *,
        name: str | None = None,
        actuated: Sequence[str] | None = None,
        q_open=None,
        q_closed=None,
        collision_shapes: Sequence[CollisionShape | dict] | None = None,
        exclude_pairs: Sequence[tuple[str, str]] = (),
    ) -> "Hand":
        """A Hand from a URDF file (user hands and the built-in ones).

        Parameters
        ----------
        path : str or Path
            URDF; revolute/prismatic joints, ``<mimic>`` tags become couplings. Meshes are not read.
        fingertips : sequence of Fingertip or dict(name, frame, offset, radius)
        palm_frame : pinocchio.SE3, 4x4 array or str
            Canonical palm frame in the root frame, or the name of a frame whose placement at
            q = 0 is taken as the canonical palm frame.
        name : str, optional
            Default: the URDF robot name.
        actuated : sequence of str, optional
            Order of ``q_act``; default the non-mimic joints in Pinocchio order.
        q_open, q_closed : array or {joint: value}, optional
            Preshapes; default the mid-range and 70 % of the range towards the upper limits.
        collision_shapes : sequence of CollisionShape or dict(name, frame, kind, size, xyz, rpy)
            Default: the URDF's primitive ``<collision>`` elements (box, sphere, cylinder; mesh
            collisions are skipped with a warning). A URDF sphere coinciding with a fingertip sphere
            is identified with it; other fingertip spheres are added.
        exclude_pairs : sequence of (str, str)
            Extra link pairs never checked for self-collision.
        """
        from .description import build_hand  # keeps this module free of file-format details

        path = Path(path)
        if not path.is_file():
            raise ValueError(f"urdf file not found: {path}")
        try:
            model = pin.buildModelFromUrdf(str(path))
        except Exception as exc:  # pinocchio raises RuntimeError/ValueError with a message
            raise ValueError(f"cannot build a Pinocchio model from {path}: {exc}") from exc
        if collision_shapes is None:
            primitives, skipped = read_collision_primitives(path)
            if skipped:
                warnings.warn(
                    f"{path.name}: mesh collision geometry of links {', '.join(skipped)} is not used; "
                    "pass collision_shapes= with primitives for them",
                    stacklevel=2,
                )
            per_link = Counter(p.link for p in primitives)
            seen = Counter()
            collision_shapes = []
            for p in primitives:  # named after the link, numbered when a link has several
                seen[p.link] += 1
                label = p.link if per_link[p.link] == 1 else f"{p.link}_{seen[p.link] - 1}"
                collision_shapes.append(CollisionShape.primitive(label, p.link, p.kind, p.size, p.placement))
        return build_hand(
            model,
            name=name or model.name,
            mimics=read_mimics(path),
            fingertips=fingertips,
            palm_frame=palm_frame,
            actuated=actuated,
            q_open=q_open,
            q_closed=q_closed,
            collision_shapes=collision_shapes,
            exclude_pairs=exclude_pairs,
            source=str(path),
        )


# ---------------------------------------------------------------------- numeric kinematics
def _placements_in_root(hand: Hand, data: pin.Data, q_full: np.ndarray):
    """Fingertip centres (n, 3), fingertip rotations (n, 3, 3), shape rotations and positions in the
    root frame, from one ``pinocchio.forwardKinematics`` pass."""
    pin.forwardKinematics(hand.model, data, q_full)
    placements = np.array([M.homogeneous for M in data.oMi])  # one binding call per joint
    R, p = placements[:, :3, :3], placements[:, :3, 3]
    (tj, tR, tp), (sj, sR, sp) = hand._attachments
    tips = np.einsum("nij,nj->ni", R[tj], tp) + p[tj]
    shape_p = np.einsum("nij,nj->ni", R[sj], sp) + p[sj]
    return tips, R[tj] @ tR, R[sj] @ sR, shape_p


def forward_kinematics(
    hand: Hand, data: pin.Data, q_act, palm_pose=None, check_limits: bool = True
) -> HandPlacements:
    """Fingertip centres, fingertip frames and collision-shape placements in the world frame.

    Parameters
    ----------
    hand : Hand
    data : pinocchio.Data
        Workspace from ``hand.data()`` (overwritten).
    q_act : (n_act,) array_like
        Actuated joint coordinates (rad), in ``hand.actuated_joint_names`` order.
    palm_pose : (4, 4) array or pinocchio.SE3, optional
        Pose of the canonical palm frame in the world; identity if omitted.
    check_limits : bool
        Raise ValueError if ``q_act`` is outside the limits (tolerance 1e-6 rad).
    """
    q = hand.check_limits(q_act) if check_limits else hand._as_q_act(q_act)
    return forward_kinematics_full(hand, data, hand.q_full(q), palm_pose)


def forward_kinematics_full(hand: Hand, data: pin.Data, q_full, palm_pose=None) -> HandPlacements:
    """:func:`forward_kinematics` from all joint coordinates (Pinocchio q order, couplings *not*
    applied), for records whose coupled joints were set independently (e.g. DexGraspNet's Shadow
    grasps); build ``q_full`` with :meth:`Hand.q_full_from_names`."""
    q = np.asarray(q_full, dtype=float).reshape(-1)
    if q.shape != (hand.model.nq,) or not np.all(np.isfinite(q)):
        raise ValueError(f"q_full must be {hand.model.nq} finite numbers (Pinocchio q order), got shape {np.shape(q_full)}")
    root = hand.root_pose(palm_pose)
    tips, tip_R, shape_R, shape_p = _placements_in_root(hand, data, q)
    R, p = root.rotation, root.translation
    return HandPlacements(
        tips=tips @ R.T + p,
        tip_rotations=R @ tip_R,
        shape_positions=shape_p @ R.T + p,
        shape_rotations=R @ shape_R,
    )


def fingertip_jacobians(hand: Hand, data: pin.Data, q_act, palm_pose=None) -> np.ndarray:
    """World-frame Jacobians of the fingertips with respect to ``q_act``.

    Returns
    -------
    (n_tips, 6, n_act) ndarray
        Rows 0-2: velocity of the contact-sphere centre (m/s per rad/s); rows 3-5: angular
        velocity of the fingertip frame; both in world axes. Couplings are included.
    """
    q_full = hand.q_full(q_act)
    model = hand.model
    pin.computeJointJacobians(model, data, q_full)
    pin.updateFramePlacements(model, data)
    R = hand.root_pose(palm_pose).rotation
    out = np.empty((hand.n_tips, 6, hand.n_act))
    for k, tip in enumerate(hand.fingertips):
        fid = model.getFrameId(tip.frame)
        J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        r = data.oMf[fid].rotation @ tip.offset
        J_lin = J[:3] - pin.skew(r) @ J[3:]
        out[k, :3] = R @ J_lin @ hand.coupling
        out[k, 3:] = R @ J[3:] @ hand.coupling
    return out
