"""Builder: a :class:`~firmopt.robots.Hand` from a URDF file (:func:`from_urdf`).

Pinocchio builds the kinematic model; this module reads what that model does not keep, the
``<mimic>`` couplings and the primitive ``<collision>`` elements (parsed into
:mod:`firmopt.geometry` shapes), and hands everything to the assembler
(:func:`firmopt.robots.assemble.build_hand`).
"""

from __future__ import annotations

import warnings
import xml.etree.ElementTree as ET
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import pinocchio as pin

from firmopt.geometry import Primitive, primitive

from .assemble import Mimic, build_hand, pinocchio_model, se3_from_xyz_rpy
from .model import CollisionShape, Fingertip, Hand

__all__ = ["UrdfCollision", "from_urdf", "read_collision_primitives", "read_mimics"]


@dataclass(frozen=True)
class UrdfCollision:
    """A primitive ``<collision>`` element of a URDF link: its shape (URDF sizes are full lengths,
    as :mod:`firmopt.geometry`'s) and the shape frame in the link frame."""

    link: str
    shape: Primitive
    placement: pin.SE3


def _floats(text: str | None, default: tuple[float, ...]) -> tuple[float, ...]:
    return default if text is None else tuple(float(v) for v in text.split())


def _root(path: str | Path) -> ET.Element:
    try:
        return ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise ValueError(f"urdf: cannot read {path}: {exc}") from exc


def read_mimics(path: str | Path) -> tuple[Mimic, ...]:
    """All ``<mimic>`` tags of a URDF file, in file order."""
    mimics = []
    for joint in _root(path).iter("joint"):
        tag = joint.find("mimic")
        if tag is not None:
            mimics.append(
                Mimic(
                    joint=joint.get("name"),
                    master=tag.get("joint"),
                    multiplier=float(tag.get("multiplier", 1.0)),
                    offset=float(tag.get("offset", 0.0)),
                )
            )
    return tuple(mimics)


def read_collision_primitives(path: str | Path) -> tuple[tuple[UrdfCollision, ...], tuple[str, ...]]:
    """Primitive collision shapes of a URDF (box, sphere, cylinder).

    Returns
    -------
    primitives : tuple of UrdfCollision
        In file order.
    skipped_links : tuple of str
        Links whose ``<collision>`` is a mesh (or another non-primitive), which are not read.
    """
    primitives, skipped = [], []
    for link in _root(path).iter("link"):
        name = link.get("name")
        for collision in link.findall("collision"):
            origin = collision.find("origin")
            placement = se3_from_xyz_rpy(
                _floats(None if origin is None else origin.get("xyz"), (0.0, 0.0, 0.0)),
                _floats(None if origin is None else origin.get("rpy"), (0.0, 0.0, 0.0)),
            )
            geometry = collision.find("geometry")
            shape = None if geometry is None or len(geometry) == 0 else geometry[0]
            if shape is not None and shape.tag == "box":
                size = _floats(shape.get("size"), ())
            elif shape is not None and shape.tag == "sphere":
                size = (float(shape.get("radius")),)
            elif shape is not None and shape.tag == "cylinder":
                size = (float(shape.get("radius")), float(shape.get("length")))
            else:
                skipped.append(name)
                continue
            primitives.append(UrdfCollision(name, primitive(shape.tag, size), placement))
    return tuple(primitives), tuple(dict.fromkeys(skipped))


def from_urdf(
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
) -> Hand:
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
        is identified with it; other fingertip spheres are added. ``kind`` and ``size`` as in
        :func:`firmopt.geometry.primitive`.
    exclude_pairs : sequence of (str, str)
        Extra link pairs never checked for self-collision.
    """
    path = Path(path)
    model = pinocchio_model(path, pin.buildModelFromUrdf, "urdf")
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
            collision_shapes.append(CollisionShape(label, p.link, p.placement, p.shape))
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
