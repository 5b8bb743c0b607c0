"""Initial conditions for grasp synthesis: a palm pose facing the object and a finger preshape.

Like FRoGGeR's sampler (paper ``sec:synthesis``): the palm is placed around the object's oriented
bounding box, facing it from one of the box's six face normals (tilted at random) with a random
roll; the fingers take a preshape between the hand's
open and closed configurations; the palm is then moved so that the fingertip centroid sits over
the object's centre while the palm stays clear of the object. Each hand has its own sampler
settings (:data:`HAND_SAMPLERS`): how far the fingers are pre-closed and how the thumb opposes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["SamplerConfig", "HAND_SAMPLERS", "InitialGuess", "principal_axes", "sample_initial", "sampler_for",
           "TABLE_DRAWS", "TABLE_MAX_DESCENT"]

#: Draws of a sample with a table before the one whose hand reaches lowest is kept.
TABLE_DRAWS = 16
#: With a table, approach directions (face normals) at most this far below the horizon (rad): the
#: palm comes from above or the side, never from under the object.
TABLE_MAX_DESCENT = float(np.deg2rad(30.0))


@dataclass(frozen=True)
class SamplerConfig:
    """Settings of the initial-condition sampler.

    Attributes
    ----------
    preshape : (float, float)
        Range of the blend ``s`` in ``q = q_open + s (q_closed - q_open)``.
    clearance : (float, float)
        Range of the palm's clearance from the object along the approach axis (m).
    tip_depth : (float, float)
        Where the fingertip centroid is put along the approach axis, as a fraction of the object's
        half-depth past its centre (0: at the centre).
    lateral_noise : float
        Standard deviation of a random shift of the palm across the approach axis (m).
    q_noise : float
        Standard deviation of joint noise added to the preshape (rad), clipped to the limits.
    approach_jitter : float
        Standard deviation (rad, roughly) of the tilt of the approach direction away from the
        oriented bounding box's face normal it is drawn from.
    """

    preshape: tuple[float, float] = (0.25, 0.6)
    clearance: tuple[float, float] = (0.005, 0.02)
    tip_depth: tuple[float, float] = (-0.2, 0.2)
    lateral_noise: float = 0.005
    q_noise: float = 0.05
    approach_jitter: float = 0.35

    def __post_init__(self):
        for name in ("preshape", "clearance", "tip_depth"):
            lo, hi = getattr(self, name)
            if not lo <= hi:
                raise ValueError(f"{name} must be a (low, high) range with low <= high, got {(lo, hi)}")
        if self.lateral_noise < 0 or self.q_noise < 0:
            raise ValueError("lateral_noise and q_noise must be >= 0")


#: Per-hand sampler settings (hands not listed use the defaults).
HAND_SAMPLERS: dict[str, SamplerConfig] = {
    "allegro": SamplerConfig(preshape=(0.2, 0.5), clearance=(0.005, 0.02)),
    "leap": SamplerConfig(preshape=(0.2, 0.5), clearance=(0.005, 0.02)),
    "realhand_l6": SamplerConfig(preshape=(0.15, 0.45), clearance=(0.003, 0.012), lateral_noise=0.003),
    "shadow": SamplerConfig(preshape=(0.2, 0.5), clearance=(0.005, 0.015)),
}


def sampler_for(hand_name: str) -> SamplerConfig:
    """The sampler settings of a hand (defaults for hands without their own)."""
    return HAND_SAMPLERS.get(hand_name, SamplerConfig())


@dataclass(frozen=True)
class InitialGuess:
    """A sampled initial condition: palm pose (4x4, object frame) and actuated joint angles."""

    palm_pose: np.ndarray
    q: np.ndarray


def principal_axes(vertices: np.ndarray) -> np.ndarray:
    """The principal axes (rows of a 3 x 3 array) of a vertex set: the face normals of its oriented
    bounding box, up to sign."""
    vertices = np.asarray(vertices, dtype=float)
    return np.linalg.svd(vertices - vertices.mean(axis=0), full_matrices=False)[2]


def _approach_direction(axes: np.ndarray, rng: np.random.Generator, jitter: float,
                        above_table: bool = False) -> np.ndarray:
    """A face normal of the object's oriented bounding box (``axes``: :func:`principal_axes`), each
    of the six with equal probability (with ``above_table``, those at most
    :data:`TABLE_MAX_DESCENT` below the horizon), tilted by Gaussian noise of scale ``jitter``
    (kept above that limit)."""
    low = -np.sin(TABLE_MAX_DESCENT)
    if above_table:
        normals = np.concatenate([axes, -axes])
        normals = normals[normals[:, 2] >= low - 1e-9]
        u = normals[rng.integers(len(normals))]
    else:
        u = axes[rng.integers(3)] * rng.choice((-1.0, 1.0))
    u = u + jitter * rng.normal(size=3)
    u = u / np.linalg.norm(u)
    if above_table and u[2] < low:  # tilted too far down: back onto the limit, same azimuth
        flat = np.hypot(u[0], u[1])
        u = np.array([u[0] / flat * np.cos(TABLE_MAX_DESCENT), u[1] / flat * np.cos(TABLE_MAX_DESCENT), low]) \
            if flat > 1e-9 else np.array([1.0, 0.0, 0.0])
    return u


def _random_rotation_facing(u: np.ndarray, roll: float) -> np.ndarray:
    """Rotation whose z axis is ``-u`` (the palm faces the object from direction ``u``)."""
    z = -u / np.linalg.norm(u)
    helper = np.eye(3)[int(np.argmin(np.abs(z)))]
    x0 = helper - (helper @ z) * z
    x0 /= np.linalg.norm(x0)
    y0 = np.cross(z, x0)
    x = np.cos(roll) * x0 + np.sin(roll) * y0
    return np.column_stack([x, np.cross(z, x), z])


def sample_initial(hand, obj, rng: np.random.Generator, config: SamplerConfig | None = None,
                   axes: np.ndarray | None = None, table_height: float | None = None) -> InitialGuess:
    """Sample a palm pose facing ``obj`` and a preshape of ``hand``.

    Parameters
    ----------
    hand : firmopt.robots.Hand
    obj : firmopt.objects.Object
    rng : numpy.random.Generator
    config : SamplerConfig, optional
        Default: :func:`sampler_for` the hand.
    axes : (3, 3) ndarray, optional
        :func:`principal_axes` of ``obj.mesh.vertices``, computed here when not given (an SVD of
        every vertex: pass it when sampling one object many times).
    table_height : float, optional
        z (object frame) of a table plane: no approach from below, and the hand's collision shapes
        above it (:data:`TABLE_DRAWS` draws at most; else the draw whose hand reaches lowest the
        least).
    """
    from firmopt.robots import forward_kinematics

    from .checks import lowest_point

    cfg = sampler_for(hand.name) if config is None else config
    vertices = np.asarray(obj.mesh.vertices, dtype=float)
    axes = principal_axes(vertices) if axes is None else axes
    if table_height is None:
        return _draw(hand, vertices, rng, cfg, axes, False)
    best, best_low = None, -np.inf
    for _ in range(TABLE_DRAWS):
        guess = _draw(hand, vertices, rng, cfg, axes, True)
        low = lowest_point(hand, forward_kinematics(hand, hand.data(), guess.q, palm_pose=guess.palm_pose))
        if low >= table_height:
            return guess
        if low > best_low:
            best, best_low = guess, low
    return best


def _draw(hand, vertices: np.ndarray, rng: np.random.Generator, cfg: SamplerConfig, axes: np.ndarray,
          above_table: bool) -> InitialGuess:
    """One draw of :func:`sample_initial`."""
    from firmopt.robots import forward_kinematics

    u = _approach_direction(axes, rng, cfg.approach_jitter, above_table)
    R = _random_rotation_facing(u, rng.uniform(-np.pi, np.pi))
    s = rng.uniform(*cfg.preshape)
    q = hand.q_open + s * (hand.q_closed - hand.q_open)
    q = hand.clip(q + rng.normal(scale=cfg.q_noise, size=q.shape)) if cfg.q_noise else q
    tips = forward_kinematics(hand, hand.data(), q).tips  # palm frame = world here
    centroid = tips.mean(axis=0)
    support = float(np.max(vertices @ u))  # object extent along the approach direction
    depth = rng.uniform(*cfg.tip_depth) * support
    # fingertip centroid at the object's centre (shifted along u by `depth`), palm clear of the object
    p = -depth * u - R @ centroid
    lateral = rng.normal(scale=cfg.lateral_noise, size=3)
    p += lateral - (lateral @ u) * u
    gap = p @ u - support
    need = rng.uniform(*cfg.clearance)
    if gap < need:
        p += (need - gap) * u
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return InitialGuess(T, q)
