"""Trial protocols: the lift with graded lateral pull, the six-axis shake, and their verdicts.

Timelines (paper ``apx:drkexec``, ``sssec:pickcompanion``, ``sssec:gagraspsimtest``):

*Lift* — the object is welded in place (a stand-in for the table) while the pad forces ramp up
(``grip_ramp``) and settle (``grip_hold``); the weld is released and the mount rises
``raise_height`` along a minimum-jerk profile in ``raise_time`` and dwells ``dwell``; then a lateral
force on the object's centre of mass grows through ``pull_multiples`` x the object's weight (each
reached by a minimum-jerk ramp of ``pull_ramp`` and held ``pull_hold``). The raise succeeds when
the object stays within the tolerance relative to the hand with at least ``min_pads`` pads in
contact; the graded outcome is the highest pull multiple held.

*Shake* — gravity off; after the same grip, a force ``mass * accel`` along each of +-x, +-y, +-z
(object axes) ramps up over ``ramp`` and is held ``hold``, one direction at a time from the same
gripped state. The outcome is the number of directions that retain the object.

Two verdicts are reported throughout: *standard* (3 cm / 30 degrees, the paper's) and *strict*
(2 mm / 2 degrees, for checking certificates, where any visible slip counts).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields

import numpy as np

from ..targets import GRAVITY  # m/s^2; also the unit of the grip and pull forces (multiples of the weight m g)
from ..validation import check_int, check_nonnegative, check_positive

__all__ = [
    "GRAVITY",
    "Tolerance",
    "STANDARD",
    "STRICT",
    "Protocol",
    "LiftProtocol",
    "ShakeProtocol",
    "SHAKE_DIRECTIONS",
    "min_jerk",
]


SHAKE_DIRECTIONS: dict[str, tuple[float, float, float]] = {
    "+x": (1.0, 0.0, 0.0),
    "-x": (-1.0, 0.0, 0.0),
    "+y": (0.0, 1.0, 0.0),
    "-y": (0.0, -1.0, 0.0),
    "+z": (0.0, 0.0, 1.0),
    "-z": (0.0, 0.0, -1.0),
}


def min_jerk(tau: float) -> float:
    """Minimum-jerk blend ``10 t^3 - 15 t^4 + 6 t^5`` of ``tau`` clipped to [0, 1] (a scalar: called every step)."""
    t = 0.0 if tau <= 0.0 else (1.0 if tau >= 1.0 else float(tau))
    return t * t * t * (10.0 + t * (-15.0 + 6.0 * t))


@dataclass(frozen=True)
class Tolerance:
    """Largest slip (m) and rotation (degrees) of the object relative to the hand still counted as held."""

    slip: float
    rotation: float

    def __post_init__(self):
        object.__setattr__(self, "slip", check_positive(self.slip, "Tolerance.slip", "m"))
        object.__setattr__(self, "rotation", check_positive(self.rotation, "Tolerance.rotation", "degrees"))

    def holds(self, slip: float, rotation: float) -> bool:
        return slip <= self.slip and rotation <= self.rotation


STANDARD = Tolerance(0.03, 30.0)
STRICT = Tolerance(0.002, 2.0)


_MAY_BE_ZERO = {"grip_hold", "dwell", "pull_ramp"}  # durations that may be 0; every other number must be > 0


@dataclass(frozen=True)
class Protocol:
    """Grip and verdict parameters shared by every protocol.

    Parameters
    ----------
    grip : float
        Sum of the pad normal forces in multiples of the object's weight ``m g`` (split among the
        pads by the grasp's balanced internal force). The default 5 makes a centred two-pad pinch
        need mu > 0.2 to hold its weight and 0.28 / 0.63 / 1.22 for the 1 / 3 / 6 x pulls, so the
        sweep 0.2 ... 0.7 grades it.
    grip_ramp, grip_hold : float
        Seconds to ramp the pad forces up (object welded in place) and to let them settle.
    min_pads : int
        Fewest pads (finger groups) touching the object for it to count as held.
    standard, strict : Tolerance
        The two verdicts (3 cm / 30 deg and 2 mm / 2 deg).
    check_every : int
        Simulation steps between pose and contact checks (an early exit happens at a check).
    """

    grip: float = 5.0  # sum of the pad normal forces, in multiples of the object's weight m g
    grip_ramp: float = 0.1
    grip_hold: float = 0.1
    min_pads: int = 2
    standard: Tolerance = STANDARD
    strict: Tolerance = STRICT
    check_every: int = 10  # simulation steps between pose and contact checks

    def __post_init__(self):
        name = type(self).__name__
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, float | int) and not isinstance(v, bool) and f.name not in ("min_pads", "check_every"):
                check = check_nonnegative if f.name in _MAY_BE_ZERO else check_positive
                object.__setattr__(self, f.name, check(v, f"{name}.{f.name}"))
        for key in ("min_pads", "check_every"):
            object.__setattr__(self, key, check_int(getattr(self, key), f"{name}.{key}", low=1))
        for key in ("standard", "strict"):
            if not isinstance(getattr(self, key), Tolerance):
                raise ValueError(f"{name}.{key} must be a Tolerance, got {getattr(self, key)!r}")

    def to_dict(self) -> dict:
        """Plain-data record of every parameter (stored with each trial)."""
        return asdict(self)


@dataclass(frozen=True)
class LiftProtocol(Protocol):
    """Gravity-on lift with a graded lateral pull (see the module docstring).

    Parameters (besides :class:`Protocol`'s)
    ----------------------------------------
    raise_height, raise_time, dwell : float
        Minimum-jerk raise of the mount (m, s) and the pause after it (s).
    pull_multiples : tuple of float
        Increasing lateral pull stages in multiples of the weight (``()``: raise only).
    pull_ramp, pull_hold : float
        Seconds to ramp to each stage and to hold it.
    pull_direction : 3-vector, optional
        Horizontal pull direction in object axes. By default the horizontal direction in which the
        pads' normals help least: the eigenvector of ``sum_i n_i,h n_i,h^T`` with the smallest
        eigenvalue (``n_i,h`` the horizontal part of the inward normals); for a pinch, across the
        pinch line, where friction alone must carry the pull.
    """

    name: str = field(default="lift", init=False)
    raise_height: float = 0.12
    raise_time: float = 0.8
    dwell: float = 0.2
    pull_multiples: tuple[float, ...] = (1.0, 3.0, 6.0)
    pull_ramp: float = 0.25
    pull_hold: float = 1.0
    pull_direction: tuple[float, float, float] | None = None

    def __post_init__(self):
        super().__post_init__()
        mult = tuple(check_positive(k, "LiftProtocol.pull_multiples entries") for k in self.pull_multiples)
        if list(mult) != sorted(mult):
            raise ValueError(f"LiftProtocol.pull_multiples must be increasing positive numbers, got {self.pull_multiples!r}")
        object.__setattr__(self, "pull_multiples", mult)
        if self.pull_direction is not None:
            d = np.asarray(self.pull_direction, dtype=float).ravel()
            if d.shape != (3,) or not np.all(np.isfinite(d)) or abs(d[2]) > 1e-9 or np.linalg.norm(d) < 1e-9:
                raise ValueError(
                    f"LiftProtocol.pull_direction must be a horizontal 3-vector (z = 0), got {self.pull_direction!r}"
                )
            object.__setattr__(self, "pull_direction", tuple((d / np.linalg.norm(d)).tolist()))

    @property
    def a_max(self) -> float:
        """Peak acceleration of the minimum-jerk raise, ``10 / sqrt(3) * h / T^2`` (m/s^2)."""
        return 10.0 / math.sqrt(3.0) * self.raise_height / self.raise_time**2

    def resolve_pull_direction(self, normals: np.ndarray) -> np.ndarray:
        """The pull direction for contacts with these inward normals (object axes, unit, z = 0)."""
        if self.pull_direction is not None:
            return np.asarray(self.pull_direction)
        h = np.asarray(normals, dtype=float)[:, :2]
        w, v = np.linalg.eigh(h.T @ h)
        d = v[:, 0]
        if d[int(np.argmax(np.abs(d) > 1e-12))] < 0:  # deterministic sign: first non-zero entry positive
            d = -d
        return np.array([d[0], d[1], 0.0])


@dataclass(frozen=True)
class ShakeProtocol(Protocol):
    """Gravity-off six-axis shake (see the module docstring).

    Parameters (besides :class:`Protocol`'s)
    ----------------------------------------
    accel : float
        Disturbance force per unit object mass (m/s^2; default one g).
    ramp, hold : float
        Seconds to ramp the disturbance up and to hold it, per direction.
    directions : tuple of str
        Which of ``+x -x +y -y +z -z`` (object axes) to test.
    """

    name: str = field(default="shake", init=False)
    accel: float = GRAVITY  # disturbance force = object mass * accel
    ramp: float = 0.1
    hold: float = 0.5
    directions: tuple[str, ...] = tuple(SHAKE_DIRECTIONS)

    def __post_init__(self):
        super().__post_init__()
        dirs = tuple(self.directions)
        bad = [d for d in dirs if d not in SHAKE_DIRECTIONS]
        if bad or not dirs or len(set(dirs)) != len(dirs):
            raise ValueError(f"ShakeProtocol.directions must be distinct names from {list(SHAKE_DIRECTIONS)}, got {self.directions!r}")
        object.__setattr__(self, "directions", dirs)
