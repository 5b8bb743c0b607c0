"""Arm descriptions a hand can be mounted on: the Franka Emika Panda from ``example-robot-data``.

:func:`arm_description` reads the arm at run time from the installed ``example-robot-data`` wheel
(``robots/panda_description/urdf/panda.urdf``; nothing of it is copied into firmopt) and returns an
:class:`ArmDescription`: the Pinocchio model of the seven-joint arm **without its gripper** (the
``panda_hand`` and finger links and joints are removed from the URDF text before Pinocchio parses
it, so neither their joints nor their masses remain), the flange frame ``panda_link8`` (107 mm past
joint 7 on its axis, where a tool is bolted), the capsule proxies of the arm's collision meshes,
the collision pairs the arm's SRDF disables, a neutral configuration and servo gains.

Collision proxies (:func:`capsule_cover`): each link's collision mesh (``meshes/collision/*.stl``)
is split in two by two-means clustering of its vertices and each half is covered by the smallest
enclosing capsule along one of six candidate axes (the half's principal axes and the link axes);
the union of the two capsules contains every vertex of the mesh, so a clearance between proxies is
a clearance between the meshes (the proxies are up to ~1 cm fatter than the meshes).

The mount of each hand on the flange (:data:`MOUNTS`) is the pose of the hand's root frame in the
flange frame (the adapter plate between them is not modelled as a shape).
"""

from __future__ import annotations

import functools
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.optimize import minimize

from firmopt.geometry import Capsule

from .assemble import se3_from_xyz_rpy
from .description import package_file
from .model import CollisionShape

__all__ = ["ARMS", "MOUNTS", "ArmDescription", "arm_description", "capsule_cover", "check_arm", "mount_of"]

ARMS = ("panda",)
"""Arm names accepted by :func:`arm_description` and ``robots.load(hand, arm=...)``."""

_PANDA_URDF = "robots/panda_description/urdf/panda.urdf"
_PANDA_SRDF = "robots/panda_description/srdf/panda.srdf"
#: The gripper links removed from the Panda URDF (with every joint that reaches them).
_PANDA_GRIPPER = ("panda_hand", "panda_hand_tcp", "panda_leftfinger", "panda_rightfinger")

#: Pose of each hand's root frame in the flange frame ``(xyz m, rpy rad)``, the hand's mounting face
#: ``ADAPTER`` (or more) past the flange, the yaw chosen so that no finger reaches the arm's proxies
#: at the neutral arm over the preshapes and random hand configurations (``tests/test_robots_arm.py``):
#:
#: * allegro: mounted at its wrist, ``palm_link`` fingers along the flange's +z, the palm box's
#:   proximal face (z = -0.095) 10 mm past the flange; yaw 90 degrees (at 0 the thumb base reaches
#:   link 7);
#: * leap: mounted on the back of the palm (as the LEAP hand's own mount plate), ``palm_lower``'s
#:   palm normal (-z) along the flange's +z (roll 180 degrees), the palm centre on the flange axis,
#:   the dorsal face (z = +0.0113) on a 38.7 mm standoff (the thumb swings behind the palm: at
#:   18.7 mm it reached link 7);
#: * realhand_l6: ``hand_base_link`` fingers along +z from its base plate at z = 0;
#: * shadow: ``forearm`` fingers along +z from the forearm's base at z = 0.
MOUNTS = {
    "allegro": ((0.0, 0.0, 0.105), (0.0, 0.0, np.pi / 2)),
    "leap": ((0.048, -0.0365, 0.05), (np.pi, 0.0, 0.0)),
    "realhand_l6": ((0.0, 0.0, 0.01), (0.0, 0.0, 0.0)),
    "shadow": ((0.0, 0.0, 0.01), (0.0, 0.0, 0.0)),
}
ADAPTER = 0.01
"""Thickness (m) of the adapter plate between the flange and a hand (in :data:`MOUNTS`)."""

