"""Collision constraints of synthesis linearized at Coal's witness points: SX rows with parameters.

Coal gives, for a hand shape and the object (or two hand shapes), the signed distance ``d`` and
the unit normal ``n`` between the witness points. Around that configuration the rows keep the
*gap along the fixed axis* ``n`` (the separating-axis bound of the distance) above the clearance:

    hand-object    n . p(x) - s(x, n) - n . w_obj                          (n fixed in the object frame)
    shapes i, j    n . (p_j(x) - p_i(x)) - s_i(x, n) - s_j(x, n)           (n fixed in the palm frame)

with ``p`` a shape's origin and ``s(x, n)`` its support half-width along ``n`` (the shape as a
rounded box, :mod:`firmopt.geometry.support`). At the point of linearization the gap equals
Coal's distance (for convex pairs the witness direction is a separating axis achieving it); away
from it, it never exceeds the distance of two shapes (any axis gives a lower bound) and of a
shape and a convex object piece (it stays behind the tangent plane), so a row that holds cannot
hide a collision it was built for: unlike a witness *point* kept outside, a box cannot tip
another corner in (on Allegro, rounds with witness points needed more re-solves for a distal
box than these). The smoothing of the support widths is compensated in the offset at the point
of linearization.

The rows are *slots*: a few SX rows whose shapes (one-hot selections) and witness data are NLP
parameters, so one compiled program serves every round and every attempt and no callback runs
inside Ipopt. That was the cheapest of the designs tried per Ipopt iteration: an exact phase with
a Coal callback (:mod:`firmopt.experimental`), or one row per self-collision pair (Ipopt's cost
grows with the rows, free rows included), cost several times more than a few slots, which cost
little more than no collision rows (``tests/benchmarks/test_bench_synthesis.py`` times a round
with slots, ``test_bench_collision.py`` the callbacks). An unused slot reads 1 m with a zero
gradient.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from firmopt.geometry.support import support_width, support_width_numeric

__all__ = ["ACTIVATION", "SlotAssignment", "WitnessSlots"]

#: Shapes/pairs within this distance (m) of their clearance get a slot.
ACTIVATION = 0.004


@dataclass(frozen=True)
class SlotAssignment:
    """Which hand-object rows (indices into ``WitnessSlots.others``) and self-collision pairs
    (indices into ``WitnessSlots.pairs``) hold the slots, and the slots' parameter values."""

    objects: tuple[int, ...]
    pairs: tuple[int, ...]
    values: np.ndarray


