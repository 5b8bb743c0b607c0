"""Read what Pinocchio's URDF model does not keep: mimic couplings and primitive collision shapes."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

@dataclass(frozen=True)
class Mimic:
    """URDF ``<mimic>``: ``q[joint] = multiplier * q[master] + offset`` (rad or m)."""

    joint: str
    master: str
    multiplier: float
    offset: float


@dataclass(frozen=True)
class UrdfPrimitive:
    """A primitive ``<collision>`` element of a URDF link.

    ``size`` follows :func:`firmopt.robots.collision.make_geometry`: box (lx, ly, lz) full side
    lengths, sphere (r,), cylinder (r, length); ``placement`` is the shape frame in the link frame.
    """

    link: str
    kind: str
    size: tuple[float, ...]
    placement: pin.SE3


def se3_from_xyz_rpy(xyz=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0)) -> pin.SE3:
    """URDF-convention placement: rotation ``Rz(yaw) Ry(pitch) Rx(roll)`` then translation ``xyz``."""
    rotation = pin.rpy.rpyToMatrix(*(float(a) for a in rpy))
    return pin.SE3(rotation, np.asarray(xyz, dtype=float))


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


def read_collision_primitives(path: str | Path) -> tuple[tuple[UrdfPrimitive, ...], tuple[str, ...]]:
    """Primitive collision shapes of a URDF (box, sphere, cylinder).

    Returns
    -------
    primitives : tuple of UrdfPrimitive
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
            primitives.append(UrdfPrimitive(name, shape.tag, size, placement))
    return tuple(primitives), tuple(dict.fromkeys(skipped))
