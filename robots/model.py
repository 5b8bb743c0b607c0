"""The hand model data: :class:`Hand` (a Pinocchio ``Model`` + fingertips, palm frame, collision shapes).

Pinocchio style: a :class:`Hand` is immutable model data; :meth:`Hand.data` gives a scratch
``pinocchio.Data``; kinematics are free functions over both (:mod:`firmopt.robots.kinematics`),
builders make hands (:func:`firmopt.robots.from_urdf`, :func:`firmopt.robots.from_mjcf`, the
``hand.toml`` reader) and exporters read them (:func:`firmopt.robots.casadi_fk`,
:func:`firmopt.robots.to_mjspec`). Units are SI (m, rad). Frames:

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
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Mapping

import numpy as np
import pinocchio as pin

from firmopt.geometry import Shape
from firmopt.validation import check_positive

from .frames import as_se3, attach

if TYPE_CHECKING:  # pragma: no cover
    import coal

    from .actuation import Actuation

__all__ = ["Attachments", "AttachmentTable", "CollisionShape", "Fingertip", "Hand"]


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
    pad_axis : (3,) ndarray
        Unit outward direction of the fingertip's pad in ``frame`` (the side the finger presses
        with; normalized here). Default +x, the pad side of the built-in hands' fingertip frames.
        Synthesis keeps each contact normal within a cone about it (``pad_angle``).
    """

    name: str
    frame: str
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    radius: float = 0.01
    pad_axis: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))

    def __post_init__(self):
        offset = np.asarray(self.offset, dtype=float).reshape(-1)
        if offset.shape != (3,) or not np.all(np.isfinite(offset)):
            raise ValueError(f"Fingertip {self.name!r}: offset must be 3 finite numbers, got {self.offset}")
        object.__setattr__(self, "offset", offset)
        axis = np.asarray(self.pad_axis, dtype=float).reshape(-1)
        if axis.shape != (3,) or not np.all(np.isfinite(axis)) or not np.linalg.norm(axis) > 1e-9:
            raise ValueError(f"Fingertip {self.name!r}: pad_axis must be 3 finite numbers, not all zero, "
                             f"got {self.pad_axis}")
        object.__setattr__(self, "pad_axis", axis / np.linalg.norm(axis))
        object.__setattr__(self, "radius", check_positive(self.radius, f"Fingertip {self.name!r}: radius", "m"))


@dataclass(frozen=True, eq=False)
class CollisionShape:
    """A collision shape rigidly attached to a frame of the hand.

    Attributes
    ----------
    name : str
    frame : str
        Pinocchio frame the shape is attached to.
    placement : pinocchio.SE3
        Shape frame in ``frame`` (capsules and cylinders extend along its z axis).
    shape : firmopt.geometry.Shape
        The geometry (full-length sizes, see :mod:`firmopt.geometry.shapes`).
    fingertip_index : int or None
        Index into ``hand.fingertips`` when the shape is that fingertip's contact sphere.
    """

    name: str
    frame: str
    placement: pin.SE3
    shape: Shape
    fingertip_index: int | None = None

    @property
    def is_fingertip(self) -> bool:
        return self.fingertip_index is not None

    @functools.cached_property
    def geometry(self) -> "coal.CollisionGeometry":
        """The shape's Coal geometry (built once per collision shape)."""
        return self.shape.coal_geometry()

    @property
    def kind(self) -> str:
        """``shape.kind``: the description-file kind (``"sphere"``, ``"box"``, ``"capsule"``, ``"cylinder"``)."""
        return self.shape.kind

    @property
    def size(self) -> tuple[float, ...]:
        """``shape.size``: the description-file size (full lengths, m)."""
        return self.shape.size


@dataclass(frozen=True)
class Attachments:
    """Frames rigidly attached to joints: joint ids (k,), rotations (k, 3, 3) and translations (k, 3)
    of each frame in its joint's frame."""

    joints: np.ndarray
    rotations: np.ndarray
    translations: np.ndarray

    @classmethod
    def of(cls, model: pin.Model, frames_and_placements) -> "Attachments":
        """The attachments of ``(frame name, placement in that frame)`` pairs."""
        items = [attach(model, frame, M) for frame, M in frames_and_placements]
        return cls(np.array([j for j, _ in items], dtype=int),
                   np.array([M.rotation for _, M in items]).reshape(-1, 3, 3),
                   np.array([M.translation for _, M in items]).reshape(-1, 3))


@dataclass(frozen=True)
class AttachmentTable:
    """Where the fingertip frames (origin at the contact-sphere centre) and the collision-shape
    frames sit on the joints: what numeric FK, :func:`~firmopt.robots.casadi_fk` and the MJCF export read."""

    tips: Attachments
    shapes: Attachments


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
        preshapes and random configurations; use it to reject hopeless objects early.
    source : str
        Where the description came from (a path).
    actuation : Actuation or None
        Effort limits and servo gains from the description (``[actuation]`` of a ``hand.toml``);
        :func:`firmopt.robots.actuation_of` derives them when None.
    centroid_weight : float
        Default weight of synthesis's centring cost (``[synthesis]`` of a ``hand.toml``; 0: off),
        see :class:`firmopt.problems.GraspSynthesis`.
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
    actuation: "Actuation | None" = None
    centroid_weight: float = 0.0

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

    @functools.cached_property
    def attachments(self) -> AttachmentTable:
        """The fingertip frames (at the sphere centres) and the shape frames on their joints."""
        return AttachmentTable(
            tips=Attachments.of(self.model, [(t.frame, pin.SE3(np.eye(3), t.offset)) for t in self.fingertips]),
            shapes=Attachments.of(self.model, [(s.frame, s.placement) for s in self.collision_shapes]),
        )

    def data(self) -> pin.Data:
        """A fresh Pinocchio workspace for ``model``."""
        return self.model.createData()

    # ------------------------------------------------------------------ configurations
    def as_q_act(self, q_act, name: str = "q_act") -> np.ndarray:
        """``q_act`` as a finite (n_act,) array; a ValueError naming ``name`` and the joints otherwise."""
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
        q = self.as_q_act(q_act, name)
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
        return np.clip(self.as_q_act(q_act), self.lower, self.upper)

    def q_full(self, q_act) -> np.ndarray:
        """All joint coordinates (Pinocchio q order) from the actuated ones (couplings applied)."""
        return self.coupling @ self.as_q_act(q_act) + self.coupling_offset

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