#: Joint-impedance gains of libfranka's ``joint_impedance_control`` example (N m/rad, N m s/rad):
#: the MuJoCo export's arm servos.
_PANDA_KP = (600.0, 600.0, 600.0, 600.0, 250.0, 150.0, 50.0)
_PANDA_KV = (50.0, 50.0, 50.0, 20.0, 20.0, 20.0, 10.0)
#: The SRDF's ``default`` group state (rad): elbow up, flange pointing down.
_PANDA_NEUTRAL = (0.0, -0.785398, 0.0, -2.35619, 0.0, 1.5707, 0.785398)


@dataclass(frozen=True, eq=False)
class ArmDescription:
    """A serial arm ready to carry a hand.

    Attributes
    ----------
    name : str
    model : pinocchio.Model
        The arm alone (no gripper); every joint revolute with limits.
    flange : str
        The frame a hand is mounted on.
    base_link : str
        The arm's root link (bolted to the world).
    shapes : tuple of CollisionShape
        Capsule proxies of the links' collision meshes (module docstring).
    disabled_pairs : tuple of (str, str)
        Link pairs the arm's SRDF declares never or always in contact (not checked).
    q_neutral : (n,) ndarray
    kp, kv : (n,) ndarray
        Servo gains of the MuJoCo export (N m/rad, N m s/rad).
    """

    name: str
    model: pin.Model
    flange: str
    base_link: str
    shapes: tuple[CollisionShape, ...]
    disabled_pairs: tuple[tuple[str, str], ...]
    q_neutral: np.ndarray
    kp: np.ndarray
    kv: np.ndarray

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(self.model.names[1:])

    @property
    def nq(self) -> int:
        return self.model.nq


def check_arm(name: str) -> str:
    """``name`` if it is a known arm; a ValueError listing :data:`ARMS` otherwise."""
    if name not in ARMS:
        raise ValueError(f"unknown arm {name!r}; known arms: {', '.join(ARMS)}")
    return name


def mount_of(hand_name: str) -> pin.SE3:
    """Pose of hand ``hand_name``'s root frame in the flange frame (:data:`MOUNTS`)."""
    if hand_name not in MOUNTS:
        raise ValueError(f"no mount for hand {hand_name!r}; hands with a mount: {', '.join(MOUNTS)}")
    xyz, rpy = MOUNTS[hand_name]
    return se3_from_xyz_rpy(xyz, rpy)


