"""Shape types of every layer: primitives with one size convention, and convex mesh pieces.

Sizes are **full lengths**, as in Coal, URDF and trimesh: ``Sphere(radius)``, ``Box(extents)``
(full side lengths along the shape's x, y, z), ``Cylinder(radius, length)`` and
``Capsule(radius, length)`` with ``length`` the length of the cylindrical part along the shape's
z axis (a capsule adds two hemispherical caps). Every shape is centred at its frame's origin with
its symmetry axes on the frame axes. :class:`ConvexMesh` is a convex polyhedron given by its
triangulated surface (an object's collision piece).

Callers dispatch by method, never on a kind string: each shape gives its Coal geometry, bounding
radius, surface tessellation, MuJoCo geom (the half sizes MuJoCo wants are computed here only) and
the lowest point along world z for a placement; the primitives also their analytic signed distance
(:mod:`firmopt.geometry.sdf`), their support function as a rounded box
(:mod:`firmopt.geometry.support`), the same lowest point as SX rows, volume and inertia.
``kind`` and ``size`` are the description-file notation (``hand.toml``, :func:`primitive`).
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass, field
from typing import ClassVar, Sequence

import casadi as ca
import numpy as np

from firmopt.validation import check_choice, check_positive

from .sdf import box_sdf, capsule_sdf, cylinder_sdf, sphere_sdf
from .support import support_width, support_width_numeric

__all__ = ["Shape", "Primitive", "Sphere", "Box", "Cylinder", "Capsule", "ConvexMesh", "PRIMITIVES", "DETAILS",
           "primitive"]

#: Tessellations of :meth:`Shape.to_trimesh`: ``"fine"`` (objects: drawing, simulation, Coal
#: pieces) and ``"coarse"`` (the matplotlib drawing of a whole hand).
DETAILS = ("fine", "coarse")


def _mjt():
    import mujoco

    return mujoco.mjtGeom


class Shape(abc.ABC):
    """A rigid shape in its own frame (see the module docstring for the conventions).

    Every shape also has ``extents``: the full side lengths (3,) of its axis-aligned bounding box
    in its frame (m; the defining field of a :class:`Box`).
    """

    #: Name in description files and MuJoCo (``"sphere"``, ``"box"``, ``"cylinder"``, ``"capsule"``, ``"mesh"``).
    kind: ClassVar[str]

    @abc.abstractmethod
    def coal_geometry(self):
        """A new ``coal.CollisionGeometry`` of the shape (exact Coal primitive or ``coal.Convex``)."""

    @property
    @abc.abstractmethod
    def bounding_radius(self) -> float:
        """Radius of the smallest sphere about the shape's origin that contains it (m)."""

    @abc.abstractmethod
    def to_trimesh(self, detail: str = "fine"):
        """``trimesh.Trimesh`` of the surface in the shape frame (``detail`` one of :data:`DETAILS`)."""

    @property
    @abc.abstractmethod
    def mj_type(self):
        """The ``mujoco.mjtGeom`` of the shape."""

    @property
    @abc.abstractmethod
    def mj_size(self) -> np.ndarray:
        """(3,) MuJoCo geom ``size`` (half sizes; zeros for a mesh, whose size is its vertices)."""

    @abc.abstractmethod
    def lowest_z(self, position: np.ndarray, rotation: np.ndarray) -> float:
        """Lowest world z of the shape placed at ``position`` (3,) with ``rotation`` (3, 3)."""


class Primitive(Shape):
    """A primitive: analytic signed distance, rounded-box support function, volume and inertia."""

    @property
    @abc.abstractmethod
    def size(self) -> tuple[float, ...]:
        """The description-file size (full lengths, m): sphere ``(r,)``, box ``(lx, ly, lz)``,
        cylinder and capsule ``(r, length)``."""

    @property
    @abc.abstractmethod
    def volume(self) -> float:
        """Enclosed volume, m^3."""

    @abc.abstractmethod
    def inertia_per_mass(self) -> np.ndarray:
        """Principal moments (3,) about the centre at uniform density divided by the mass, m^2."""

    @abc.abstractmethod
    def sdf(self, p):
        """Exact signed distance (> 0 outside) as a CasADi expression of the point ``p`` (3x1)."""

    @abc.abstractmethod
    def rounded_box(self) -> tuple[np.ndarray, float]:
        """The shape as a rounded box: half extents ``h`` (3,) and rounding radius ``r`` (m).

        Exact for boxes, spheres and capsules; a cylinder is its circumscribed box (its support is
        over-estimated by at most ``(sqrt 2 - 1) r``).
        """

    @abc.abstractmethod
    def lowest_z_rows(self, position, rotation):
        """:meth:`lowest_z` as SX rows (their minimum is the lowest z; one row per sphere and box,
        two for the ends of a capsule or cylinder), for an SX ``position`` (3x1) and ``rotation`` (3x3)."""

    def support_width(self, rotation, axis):
        """SX support half-width along the unit ``axis`` for ``rotation`` (smoothed, never below
        the exact width; :func:`firmopt.geometry.support.support_width`)."""
        h, r = self.rounded_box()
        return support_width(rotation, axis, h, r)

    def support_width_numeric(self, rotation: np.ndarray, axis: np.ndarray, smooth: bool = True) -> float:
        """:meth:`support_width` in numpy (``smooth=False``: the exact width of the rounded box)."""
        h, r = self.rounded_box()
        return support_width_numeric(rotation, axis, h, r, smooth)


