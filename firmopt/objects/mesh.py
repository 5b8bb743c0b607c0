"""Triangle-mesh objects: loading, watertightness, mass properties, collision pieces, SDF back ends."""

from __future__ import annotations

import dataclasses
from functools import cached_property
from pathlib import Path

import numpy as np
import trimesh

from firmopt.geometry import ConvexMesh
from firmopt.validation import check_positive

from .base import Object, resolve_mass
from .sdf import BACKENDS, DEFAULT_BACKEND, MeshDistanceField, bspline_sdf

__all__ = ["CONTACT_SURFACES", "Mesh", "MeshError", "SUPPORTED_FORMATS", "REPAIRS"]

SUPPORTED_FORMATS = (".obj", ".stl", ".ply", ".off")
#: Surfaces a mesh object can put contacts on (:attr:`Mesh.contact_surface`).
CONTACT_SURFACES = ("scan", "collision")
#: Explicit fallbacks for a mesh that does not enclose a volume (never applied silently).
REPAIRS = ("fill", "hull")


class MeshError(ValueError):
    """A mesh that cannot be used as a solid (empty, open, zero volume) — the message says why."""


def _volume_problem(mesh: trimesh.Trimesh) -> str | None:
    if not mesh.is_watertight:
        return "is not watertight (open boundary or non-manifold edges)"
    if not mesh.is_winding_consistent:
        return "has inconsistent face winding"
    return None


