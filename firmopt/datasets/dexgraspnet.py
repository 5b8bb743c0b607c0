"""Import DexGraspNet (Shadow Hand) grasps as :class:`~firmopt.grasp.Grasp` records.

DexGraspNet (Wang et al., ICRA 2023) stores, per object code, a pickled numpy object array
``<code>.npy`` of dicts ``{"qpos": {...}, "scale": s}``: the 22 Shadow joint angles
``robot0:FFJ3 .. robot0:THJ0`` (radians), the wrist translation ``WRJTx, WRJTy, WRJTz`` (metres) and
rotation ``WRJRx, WRJRy, WRJRz`` (Euler angles, static axes x-y-z, DexGraspNet's
``transforms3d.euler.euler2mat(rx, ry, rz)``) of the hand's root body ``robot0:palm`` in the frame
of the object mesh ``meshdata/<code>/coacd/decomposed.obj`` scaled by ``s``.

Conversion (recorded in every grasp's ``provenance["conversion"]``)
-------------------------------------------------------------------
1. **Forward kinematics** of DexGraspNet's own hand model ``shadow_hand_wrist_free.xml``: a
   :class:`firmopt.robots.Hand` built from it by :func:`firmopt.robots.from_mjcf` (Pinocchio's
   MJCF parser; 22 revolute joints, the palm is the root) and
   :func:`firmopt.robots.forward_kinematics_full`, then the wrist pose ``[R(WRJR), WRJT]`` maps
   the palm frame into the scaled mesh frame.
2. **The fingertip** of each of the five fingers is one of the distal link's contact candidates of
   DexGraspNet's ``contact_points.json`` (10 points spread over the finger pad, the points
   DexGraspNet itself places contacts on): the candidate with the **smallest signed distance** to
   the object surface (the deepest one when the pad penetrates, else the nearest one).
3. **The object** is the union of the convex pieces of ``decomposed.obj``
   (:class:`firmopt.objects.union.ConvexUnion`, formed with manifold3d), scaled by ``s``, after
   growing every piece by :data:`CRACK_CLOSING` of the mesh's largest extent
   (at most ~36 um in the sample): CoACD pieces touch or leave hairline cracks, which a plain union
   keeps as double walls *inside* the object, and a penetrating fingertip would be projected onto
   one. Its volume and centre of mass are those of this solid at uniform density; its outer
   surface is what fingertips are projected on.
4. **Contacts**: each fingertip is projected onto that surface (exact closest point); the contact
   normal is the **inward** normal there, minus the gradient of the signed distance at the fingertip
   (the face normal when the closest point lies inside a face). Projected contacts lie on the mesh
   within :data:`ON_MESH_TOL`.
5. **Object frame** = the scaled mesh frame translated to the centre of mass, so contact points,
   fingertip positions and the palm pose are relative to the COM and ``contacts.center`` is the
   origin: torques are about the centre of mass (``provenance["conversion"]["com_in_mesh_frame"]``
   gives the offset back to DexGraspNet's mesh frame).

Fingertips off the surface
--------------------------
A fingertip whose distance to the surface exceeds ``contact_tol`` (default
:data:`DEFAULT_CONTACT_TOL` = 5 mm, either side: hovering or penetrating) is *off the surface*; it
did not touch the object in DexGraspNet's pose (DexGraspNet places its four optimized contacts on
any link, so not every fingertip touches). ``off_surface`` says what happens to such a grasp:

``"flag"`` (default; the paper's protocol of projecting all five fingertips)
    keep all five projected fingertips; ``meta["flags"]`` contains ``"fingertip off the surface"``
    and ``meta["off_surface"]`` names the fingers.
``"drop"``
    skip the grasp (counted under the reason ``"fingertip off the surface"``).
``"omit"``
    keep the grasp with the touching fingertips only (the true-contact view).

A grasp with **no** fingertip within ``contact_tol`` is always skipped (reason ``"no fingertip on
the mesh"``): the record does not touch this mesh (a wrong mesh, scale or pose). Non-finite values
and non-positive scales are counted skips too. Structural problems (missing files, a record that is
not a ``{"qpos", "scale"}`` dict, missing or unknown qpos keys) raise :class:`DexGraspNetError` (a
``ValueError``) or ``FileNotFoundError`` naming the file and the grasp index: they mean the files
are not what this importer understands, and a partial pool would hide that.

``np.load(..., allow_pickle=True)`` runs the pickles in the grasp files: import only files you trust.
"""