class WitnessSlots:
    """Slots of linearized hand-object and self-collision rows (see the module docstring).

    Parameters
    ----------
    hand : firmopt.robots.Hand
    obj : firmopt.objects.Object
    shape_p, shape_R : casadi.SX
        Shape placements in the object frame (``robots.casadi_fk(hand)`` layout: 3 x n, 3 x 3n).
    palm_shape_p, palm_shape_R : casadi.SX
        The same in the canonical palm frame.
    n_object_slots, n_pair_slots : int
        Number of slots of each kind (rows of the NLP).
    clearances : (len(others),) array
        Required distance of each non-fingertip shape from the object (m).
    self_margin : float
        Required distance of the self-collision pairs (m).
    cutoff : float
        Coal queries beyond it may return bounding-sphere lower bounds (``SelfDistance``,
        ``HandObjectDistance``); keep it above ``ACTIVATION`` plus the clearances.

    Attributes
    ----------
    others : list of int
        The non-fingertip shapes (candidates of the hand-object slots).
    pairs : (n_pairs, 2) int ndarray
        The self-collision pairs (candidates of the pair slots).
    params : casadi.SX
        The slots' parameters (``n_params``).
    rows : casadi.SX
        The slots' gaps minus their clearances (``n_slots``; keep them >= 0).
    """

    def __init__(self, hand, obj, shape_p: ca.SX, shape_R: ca.SX, palm_shape_p: ca.SX, palm_shape_R: ca.SX,
                 n_object_slots: int, n_pair_slots: int, clearances, self_margin: float, cutoff: float):
        from firmopt.objects import HandObjectDistance
        from firmopt.robots import SelfDistance

        self.others = [k for k, s in enumerate(hand.collision_shapes) if not s.is_fingertip]
        self.pairs = np.asarray(hand.self_collision_pairs, dtype=int).reshape(-1, 2)
        self.clearances = np.asarray(clearances, dtype=float)
        self.self_margin = float(self_margin)
        boxes = [s.shape.rounded_box() for s in hand.collision_shapes]
        self.half = np.array([h for h, _ in boxes])
        self.rounding = np.array([r for _, r in boxes])
        n = self.n_shapes = len(hand.collision_shapes)
        self.n_object_slots = int(n_object_slots) if self.others else 0
        self.n_pair_slots = int(n_pair_slots) if len(self.pairs) else 0
        # object slot: selection (n), axis (3), h (3), r, offset; pair slot: selections of i and j,
        # axis (3, palm frame), h_i (3), r_i, h_j (3), r_j, offset
        self._object_size, self._pair_size = n + 8, 2 * n + 12
        self.n_params = self.n_object_slots * self._object_size + self.n_pair_slots * self._pair_size
        self.params = ca.SX.sym("witness", self.n_params)

        def shape(P, R, select):  # origin and rotation of the selected shape
            return ca.mtimes(P, select), sum((select[k] * R[:, 3 * k:3 * k + 3] for k in range(n)), ca.SX.zeros(3, 3))

        rows, offset = [], 0
        for _ in range(self.n_object_slots):
            v = self.params[offset:offset + self._object_size]
            offset += self._object_size
            p, R = shape(shape_p, shape_R, v[:n])
            axis, h, r, b = v[n:n + 3], v[n + 3:n + 6], v[n + 6], v[n + 7]
            rows.append(ca.dot(axis, p) - support_width(R, axis, h, r) - b)
        for _ in range(self.n_pair_slots):
            v = self.params[offset:offset + self._pair_size]
            offset += self._pair_size
            (pi, Ri), (pj, Rj) = shape(palm_shape_p, palm_shape_R, v[:n]), shape(palm_shape_p, palm_shape_R, v[n:2 * n])
            axis, b = v[2 * n:2 * n + 3], v[2 * n + 11]
            rows.append(ca.dot(axis, pj - pi) - support_width(Ri, axis, v[2 * n + 3:2 * n + 6], v[2 * n + 6])
                        - support_width(Rj, axis, v[2 * n + 7:2 * n + 10], v[2 * n + 10]) - b)
        self.rows = ca.vertcat(*rows) if rows else ca.SX(0, 1)
        self.n_slots = self.n_object_slots + self.n_pair_slots
        self._object = HandObjectDistance([hand.collision_shapes[k].geometry for k in self.others], obj,
                                          cutoff=cutoff) if self.others else None
        self._self = SelfDistance(hand, cutoff=cutoff) if len(self.pairs) else None

    def empty(self) -> SlotAssignment:
        """Every slot unused (each row reads 1 m, gradient 0)."""
        values = np.zeros(self.n_params)
        ends = np.concatenate([self._object_size * np.arange(1, self.n_object_slots + 1),
                               self.n_object_slots * self._object_size
                               + self._pair_size * np.arange(1, self.n_pair_slots + 1)])
        values[ends.astype(int) - 1] = -1.0
        return SlotAssignment((), (), values)

    def assign(self, placements, palm_rotation: np.ndarray, previous: SlotAssignment | None = None,
               activation: float = ACTIVATION) -> SlotAssignment:
        """Linearize at ``placements`` (``HandPlacements`` in the object frame; ``palm_rotation``
        the palm's rotation there).

        The rows within ``activation`` of their clearance get the slots, the most violated first;
        rows of ``previous`` keep theirs while they stay within ``3 activation``. Each slot's
        offset makes its row equal Coal's distance minus the clearance here.
        """
        values = self.empty().values
        objects, pairs = (), ()
        n, P, R = self.n_shapes, placements.shape_positions, placements.shape_rotations
        if self._object is not None and self.n_object_slots:
            qo = self._object(positions=P[self.others], rotations=R[self.others])
            objects = self._choose(qo.distance - self.clearances, self.n_object_slots, activation,
                                   () if previous is None else previous.objects)
            for slot, r in enumerate(objects):
                k, axis = self.others[r], qo.normals[r]  # from the object into the shape
                gap = axis @ P[k] - support_width_numeric(R[k], axis, self.half[k], self.rounding[k])
                v = np.zeros(self._object_size)
                v[k] = 1.0
                v[n:] = np.concatenate([axis, self.half[k], [self.rounding[k], gap - qo.distance[r] + self.clearances[r]]])
                values[slot * self._object_size:(slot + 1) * self._object_size] = v
        if self._self is not None and self.n_pair_slots:
            qs = self._self(placements)
            pairs = self._choose(qs.distance - self.self_margin, self.n_pair_slots, activation,
                                 () if previous is None else previous.pairs)
            start = self.n_object_slots * self._object_size
            for slot, r in enumerate(pairs):
                i, j = self.pairs[r]
                axis = palm_rotation.T @ qs.normals[r]  # from shape i towards shape j, palm frame
                Ri, Rj = palm_rotation.T @ R[i], palm_rotation.T @ R[j]
                gap = (qs.normals[r] @ (P[j] - P[i]) - support_width_numeric(Ri, axis, self.half[i], self.rounding[i])
                       - support_width_numeric(Rj, axis, self.half[j], self.rounding[j]))
                v = np.zeros(self._pair_size)
                v[i], v[n + j] = 1.0, 1.0
                v[2 * n:] = np.concatenate([axis, self.half[i], [self.rounding[i]], self.half[j], [self.rounding[j]],
                                            [gap - qs.distance[r] + self.self_margin]])
                values[start + slot * self._pair_size:start + (slot + 1) * self._pair_size] = v
        return SlotAssignment(tuple(objects), tuple(pairs), values)

    @staticmethod
    def _choose(excess: np.ndarray, n_slots: int, activation: float, previous) -> list[int]:
        """Rows for the slots, the worst first: those within ``activation`` of their clearance and
        previous holders still within ``3 activation``."""
        candidates = {r for r in previous if excess[r] < 3 * activation}
        candidates |= set(np.flatnonzero(excess < activation).tolist())
        return sorted(candidates, key=lambda r: excess[r])[:n_slots]
