"""Hand descriptions (Pinocchio + Coal + CasADi + MuJoCo) and their loader.

>>> import firmopt.robots as robots
>>> hand = robots.load("allegro")            # or "leap", "realhand_l6", "shadow"
>>> placements = robots.forward_kinematics(hand, hand.data(), hand.q_open)

The project's own descriptions live in ``robots/<name>/`` (URDF kinematics + ``hand.toml`` with
fingertips, palm frame, preshapes and primitive collision shapes); the Allegro URDF comes from the
``example-robot-data`` package at run time.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from .collision import PairQuery, SelfDistance, pair_distances
from .hand import (
    CollisionShape,
    Fingertip,
    Hand,
    HandPlacements,
    fingertip_jacobians,
    forward_kinematics,
    forward_kinematics_full,
)
from .proxies import ProxySpheres, proxy_spheres

__all__ = [
    "CollisionShape",
    "Fingertip",
    "Hand",
    "HandPlacements",
    "PairQuery",
    "ProxySpheres",
    "SelfDistance",
    "available_hands",
    "fingertip_jacobians",
    "forward_kinematics",
    "forward_kinematics_full",
    "load",
    "pair_distances",
    "proxy_spheres",
]

_HANDS = ("allegro", "leap", "realhand_l6", "shadow")


def available_hands() -> tuple[str, ...]:
    """Names accepted by :func:`load`."""
    return _HANDS


def description_path(name: str) -> Path:
    """The ``hand.toml`` of a built-in hand."""
    if name not in _HANDS:
        raise ValueError(f"unknown hand {name!r}; available hands: {', '.join(_HANDS)}")
    return Path(str(resources.files(__name__).joinpath(name, "hand.toml")))


def load(name: str) -> Hand:
    """Load a built-in hand by name (``available_hands()``); a new Hand on each call."""
    from .description import load_description

    return load_description(description_path(name))
