"""The :class:`Grasp` record: plain data that every stage after synthesis works from.

A grasp record holds the contacts (points and **inward** normals in the object frame, torque
reference at the object's centre of mass), and, when known, the hand, its actuated joint angles,
the canonical palm pose in the object frame, the object id and the provenance (which program,
file, index and conversion produced it). Records round-trip through JSON/JSONL and NPZ with a
schema version, so pools from any synthesizer can be scored without re-running anything.

Pool file format (``schema = "firmopt.grasp/2"``), one JSON object per grasp (JSONL)::

    {"schema": "firmopt.grasp/2", "id": "allegro/cylinder/seed-3",
     "contacts": {"points": [[x, y, z], ...], "normals": [[nx, ny, nz], ...], "center": [0, 0, 0]},
     "hand": "allegro", "q": [...], "palm_pose": [[4x4]], "object": "cylinder",
     "contact_names": ["index", ...], "targets": {"pregrasp_qpos": [...], "grasp_qpos": [...],
     "squeeze_qpos": [...], "tau": [...], ...}, "provenance": {...}, "meta": {...}}

Only ``schema`` and ``contacts`` are required; units are SI (metres). Version 2 added ``targets``
(:class:`firmopt.targets.ExecutionTargets`); version 1 records load with ``targets=None``, and
the layers that execute a grasp (``firmopt.validate.hand_lift``, ``hand_shake``, the export)
compute missing targets from ``q``, ``palm_pose``, the hand and the object
(:func:`firmopt.robots.execution_targets`): the record alone does not know the object's mass.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Iterable, Iterator, Sequence

import numpy as np

from .targets import ExecutionTargets
from .records import append_jsonl, atomic_write_bytes, atomic_write_text, jsonl_entries, to_jsonable
from .validation import frozen_array
from .wrench import ContactSet

__all__ = ["Grasp", "SCHEMA", "READABLE_SCHEMAS", "load_grasps", "iter_grasps", "save_grasps", "GraspFormatError"]

SCHEMA = "firmopt.grasp/2"
#: Every schema this firmopt reads (older versions load with the fields they lack left empty).
READABLE_SCHEMAS = ("firmopt.grasp/1", SCHEMA)


class GraspFormatError(ValueError):
    """A grasp record or pool file that cannot be read (names the file and the record index)."""


def _opt_array(value: Any, shape: tuple[int, ...] | None, name: str) -> np.ndarray | None:
    return None if value is None else frozen_array(value, name, shape)


@dataclass(frozen=True, eq=False)
class Grasp:
    """A grasp as plain data (object frame, SI units).

    Parameters
    ----------
    contacts : ContactSet
        Contact points and inward normals in the object frame, ``center`` = object centre of mass.
    hand : str, optional
        Hand name (e.g. ``"allegro"``).
    q : array_like, optional
        Actuated joint angles of the hand (radians), in the hand's actuated order.
    palm_pose : array_like (4, 4), optional
        Pose of the hand's canonical palm frame in the object frame.
    object : str, optional
        Object id (as ``firmopt.objects`` writes it, e.g. ``"cylinder"``, ``"ycb:006_mustard_bottle"``).
    contact_names : sequence of str, optional
        Which fingertip/link produced each contact.
    provenance : dict
        Where the record came from (synthesizer, seed, source file, index, conversion ...).
    meta : dict
        Free-form extra data (flags, scores from the source, ...).
    targets : ExecutionTargets, optional
        Joint targets for the hand's position servos (pregrasp, grasp, squeeze) and the torques.
    id : str, optional
        Stable identifier; by default a content hash.
    """

    contacts: ContactSet
    hand: str | None = None
    q: np.ndarray | None = None
    palm_pose: np.ndarray | None = None
    object: str | None = None
    contact_names: tuple[str, ...] | None = None
    provenance: dict = field(default_factory=dict)
    meta: dict = field(default_factory=dict)
    id: str = ""
    targets: ExecutionTargets | None = None

    def __post_init__(self):
        if not isinstance(self.contacts, ContactSet):
            raise ValueError(f"contacts must be a ContactSet, got {type(self.contacts).__name__}")
        object.__setattr__(self, "q", _opt_array(self.q, None, "q"))
        object.__setattr__(self, "palm_pose", _opt_array(self.palm_pose, (4, 4), "palm_pose"))
        if self.contact_names is not None:
            names = tuple(str(s) for s in self.contact_names)
            if len(names) != self.contacts.n:
                raise ValueError(f"contact_names must name all {self.contacts.n} contacts, got {len(names)}")
            object.__setattr__(self, "contact_names", names)
        if self.targets is not None:
            if not isinstance(self.targets, ExecutionTargets):
                raise ValueError(f"targets must be ExecutionTargets, got {type(self.targets).__name__}")
            if self.q is not None and self.targets.grasp_qpos.shape != self.q.shape:
                raise ValueError(f"targets are for {self.targets.grasp_qpos.size} joints, q has {self.q.size}")
        if not self.id:
            object.__setattr__(self, "id", self._content_hash())

    # -- identity ----------------------------------------------------------------------------
    def _content_hash(self) -> str:
        h = hashlib.sha1()
        for arr in (self.contacts.points, self.contacts.normals, self.contacts.center):
            h.update(np.ascontiguousarray(arr, dtype=float).tobytes())
        h.update(json.dumps([self.hand, self.object], sort_keys=True).encode())
        if self.q is not None:
            h.update(np.ascontiguousarray(self.q).tobytes())
        return h.hexdigest()[:16]

    @property
    def n_contacts(self) -> int:
        return self.contacts.n

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Grasp):
            return NotImplemented
        return self.to_dict() == other.to_dict()

    __hash__ = None  # type: ignore[assignment]

    def with_contacts(self, contacts: ContactSet, **changes: Any) -> "Grasp":
        """A copy with other contacts (and a fresh id unless one is given)."""
        return replace(self, contacts=contacts, id=changes.pop("id", ""), **changes)

    # -- serialization -----------------------------------------------------------------------
    def to_dict(self) -> dict:
        """JSON-ready dict (schema ``firmopt.grasp/2``)."""
        c = self.contacts
        d: dict[str, Any] = {
            "schema": SCHEMA,
            "id": self.id,
            "contacts": {"points": c.points, "normals": c.normals, "center": c.center, "tangents": c.tx},
            "hand": self.hand,
            "q": self.q,
            "palm_pose": self.palm_pose,
            "object": self.object,
            "contact_names": list(self.contact_names) if self.contact_names is not None else None,
            "provenance": self.provenance,
            "meta": self.meta,
            "targets": self.targets.to_dict() if self.targets is not None else None,
        }
        return to_jsonable(d)

    @classmethod
    def from_dict(cls, d: dict) -> "Grasp":
        """Rebuild a grasp from :meth:`to_dict` output (raises :class:`GraspFormatError`)."""
        if not isinstance(d, dict):
            raise GraspFormatError(f"a grasp record must be a JSON object, got {type(d).__name__}")
        schema = d.get("schema", SCHEMA)
        if not str(schema).startswith("firmopt.grasp/"):
            raise GraspFormatError(f"unknown record schema {schema!r}; expected {SCHEMA!r}")
        if str(schema) not in READABLE_SCHEMAS:
            raise GraspFormatError(f"unsupported schema version {schema!r}; this firmopt reads {', '.join(READABLE_SCHEMAS)}")
        if "contacts" not in d:
            raise GraspFormatError("grasp record has no 'contacts'")
        c = d["contacts"]
        try:
            contacts = ContactSet(c["points"], c["normals"], c.get("center"), c.get("tangents"))
            targets = d.get("targets")
            return cls(
                targets=ExecutionTargets.from_dict(targets) if targets is not None else None,
                contacts=contacts,
                hand=d.get("hand"),
                q=d.get("q"),
                palm_pose=d.get("palm_pose"),
                object=d.get("object"),
                contact_names=d.get("contact_names"),
                provenance=dict(d.get("provenance") or {}),
                meta=dict(d.get("meta") or {}),
                id=str(d.get("id") or ""),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise GraspFormatError(f"invalid grasp record: {exc}") from None

    def to_json(self, indent: int | None = None) -> str:
        return json.dumps(self.to_dict(), indent=indent)

    @classmethod
    def from_json(cls, text: str) -> "Grasp":
        try:
            return cls.from_dict(json.loads(text))
        except json.JSONDecodeError as exc:
            raise GraspFormatError(f"not valid JSON: {exc.msg}") from None

    def to_npz(self, path: str | os.PathLike) -> Path:
        """Write this grasp to an ``.npz`` file (arrays native, the rest as embedded JSON)."""
        return save_grasps(path, [self])

    @classmethod
    def from_npz(cls, path: str | os.PathLike) -> "Grasp":
        grasps = load_grasps(path)
        if len(grasps) != 1:
            raise GraspFormatError(f"{path}: expected one grasp, found {len(grasps)}")
        return grasps[0]


def _npz_bytes(grasps: Sequence[Grasp]) -> bytes:
    import io

    arrays: dict[str, np.ndarray] = {"schema": np.array(SCHEMA), "count": np.array(len(grasps))}
    for k, g in enumerate(grasps):
        d = g.to_dict()
        arrays[f"g{k}_points"] = g.contacts.points
        arrays[f"g{k}_normals"] = g.contacts.normals
        arrays[f"g{k}_center"] = g.contacts.center
        arrays[f"g{k}_tangents"] = g.contacts.tx
        if g.q is not None:
            arrays[f"g{k}_q"] = g.q
        if g.palm_pose is not None:
            arrays[f"g{k}_palm_pose"] = g.palm_pose
        rest = {key: d[key] for key in ("id", "hand", "object", "contact_names", "provenance", "meta", "targets")}
        arrays[f"g{k}_json"] = np.array(json.dumps(rest))
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    return buf.getvalue()


def _load_npz(path: Path) -> list[Grasp]:
    import zipfile

    try:
        return _read_npz(path)
    except GraspFormatError:
        raise
    except (ValueError, OSError, KeyError, EOFError, zipfile.BadZipFile) as exc:
        # not a zip, a truncated one, pickled (object) arrays, missing keys: numpy's words name none
        why = f"missing array {exc}" if isinstance(exc, KeyError) else type(exc).__name__
        raise GraspFormatError(f"{path}: not a readable firmopt grasp NPZ (as save_grasps writes; {why})") from None


def _read_npz(path: Path) -> list[Grasp]:
    with np.load(path, allow_pickle=False) as z:
        if "schema" not in z or str(z["schema"]) not in READABLE_SCHEMAS:
            raise GraspFormatError(f"{path}: not a firmopt grasp NPZ (schema {SCHEMA!r} expected)")
        out = []
        for k in range(int(z["count"])):
            rest = json.loads(str(z[f"g{k}_json"]))
            d = dict(
                rest,
                schema=SCHEMA,
                contacts={
                    "points": z[f"g{k}_points"],
                    "normals": z[f"g{k}_normals"],
                    "center": z[f"g{k}_center"],
                    "tangents": z[f"g{k}_tangents"],
                },
                q=z[f"g{k}_q"] if f"g{k}_q" in z else None,
                palm_pose=z[f"g{k}_palm_pose"] if f"g{k}_palm_pose" in z else None,
            )
            out.append(_from_record(d, path, k))
        return out


def _from_record(d: Any, path: Path, index: int, where: str = "") -> Grasp:
    try:
        return Grasp.from_dict(d)
    except GraspFormatError as exc:
        raise GraspFormatError(f"{path}: record {index}: {exc}{where}") from None


def _iter_jsonl(path: Path) -> Iterator[Grasp]:
    # record k is the k-th non-blank line (jsonl_entries skips blanks, reads bytes and reports a
    # file that is not UTF-8 or a malformed line by its number)
    entries = jsonl_entries(path)
    k = 0
    while True:
        try:
            item = next(entries, None)
        except ValueError as exc:  # a malformed line (jsonl_entries names the file and the line)
            raise GraspFormatError(str(exc)) from None
        if item is None:
            return
        line, _, d = item
        yield _from_record(d, path, k, f" (line {line} of the file)")
        k += 1


def iter_grasps(path: str | os.PathLike) -> Iterator[Grasp]:
    """The grasp records of a file, one at a time (the formats and errors of :func:`load_grasps`).

    A JSONL file is read line by line, so a pool of ``10^5`` grasps streams through a command in
    flat memory; the other formats are loaded whole first.
    """
    path = Path(path)
    if path.suffix.lower() == ".jsonl" and path.is_file():
        return _iter_jsonl(path)
    return iter(load_grasps(path))


def load_grasps(path: str | os.PathLike) -> list[Grasp]:
    """Load grasp records from a JSON (one record or a list), JSONL, NPZ or Parquet file.

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    GraspFormatError
        If a record is malformed (the message names the file and the record index).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"grasp file not found: {path}")
    suffix = path.suffix.lower()
    if suffix == ".npz":
        return _load_npz(path)
    if suffix == ".parquet":
        try:
            import pyarrow.parquet as pq
        except ImportError:
            raise GraspFormatError(f"{path}: reading Parquet needs pyarrow (pip install 'firmopt[parquet]')") from None
        rows = pq.read_table(path).to_pylist()
        return [_from_record(json.loads(r["record"]), path, k) for k, r in enumerate(rows)]
    if suffix == ".jsonl":
        return list(_iter_jsonl(path))
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise GraspFormatError(f"{path}: not a text (UTF-8) grasp file: byte {exc.start} is {exc.object[exc.start:exc.start + 1]!r}") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError:
        return list(_iter_jsonl(path))  # JSON Lines with another extension
    items = data if isinstance(data, list) else data.get("grasps", [data]) if isinstance(data, dict) else None
    if items is None:
        raise GraspFormatError(f"{path}: expected a grasp record or a list of records")
    return [_from_record(d, path, k) for k, d in enumerate(items)]


