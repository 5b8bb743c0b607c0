"""A hand's actuation data: joint effort limits and position-servo gains, per actuated joint.

The built-in hands carry them in their ``hand.toml``'s own ``[actuation]`` table (each value's
source in a comment there)::

    [actuation]
    effort = 0.7                  # N m, every actuated joint (or a table {joint = N m})
    kp = 3.0                      # N m/rad, position-servo stiffness (number or table)
    kv = 0.05                     # N m s/rad, servo damping (number or table)

A table may give some joints and a ``default`` for the rest. Without an ``effort`` entry the
description's own joint effort limits (the URDF ``<limit effort>`` of each actuated joint) are
used; a joint with none (missing, zero or infinite) gets :data:`DEFAULT_EFFORT` with a warning
naming it, never a silent zero. Missing gains take :data:`DEFAULT_KP` / :data:`DEFAULT_KV`.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Mapping

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from .model import Hand

__all__ = ["Actuation", "actuation_of", "parse_actuation", "DEFAULT_EFFORT", "DEFAULT_KP", "DEFAULT_KV",
           "MissingEffortWarning"]

#: Effort limit (N m) of a joint whose description gives none: about a small hobby servo's or a
#: Dynamixel XC330's stall torque, the class of the hands firmopt ships.
DEFAULT_EFFORT = 1.0
#: Position-servo stiffness (N m/rad) and damping (N m s/rad) when the description gives none (the
#: built-in hands' values, ``robots/allegro/hand.toml`` says why).
DEFAULT_KP = 10.0
DEFAULT_KV = 0.2


class MissingEffortWarning(UserWarning):
    """A hand description gives no effort limit for some actuated joints (the default is used)."""


@dataclass(frozen=True)
class Actuation:
    """Effort limits and servo gains of the actuated joints (``hand.actuated_joint_names`` order).

    Attributes
    ----------
    effort : (n_act,) ndarray
        Largest torque (N m) each actuator exerts; the MuJoCo export's actuator force range.
    kp, kv : (n_act,) ndarray
        Position-servo stiffness (N m/rad) and damping (N m s/rad).
    defaulted : tuple of str
        Joints whose effort is :data:`DEFAULT_EFFORT` (the description gives none).
    """

    effort: np.ndarray
    kp: np.ndarray
    kv: np.ndarray
    defaulted: tuple[str, ...] = ()

    def __post_init__(self):
        for name in ("effort", "kp", "kv"):
            arr = np.array(getattr(self, name), dtype=float)
            if arr.ndim != 1 or not np.all(np.isfinite(arr)):
                raise ValueError(f"Actuation.{name} must be a finite 1-D array, got {getattr(self, name)!r}")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        if np.any(self.effort <= 0) or np.any(self.kp <= 0) or np.any(self.kv < 0):
            raise ValueError("Actuation: effort and kp must be > 0 and kv >= 0 for every actuated joint")
        if not self.effort.shape == self.kp.shape == self.kv.shape:
            raise ValueError("Actuation: effort, kp and kv need one value per actuated joint")


def _per_joint(value: Any, joints: tuple[str, ...], key: str, default: float | None) -> tuple[np.ndarray, list[str]]:
    """One value per joint from a number or a ``{joint: value, "default": value}`` table; the joints
    left without one are returned (their value ``nan`` when ``default`` is None)."""
    if value is None:
        value = {}
    if isinstance(value, Mapping):
        unknown = sorted(set(value) - set(joints) - {"default"})
        if unknown:
            raise ValueError(f"[actuation] {key}: unknown joints {unknown}; the actuated joints are {list(joints)}")
        fallback = value.get("default", default)
        out = [value.get(j, fallback) for j in joints]
        missing = [j for j, v in zip(joints, out) if v is None]
        return np.array([np.nan if v is None else float(v) for v in out]), missing
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"[actuation] {key} must be a number or a table {{joint = number}}, got {value!r}")
    return np.full(len(joints), float(value)), []


def parse_actuation(hand: "Hand", table: Mapping[str, Any] | None) -> Actuation:
    """The :class:`Actuation` of ``hand`` from a ``[actuation]`` table (None: the description's
    effort limits and the default gains; see the module docstring)."""
    table = dict(table or {})
    unknown = sorted(set(table) - {"effort", "kp", "kv"})
    if unknown:
        raise ValueError(f"[actuation] of {hand.name!r}: unknown keys {unknown}; allowed: effort, kp, kv")
    joints = hand.actuated_joint_names
    effort, missing = _per_joint(table.get("effort"), joints, "effort", None)
    if missing:
        urdf = np.asarray(hand.model.effortLimit, dtype=float)
        for k, joint in enumerate(joints):
            if joint in missing:
                value = urdf[hand.joint_names.index(joint)]
                effort[k] = value if np.isfinite(value) and value > 0 else np.nan
    defaulted = tuple(j for j, e in zip(joints, effort) if not np.isfinite(e))
    if defaulted:
        warnings.warn(f"hand {hand.name!r}: no effort limit for {', '.join(defaulted)}; using the default "
                      f"{DEFAULT_EFFORT:g} N m (robots.actuation.DEFAULT_EFFORT)", MissingEffortWarning, stacklevel=3)
        effort = np.where(np.isfinite(effort), effort, DEFAULT_EFFORT)
    kp, _ = _per_joint(table.get("kp"), joints, "kp", DEFAULT_KP)
    kv, _ = _per_joint(table.get("kv"), joints, "kv", DEFAULT_KV)
    return Actuation(effort, kp, kv, defaulted)


def actuation_of(hand: "Hand") -> Actuation:
    """The hand's :class:`Actuation`: its description's (``hand.actuation``), else derived from the
    model's joint effort limits with the default gains (a warning names joints without a limit)."""
    if hand.actuation is not None:
        return hand.actuation
    return parse_actuation(hand, None)
