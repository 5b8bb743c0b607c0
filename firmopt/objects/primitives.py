"""Geometric primitives with analytic signed distances as CasADi expressions.

Every primitive is centred at its centre of mass (uniform density) with its symmetry axes on the
object axes; the axis of rotational symmetry of the cylinder and the capsule is **z**.

Signed distances are the exact Euclidean ones, written once as CasADi expressions (the pure
functions ``sphere_sdf`` ... below) and compiled to ``casadi.Function``; the numerical queries
(``signed_distance``, ``normal``) evaluate the same compiled function, so the NLP and the checks
see one formula.

Smoothness (what Ipopt sees)
----------------------------
- ``Sphere``: C-infinity except at the centre.
- ``Capsule``: C1 everywhere except on its axis segment; the Hessian jumps on the planes
  ``z = +-length/2`` (cylinder part / cap part).
- ``Box``, ``Cylinder``: outside the solid the exact distance to a convex set is C1 (its level
  sets at distance r > 0 are rounded, so a fingertip sphere centre at signed distance = radius
  moves on a C1 surface; the Hessian jumps where the closest feature changes from face to
  edge/vertex); inside, the gradient is discontinuous on the medial planes and on the surface
  edges the normal jumps.

No expression has a NaN derivative: norms are ``sqrt(fmax(|v|^2, tiny^2))`` (``tiny`` = 1e-12 m),
whose gradient is zero, not NaN, at ``v = 0``.
"""

from __future__ import annotations

import abc
import dataclasses
import math
from functools import cached_property

import casadi as ca
import numpy as np
import trimesh

from .base import Object, check_positive, resolve_mass

__all__ = [
    "Primitive",
    "Sphere",
    "Box",
    "Cylinder",
    "Capsule",
    "safe_norm",
    "sphere_sdf",
    "box_sdf",
    "cylinder_sdf",
    "capsule_sdf",
]

_TINY = 1e-12  # m: floor of every norm, keeps derivatives finite at 0


# -- the math (pure functions on CasADi symbols: SX, MX or DM) ----------------------------------
def safe_norm(v):
    """Euclidean norm floored at 1e-12 with a finite (zero) derivative at ``v = 0``."""
    return ca.sqrt(ca.fmax(ca.sumsqr(v), _TINY**2))


def _box_sdf_from_offsets(q):
    """Exact box distance from the per-axis offsets ``q = |p| - half_extents`` (any dimension)."""
    return safe_norm(ca.fmax(q, 0)) + ca.fmin(ca.mmax(q), 0)


def sphere_sdf(p, radius: float):
    """Signed distance of a sphere of ``radius`` centred at the origin."""
    return safe_norm(p) - radius


def box_sdf(p, half_extents):
    """Signed distance of an axis-aligned box with ``half_extents`` (3,) centred at the origin."""
    return _box_sdf_from_offsets(ca.fabs(p) - ca.DM(half_extents))


def cylinder_sdf(p, radius: float, half_height: float):
    """Signed distance of a z-axis cylinder (``radius``, ``half_height``) centred at the origin."""
    q = ca.vertcat(safe_norm(p[:2]) - radius, ca.fabs(p[2]) - half_height)
    return _box_sdf_from_offsets(q)


def capsule_sdf(p, radius: float, half_length: float):
    """Signed distance of a z-axis capsule: segment ``[-half_length, half_length]`` swept by ``radius``."""
    z = ca.fmin(ca.fmax(p[2], -half_length), half_length)
    return safe_norm(p - ca.vertcat(0, 0, z)) - radius