from __future__ import annotations

import json
import math
import os
import pickle
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from ..grasp import Grasp
from ..objects.mesh import MeshError
from ..objects.union import ConvexUnion
from ..wrench import ContactSet
from .pool import ImportedPool, ImportReport, Skip

__all__ = [
    "load_dexgraspnet",
    "DexGraspNetHand",
    "DexGraspNetError",
    "euler_sxyz",
    "wrist_pose",
    "FINGERTIP_LINKS",
    "WRIST_TRANSLATION",
    "WRIST_ROTATION",
    "DEFAULT_CONTACT_TOL",
    "ON_MESH_TOL",
    "CRACK_CLOSING",
    "OFF_SURFACE_POLICIES",
    "SKIP_REASONS",
]

#: Distal links whose contact candidates define the five fingertips (index, middle, ring, little, thumb).
FINGERTIP_LINKS = ("robot0:ffdistal", "robot0:mfdistal", "robot0:rfdistal", "robot0:lfdistal", "robot0:thdistal")
#: qpos keys of the wrist translation (metres, scaled mesh frame).
WRIST_TRANSLATION = ("WRJTx", "WRJTy", "WRJTz")
#: qpos keys of the wrist rotation (Euler angles, static x-y-z axes).
WRIST_ROTATION = ("WRJRx", "WRJRy", "WRJRz")
#: Largest fingertip-to-surface distance (either side, metres) at which a fingertip counts as touching.
DEFAULT_CONTACT_TOL = 0.005
#: Imported contact points lie on the scaled mesh within this distance (metres).
ON_MESH_TOL = 1e-6
#: Each convex piece is grown by this fraction of the mesh's largest extent before the union (closes cracks).
CRACK_CLOSING = 1.25e-4
#: What to do with a grasp that has a fingertip off the surface (see the module docstring).
OFF_SURFACE_POLICIES = ("flag", "drop", "omit")

FLAG_OFF_SURFACE = "fingertip off the surface"
SKIP_NONFINITE = "non-finite qpos or scale"
SKIP_SCALE = "scale not positive"
SKIP_OFF_SURFACE = FLAG_OFF_SURFACE
SKIP_NO_CONTACT = "no fingertip on the mesh"
#: Every reason a record can be skipped for.
SKIP_REASONS = (SKIP_NONFINITE, SKIP_SCALE, SKIP_OFF_SURFACE, SKIP_NO_CONTACT)

HAND_ID = "dexgraspnet:shadow"
MJCF_NAME = "shadow_hand_wrist_free.xml"
CONTACT_POINTS_NAME = "contact_points.json"


class DexGraspNetError(ValueError):
    """A DexGraspNet file this importer cannot read (the message names the file and grasp index)."""


# -- hand model -------------------------------------------------------------------------------


def euler_sxyz(angles: Sequence[float]) -> np.ndarray:
    """Rotation matrix of Euler angles about the static x, then y, then z axes.

    ``R = Rz(rz) @ Ry(ry) @ Rx(rx)``: ``transforms3d.euler.euler2mat(rx, ry, rz)`` (axes ``"sxyz"``),
    which DexGraspNet uses for ``WRJRx, WRJRy, WRJRz``.
    """
    from scipy.spatial.transform import Rotation

    a = np.asarray(angles, dtype=float)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"angles must be 3 finite numbers (rx, ry, rz) in radians, got {angles!r}")
    return Rotation.from_euler("xyz", a).as_matrix()  # lower case: extrinsic (static) axes


def wrist_pose(qpos: Mapping[str, float]) -> np.ndarray:
    """Pose (4, 4) of the palm (the hand's root body) in the scaled mesh frame, from a DexGraspNet qpos."""
    T = np.eye(4)
    T[:3, :3] = euler_sxyz([qpos[k] for k in WRIST_ROTATION])
    T[:3, 3] = [qpos[k] for k in WRIST_TRANSLATION]
    return T