def _enclosing_capsule(V: np.ndarray, axis: np.ndarray) -> tuple[float, float, np.ndarray, np.ndarray]:
    """The smallest capsule along ``axis`` containing the points ``V``: (volume, radius, centre, axis)."""
    a = axis / np.linalg.norm(axis)
    u = np.cross(a, [1.0, 0.0, 0.0])
    if np.linalg.norm(u) < 1e-6:
        u = np.cross(a, [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    w = np.cross(a, u)
    t, pu, pw = V @ a, V @ u, V @ w
    c = minimize(lambda c: np.max(np.hypot(pu - c[0], pw - c[1])),
                 [0.5 * (pu.max() + pu.min()), 0.5 * (pw.max() + pw.min())], method="Nelder-Mead",
                 options={"xatol": 1e-7, "fatol": 1e-8}).x
    rho = np.hypot(pu - c[0], pw - c[1])
    r = float(rho.max()) + 1e-6
    h = np.sqrt(np.maximum(r**2 - rho**2, 0.0))
    lo, hi = np.min(t + h), np.max(t - h)  # every point within r of the segment [lo, hi]
    if lo > hi:
        lo = hi = 0.5 * (lo + hi)
    centre = c[0] * u + c[1] * w + 0.5 * (lo + hi) * a
    return float(np.pi * r * r * (hi - lo) + 4.0 / 3.0 * np.pi * r**3), r, centre, a * (hi - lo)


def capsule_cover(vertices: np.ndarray, n: int = 2) -> list[tuple[Capsule, pin.SE3]]:
    """``n`` (1 or 2) capsules whose union contains ``vertices`` ((k, 3), one frame): two-means
    clusters, each covered by its smallest enclosing capsule along six candidate axes (module
    docstring). Returns (shape, placement of the capsule frame, z along its axis)."""
    V = np.asarray(vertices, dtype=float)
    labels = np.zeros(len(V), dtype=int)
    if n == 2:
        principal = np.linalg.eigh(np.cov(V.T))[1][:, -1]
        t = (V - V.mean(0)) @ principal
        centres = V[[t.argmin(), t.argmax()]]
        for _ in range(50):
            labels = np.argmin(((V[:, None] - centres[None]) ** 2).sum(-1), axis=1)
            centres = np.array([V[labels == k].mean(0) for k in range(2)])
    out = []
    for k in range(n):
        part = V[labels == k]
        axes = list(np.linalg.eigh(np.cov(part.T))[1].T) + list(np.eye(3))
        _, r, centre, seg = min((_enclosing_capsule(part, ax) for ax in axes), key=lambda c: c[0])
        length = float(np.linalg.norm(seg))
        z = seg / length if length > 1e-9 else np.array([0.0, 0.0, 1.0])
        x = np.cross(z, [1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.cross(z, [0.0, 1.0, 0.0])
        x /= np.linalg.norm(x)
        out.append((Capsule(r, length), pin.SE3(np.column_stack([x, np.cross(z, x), z]), centre)))
    return out


def _strip(urdf_text: str, links: tuple[str, ...]) -> str:
    """The URDF text without ``links`` and the joints whose child is one of them."""
    root = ET.fromstring(urdf_text)
    for element in list(root):
        name = element.get("name") if element.tag == "link" else None
        if element.tag == "joint":
            name = element.find("child").get("link")
        if name in links:
            root.remove(element)
    return ET.tostring(root, encoding="unicode")


def _mesh_paths(urdf_path, urdf_text: str) -> dict[str, str]:
    """Collision mesh file of each link (``package://example-robot-data/...`` resolved in the wheel)."""
    share = urdf_path.parents[4]  # <share>/example-robot-data/robots/panda_description/urdf/panda.urdf
    out = {}
    for link in ET.fromstring(urdf_text).iter("link"):
        mesh = link.find("collision/geometry/mesh")
        if mesh is not None:
            out[link.get("name")] = str(share / mesh.get("filename").replace("package://", ""))
    return out


def _srdf_disabled(path) -> tuple[tuple[str, str], ...]:
    root = ET.parse(path).getroot()
    return tuple((d.get("link1"), d.get("link2")) for d in root.iter("disable_collisions"))


@functools.cache
def arm_description(name: str = "panda") -> ArmDescription:
    """The arm ``name`` (:data:`ARMS`), read from the installed ``example-robot-data`` wheel (cached)."""
    import trimesh

    check_arm(name)
    urdf = package_file("example-robot-data", _PANDA_URDF)
    text = urdf.read_text()
    stripped = _strip(text, _PANDA_GRIPPER)
    model = pin.buildModelFromXML(stripped)
    shapes = []
    for link, mesh_file in _mesh_paths(urdf, stripped).items():
        vertices = np.asarray(trimesh.load(mesh_file, force="mesh").vertices)
        for k, (capsule, placement) in enumerate(capsule_cover(vertices, 2)):
            shapes.append(CollisionShape(f"{link}_{k}", link, placement, capsule))
    disabled = tuple(p for p in _srdf_disabled(package_file("example-robot-data", _PANDA_SRDF))
                     if not set(p) & set(_PANDA_GRIPPER))
    return ArmDescription(name=name, model=model, flange="panda_link8", base_link="panda_link0",
                          shapes=tuple(shapes), disabled_pairs=disabled, q_neutral=np.array(_PANDA_NEUTRAL),
                          kp=np.array(_PANDA_KP), kv=np.array(_PANDA_KV))