# -- the records --------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True, kw_only=True, repr=False)
class Primitive(Object):
    """Common record fields and behaviour of the primitives (the dimensions live in subclasses).

    Parameters (keyword-only, shared by every primitive)
    -----------------------------------------------------
    mass : float, optional
        kg; when given, ``density`` is derived from it.
    density : float
        kg/m^3, used when ``mass`` is None (default 1000, water).
    name : str, optional
        Defaults to the kind (``"sphere"``...).
    id : str, optional
        Defaults to a canonical string ``kind(dim=value,...,mass=value)`` that ``from_id`` parses.
    stand_in : bool
        True when the primitive stands in for a real object (presets of YCB objects).
    note : str
        Free text carried in the record (e.g. where stand-in dimensions come from).
    """

    mass: float | None = None
    density: float = dataclasses.field(default=1000.0, compare=False)  # derived once mass is set
    name: str | None = None
    id: str | None = None
    stand_in: bool = False
    note: str = ""

    def __post_init__(self) -> None:
        for key, value in self.dims().items():
            if isinstance(value, tuple):  # Box.extents, validated and stored by Box
                for v in value:
                    check_positive(f"{type(self).__name__}.{key}", v)
            else:
                object.__setattr__(self, key, check_positive(f"{type(self).__name__}.{key}", value))
        mass, density = resolve_mass(self.volume, self.mass, self.density)
        object.__setattr__(self, "mass", mass)
        object.__setattr__(self, "density", density)
        if self.name is None:
            object.__setattr__(self, "name", self.kind)
        if self.id is None:
            object.__setattr__(self, "id", self.canonical_id())

    # subclass interface
    @abc.abstractmethod
    def dims(self) -> dict:
        """The defining dimensions, ``{field: value}`` in SI units."""

    @abc.abstractmethod
    def sdf_expression(self, p):
        """Signed distance as a CasADi expression of the point ``p`` (3x1)."""

    @abc.abstractmethod
    def _principal_inertia_per_mass(self) -> np.ndarray:
        """Principal moments (3,) about the centre of mass divided by the mass, m^2."""

    @abc.abstractmethod
    def _coal_geometry(self):
        """The exact Coal shape in the object frame."""

    @abc.abstractmethod
    def _make_mesh(self) -> trimesh.Trimesh:
        """A fine tessellation of the surface (object frame)."""

    # record
    @property
    def kind(self) -> str:
        return type(self).__name__.lower()

    def canonical_id(self) -> str:
        """``kind(dim=value,...,mass=value)`` with exact float reprs (``from_id`` inverts it)."""
        parts = [f"{k}={_fmt(v)}" for k, v in self.dims().items()] + [f"mass={self.mass!r}"]
        return f"{self.kind}({','.join(parts)})"

    def to_dict(self) -> dict:
        dims = {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.dims().items()}
        return {
            "kind": self.kind,
            **dims,
            "mass": self.mass,
            "density": self.density,
            "name": self.name,
            "id": self.id,
            "stand_in": self.stand_in,
            "note": self.note,
        }

    # mass properties
    @property
    def inertia(self) -> np.ndarray:
        return np.diag(self.mass * self._principal_inertia_per_mass())

    # geometry
    @cached_property
    def mesh(self) -> trimesh.Trimesh:
        return self._make_mesh()

    @property
    def collision_meshes(self) -> list:
        return [self.mesh]

    @cached_property
    def collision_geometries(self) -> tuple:
        return (self._coal_geometry(),)

    @cached_property
    def _sdf_and_gradient(self) -> ca.Function:
        p = ca.SX.sym("p", 3)
        d = self.sdf_expression(p)
        return ca.Function(f"sdf_grad_{self.kind}", [p], [d, ca.gradient(d, p)])

    def _distance_and_normal(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        d, g = self._sdf_and_gradient(points.T)
        d = np.asarray(d).ravel()
        g = np.asarray(g).T.reshape(-1, 3)
        length = np.linalg.norm(g, axis=1)
        degenerate = length < 0.5  # the gradient of an exact SDF is a unit vector almost everywhere
        g[degenerate] = (0.0, 0.0, 1.0)
        length[degenerate] = 1.0
        return d, g / length[:, None]

    def casadi_sdf(self, backend: str | None = None) -> ca.Function:
        """Analytic SX function ``sdf(p[3]) -> sdf`` (exact derivatives by AD; smoothness above).

        Parameters
        ----------
        backend : {None, "analytic"}
            Primitives have a single (analytic) back end.
        """
        if backend not in (None, "analytic"):
            raise ValueError(f"backend for a primitive must be None or 'analytic', got {backend!r}")
        p = ca.SX.sym("p", 3)
        return ca.Function(f"sdf_{self.kind}", [p], [self.sdf_expression(p)], ["p"], ["sdf"])


def _fmt(value) -> str:
    if isinstance(value, tuple):
        return "[" + ",".join(repr(float(v)) for v in value) + "]"
    return repr(float(value))


@dataclasses.dataclass(frozen=True, repr=False)
class Sphere(Primitive):
    """Solid sphere of ``radius`` (m) centred at the origin."""

    radius: float

    def dims(self) -> dict:
        return {"radius": self.radius}

    @property
    def volume(self) -> float:
        return 4.0 / 3.0 * math.pi * self.radius**3

    def _principal_inertia_per_mass(self) -> np.ndarray:
        return np.full(3, 0.4 * self.radius**2)

    def sdf_expression(self, p):
        return sphere_sdf(p, self.radius)

    @property
    def extents(self) -> np.ndarray:
        return np.full(3, 2.0 * self.radius)

    @property
    def bounding_radius(self) -> float:
        return float(self.radius)

    def _coal_geometry(self):
        import coal

        return coal.Sphere(float(self.radius))

    def _make_mesh(self) -> trimesh.Trimesh:
        return trimesh.creation.icosphere(subdivisions=4, radius=self.radius)


@dataclasses.dataclass(frozen=True, repr=False)
class Box(Primitive):
    """Solid box with full side lengths ``extents = (x, y, z)`` (m) along the object axes."""

    extents: np.ndarray = dataclasses.field(compare=False)  # compared through _extents_key
    _extents_key: tuple = dataclasses.field(init=False, repr=False, default=())

    def __post_init__(self) -> None:
        try:
            ext = np.array(self.extents, dtype=float).ravel()
        except (TypeError, ValueError):
            ext = np.empty(0)
        if ext.shape != (3,):
            raise ValueError(f"Box.extents must be three side lengths (x, y, z) in m, got {self.extents!r}")
        ext.flags.writeable = False
        object.__setattr__(self, "extents", ext)
        object.__setattr__(self, "_extents_key", tuple(float(v) for v in ext))
        super().__post_init__()

    def dims(self) -> dict:
        return {"extents": self._extents_key}

    @property
    def half_extents(self) -> np.ndarray:
        return 0.5 * np.asarray(self.extents)

    @property
    def volume(self) -> float:
        x, y, z = self._extents_key
        return x * y * z

    def _principal_inertia_per_mass(self) -> np.ndarray:
        x2, y2, z2 = np.square(self.extents)
        return np.array([y2 + z2, x2 + z2, x2 + y2]) / 12.0

    def sdf_expression(self, p):
        return box_sdf(p, self.half_extents)

    @property
    def bounding_radius(self) -> float:
        return float(np.linalg.norm(self.half_extents))

    def _coal_geometry(self):
        import coal

        return coal.Box(*self._extents_key)

    def _make_mesh(self) -> trimesh.Trimesh:
        return trimesh.creation.box(extents=self.extents)


@dataclasses.dataclass(frozen=True, repr=False)
class Cylinder(Primitive):
    """Solid cylinder of ``radius`` and ``height`` (m), axis z, centred at the origin."""

    radius: float
    height: float

    def dims(self) -> dict:
        return {"radius": self.radius, "height": self.height}

    @property
    def volume(self) -> float:
        return math.pi * self.radius**2 * self.height

    def _principal_inertia_per_mass(self) -> np.ndarray:
        r2, h2 = self.radius**2, self.height**2
        return np.array([(3 * r2 + h2) / 12.0, (3 * r2 + h2) / 12.0, r2 / 2.0])

    def sdf_expression(self, p):
        return cylinder_sdf(p, self.radius, 0.5 * self.height)

    @property
    def extents(self) -> np.ndarray:
        return np.array([2 * self.radius, 2 * self.radius, self.height], dtype=float)

    @property
    def bounding_radius(self) -> float:
        return math.hypot(self.radius, 0.5 * self.height)

    def _coal_geometry(self):
        import coal

        return coal.Cylinder(float(self.radius), float(self.height))

    def _make_mesh(self) -> trimesh.Trimesh:
        return trimesh.creation.cylinder(radius=self.radius, height=self.height, sections=96)


@dataclasses.dataclass(frozen=True, repr=False)
class Capsule(Primitive):
    """Solid capsule: a z-axis segment of ``length`` (m, cylinder part) swept by ``radius`` (m).

    The total height is ``length + 2 * radius``.
    """

    radius: float
    length: float

    def dims(self) -> dict:
        return {"radius": self.radius, "length": self.length}

    @property
    def volume(self) -> float:
        r, length = self.radius, self.length
        return math.pi * r**2 * length + 4.0 / 3.0 * math.pi * r**3

    def _principal_inertia_per_mass(self) -> np.ndarray:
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

    def sdf_expression(self, p):
        return capsule_sdf(p, self.radius, 0.5 * self.length)

    @property
    def extents(self) -> np.ndarray:
        return np.array([2 * self.radius, 2 * self.radius, self.length + 2 * self.radius])

    @property
    def bounding_radius(self) -> float:
        return 0.5 * self.length + self.radius

    def _coal_geometry(self):
        import coal

        return coal.Capsule(float(self.radius), float(self.length))

    def _make_mesh(self) -> trimesh.Trimesh:
        return trimesh.creation.capsule(height=self.length, radius=self.radius, count=[96, 96])