@dataclass(frozen=True)
class DexGraspNetHand:
    """DexGraspNet's Shadow Hand: its :class:`firmopt.robots.Hand` and the fingertip contact candidates.

    The hand is built from the MJCF by :func:`firmopt.robots.from_mjcf` (22 revolute joints, every
    one actuated, the root body ``robot0:palm`` is the palm frame); its fingertips are the distal
    links of :data:`FINGERTIP_LINKS` (fingertip frame = link frame, with a nominal 1 cm contact
    sphere that only the hand's bookkeeping uses: the importer places contacts on the candidates).

    Attributes
    ----------
    hand : firmopt.robots.Hand
        Forward kinematics with :func:`firmopt.robots.forward_kinematics_full` on ``hand.data()``.
    candidates : tuple of ndarray
        Per fingertip link, the (k, 3) contact candidates in the link frame (metres).
    mjcf : pathlib.Path
        The MJCF file the hand was built from.
    """

    hand: Any
    candidates: tuple[np.ndarray, ...]
    mjcf: Path

    @classmethod
    def load(cls, mjcf: str | os.PathLike, contact_points: str | os.PathLike | None = None) -> "DexGraspNetHand":
        """Build the hand from DexGraspNet's MJCF and ``contact_points.json`` (default: beside the MJCF)."""
        from .. import robots

        mjcf = Path(mjcf)
        cp_path = Path(contact_points) if contact_points is not None else mjcf.with_name(CONTACT_POINTS_NAME)
        for p in (mjcf, cp_path):
            if not p.is_file():
                raise FileNotFoundError(f"DexGraspNet hand file not found: {p}")
        try:
            table = json.loads(cp_path.read_text(encoding="utf-8"))
        except json.JSONDecodeError as exc:
            raise DexGraspNetError(f"{cp_path}: not valid JSON ({exc.msg})") from None
        fingertips = [robots.Fingertip(link.split(":")[-1], link) for link in FINGERTIP_LINKS]
        try:
            hand = robots.from_mjcf(mjcf, fingertips, name=HAND_ID)
        except ValueError as exc:
            raise DexGraspNetError(f"{mjcf}: {exc} (is this DexGraspNet's Shadow Hand?)") from None
        cands = []
        for link in FINGERTIP_LINKS:
            # DexGraspNet (pytorch_kinematics) names the link frames '<body>_child'
            pts = np.asarray(table.get(f"{link}_child", []), dtype=float).reshape(-1, 3)
            if pts.shape[0] == 0:
                raise DexGraspNetError(f"{cp_path}: no contact candidates for {link}_child")
            pts.setflags(write=False)
            cands.append(pts)
        return cls(hand=hand, candidates=tuple(cands), mjcf=mjcf)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The hand's joints in configuration order (``q[i]`` is ``joint_names[i]``)."""
        return self.hand.joint_names

    @property
    def qpos_keys(self) -> frozenset[str]:
        """The keys a DexGraspNet qpos must have: the joints and the six wrist coordinates."""
        return frozenset(self.joint_names) | frozenset(WRIST_TRANSLATION) | frozenset(WRIST_ROTATION)

    def fingertip_candidates(self, data: Any, q: np.ndarray, palm_pose: np.ndarray) -> list[np.ndarray]:
        """Contact candidates of every fingertip link in the frame of ``palm_pose`` (list of (k, 3)).

        ``data`` is a scratch ``self.hand.data()``; ``q`` follows :attr:`joint_names`.
        """
        from ..robots import forward_kinematics_full

        P = forward_kinematics_full(self.hand, data, q)  # palm (root) frame
        R, t = palm_pose[:3, :3], palm_pose[:3, 3]
        return [(c @ Rk.T + pk) @ R.T + t for c, Rk, pk in zip(self.candidates, P.tip_rotations, P.tips)]


# -- the importer -----------------------------------------------------------------------------


def _first_existing(candidates: Iterable[Path], what: str, hint: str) -> Path:
    candidates = list(candidates)
    for c in candidates:
        if c.exists():
            return c
    raise FileNotFoundError(f"{what} not found; looked for {', '.join(str(c) for c in candidates)} ({hint})")


