"""Proxy spheres: unions of spheres inscribed in a hand's collision shapes, for smooth collision terms.

For the fast phase of grasp synthesis, every collision shape is replaced by spheres lying inside
it, so that a self-collision pair ``(i, j)`` becomes the smooth constraints
``|c_a - c_b| - r_a - r_b >= margin`` over the sphere pairs ``a`` of shape i, ``b`` of shape j.
The **coverage error** ``e_i`` of shape i is the largest distance from a point of the shape
(surface or inside) to the union of its spheres. With ``proxy`` the smallest sphere-pair value:

    proxy - e_i - e_j  <=  max(exact, 0)        and        exact  <=  proxy,

the right one because the spheres are inscribed, the left one because every point of a shape is
within ``e`` of its spheres (it holds for penetrating and nested shapes too, as the spheres fill
the shapes' insides). So ``proxy >= margin + e_i + e_j`` guarantees ``exact >= margin`` for any
``margin >= 0``, and ``proxy >= margin`` alone errs by at most ``e_i + e_j`` (an inscribed
approximation: optimistic, never conservative).

Construction (``tolerance`` = the largest coverage error asked for; None = the largest inscribed
spheres, one layer, neighbours tangent):

sphere
    itself (error 0).
capsule (r, length)
    spheres of radius r along the axis, spaced ``s <= 2 sqrt(2 r e + e^2)``; error
    ``sqrt(r^2 + s^2/4) - r`` (on the surface mid-way between two spheres). None: tangent
    spheres (s = 2r, error (sqrt 2 - 1) r).
box (half sides h)
    spheres of one radius ``rho = min(h) / layers`` centred on a lattice with spacing ``<= 2 rho``
    filling the box shrunk by ``rho``. The error is exactly ``(sqrt 3 - 1) rho``, attained at the
    corners (a corner is ``sqrt 3 rho`` from the centre of the sphere tangent to its three faces).
    None: one layer (``rho = min(h)``); a tolerance sets
    ``layers = ceil((sqrt 3 - 1) min(h) / tolerance)``. Boxes are expensive to cover: a sharp
    corner or edge needs small spheres near it, so the count grows like ``1 / tolerance^3``
    (an Allegro phalanx, 19.6 x 27.5 x 54 mm: 6 spheres at 7.2 mm, 36 at 3.6 mm).
cylinder (r, length)
    one row of tangent spheres of radius r along the axis when ``r <= length / 2`` and its error
    ``(sqrt 2 - 1) r`` (at the rims) meets the tolerance; otherwise layers of concentric rings of
    spheres of radius ``rho = min(r, length/2) / layers`` (spacing ``<= 2 rho`` along the axis,
    between rings and along each ring), with the error bound ``(sqrt 3 - 1) rho`` (not
    necessarily attained).

Sphere counts for the built-in hands (spheres / sphere pairs of the self-collision pairs, largest
coverage error): ``tolerance=None`` allegro 87 / 3080 (14.9 mm, the palm), leap 104 / 4204
(16.8 mm), realhand_l6 73 / 1532 (13.7 mm), shadow 88 / 2916 (47.6 mm, the forearm);
``tolerance=0.0075`` allegro 152 / 7018, leap 578 / 108724, realhand_l6 122 / 2446, shadow
829 / 113047. With many sphere pairs use :meth:`ProxySpheres.pair_distance_function` with
``smoothing`` (one soft-min value per shape pair), a per-shape ``tolerance`` (coarse spheres for
a palm or forearm) or a subset of the shape pairs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Sequence

import casadi as ca
import numpy as np

from .collision import check_pairs, make_geometry

if TYPE_CHECKING:  # pragma: no cover
    from .hand import Hand

__all__ = ["ProxySpheres", "primitive_proxies", "proxy_spheres"]

_CORNER = math.sqrt(3.0) - 1.0  # coverage error of a lattice of spacing 2 rho, per unit rho
_EDGE = math.sqrt(2.0) - 1.0  # the same along a row of tangent spheres
_SAFE_NORM = 1e-18  # m^2 under the square root of a centre distance: a finite gradient at 0


def _count(extent: float, rho: float) -> int:
    """Points needed on ``[-extent, extent]`` with spacing <= 2 rho (1 point when extent is 0)."""
    return 1 if extent <= 1e-12 else math.ceil(extent / rho - 1e-9) + 1


def _layers(half_min: float, tolerance: float | None) -> int:
    return 1 if tolerance is None else max(1, math.ceil(_CORNER * half_min / tolerance - 1e-9))


def _box(half: np.ndarray, tolerance: float | None):
    rho = float(half.min()) / _layers(float(half.min()), tolerance)
    axes = [np.linspace(-(h - rho), h - rho, _count(h - rho, rho)) for h in half]
    centres = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    return centres, np.full(len(centres), rho), _CORNER * rho


def _cylinder(radius: float, half_length: float, tolerance: float | None):
    base = min(radius, half_length)
    axis_row = radius <= half_length and (tolerance is None or _EDGE * radius <= tolerance)
    rho = base if axis_row else base / _layers(base, tolerance)
    heights = np.linspace(-(half_length - rho), half_length - rho, _count(half_length - rho, rho))
    ring_radii = np.linspace(radius - rho, 0.0, _count((radius - rho) / 2, rho)) if radius > rho else np.zeros(1)
    rings = []
    for u in ring_radii:  # chord between neighbours <= 2 rho, measured on the circle of radius u + rho
        m = 1 if u <= 1e-12 else math.ceil(math.pi * (u + rho) / rho - 1e-9)
        phi = 2 * np.pi * np.arange(m) / m
        rings.append(np.stack([u * np.cos(phi), u * np.sin(phi)], axis=1))
    layer = np.vstack(rings)
    centres = np.vstack([np.column_stack([layer, np.full(len(layer), z)]) for z in heights])
    # one sphere per layer (rho = radius): the rim, sqrt 2 rho from the end sphere's centre, is the worst
    return centres, np.full(len(centres), rho), (_EDGE if len(rings) == 1 else _CORNER) * rho


def _capsule(radius: float, length: float, tolerance: float | None):
    spacing = 2 * radius if tolerance is None else 2 * math.sqrt(2 * radius * tolerance + tolerance**2)
    n = _count(length / 2, spacing / 2)
    z = np.linspace(-length / 2, length / 2, n)
    step = length / (n - 1) if n > 1 else 0.0
    centres = np.column_stack([np.zeros(n), np.zeros(n), z])
    return centres, np.full(n, radius), math.sqrt(radius**2 + step**2 / 4) - radius


def primitive_proxies(kind: str, size: Sequence[float], tolerance: float | None = None):
    """Spheres inscribed in one primitive (its own frame) and their coverage error.

    Parameters
    ----------
    kind : {"sphere", "capsule", "cylinder", "box"}
    size : sequence of float
        As :func:`firmopt.robots.collision.make_geometry` (m).
    tolerance : float, optional
        Largest coverage error wanted (m, > 0); None = one layer of the largest inscribed spheres,
        neighbours tangent (see the module docstring).

    Returns
    -------
    centres : (k, 3) ndarray
    radii : (k,) ndarray
    coverage_error : float
        Largest distance from a point of the primitive (surface or inside) to the union of the
        spheres (m); exact for spheres, capsules and boxes, an upper bound for cylinders.
    """
    make_geometry(kind, size)  # validates kind and size
    if tolerance is not None and not (math.isfinite(tolerance) and tolerance > 0):
        raise ValueError(f"tolerance must be None or a finite distance > 0 m, got {tolerance!r}")
    size = [float(s) for s in size]
    if kind == "sphere":
        return np.zeros((1, 3)), np.array(size), 0.0
    if kind == "capsule":
        return _capsule(size[0], size[1], tolerance)
    if kind == "cylinder":
        return _cylinder(size[0], size[1] / 2, tolerance)
    return _box(np.array(size) / 2, tolerance)


@dataclass(frozen=True, eq=False)
class ProxySpheres:
    """Proxy spheres of every collision shape of a hand (see the module docstring).

    Attributes
    ----------
    shape : (n,) int ndarray
        Index into ``hand.collision_shapes`` of the shape each sphere belongs to (sorted).
    centres : (n, 3) ndarray
        Sphere centres in their shape's frame (m).
    radii : (n,) ndarray
    coverage_error : (n_shapes,) ndarray
        Per shape, the largest distance from a point of the shape to the union of its spheres.
    shape_pairs : (m, 2) int ndarray
        The shape pairs the proxy pairs approximate (``hand.self_collision_pairs`` by default).
    tolerances : tuple
        The tolerance each shape's spheres were built with (m or None).
    """

    shape: np.ndarray
    centres: np.ndarray
    radii: np.ndarray
    coverage_error: np.ndarray
    shape_pairs: np.ndarray
    tolerances: tuple = ()

    def __post_init__(self):
        for name in ("shape", "centres", "radii", "coverage_error", "shape_pairs"):
            getattr(self, name).flags.writeable = False

    @property
    def n_proxies(self) -> int:
        return len(self.radii)

    @property
    def n_shapes(self) -> int:
        return len(self.coverage_error)

    def of_shape(self, index: int) -> np.ndarray:
        """Indices of the spheres of shape ``index``."""
        return np.flatnonzero(self.shape == index)

    @cached_property
    def pairs(self) -> np.ndarray:
        """(k, 2) sphere index pairs: every sphere of shape i with every sphere of shape j, for each
        shape pair ``(i, j)`` in ``shape_pairs`` order (see :attr:`pair_owner`)."""
        blocks = [np.stack(np.meshgrid(self.of_shape(i), self.of_shape(j), indexing="ij"), -1).reshape(-1, 2)
                  for i, j in self.shape_pairs]
        return np.vstack(blocks) if blocks else np.zeros((0, 2), dtype=int)

    @cached_property
    def pair_owner(self) -> np.ndarray:
        """(k,) index into ``shape_pairs`` of each sphere pair."""
        counts = [len(self.of_shape(i)) * len(self.of_shape(j)) for i, j in self.shape_pairs]
        return np.repeat(np.arange(len(self.shape_pairs)), counts)

    @property
    def pair_errors(self) -> np.ndarray:
        """(m,) ``e_i + e_j`` per shape pair: add it to a margin to make the proxy constraint safe."""
        return self.coverage_error[self.shape_pairs].sum(axis=1)

    # ------------------------------------------------------------------ CasADi
    def _world_centres(self, shape_p, shape_R):
        columns = []
        for s in range(self.n_shapes):
            k = self.of_shape(s)
            if k.size:
                local = ca.DM(self.centres[k].T)
                columns.append(ca.mtimes(shape_R[:, 3 * s:3 * s + 3], local) + ca.repmat(shape_p[:, s], 1, k.size))
        return ca.horzcat(*columns)  # shapes in order and ``shape`` sorted: sphere order

    def world_function(self, name: str = "proxy_centres") -> ca.Function:
        """``casadi.Function`` ``(shape_p[3 x n_shapes], shape_R[3 x 3 n_shapes]) -> (centres[3 x n], radii[n])``.

        Inputs in the ``hand.casadi_fk()`` layout; centres in the world frame.
        """
        p, R = ca.SX.sym("shape_p", 3, self.n_shapes), ca.SX.sym("shape_R", 3, 3 * self.n_shapes)
        return ca.Function(name, [p, R], [self._world_centres(p, R), ca.DM(self.radii)],
                           ["shape_p", "shape_R"], ["centres", "radii"], {"cse": True})

    def pair_distance_function(self, smoothing: float | None = None, name: str = "proxy_distance") -> ca.Function:
        """``casadi.Function`` ``(shape_p, shape_R) -> d``: smooth approximate self-collision distances.

        Parameters
        ----------
        smoothing : float, optional
            None: ``d[k] = |c_a - c_b| - r_a - r_b`` for every sphere pair of :attr:`pairs`.
            A length ``tau`` (m, > 0): one value per shape pair, the soft minimum
            ``-tau log sum_k exp(-d_k / tau)`` over its sphere pairs, which lies in
            ``[min_k d_k - tau log K, min_k d_k]`` (K sphere pairs): never above the proxy distance.

        Notes
        -----
        The centre distance is ``sqrt(|c_a - c_b|^2 + 1e-18)`` (a finite gradient when two centres
        coincide; at most 1e-9 m above the true distance).
        """
        if smoothing is not None and not (math.isfinite(smoothing) and smoothing > 0):
            raise ValueError(f"smoothing must be None or a finite length > 0 m, got {smoothing!r}")
        p, R = ca.SX.sym("shape_p", 3, self.n_shapes), ca.SX.sym("shape_R", 3, 3 * self.n_shapes)
        centres = self._world_centres(p, R)
        a, b = self.pairs[:, 0].tolist(), self.pairs[:, 1].tolist()
        gap = centres[:, a] - centres[:, b]
        d = ca.sqrt(ca.sum1(gap * gap) + _SAFE_NORM).T - ca.DM(self.radii[a] + self.radii[b])
        if smoothing is not None:
            values, start = [], 0
            for count in np.bincount(self.pair_owner, minlength=len(self.shape_pairs)):
                block = d[start:start + count]
                low = ca.mmin(block)
                values.append(low - smoothing * ca.log(ca.sum1(ca.exp(-(block - low) / smoothing))))
                start += count
            d = ca.vertcat(*values)
        return ca.Function(name, [p, R], [d], ["shape_p", "shape_R"], ["d"], {"cse": True})


def proxy_spheres(
    hand: "Hand", tolerance: float | None = None, pairs: Sequence[tuple[int, int]] | None = None
) -> ProxySpheres:
    """Proxy spheres of every collision shape of ``hand`` (see the module docstring).

    Parameters
    ----------
    hand : Hand
    tolerance : float or sequence, optional
        Largest coverage error wanted per shape (m); None = one layer of tangent spheres; or one
        entry (float or None) per collision shape, e.g. coarse spheres for a palm that only the
        fingertips can reach.
    pairs : sequence of (i, j), optional
        Shape pairs to approximate; default ``hand.self_collision_pairs``.
    """
    n = len(hand.collision_shapes)
    per_shape = tolerance if isinstance(tolerance, (list, tuple, np.ndarray)) else [tolerance] * n
    if len(per_shape) != n:
        raise ValueError(f"tolerance must be None, a distance or {n} entries (one per collision shape), "
                         f"got {len(per_shape)} entries")
    shapes, centres, radii, errors = [], [], [], []
    for k, (s, tol) in enumerate(zip(hand.collision_shapes, per_shape)):
        c, r, e = primitive_proxies(s.kind, s.size, None if tol is None else float(tol))
        shapes.append(np.full(len(r), k))
        centres.append(c)
        radii.append(r)
        errors.append(e)
    shape_pairs = check_pairs(hand.self_collision_pairs if pairs is None else pairs, n)
    return ProxySpheres(np.concatenate(shapes), np.vstack(centres), np.concatenate(radii), np.array(errors),
                        shape_pairs, tuple(per_shape))
