"""The rigid-object record every other stage codes against, and its input checks.

Conventions: SI units; the **object frame** has its origin at the centre of mass;
the signed distance is positive outside, negative inside (metres); ``normal`` is the **outward**
unit normal, i.e. the gradient of the signed distance (a grasp contact stores the inward normal
``-normal``).
"""

from __future__ import annotations

import abc
from typing import Any

import numpy as np

from firmopt.validation import check_positive

__all__ = ["Object", "as_points", "resolve_mass"]


def resolve_mass(volume: float, mass: float | None, density: float) -> tuple[float, float]:
    """Mass and density of a body of ``volume``: a given ``mass`` wins, else ``density * volume``.

    Returns
    -------
    (mass, density) : tuple of float
        Consistent pair (``mass == density * volume``).
    """
    if mass is not None:
        m = check_positive(mass, "mass", "kg")
        return m, m / volume
    rho = check_positive(density, "density", "kg/m^3")
    return rho * volume, rho


def as_points(points: Any, name: str = "points") -> np.ndarray:
    """Validate query points: an ``(n, 3)`` (or ``(3,)``) finite array, returned as ``(n, 3)`` float.

    Raises
    ------
    ValueError
        Wrong shape, or NaN/inf entries (the message names the first offending rows).
    """
    p = np.asarray(points, dtype=float)
    if p.ndim == 1 and p.shape[0] == 3:
        p = p[None, :]
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"{name} must have shape (n, 3) or (3,), got {np.shape(points)}")
    bad = ~np.isfinite(p).all(axis=1)
    if bad.any():
        rows = np.flatnonzero(bad)[:5].tolist()
        raise ValueError(f"{name} contain NaN or inf values (rows {rows}{'...' if bad.sum() > 5 else ''})")
    return p


def _shape_like(values: np.ndarray, points: Any) -> np.ndarray:
    """Drop the leading axis again when the caller passed a single point of shape (3,)."""
    return values[0] if np.ndim(points) == 1 else values


class Object(abc.ABC):
    """A rigid object described in its own frame (origin at the centre of mass).

    Concrete objects (primitives, meshes) are immutable records; derived geometry (meshes, Coal
    geometries, compiled CasADi functions) is built lazily once per instance.

    Attributes every object provides
    --------------------------------
    name : str
        Human-readable name (``"cylinder"``, ``"006_mustard_bottle"``).
    id : str
        Stable string a ``Grasp`` record stores (``"cylinder"``, ``"ycb:006_mustard_bottle"``);
        ``firmopt.objects.from_id`` rebuilds the object from it.
    stand_in : bool
        True for a primitive standing in for a real object (e.g. the YCB tennis ball as a sphere).
    mass, volume, density : float
        kg, m^3, kg/m^3.
    inertia : (3, 3) ndarray
        Inertia tensor about the centre of mass, object axes, kg m^2.
    mesh : trimesh.Trimesh
        Surface in the object frame (for drawing, simulation, Coal).
    collision_meshes : list of trimesh.Trimesh
        Convex pieces in the object frame (MuJoCo takes convex hulls of meshes; Coal GJK/EPA).
    collision_shapes : tuple of firmopt.geometry.Shape
        The same pieces as geometry shapes (the primitive itself for a primitive object,
        ``ConvexMesh`` pieces for a mesh): what MuJoCo scenes are built from.
    collision_geometries : tuple of coal.CollisionGeometry
        The same pieces as Coal geometries (exact Coal primitives for primitive objects).
    """

    name: str
    id: str
    stand_in: bool

    # -- the record ---------------------------------------------------------------------------

    @property
    @abc.abstractmethod
    def kind(self) -> str:
        """Record kind: ``"sphere"``, ``"box"``, ``"cylinder"``, ``"capsule"`` or ``"mesh"``."""

    @abc.abstractmethod
    def to_dict(self) -> dict:
        """Plain-data record (JSON-serializable); ``firmopt.objects.from_dict`` inverts it."""

    # -- mass properties ----------------------------------------------------------------------
    mass: float
    density: float

    @property
    @abc.abstractmethod
    def volume(self) -> float:
        """Enclosed volume, m^3."""

    @property
    @abc.abstractmethod
    def inertia(self) -> np.ndarray:
        """(3, 3) inertia tensor about the centre of mass in object axes, kg m^2."""

    # -- geometry -----------------------------------------------------------------------------
    @property
    @abc.abstractmethod
    def mesh(self):
        """trimesh.Trimesh of the surface in the object frame."""

    @property
    @abc.abstractmethod
    def collision_meshes(self) -> list:
        """Convex trimesh pieces in the object frame."""

    @property
    @abc.abstractmethod
    def collision_shapes(self) -> tuple:
        """The convex pieces as :mod:`firmopt.geometry` shapes in the object frame."""

    @property
    @abc.abstractmethod
    def collision_geometries(self) -> tuple:
        """Convex Coal geometries in the object frame (same pieces as ``collision_meshes``)."""

    #: Full side lengths (3,) of the axis-aligned bounding box in the object frame, m
    #: (a record field of ``Box``, a property elsewhere).
    extents: np.ndarray

    @property
    def bounding_radius(self) -> float:
        """Largest distance from the centre of mass to a surface point, m."""
        return float(np.linalg.norm(self.mesh.vertices, axis=1).max())

    # -- signed distance ----------------------------------------------------------------------
    @abc.abstractmethod
    def _distance_and_normal(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Signed distances (n,) and outward unit normals (n, 3) at validated points (n, 3)."""

    def signed_distance(self, points) -> np.ndarray:
        """Signed distance (n,) at points (n, 3) in the object frame: > 0 outside, < 0 inside, m."""
        return _shape_like(self._distance_and_normal(as_points(points))[0], points)

    def normal(self, points) -> np.ndarray:
        """Outward unit normal (n, 3): the gradient of the signed distance at the points.

        Where the signed distance is not differentiable (on the medial axis inside the object, e.g.
        the centre of a sphere) it is one of the one-sided gradients.
        """
        return _shape_like(self._distance_and_normal(as_points(points))[1], points)

    def closest_point(self, points) -> np.ndarray:
        """Projection (n, 3) of the points onto the surface: ``p - sdf(p) * normal(p)``."""
        p = as_points(points)
        d, n = self._distance_and_normal(p)
        return _shape_like(p - d[:, None] * n, points)

    @abc.abstractmethod
    def casadi_sdf(self, backend: str | None = None):
        """``casadi.Function`` ``sdf(p[3]) -> d`` with exact/AD derivatives (see the subclasses)."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}(id={self.id!r}, mass={self.mass:.4g} kg, stand_in={self.stand_in})"
