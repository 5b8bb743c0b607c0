"""Builder: the built-in hands' ``hand.toml`` descriptions (format documented in ``robots/README.md``).

A ``hand.toml`` names a URDF (a file beside it, or one installed by a PyPI package) and adds the
fingertips, the palm frame, the preshapes, the collision primitives, the excluded pairs, the
actuation (effort limits, servo gains: :mod:`firmopt.robots.actuation`) and the synthesis defaults
(``[synthesis]``: :data:`SYNTHESIS_DEFAULTS`);
:func:`load_description` reads it and builds the Hand with :func:`firmopt.robots.from_urdf`.
"""

from __future__ import annotations

import dataclasses
import sys
from importlib import metadata
from pathlib import Path

import numpy as np
import pinocchio as pin

from firmopt.validation import check_nonnegative

from .actuation import parse_actuation
from .model import Hand
from .urdf import from_urdf

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["load_description", "package_file", "palm_from_axes", "SYNTHESIS_DEFAULTS"]


def package_file(distribution: str, relative: str) -> Path:
    """A data file installed by a PyPI distribution (e.g. example-robot-data's cmeel prefix)."""
    try:
        files = metadata.distribution(distribution).files or []
    except metadata.PackageNotFoundError as exc:
        raise ValueError(f"the {distribution!r} package is not installed (pip install {distribution})") from exc
    for f in files:
        if str(f).replace("\\", "/").endswith(relative):
            return Path(f.locate()).resolve()
    raise ValueError(f"{relative!r} not found in the installed {distribution!r} package")


def palm_from_axes(origin, x_axis, z_axis) -> pin.SE3:
    """Canonical palm frame from its origin and its x (to the middle finger) and z (out of the palm)
    axes, all in the root frame; the axes are orthonormalised (z kept, x made orthogonal)."""
    z = np.asarray(z_axis, dtype=float)
    z = z / np.linalg.norm(z)
    x = np.asarray(x_axis, dtype=float)
    x = x - z * (x @ z)
    x = x / np.linalg.norm(x)
    return pin.SE3(np.column_stack([x, np.cross(z, x), z]), np.asarray(origin, dtype=float))


def load_description(path: Path) -> Hand:
    """The Hand described by a built-in ``hand.toml``."""
    with open(path, "rb") as fh:
        spec = tomllib.load(fh)
    if "urdf" in spec:
        urdf = path.parent / spec["urdf"]
    else:
        urdf = package_file(spec["urdf_package"], spec["urdf_package_path"])
    palm = spec["palm"]
    shapes = spec.get("collision")
    hand = from_urdf(
        urdf,
        fingertips=spec["fingertips"],
        palm_frame=palm_from_axes(palm["origin"], palm["x_axis"], palm["z_axis"]),
        name=spec["name"],
        actuated=spec["actuated"],
        q_open=spec["preshapes"]["open"],
        q_closed=spec["preshapes"]["closed"],
        collision_shapes=shapes,
        exclude_pairs=[tuple(p) for p in spec.get("exclude_pairs", [])],
    )
    return dataclasses.replace(hand, actuation=parse_actuation(hand, spec.get("actuation")),
                               centroid_weight=_synthesis_defaults(spec.get("synthesis", {}), path)["centroid_weight"])


#: Keys of a ``hand.toml``'s ``[synthesis]`` table (the hand's synthesis defaults) and their values when absent.
SYNTHESIS_DEFAULTS = {"centroid_weight": 0.0}


def _synthesis_defaults(table: dict, path: Path) -> dict:
    """The ``[synthesis]`` table, checked (unknown keys and bad values name the file)."""
    unknown = sorted(set(table) - set(SYNTHESIS_DEFAULTS))
    if unknown:
        raise ValueError(f"{path}: unknown [synthesis] keys {unknown}; allowed: {sorted(SYNTHESIS_DEFAULTS)}")
    out = {**SYNTHESIS_DEFAULTS, **table}
    out["centroid_weight"] = check_nonnegative(out["centroid_weight"], f"{path}: [synthesis] centroid_weight")
    return out