def save_grasps(path: str | os.PathLike, grasps: Iterable[Grasp], *, append: bool = False) -> Path:
    """Write grasps to ``path`` (format from the suffix: ``.jsonl`` (default), ``.json``, ``.npz``,
    ``.parquet``). Whole-file writes are atomic; ``append=True`` appends to a JSONL file."""
    path = Path(path)
    grasps = list(grasps)
    suffix = path.suffix.lower()
    if append:
        if suffix != ".jsonl":
            raise ValueError(f"append=True needs a .jsonl file, got {path.name}")
        append_jsonl(path, [g.to_dict() for g in grasps])
        return path
    if suffix == ".npz":
        return atomic_write_bytes(path, _npz_bytes(grasps))
    if suffix == ".json":
        return atomic_write_text(path, json.dumps([g.to_dict() for g in grasps], indent=1))
    if suffix == ".parquet":
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError:
            raise ValueError("writing Parquet needs pyarrow (pip install 'firmopt[parquet]')") from None
        import io

        table = pa.table({"id": [g.id for g in grasps], "record": [g.to_json() for g in grasps]})
        buf = io.BytesIO()
        pq.write_table(table, buf)
        return atomic_write_bytes(path, buf.getvalue())
    return atomic_write_text(path, "".join(g.to_json() + "\n" for g in grasps))
