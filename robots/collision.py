"""Self-collision of a hand: the shape pairs to check and their Coal signed distances.

:func:`pair_distances` is the plain query; :class:`SelfDistance` is the reusable one (Coal
functors that warm-start GJK, witness points and normals, an optional bounding-sphere cutoff)
that synthesis linearizes between solves. The shapes' geometry is :mod:`firmopt.geometry`'s;
the Coal request is :func:`firmopt.geometry.distance_request`.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Sequence

import coal
import numpy as np

from firmopt.geometry import coal_transform, distance_request, placement_gradients

from .frames import parent_joint

if TYPE_CHECKING:  # pragma: no cover
    from .kinematics import HandPlacements
    from .model import CollisionShape, Hand

__all__ = ["PairQuery", "SelfDistance", "check_pairs", "geometric_parents", "pair_distances", "pair_gradients",
           "self_collision_pairs"]


def geometric_parents(model, bodies: set[int]) -> dict[int, int]:
    """Nearest ancestor joint that carries collision geometry, for each joint in ``bodies``.

    Joints without geometry (e.g. the zero-length knuckle of a universal joint) are skipped, so a
    phalanx hanging from the palm through a bare knuckle counts as adjacent to the palm. Joint 0
    (the root body) is its own parent.
    """
    parents = {}
    for joint in bodies:
        parent = model.parents[joint] if joint > 0 else 0
        while parent > 0 and parent not in bodies:
            parent = model.parents[parent]
        parents[joint] = parent
    return parents


def self_collision_pairs(
    model, shapes: Sequence["CollisionShape"], exclude_links: Sequence[tuple[str, str]] = ()
) -> tuple[tuple[int, int], ...]:
    """Pairs of shape indices to check for self-collision.

    Excluded: shapes on the same rigid body (same Pinocchio joint), shapes on adjacent bodies
    (a body and its nearest geometric ancestor, see :func:`geometric_parents`), and pairs of
    bodies listed in ``exclude_links`` (link or frame names, either order).
    """
    joints = [parent_joint(model, s.frame) for s in shapes]
    parents = geometric_parents(model, set(joints))
    excluded = set()
    for a, b in exclude_links:
        ja, jb = (parent_joint(model, n) for n in (a, b))
        excluded |= {(ja, jb), (jb, ja)}
    pairs = []
    for i in range(len(shapes)):
        for j in range(i + 1, len(shapes)):
            ji, jj = joints[i], joints[j]
            if ji == jj or parents[ji] == jj or parents[jj] == ji or (ji, jj) in excluded:
                continue
            pairs.append((i, j))
    return tuple(pairs)


def check_pairs(pairs: Sequence[tuple[int, int]], n_shapes: int) -> np.ndarray:
    """``pairs`` as an (m, 2) int array; ValueError unless each is two distinct indices in [0, n_shapes)."""
    array = np.asarray(pairs, dtype=int).reshape(-1, 2) if len(pairs) else np.zeros((0, 2), dtype=int)
    if array.size and (array.min() < 0 or array.max() >= n_shapes or np.any(array[:, 0] == array[:, 1])):
        raise ValueError(f"pairs must be pairs (i, j) of distinct shape indices in [0, {n_shapes}), got {list(pairs)}")
    return array


def pair_distances(
    hand: "Hand", placements: "HandPlacements", pairs: Sequence[tuple[int, int]] | None = None
) -> np.ndarray:
    """Signed distances (m; negative = penetration depth) between pairs of collision shapes.

    Parameters
    ----------
    hand : Hand
    placements : HandPlacements
        From :func:`firmopt.robots.forward_kinematics`.
    pairs : sequence of (i, j), optional
        Shape index pairs; default ``hand.self_collision_pairs``.
    """
    pairs = hand.self_collision_pairs if pairs is None else pairs
    request, out = distance_request(), np.empty(len(pairs))
    transforms = [coal_transform(placements.shape_positions[i], placements.shape_rotations[i])
                  for i in range(len(hand.collision_shapes))]
    for k, (i, j) in enumerate(pairs):
        result = coal.DistanceResult()
        out[k] = coal.distance(
            hand.collision_shapes[i].geometry, transforms[i],
            hand.collision_shapes[j].geometry, transforms[j], request, result,
        )
    return out


@dataclasses.dataclass(frozen=True)
class PairQuery:
    """Result of :meth:`SelfDistance.__call__` for m shape pairs ``(i, j)`` (world frame, SI units).

    Attributes
    ----------
    distance : (m,) ndarray
        Signed distances, negative = penetration depth.
    points_i, points_j : (m, 3) ndarray
        Witness points on shape i and on shape j.
    normals : (m, 3) ndarray
        Unit normals from shape i towards shape j: moving shape j along it increases the distance.
    exact : (m,) bool ndarray
        False where the pair was beyond the cutoff: the distance (and witness points) are those of
        the two shapes' bounding spheres.
    """

    distance: np.ndarray
    points_i: np.ndarray
    points_j: np.ndarray
    normals: np.ndarray
    exact: np.ndarray


def pair_gradients(query: PairQuery, pairs: np.ndarray, positions: np.ndarray, rotations: np.ndarray):
    """Gradients of each pair distance w.r.t. the placements ``x = R a + t`` of its two shapes.

    To first order a rigid (or affine) motion changes the distance by ``n . (delta w_j - delta w_i)``
    at the witness points ``w``, so ``dd/dt_j = n``, ``dd/dR_j[a, b] = n[a] (R_j^T (w_j - t_j))[b]``
    and the same with a minus sign for shape i (exact wherever the witness points are unique).

    Parameters
    ----------
    query : PairQuery
    pairs : (m, 2) int ndarray
    positions, rotations : (n_shapes, 3) and (n_shapes, 3, 3) ndarray

    Returns
    -------
    grad_t : (m, 2, 3) ndarray
        ``[:, 0]`` w.r.t. ``t_i``, ``[:, 1]`` w.r.t. ``t_j``.
    grad_R : (m, 2, 3, 3) ndarray
        The same for the rotation entries ``R[a, b]``.
    """
    i, j = pairs[:, 0], pairs[:, 1]
    t_i, R_i = placement_gradients(-query.normals, query.points_i, positions[i], rotations[i])
    t_j, R_j = placement_gradients(query.normals, query.points_j, positions[j], rotations[j])
    return np.stack([t_i, t_j], axis=1), np.stack([R_i, R_j], axis=1)


class SelfDistance:
    """Signed distances (Coal GJK/EPA) of a hand's self-collision pairs, with witness points.

    Parameters
    ----------
    hand : Hand
    pairs : sequence of (i, j), optional
        Shape index pairs (``i != j``); default ``hand.self_collision_pairs``.
    cutoff : float or None
        m. A pair whose bounding spheres are more than ``cutoff`` apart gets the distance between
        its bounding spheres (a lower bound of the exact one, smooth, with its exact gradient)
        without a Coal query; None = exact everywhere. Inside an NLP keep it above the clearance
        asked for (``d >= margin``): only inactive constraints see the bound, and the value stays
        above ``cutoff`` on both sides of the switch. At random configurations a cutoff of a few
        centimetres skips most pairs (``tests/benchmarks/test_bench_collision.py`` times it).

    Examples
    --------
    >>> self_distance = SelfDistance(hand)
    >>> q = self_distance(forward_kinematics(hand, hand.data(), hand.q_open))   # PairQuery
    >>> q = self_distance(positions=t, rotations=R)                             # (n, 3), (n, 3, 3)

    The distance is only C0 where the closest features jump (e.g. two faces becoming parallel):
    use it in inequality constraints (``d >= margin``). A CasADi callback on it is experimental:
    :func:`firmopt.experimental.self_distance_function`.
    """

    def __init__(self, hand: "Hand", pairs: Sequence[tuple[int, int]] | None = None, cutoff: float | None = None):
        n = len(hand.collision_shapes)
        array = check_pairs(hand.self_collision_pairs if pairs is None else pairs, n)
        if cutoff is not None and not (np.isfinite(cutoff) and cutoff >= 0):
            raise ValueError(f"cutoff must be None or a finite distance >= 0 m, got {cutoff!r}")
        self.hand, self.pairs, self.cutoff = hand, array, None if cutoff is None else float(cutoff)
        self.n_shapes = n
        geometries = [s.geometry for s in hand.collision_shapes]
        self._radii = np.array([s.shape.bounding_radius for s in hand.collision_shapes])
        # Coal functors (they warm-start GJK from the previous call), scratch placements and results
        self._work = [(i, j, coal.ComputeDistance(geometries[i], geometries[j]), coal.DistanceResult())
                      for i, j in array.tolist()]
        self._transforms = [coal.Transform3s() for _ in range(n)]
        self._request = distance_request()

    @property
    def n_pairs(self) -> int:
        return len(self.pairs)

    def __call__(self, placements: "HandPlacements | None" = None, *, positions=None, rotations=None) -> PairQuery:
        """Distances at a :class:`HandPlacements`, or at ``positions`` (n, 3) and ``rotations`` (n, 3, 3)."""
        t, R = self._placements(placements, positions, rotations)
        m, i, j = self.n_pairs, self.pairs[:, 0], self.pairs[:, 1]
        distance, points_i, normals = np.empty(m), np.empty((m, 3)), np.empty((m, 3))
        near = np.ones(m, dtype=bool)
        if self.cutoff is not None:  # bounding spheres about the shape origins t
            gap = t[j] - t[i]
            length = np.linalg.norm(gap, axis=1)
            lower = length - self._radii[i] - self._radii[j]
            near = (lower <= self.cutoff) | (length < 1e-12)
            far = ~near
            normals[far] = gap[far] / length[far, None]
            distance[far] = lower[far]
            points_i[far] = t[i[far]] + self._radii[i[far], None] * normals[far]
        for transform, p, M in zip(self._transforms, t, R):
            transform.setTranslation(p)
            transform.setRotation(M)
        request, transforms, work = self._request, self._transforms, self._work
        index = np.flatnonzero(near).tolist()
        for k in index:
            a, b, functor, result = work[k]
            result.clear()  # a result keeps the smallest distance it has seen
            distance[k] = functor(transforms[a], transforms[b], request, result)
        if index:
            points_i[index] = [work[k][3].getNearestPoint1() for k in index]
            normals[index] = [work[k][3].normal for k in index]
        # Coal's witness points satisfy w_j = w_i + d n (separated and penetrating)
        return PairQuery(distance, points_i, points_i + distance[:, None] * normals, normals, near)

    def _placements(self, placements, positions, rotations) -> tuple[np.ndarray, np.ndarray]:
        if placements is not None:
            positions, rotations = placements.shape_positions, placements.shape_rotations
        t, R = np.asarray(positions, dtype=float), np.asarray(rotations, dtype=float)
        if t.shape != (self.n_shapes, 3) or R.shape != (self.n_shapes, 3, 3):
            raise ValueError(
                f"positions/rotations must have shapes ({self.n_shapes}, 3)/({self.n_shapes}, 3, 3), "
                f"got {t.shape}/{R.shape}"
            )
        if not (np.isfinite(t).all() and np.isfinite(R).all()):
            raise ValueError("positions/rotations must be finite")
        return t, R