@dataclass(frozen=True)
class Sphere(Primitive):
    """Sphere of ``radius`` (m)."""

    radius: float
    kind: ClassVar[str] = "sphere"

    def __post_init__(self):
        object.__setattr__(self, "radius", check_positive(self.radius, "Sphere.radius", "m"))

    @property
    def size(self) -> tuple[float, ...]:
        return (self.radius,)

    @property
    def volume(self) -> float:
        return 4.0 / 3.0 * math.pi * self.radius**3

    def inertia_per_mass(self) -> np.ndarray:
        return np.full(3, 0.4 * self.radius**2)

    def sdf(self, p):
        return sphere_sdf(p, self.radius)

    def rounded_box(self) -> tuple[np.ndarray, float]:
        return np.zeros(3), self.radius

    @property
    def bounding_radius(self) -> float:
        return float(self.radius)

    @property
    def extents(self) -> np.ndarray:
        return np.full(3, 2.0 * self.radius)

    def coal_geometry(self):
        import coal

        return coal.Sphere(float(self.radius))

    def to_trimesh(self, detail: str = "fine"):
        import trimesh

        subdivisions = 4 if check_choice(detail, "detail", DETAILS) == "fine" else 2
        return trimesh.creation.icosphere(subdivisions=subdivisions, radius=self.radius)

    @property
    def mj_type(self):
        return _mjt().mjGEOM_SPHERE

    @property
    def mj_size(self) -> np.ndarray:
        return np.array([self.radius, 0.0, 0.0])

    def lowest_z(self, position: np.ndarray, rotation: np.ndarray) -> float:
        return position[2] - self.radius

    def lowest_z_rows(self, position, rotation):
        return ca.vertcat(position[2] - self.radius)


@dataclass(frozen=True)
class Box(Primitive):
    """Box with full side lengths ``extents = (lx, ly, lz)`` (m) along the shape axes."""

    extents: tuple[float, float, float]
    kind: ClassVar[str] = "box"

    def __post_init__(self):
        try:
            values = tuple(float(v) for v in np.asarray(self.extents, dtype=float).ravel())
        except (TypeError, ValueError):
            values = ()
        if len(values) != 3:
            raise ValueError(f"Box.extents must be three side lengths (x, y, z) in m, got {self.extents!r}")
        object.__setattr__(self, "extents", tuple(check_positive(v, "Box.extents", "m") for v in values))

    @property
    def size(self) -> tuple[float, ...]:
        return self.extents

    @property
    def half_extents(self) -> np.ndarray:
        """(3,) half side lengths (m)."""
        return 0.5 * np.asarray(self.extents)

    @property
    def volume(self) -> float:
        x, y, z = self.extents
        return x * y * z

    def inertia_per_mass(self) -> np.ndarray:
        x2, y2, z2 = np.square(self.extents)
        return np.array([y2 + z2, x2 + z2, x2 + y2]) / 12.0

    def sdf(self, p):
        return box_sdf(p, self.half_extents)

    def rounded_box(self) -> tuple[np.ndarray, float]:
        return np.asarray(self.extents) / 2.0, 0.0

    @property
    def bounding_radius(self) -> float:
        return float(np.linalg.norm(self.half_extents))

    def coal_geometry(self):
        import coal

        return coal.Box(*self.extents)

    def to_trimesh(self, detail: str = "fine"):
        import trimesh

        check_choice(detail, "detail", DETAILS)
        return trimesh.creation.box(extents=self.extents)

    @property
    def mj_type(self):
        return _mjt().mjGEOM_BOX

    @property
    def mj_size(self) -> np.ndarray:
        return self.half_extents

    def lowest_z(self, position: np.ndarray, rotation: np.ndarray) -> float:
        return position[2] - float(np.sum(0.5 * np.asarray(self.extents) * np.abs(rotation[2, :])))

    def lowest_z_rows(self, position, rotation):
        half = np.asarray(self.extents) / 2.0
        reach = sum(half[a] * ca.fabs(rotation[2, a]) for a in range(3))
        return ca.vertcat(position[2] - reach)


