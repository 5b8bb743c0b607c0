"""Primitive objects: a :mod:`firmopt.geometry` primitive with a mass, a name and a record.

Every primitive is centred at its centre of mass (uniform density) with its symmetry axes on the
object axes; the axis of rotational symmetry of the cylinder and the capsule is **z**. Geometry
(signed distance, Coal shape, tessellation, volume, inertia per mass) comes from the shape
:attr:`Primitive.shape`; the signed distance is its exact Euclidean one written once as a CasADi
expression (:mod:`firmopt.geometry.sdf`, where its smoothness is described) and compiled to a
``casadi.Function``, and the numerical queries (``signed_distance``, ``normal``) evaluate the same
compiled function, so the NLP and the checks see one formula.
"""

from __future__ import annotations

import abc
import dataclasses
from functools import cached_property

import casadi as ca
import numpy as np

from firmopt import geometry
from firmopt.validation import check_positive

from .base import Object, resolve_mass

__all__ = ["Primitive", "Sphere", "Box", "Cylinder", "Capsule"]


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
    #: The geometry of the object (object frame), built from the dimensions.
    shape: geometry.Primitive = dataclasses.field(init=False, compare=False, repr=False)

    def __post_init__(self) -> None:
        for key, value in self.dims().items():
            if not isinstance(value, tuple):  # Box.extents is validated and stored by Box
                object.__setattr__(self, key, check_positive(value, f"{type(self).__name__}.{key}", "m"))
        object.__setattr__(self, "shape", self._make_shape())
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
    def _make_shape(self) -> geometry.Primitive:
        """The geometry primitive of the (validated) dimensions."""

    # record
    @property
    def kind(self) -> str:
        return self.shape.kind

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
    def volume(self) -> float:
        return self.shape.volume

    @property
    def inertia(self) -> np.ndarray:
        return np.diag(self.mass * self.shape.inertia_per_mass())

    # geometry (``extents``: Box's field, the shape's bounding box for the others)
    @property
    def bounding_radius(self) -> float:
        return self.shape.bounding_radius

    @cached_property
    def mesh(self):
        return self.shape.to_trimesh("fine")

    @property
    def collision_meshes(self) -> list:
        return [self.mesh]

    @property
    def collision_shapes(self) -> tuple:
        return (self.shape,)

    @cached_property
    def collision_geometries(self) -> tuple:
        return (self.shape.coal_geometry(),)

    def sdf_expression(self, p):
        """Signed distance as a CasADi expression of the point ``p`` (3x1)."""
        return self.shape.sdf(p)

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
        """Analytic SX function ``sdf(p[3]) -> sdf`` (exact derivatives by AD).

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

    def _make_shape(self) -> geometry.Sphere:
        return geometry.Sphere(self.radius)

    @property
    def extents(self) -> np.ndarray:
        return self.shape.extents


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

    def _make_shape(self) -> geometry.Box:
        return geometry.Box(self._extents_key)

    @property
    def half_extents(self) -> np.ndarray:
        """(3,) half side lengths (m)."""
        return self.shape.half_extents


@dataclasses.dataclass(frozen=True, repr=False)
class Cylinder(Primitive):
    """Solid cylinder of ``radius`` and ``height`` (m), axis z, centred at the origin."""

    radius: float
    height: float

    def dims(self) -> dict:
        return {"radius": self.radius, "height": self.height}

    def _make_shape(self) -> geometry.Cylinder:
        return geometry.Cylinder(self.radius, self.height)

    @property
    def extents(self) -> np.ndarray:
        return self.shape.extents


@dataclasses.dataclass(frozen=True, repr=False)
class Capsule(Primitive):
    """Solid capsule: a z-axis segment of ``length`` (m, cylinder part) swept by ``radius`` (m).

    The total height is ``length + 2 * radius``.
    """

    radius: float
    length: float

    def dims(self) -> dict:
        return {"radius": self.radius, "length": self.length}

    def _make_shape(self) -> geometry.Capsule:
        return geometry.Capsule(self.radius, self.length)

    @property
    def extents(self) -> np.ndarray:
        return self.shape.extents