@dataclass(frozen=True)
class _Layout:
    """Where the grasp files, meshes and hand model of a DexGraspNet root are."""

    dataset_dir: Path
    mesh_dir: Path
    mjcf: Path

    @classmethod
    def resolve(cls, root: Path, dataset_dir, mesh_dir, mjcf) -> "_Layout":
        if not root.is_dir():
            raise FileNotFoundError(f"DexGraspNet root not found: {root}")
        hint = "pass it explicitly"
        ds = Path(dataset_dir) if dataset_dir else _first_existing(
            [root / "data" / "dataset", root / "dataset", root / "dexgraspnet"], "grasp folder", f"dataset_dir: {hint}")
        md = Path(mesh_dir) if mesh_dir else _first_existing(
            [root / "data" / "meshdata", root / "meshdata"], "mesh folder", f"mesh_dir: {hint}")
        mj = Path(mjcf) if mjcf else _first_existing(
            [root / "mjcf" / MJCF_NAME, root / "grasp_generation" / "mjcf" / MJCF_NAME], "hand model", f"mjcf: {hint}")
        for p in (ds, md):
            if not p.is_dir():
                raise FileNotFoundError(f"DexGraspNet folder not found: {p}")
        return cls(ds, md, mj)

    def mesh_path(self, code: str) -> Path:
        return self.mesh_dir / code / "coacd" / "decomposed.obj"


def _read_records(path: Path) -> np.ndarray:
    try:
        arr = np.load(path, allow_pickle=True)
    except (OSError, ValueError, EOFError, pickle.UnpicklingError) as exc:
        raise DexGraspNetError(f"{path}: not a readable numpy file ({exc})") from None
    if not isinstance(arr, np.ndarray) or arr.ndim != 1:
        raise DexGraspNetError(f"{path}: expected a 1-D object array of grasp dicts, got {type(arr).__name__} "
                               f"of shape {getattr(arr, 'shape', None)}")
    return arr


def _qpos_and_scale(rec: Any, hand: DexGraspNetHand, path: Path, k: int) -> tuple[dict, Any]:
    """The record's qpos and scale after the structural checks (raises DexGraspNetError)."""
    if not isinstance(rec, Mapping) or "qpos" not in rec or "scale" not in rec:
        raise DexGraspNetError(f"{path}: grasp {k}: expected a dict with 'qpos' and 'scale', got "
                               f"{sorted(rec) if isinstance(rec, Mapping) else type(rec).__name__}")
    qpos = rec["qpos"]
    if not isinstance(qpos, Mapping):
        raise DexGraspNetError(f"{path}: grasp {k}: 'qpos' must be a dict of joint values, got {type(qpos).__name__}")
    keys = set(qpos)
    unknown, missing = sorted(keys - hand.qpos_keys), sorted(hand.qpos_keys - keys)
    if unknown or missing:
        raise DexGraspNetError(
            f"{path}: grasp {k}: qpos keys do not match {hand.mjcf.name}: unknown {unknown}, missing {missing}; "
            f"expected the joints {list(hand.joint_names)} and {list(WRIST_TRANSLATION + WRIST_ROTATION)}"
        )
    return dict(qpos), rec["scale"]


