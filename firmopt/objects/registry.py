"""Rebuild objects from their records: ``from_dict`` (``obj.to_dict()``) and ``from_id`` (``obj.id``)."""

from __future__ import annotations

import json
import re

from .base import Object
from .primitives import Box, Capsule, Cylinder, Primitive, Sphere
from .presets import available, get

__all__ = ["from_dict", "from_id"]

_PRIMITIVES: dict[str, type[Primitive]] = {cls.__name__.lower(): cls for cls in (Sphere, Box, Cylinder, Capsule)}
_CANONICAL = re.compile(r"^(?P<kind>[a-z]+)\((?P<args>.*)\)$")
_ARG = re.compile(r"(?P<key>\w+)=(?P<value>\[[^\]]*\]|[^,]+)")


def from_dict(record: dict) -> Object:
    """Object from its ``to_dict()`` record.

    Primitive records are rebuilt exactly; mesh records reload their source (a YCB id through
    :func:`firmopt.objects.ycb` or a file path through :meth:`Mesh.load`) with the recorded mass.
    """
    if not isinstance(record, dict) or "kind" not in record:
        raise ValueError(f"an object record must be a dict with a 'kind' key, got {record!r:.200}")
    kind = record["kind"]
    if kind in _PRIMITIVES:
        cls = _PRIMITIVES[kind]
        fields = {k: record[k] for k in ("mass", "name", "id", "stand_in", "note") if k in record}
        dims = {k: record[k] for k in cls.__dataclass_fields__ if k in record and k not in fields and k != "density"}
        if "extents" in dims:
            dims["extents"] = tuple(dims["extents"])
        return cls(**dims, **fields)
    if kind == "mesh":
        from .mesh import Mesh

        return Mesh.from_dict(record)
    raise ValueError(f"unknown object kind {kind!r}; expected one of {', '.join([*_PRIMITIVES, 'mesh'])}")


def from_id(object_id: str) -> Object:
    """Object from the stable id a grasp record stores.

    Accepted forms: a preset name (``"cylinder"``, see ``available()``), ``"ycb:<name>"``
    (``FIRMOPT_YCB_DIR`` or the default asset root), ``"mesh:<path>"`` and the canonical primitive
    form ``"kind(dim=value,...,mass=value)"`` that primitives report as their id.
    """
    if not isinstance(object_id, str):
        raise ValueError(f"object id must be a string, got {object_id!r}")
    if object_id in available():
        return get(object_id)
    if object_id.startswith("ycb:"):
        from .ycb import ycb

        return ycb(object_id[4:])
    if object_id.startswith("mesh:"):
        from .mesh import Mesh

        return Mesh.load(object_id[5:])
    match = _CANONICAL.match(object_id)
    if match and match["kind"] in _PRIMITIVES:
        args = {m["key"]: json.loads(m["value"]) for m in _ARG.finditer(match["args"])}
        if "extents" in args:
            args["extents"] = tuple(args["extents"])
        try:
            return _PRIMITIVES[match["kind"]](**args)
        except TypeError as err:
            raise ValueError(f"malformed primitive id {object_id!r}: {err}") from None
    raise ValueError(
        f"unknown object id {object_id!r}; expected a preset ({', '.join(available())}), "
        "'ycb:<name>', 'mesh:<path>' or 'kind(dim=value,...,mass=value)'"
    )