class _Axial(Primitive):
    """Common parts of the z-axis primitives ``(radius, length)``."""

    radius: float
    length: float

    def __post_init__(self):
        name = type(self).__name__
        object.__setattr__(self, "radius", check_positive(self.radius, f"{name}.radius", "m"))
        object.__setattr__(self, "length", check_positive(self.length, f"{name}.length", "m"))

    @property
    def size(self) -> tuple[float, ...]:
        return (self.radius, self.length)

    @property
    def mj_size(self) -> np.ndarray:
        return np.array([self.radius, self.length / 2, 0.0])

    def lowest_z(self, position: np.ndarray, rotation: np.ndarray) -> float:
        r, length = self.radius, self.length
        return min(position[2] + sgn * 0.5 * length * rotation[2, 2] for sgn in (-1.0, 1.0)) - r

    def lowest_z_rows(self, position, rotation):
        r, length = self.radius, self.length
        return ca.vertcat(*[position[2] + sgn * 0.5 * length * rotation[2, 2] - r for sgn in (-1.0, 1.0)])


@dataclass(frozen=True)
class Cylinder(_Axial):
    """Cylinder of ``radius`` and ``length`` (m) along the shape's z axis."""

    radius: float
    length: float
    kind: ClassVar[str] = "cylinder"

    @property
    def volume(self) -> float:
        return math.pi * self.radius**2 * self.length

    def inertia_per_mass(self) -> np.ndarray:
        r2, h2 = self.radius**2, self.length**2
        return np.array([(3 * r2 + h2) / 12.0, (3 * r2 + h2) / 12.0, r2 / 2.0])

    def sdf(self, p):
        return cylinder_sdf(p, self.radius, 0.5 * self.length)

    def rounded_box(self) -> tuple[np.ndarray, float]:
        return np.array([self.radius, self.radius, self.length / 2.0]), 0.0

    @property
    def bounding_radius(self) -> float:
        return math.hypot(self.radius, 0.5 * self.length)

    @property
    def extents(self) -> np.ndarray:
        return np.array([2 * self.radius, 2 * self.radius, self.length], dtype=float)

    def coal_geometry(self):
        import coal

        return coal.Cylinder(float(self.radius), float(self.length))

    def to_trimesh(self, detail: str = "fine"):
        import trimesh

        sections = 96 if check_choice(detail, "detail", DETAILS) == "fine" else 16
        return trimesh.creation.cylinder(radius=self.radius, height=self.length, sections=sections)

    @property
    def mj_type(self):
        return _mjt().mjGEOM_CYLINDER


@dataclass(frozen=True)
class Capsule(_Axial):
    """Capsule: a z-axis segment of ``length`` (m, the cylindrical part) swept by ``radius`` (m);
    the total height is ``length + 2 radius``."""

    radius: float
    length: float
    kind: ClassVar[str] = "capsule"

    @property
    def volume(self) -> float:
        r, length = self.radius, self.length
        return math.pi * r**2 * length + 4.0 / 3.0 * math.pi * r**3

    def inertia_per_mass(self) -> np.ndarray:
        r, length = self.radius, self.length
        m_cyl = math.pi * r**2 * length / self.volume  # mass fractions of the two parts
        m_caps = 1.0 - m_cyl  # both hemispheres together
        axial = m_cyl * r**2 / 2 + m_caps * 2 * r**2 / 5
        # hemispheres: own inertia 2/5 r^2 (about their common centre) moved to their centroids
        # at 3r/8 from the flat face, then to the capsule centre at length/2 + 3r/8 (parallel axes).
        transverse = m_cyl * (length**2 / 12 + r**2 / 4) + m_caps * (
            2 * r**2 / 5 + length**2 / 4 + 3 * length * r / 8
        )
        return np.array([transverse, transverse, axial])

    def sdf(self, p):
        return capsule_sdf(p, self.radius, 0.5 * self.length)

    def rounded_box(self) -> tuple[np.ndarray, float]:
        return np.array([0.0, 0.0, self.length / 2.0]), self.radius

    @property
    def bounding_radius(self) -> float:
        return 0.5 * self.length + self.radius

    @property
    def extents(self) -> np.ndarray:
        return np.array([2 * self.radius, 2 * self.radius, self.length + 2 * self.radius])

    def coal_geometry(self):
        import coal

        return coal.Capsule(float(self.radius), float(self.length))

    def to_trimesh(self, detail: str = "fine"):
        import trimesh

        count = [96, 96] if check_choice(detail, "detail", DETAILS) == "fine" else [12, 12]
        return trimesh.creation.capsule(height=self.length, radius=self.radius, count=count)

    @property
    def mj_type(self):
        return _mjt().mjGEOM_CAPSULE