def _fill_holes(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """Close each boundary loop with a fan around its centroid (loops must be simple)."""
    edges = mesh.edges  # directed, as they run in their faces
    key = np.sort(edges, axis=1)
    _, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    boundary = edges[counts[inverse] == 1]
    successor = {int(b): int(a) for a, b in boundary}  # the fill runs against the open faces
    if len(successor) != len(boundary):
        return mesh  # a vertex on two boundary loops: leave it to the caller's other choice
    vertices, faces = [np.asarray(mesh.vertices)], [np.asarray(mesh.faces)]
    n_vertices = len(mesh.vertices)
    while successor:
        start = next(iter(successor))
        loop = [start]
        while (nxt := successor.pop(loop[-1], None)) is not None and nxt != start:
            loop.append(nxt)
        if nxt != start:
            return mesh  # the boundary is not a closed chain
        centre = n_vertices + len(vertices) - 1
        vertices.append(mesh.vertices[loop].mean(axis=0, keepdims=True))
        faces.append(np.column_stack([loop, np.roll(loop, -1), np.full(len(loop), centre)]))
    return trimesh.Trimesh(np.vstack(vertices), np.vstack(faces), process=True)


def _closed_surface(mesh: trimesh.Trimesh, repair: str | None, label: str) -> trimesh.Trimesh:
    """A copy of ``mesh`` that encloses a positive volume, applying the caller's ``repair`` if needed."""
    if repair is not None and repair not in REPAIRS:
        raise ValueError(f"repair must be None or one of {REPAIRS}, got {repair!r}")
    if len(mesh.faces) == 0:
        raise MeshError(f"{label} is empty (no triangles)")
    given = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
    # as given when that is closed (merging could fuse distinct vertices ~1e-8 apart), else with
    # coincident vertices merged (OBJ files split them along texture seams)
    mesh = given if _volume_problem(given) is None else trimesh.Trimesh(mesh.vertices, mesh.faces, process=True)
    problem = _volume_problem(mesh)
    if problem is not None:
        if repair is None:
            raise MeshError(
                f"{label} {problem}, so its volume and signed distance are undefined; choose an explicit "
                f"fallback: repair='fill' (fill holes and fix winding; fails if that is not enough) or "
                f"repair='hull' (convex hull: overestimates the volume of a concave object)"
            )
        if repair == "fill":
            mesh = _fill_holes(mesh)
            trimesh.repair.fix_winding(mesh)
            problem = _volume_problem(mesh)
            if problem is not None:
                raise MeshError(f"repair='fill' could not close {label}: it still {problem}; try repair='hull'")
        else:
            mesh = mesh.convex_hull
    if mesh.volume < 0:  # closed but inside-out
        mesh.invert()
    scale = float(np.max(mesh.extents)) if len(mesh.vertices) else 0.0
    if not mesh.volume > 1e-9 * scale**3 or scale == 0.0:
        raise MeshError(f"{label} encloses zero volume (flat or degenerate), volume={mesh.volume:.3g} m^3")
    return mesh


@dataclasses.dataclass(frozen=True, eq=False, repr=False)
class Mesh(Object):
    """A rigid object given by a watertight triangle mesh, in its object frame (origin at the COM).

    Build with :meth:`Mesh.load` (a file) or :meth:`Mesh.from_trimesh`; the attributes are the
    record (see :class:`firmopt.objects.Object`). ``com_in_source`` is the centre of mass in the
    source file's frame: object frame = source frame translated by ``-com_in_source`` (axes kept).
    ``repair`` records the fallback applied to an open mesh (``"none"``, ``"fill"``, ``"hull"``);
    ``collision`` says where the convex pieces come from (``"coacd"``, ``"hull"`` or source-frame
    files). ``contact_surface`` is the surface synthesis puts the contacts on (the signed distance
    and normals): ``"scan"`` (the surface itself) or ``"collision"``, the union of the convex
    pieces, the surface the simulator (MuJoCo, Coal) collides with, so contacts synthesized on it
    are where the simulated object is (``python -m firmopt.studies.bench_surfaces`` measures both);
    the mass properties are the scan's either way.
    """

    surface: trimesh.Trimesh
    mass: float
    density: float
    name: str
    id: str
    com_in_source: np.ndarray
    source: str = ""
    repair: str = "none"
    collision: str | tuple = "coacd"
    stand_in: bool = False
    note: str = ""
    contact_surface: str = "scan"

    def __post_init__(self) -> None:
        if self.contact_surface not in CONTACT_SURFACES:
            raise ValueError(f"contact_surface must be one of {CONTACT_SURFACES}, got {self.contact_surface!r}")

    # -- construction -------------------------------------------------------------------------
    @classmethod
    def from_trimesh(
        cls,
        mesh: trimesh.Trimesh,
        *,
        mass: float | None = None,
        density: float = 1000.0,
        repair: str | None = None,
        collision: str | tuple = "coacd",
        name: str = "mesh",
        id: str | None = None,
        source: str = "",
        note: str = "",
        contact_surface: str = "scan",
    ) -> "Mesh":
        """Object from a trimesh surface (any frame, SI units); it is re-centred at its COM.

        Parameters
        ----------
        mass : float, optional
            kg (wins over ``density``).
        density : float
            kg/m^3, used when ``mass`` is None.
        repair : {None, "fill", "hull"}
            What to do when the surface does not enclose a volume: None raises :class:`MeshError`.
        collision : {"coacd", "hull"} or tuple of paths
            Convex pieces: CoACD decomposition (cached), the convex hull, or convex piece files in
            the same frame as ``mesh``.
        contact_surface : {"scan", "collision"}
            The surface synthesis puts contacts on (see the class docstring).
        """
        if not isinstance(mesh, trimesh.Trimesh):
            raise ValueError(f"mesh must be a trimesh.Trimesh, got {type(mesh).__name__}")
        if isinstance(collision, str) and collision not in ("coacd", "hull"):
            raise ValueError(f"collision must be 'coacd', 'hull' or a tuple of piece files, got {collision!r}")
        label = f"mesh {source or name!r}"
        surface = _closed_surface(mesh, repair, label)
        mass, density = resolve_mass(float(surface.volume), mass, density)
        com = np.array(surface.center_mass, dtype=float)
        surface.apply_translation(-com)
        com.flags.writeable = False
        if not isinstance(collision, str):
            collision = tuple(str(Path(p)) for p in collision)
        return cls(
            surface=surface,
            mass=mass,
            density=density,
            name=name,
            id=id or (f"mesh:{source}" if source else f"mesh:{name}"),
            com_in_source=com,
            source=source,
            repair=repair or "none",
            collision=collision,
            note=note,
            contact_surface=contact_surface,
        )

    @classmethod
    def load(
        cls,
        path,
        mass: float | None = None,
        density: float = 1000.0,
        repair: str | None = None,
        collision: str | tuple = "coacd",
        name: str | None = None,
        id: str | None = None,
        note: str = "",
        contact_surface: str = "scan",
    ) -> "Mesh":
        """Load an OBJ/STL/PLY/OFF file (metres) as a solid centred at its centre of mass.

        Raises
        ------
        FileNotFoundError
            No such file.
        ValueError
            Unsupported format; :class:`MeshError` for an empty, open or zero-volume mesh (see
            ``repair`` in :meth:`from_trimesh`); non-positive mass or density.
        """
        path = Path(path).expanduser()
        if path.suffix.lower() not in SUPPORTED_FORMATS:
            raise ValueError(f"unsupported mesh format {path.suffix!r} for {path}; supported: {SUPPORTED_FORMATS}")
        if not path.is_file():
            raise FileNotFoundError(f"mesh file not found: {path}")
        if mass is not None:
            check_positive(mass, "mass", "kg")
        check_positive(density, "density", "kg/m^3")
        try:
            loaded = trimesh.load(path, force="mesh", process=False)
        except ImportError:  # trimesh reaching for an optional decoder: the file is not a valid mesh
            raise MeshError(f"could not read mesh file {path}: not a valid {path.suffix.lstrip('.').upper()} "
                            "file") from None
        except Exception as err:  # trimesh raises many types on malformed files
            raise MeshError(f"could not read mesh file {path}: {err}") from None
        if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
            raise MeshError(f"mesh file {path} is empty (no triangles)")
        return cls.from_trimesh(
            loaded,
            mass=mass,
            density=density,
            repair=repair,
            collision=collision,
            name=name or path.stem,
            id=id,
            source=str(path.resolve()),
            note=note,
            contact_surface=contact_surface,
        )

    @classmethod
    def from_dict(cls, record: dict) -> "Mesh":
        """Reload a ``to_dict()`` record from its source (``ycb:`` ids through ``ycb()``)."""
        collision = record.get("collision", "coacd")
        collision = collision if isinstance(collision, str) else tuple(collision)
        if str(record.get("id", "")).startswith("ycb:"):
            from .ycb import ycb

            # the YCB root the record was loaded from (else FIRMOPT_YCB_DIR, e.g. on another machine)
            folder = next((p for p in Path(record["source"]).parents if p.name == record["id"][4:]), None)
            root = folder.parent if folder is not None and folder.parent.is_dir() else None
            return ycb(record["id"][4:], root=root, mass=record.get("mass"), repair=_opt_repair(record.get("repair")),
                       collision=collision, contact_surface=record.get("contact_surface", "scan"))
        return cls.load(
            record["source"],
            mass=record.get("mass"),
            repair=_opt_repair(record.get("repair")),
            collision=collision,
            name=record.get("name"),
            id=record.get("id"),
            note=record.get("note", ""),
            contact_surface=record.get("contact_surface", "scan"),
        )

    # -- record -------------------------------------------------------------------------------
    @property
    def kind(self) -> str:
        return "mesh"

    def to_dict(self) -> dict:
        return {
            "kind": "mesh",
            "name": self.name,
            "id": self.id,
            "source": self.source,
            "mass": self.mass,
            "density": self.density,
            "repair": self.repair,
            "collision": self.collision if isinstance(self.collision, str) else list(self.collision),
            "com_in_source": self.com_in_source.tolist(),
            "stand_in": self.stand_in,
            "note": self.note,
            "contact_surface": self.contact_surface,
        }

    # -- mass properties ----------------------------------------------------------------------
    @property
    def volume(self) -> float:
        return float(self.surface.volume)

    @cached_property
    def inertia(self) -> np.ndarray:
        # trimesh integrates at unit density about the centre of mass (the origin here)
        return np.asarray(self.surface.moment_inertia, dtype=float) * self.density

    # -- geometry -----------------------------------------------------------------------------
    @property
    def mesh(self) -> trimesh.Trimesh:
        return self.surface

    @property
    def extents(self) -> np.ndarray:
        return np.asarray(self.surface.extents, dtype=float)

    @cached_property
    def collision_meshes(self) -> list:
        if self.collision == "hull":
            return [self.surface.convex_hull]
        if self.collision == "coacd":
            from .decompose import convex_decomposition

            return convex_decomposition(self.surface)
        pieces = []
        for path in self.collision:
            piece = trimesh.load(path, force="mesh", process=False)
            piece.apply_translation(-self.com_in_source)
            pieces.append(piece.convex_hull)
        return pieces

    @cached_property
    def collision_shapes(self) -> tuple:
        return tuple(ConvexMesh.from_trimesh(piece) for piece in self.collision_meshes)

    @cached_property
    def collision_geometries(self) -> tuple:
        return tuple(piece.coal_geometry() for piece in self.collision_shapes)

    # -- signed distance ----------------------------------------------------------------------
    @cached_property
    def contact_mesh(self) -> trimesh.Trimesh:
        """The surface contacts are put on: the scan, or the union of the convex collision pieces
        (``contact_surface="collision"``; manifold3d's boolean union)."""
        if self.contact_surface == "scan":
            return self.surface
        union = trimesh.boolean.union(self.collision_meshes, engine="manifold")
        if not union.is_watertight:
            raise MeshError(f"the union of the collision pieces of {self.id!r} is not watertight")
        return union

    @cached_property
    def field(self) -> MeshDistanceField:
        """Exact signed-distance field of :attr:`contact_mesh` (Coal BVH + pseudonormal signs)."""
        return MeshDistanceField(self.contact_mesh.vertices, self.contact_mesh.faces)

    def _distance_and_normal(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        q = self.field.query(points)
        return q.distance, q.normal

    @cached_property
    def _casadi_functions(self) -> dict:
        return {}  # built B-splines, by (backend, spacing, margin)

    def casadi_sdf(self, backend: str | None = None, spacing: float = 0.003, margin: float = 0.03):
        """``casadi.Function`` ``sdf(p[3]) -> sdf`` for the mesh (see :mod:`firmopt.objects.sdf`).

        Parameters
        ----------
        backend : {None, "bspline"}
            None = ``"bspline"``: a C2 tricubic B-spline of the exact SDF on a grid (built once,
            cached on disk; callable from SX and MX), the back end synthesis runs on. The exact
            field as a ``casadi.Callback`` is an experimental alternative:
            :func:`firmopt.experimental.exact_mesh_sdf` (``tests/benchmarks/test_bench_sdf.py``
            compares the two inside Ipopt).
        spacing, margin : float
            Grid spacing and margin beyond the mesh bounds (m) of the B-spline back end.
        """
        backend = DEFAULT_BACKEND if backend is None else backend
        if backend not in BACKENDS:
            raise ValueError(f"backend must be None or one of {BACKENDS}, got {backend!r}")
        key = (backend, spacing, margin)
        if key not in self._casadi_functions:
            self._casadi_functions[key] = bspline_sdf(self.field, spacing, margin, name=f"sdf_{backend}")
        return self._casadi_functions[key]


def _opt_repair(value: str | None) -> str | None:
    return None if value in (None, "none") else value