def _as_float(value: Any) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def load_dexgraspnet(
    root: str | os.PathLike,
    *,
    objects: Sequence[str] | None = None,
    max_per_object: int | None = None,
    contact_tol: float = DEFAULT_CONTACT_TOL,
    off_surface: str = "flag",
    dataset_dir: str | os.PathLike | None = None,
    mesh_dir: str | os.PathLike | None = None,
    mjcf: str | os.PathLike | None = None,
    progress: bool = False,
) -> ImportedPool:
    """Import DexGraspNet Shadow-Hand grasps as :class:`~firmopt.grasp.Grasp` records.

    Parameters
    ----------
    root : path
        A DexGraspNet checkout or sample: grasps in ``data/dataset`` (or ``dataset``,
        ``dexgraspnet``), meshes in ``data/meshdata`` (or ``meshdata``), the hand in ``mjcf`` (or
        ``grasp_generation/mjcf``); override each with ``dataset_dir``, ``mesh_dir``, ``mjcf``.
    objects : sequence of str, optional
        Object codes to import (default: every ``<code>.npy`` in the grasp folder, sorted).
    max_per_object : int, optional
        Read only the first records of every object file (e.g. 8, as in the paper's subset).
    contact_tol : float
        Largest fingertip-to-surface distance (metres, either side) at which a fingertip touches.
    off_surface : {"flag", "drop", "omit"}
        What to do with a grasp that has a fingertip farther than ``contact_tol`` (module docstring).
    progress : bool
        Show a tqdm progress bar.

    Returns
    -------
    ImportedPool
        A ``list`` of grasps (ids ``dexgraspnet/<code>/<index>``, objects ``dexgraspnet:<code>``,
        hand ``"dexgraspnet:shadow"``, ``q`` in the MJCF joint order, ``palm_pose`` of
        ``robot0:palm``, contacts named after the fingertip links) with ``.report``, an
        :class:`~firmopt.datasets.pool.ImportReport` of every kept, flagged and skipped record.
        ``meta`` holds ``scale``, the FK fingertip positions ``tip_points`` (object frame), their
        signed distances ``tip_distance`` (> 0 outside, metres), the chosen candidate index
        ``tip_candidate``, ``off_surface`` (finger links) and ``flags``.

    Raises
    ------
    FileNotFoundError
        Root, folders, hand files or an object's mesh missing (the message names the path).
    DexGraspNetError
        An unreadable file, a malformed record or qpos keys that do not match the hand model
        (the message names the file and the grasp index).
    ValueError
        Invalid arguments.
    """
    if off_surface not in OFF_SURFACE_POLICIES:
        raise ValueError(f"off_surface must be one of {OFF_SURFACE_POLICIES}, got {off_surface!r}")
    tol = _as_float(contact_tol)
    if not (tol > 0 and math.isfinite(tol)):
        raise ValueError(f"contact_tol must be a finite distance > 0 in metres, got {contact_tol!r}")
    if max_per_object is not None and (int(max_per_object) != max_per_object or max_per_object < 1):
        raise ValueError(f"max_per_object must be a positive integer or None, got {max_per_object!r}")

    layout = _Layout.resolve(Path(root), dataset_dir, mesh_dir, mjcf)
    available = sorted(p.stem for p in layout.dataset_dir.glob("*.npy"))
    if objects is None:
        codes = available
        if not codes:
            raise FileNotFoundError(f"no grasp files (*.npy) in {layout.dataset_dir}")
    else:
        codes = [str(c) for c in objects]
        unknown = [c for c in codes if c not in available]
        if unknown:
            raise ValueError(f"objects {unknown} have no grasp file in {layout.dataset_dir}; available: {available}")
    hand = DexGraspNetHand.load(layout.mjcf)
    settings = {"contact_tol": tol, "off_surface": off_surface, "max_per_object": max_per_object,
                "on_mesh_tol": ON_MESH_TOL, "mjcf": str(layout.mjcf)}
    report = ImportReport(source="dexgraspnet", root=str(Path(root)), settings=settings)
    grasps: list[Grasp] = []
    for code in codes:
        path = layout.dataset_dir / f"{code}.npy"
        records = _read_records(path)
        if max_per_object is not None:
            records = records[: int(max_per_object)]
        mesh_path = layout.mesh_path(code)
        if not mesh_path.is_file():
            raise FileNotFoundError(f"{path}: the mesh of object {code!r} is missing: {mesh_path}")
        try:
            surface = ConvexUnion.load(mesh_path, CRACK_CLOSING)
        except MeshError as exc:
            raise DexGraspNetError(str(exc)) from None
        grasps.extend(_import_file(path, code, records, hand, surface, tol, off_surface, report, progress))
    return ImportedPool(grasps, report)


