"""The paper's object set as named presets: four primitives and four primitive YCB stand-ins.

The stand-ins carry the real objects' dimensions, **measured** as the axis-aligned extents of the
YCB Google-16k scans (``firmopt data fetch ycb``; the watertight ``_clean`` remesh where there is
one), and the masses listed for the YCB object set (Calli et al., 2015):

=================  ==========  ==========================================  ========
preset             primitive   measured extents (mm)                       mass
=================  ==========  ==========================================  ========
tennis_ball        Sphere      66.98 x 67.03 x 66.46 -> radius 33.41 mm    0.058 kg
master_chef_can    Cylinder    102.53 x 102.38 x 140.18 -> r 51.23, h 140.2  0.414 kg
tomato_soup_can    Cylinder    67.64 x 67.65 x 101.74 -> r 33.82, h 101.7  0.349 kg
potted_meat_can    Box         102.03 x 60.07 x 83.64                      0.370 kg
=================  ==========  ==========================================  ========

(radius = mean of the transverse extents / 2; the scan's z axis is the can axis.) Every stand-in
record has ``stand_in=True`` and a ``note`` naming the YCB object; for the real geometry use
``firmopt.objects.ycb(name)``.
"""

from __future__ import annotations

from functools import cache
from typing import Callable

from .base import Object
from .primitives import Box, Cylinder, Sphere

__all__ = ["get", "available", "YCB_MASSES"]

#: Masses (kg) listed for the YCB object set (Calli et al., 2015), by YCB id.
YCB_MASSES: dict[str, float] = {
    "002_master_chef_can": 0.414,
    "005_tomato_soup_can": 0.349,
    "006_mustard_bottle": 0.603,
    "010_potted_meat_can": 0.370,
    "056_tennis_ball": 0.058,
}


def _stand_in(ycb_id: str, extents_mm: str) -> dict:
    return {
        "mass": YCB_MASSES[ycb_id],
        "stand_in": True,
        "note": f"primitive stand-in for YCB {ycb_id}; dimensions from the scan's extents {extents_mm} mm",
    }


_PRESETS: dict[str, Callable[[], Object]] = {
    "sphere": lambda: Sphere(0.035, name="sphere", id="sphere"),
    "cube": lambda: Box((0.06, 0.06, 0.06), name="cube", id="cube"),
    "box": lambda: Box((0.04, 0.06, 0.10), name="box", id="box"),
    "cylinder": lambda: Cylinder(0.03, 0.10, name="cylinder", id="cylinder"),
    "tennis_ball": lambda: Sphere(
        0.03341, name="tennis_ball", id="tennis_ball", **_stand_in("056_tennis_ball", "66.98 x 67.03 x 66.46")
    ),
    "master_chef_can": lambda: Cylinder(
        0.05123,
        0.14018,
        name="master_chef_can",
        id="master_chef_can",
        **_stand_in("002_master_chef_can", "102.53 x 102.38 x 140.18"),
    ),
    "tomato_soup_can": lambda: Cylinder(
        0.03382,
        0.10174,
        name="tomato_soup_can",
        id="tomato_soup_can",
        **_stand_in("005_tomato_soup_can", "67.64 x 67.65 x 101.74"),
    ),
    "potted_meat_can": lambda: Box(
        (0.10203, 0.06007, 0.08364),
        name="potted_meat_can",
        id="potted_meat_can",
        **_stand_in("010_potted_meat_can", "102.03 x 60.07 x 83.64"),
    ),
}


def available() -> tuple[str, ...]:
    """Names accepted by :func:`get`."""
    return tuple(_PRESETS)


@cache
def _build(name: str) -> Object:
    return _PRESETS[name]()


def get(name: str) -> Object:
    """The preset object ``name`` (one shared immutable instance per name).

    Parameters
    ----------
    name : str
        One of ``available()``: ``sphere`` (r 35 mm), ``cube`` (60 mm), ``box`` (40 x 60 x 100 mm),
        ``cylinder`` (r 30 mm, h 100 mm) — density 1000 kg/m^3 — and the YCB stand-ins
        ``tennis_ball``, ``master_chef_can``, ``tomato_soup_can``, ``potted_meat_can``.

    Raises
    ------
    ValueError
        Unknown name (the message lists the names).
    """
    if not isinstance(name, str) or name not in _PRESETS:
        raise ValueError(f"unknown object preset {name!r}; available: {', '.join(_PRESETS)}")
    return _build(name)