@dataclass(frozen=True, eq=False)
class ConvexMesh(Shape):
    """A convex polyhedron given by its surface: ``vertices`` (k, 3) in m and ``faces`` (f, 3),
    triangles indexing them (e.g. an object's convex collision piece). Read-only arrays."""

    vertices: np.ndarray = field(repr=False)
    faces: np.ndarray = field(repr=False)
    kind: ClassVar[str] = "mesh"

    def __post_init__(self):
        v = np.array(self.vertices, dtype=float)
        f = np.array(self.faces, dtype=np.int64)
        if v.ndim != 2 or v.shape[1] != 3 or len(v) < 4 or not np.all(np.isfinite(v)):
            raise ValueError(f"ConvexMesh.vertices must be at least 4 finite points of shape (k, 3), got shape {v.shape}")
        if f.ndim != 2 or f.shape[1] != 3 or len(f) < 4 or f.min() < 0 or f.max() >= len(v):
            raise ValueError("ConvexMesh.faces must be at least 4 triangles (f, 3) indexing its vertices")
        v.flags.writeable = False
        f.flags.writeable = False
        object.__setattr__(self, "vertices", v)
        object.__setattr__(self, "faces", f)

    @classmethod
    def from_trimesh(cls, mesh) -> "ConvexMesh":
        """The piece of a convex ``trimesh.Trimesh`` (same frame)."""
        return cls(np.asarray(mesh.vertices), np.asarray(mesh.faces))

    def coal_geometry(self):
        import coal

        points = coal.StdVec_Vec3s()
        for v in self.vertices:
            points.append(v)
        triangles = coal.StdVec_Triangle()
        for a, b, c in self.faces:
            triangles.append(coal.Triangle(int(a), int(b), int(c)))
        return coal.Convex(points, triangles)

    @property
    def bounding_radius(self) -> float:
        return float(np.linalg.norm(self.vertices, axis=1).max())

    @property
    def extents(self) -> np.ndarray:
        return np.ptp(self.vertices, axis=0)

    def to_trimesh(self, detail: str = "fine"):
        import trimesh

        check_choice(detail, "detail", DETAILS)
        return trimesh.Trimesh(self.vertices, self.faces, process=False)

    @property
    def mj_type(self):
        return _mjt().mjGEOM_MESH

    @property
    def mj_size(self) -> np.ndarray:
        return np.zeros(3)

    def lowest_z(self, position: np.ndarray, rotation: np.ndarray) -> float:
        return float(position[2] + (self.vertices @ np.asarray(rotation)[2]).min())


#: The primitive types by description-file kind.
PRIMITIVES: dict[str, type[Primitive]] = {cls.kind: cls for cls in (Sphere, Box, Cylinder, Capsule)}
_N_SIZE = {"sphere": 1, "box": 3, "cylinder": 2, "capsule": 2}


def primitive(kind: str, size: Sequence[float]) -> Primitive:
    """The primitive of a description file's ``kind`` and ``size`` (full lengths, m; see :class:`Primitive.size`).

    Raises
    ------
    ValueError
        Unknown kind (the message lists the kinds), or not the kind's number of positive sizes.
    """
    if kind not in PRIMITIVES:
        raise ValueError(f"kind must be one of {sorted(PRIMITIVES)}, got {kind!r}")
    values = tuple(float(s) for s in size)
    if len(values) != _N_SIZE[kind] or not all(math.isfinite(s) and s > 0 for s in values):
        raise ValueError(f"size of a {kind} must be {_N_SIZE[kind]} positive numbers (metres), got {values}")
    return Box(values) if kind == "box" else PRIMITIVES[kind](*values)