def _import_file(path: Path, code: str, records: np.ndarray, hand: DexGraspNetHand, surface: ConvexUnion,
                 tol: float, off_surface: str, report: ImportReport, progress: bool) -> list[Grasp]:
    """Convert the records of one object file (see :func:`load_dexgraspnet`).

    Three passes, so the distance queries run in batches: checks and forward kinematics per record,
    fingertip choice over all candidates, one exact projection of all fingertips.
    """
    from tqdm.auto import tqdm

    obj = f"dexgraspnet:{code}"
    data = hand.hand.data()
    valid = []  # (index, q, palm pose, scale, candidates (n_tips, k, 3) in the scaled mesh frame)
    for k, rec in enumerate(tqdm(records, desc=code[:40], disable=not progress, leave=False)):
        qpos, scale = _qpos_and_scale(rec, hand, path, k)
        values = np.array([_as_float(v) for v in qpos.values()] + [_as_float(scale)])
        if not np.all(np.isfinite(values)):
            bad = [key for key, v in zip(list(qpos) + ["scale"], values) if not math.isfinite(v)]
            report.skipped(Skip(str(path), k, obj, SKIP_NONFINITE, f"non-finite: {bad}"))
            continue
        s = float(scale)
        if s <= 0:
            report.skipped(Skip(str(path), k, obj, SKIP_SCALE, f"scale = {s!r}"))
            continue
        q = np.array([float(qpos[n]) for n in hand.joint_names])
        palm = wrist_pose(qpos)
        valid.append((k, q, palm, s, hand.fingertip_candidates(data, q, palm)))
    if not valid:
        return []
    # fingertip = the candidate with the smallest signed distance (in file units: mesh frame / scale)
    flat = [c / s for _, _, _, s, cands in valid for c in cands]  # per (record, finger)
    ranking = np.split(surface.ranking_distance(np.concatenate(flat)), np.cumsum([len(c) for c in flat])[:-1])
    chosen_flat = [int(np.argmin(r)) for r in ranking]
    shape = (len(valid), len(FINGERTIP_LINKS))
    tips_unit = np.array([c[j] for c, j in zip(flat, chosen_flat)]).reshape(shape + (3,))
    chosen = np.array(chosen_flat).reshape(shape).tolist()
    closest, sd_unit, n_out = surface.project(tips_unit.reshape(-1, 3))
    closest, sd_unit, n_out = closest.reshape(shape + (3,)), sd_unit.reshape(shape), n_out.reshape(shape + (3,))
    out = []
    for r, (k, q, palm, s, _) in enumerate(valid):
        com = s * surface.com  # centre of mass of the scaled object, mesh frame
        grasp = _grasp(path, code, k, q, palm, com, s, s * tips_unit[r] - com, s * sd_unit[r], s * closest[r] - com,
                       -n_out[r], chosen[r], hand, surface, tol, off_surface, report)
        if grasp is not None:
            out.append(grasp)
    return out


def _grasp(path, code, k, q, palm, com, s, tips, dist, points, normals, chosen, hand, surface, tol, off_surface,
           report) -> Grasp | None:
    """One grasp from its projected fingertips (object frame, metres), or None after counting the skip."""
    obj_id = f"dexgraspnet:{code}"
    names = np.array(FINGERTIP_LINKS)
    touching = np.abs(dist) <= tol
    if not touching.any():
        report.skipped(Skip(str(path), k, obj_id, SKIP_NO_CONTACT,
                            f"fingertip distances {np.round(dist * 1000, 1).tolist()} mm, contact_tol {tol * 1000:g} mm"))
        return None
    off = names[~touching].tolist()
    if off and off_surface == "drop":
        report.skipped(Skip(str(path), k, obj_id, SKIP_OFF_SURFACE,
                            f"{off} farther than {tol * 1000:g} mm: {np.round(dist[~touching] * 1000, 1).tolist()} mm"))
        return None
    keep = touching if off_surface == "omit" else np.ones(len(names), dtype=bool)
    pose = palm.copy()
    pose[:3, 3] -= com
    flags = [FLAG_OFF_SURFACE] if off else []
    report.kept(obj_id, flags)
    return Grasp(
        contacts=ContactSet(points[keep], normals[keep], np.zeros(3)),
        hand=HAND_ID,
        q=q,
        palm_pose=pose,
        object=obj_id,
        contact_names=names[keep].tolist(),
        provenance={
            "source": "dexgraspnet",
            "file": str(path),
            "index": k,
            "mesh": str(surface.path),
            "conversion": {
                "hand_model": str(hand.mjcf),
                "fk": "pinocchio",
                "wrist_euler": "sxyz",
                "fingertip": "distal contact candidate with the smallest signed distance",
                "surface": "union of the convex pieces, each grown to close cracks (manifold3d), scaled",
                "piece_growth": s * surface.grow,
                "normal": "inward, minus the signed-distance gradient",
                "frame": "centre of mass of the scaled solid (uniform density)",
                "com_in_mesh_frame": com,
                "scale": s,
                "contact_tol": tol,
                "off_surface": off_surface,
            },
        },
        meta={
            "scale": s,
            "joint_names": list(hand.joint_names),
            "tip_points": tips,
            "tip_distance": dist,
            "tip_candidate": list(chosen),
            "off_surface": off,
            "flags": flags,
        },
        id=f"dexgraspnet/{code}/{k}",
    )
