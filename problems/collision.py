"""The exact collision constraints of synthesis as one CasADi callback of the hand's coordinates.

Rows: the Coal signed distance of every non-fingertip hand shape to the object, then of every
self-collision pair. The callback takes the hand part of the decision vector ``x = (palm position,
quaternion, q)`` directly: it evaluates the shape placements and their Jacobian with a compiled
SX function (the hand's CasADi FK), queries Coal only for the *active* rows, and chains Coal's
witness-point gradients with the placement Jacobian, so the NLP graph around it stays one node
(measured on Allegro: ~5x cheaper per Ipopt iteration than composing the shape-level callbacks
with the FK in an MX graph). Inactive rows (far from contact when the exact phase starts) read a
constant ``INACTIVE`` with a zero gradient; the caller leaves their bounds open.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from firmopt.callbacks import SparseJacobianCallback

__all__ = ["CollisionConstraints", "INACTIVE"]

#: Value (m) reported for inactive rows.
INACTIVE = 1.0


class CollisionConstraints:
    """Coal distances of a hand (shapes vs object, self-collision pairs) as a function of ``x``.

    Parameters
    ----------
    hand : firmopt.robots.Hand
    obj : firmopt.objects.Object
    x : casadi.SX
        The hand's decision variables ``(palm position, quaternion, q)`` (column).
    shape_p, shape_R : casadi.SX
        Shape placements as expressions of ``x`` (the hand's ``casadi_fk`` layout).
    cutoff : float
        Distances beyond it may be lower bounds (see ``HandObjectDistance``/``SelfDistance``).
    """

    def __init__(self, hand, obj, x: ca.SX, shape_p: ca.SX, shape_R: ca.SX, cutoff: float = 0.02):
        from firmopt.objects import HandObjectDistance
        from firmopt.robots import SelfDistance

        self.hand, self.obj, self.cutoff = hand, obj, float(cutoff)
        self.others = [k for k, s in enumerate(hand.collision_shapes) if not s.is_fingertip]
        self.pairs = np.asarray(hand.self_collision_pairs, dtype=int).reshape(-1, 2)
        self.n_rows = len(self.others) + len(self.pairs)
        self.n_x = x.shape[0]
        self._placements = ca.Function("shape_placements", [x], [shape_p, shape_R])
        self._placement_jacobians = ca.Function(
            "shape_placement_jacobians", [x], [ca.jacobian(ca.vec(shape_p), x), ca.jacobian(ca.vec(shape_R), x)]
        )
        self._object = {}  # active shape subsets -> HandObjectDistance
        self._self = {}  # active pair subsets -> SelfDistance
        self._HandObjectDistance, self._SelfDistance = HandObjectDistance, SelfDistance
        self.active = np.ones(self.n_rows, dtype=bool)
        self._memo_x, self._memo = None, None
        rows = np.repeat(np.arange(self.n_rows), self.n_x)
        cols = np.tile(np.arange(self.n_x), self.n_rows)
        self.function = SparseJacobianCallback("hand_collisions", [(self.n_x, 1)], self.n_rows, [(rows, cols)],
                                               lambda x_: self._query(x_)[0], lambda x_: [self._jacobian(x_).ravel()])

    def set_active(self, active: np.ndarray) -> None:
        """Choose the rows Coal evaluates (the others read ``INACTIVE``)."""
        active = np.asarray(active, dtype=bool)
        if active.shape != (self.n_rows,):
            raise ValueError(f"active must have {self.n_rows} entries, got {active.shape}")
        self.active = active.copy()
        self._memo_x = None

    def _query(self, x: np.ndarray):
        """Distances at ``x`` and what their Jacobian needs (memoized: Ipopt asks g then its
        Jacobian at the same point, and evaluates many trial points whose Jacobian it never asks)."""
        x = np.asarray(x, dtype=float).ravel()
        if self._memo_x is not None and np.array_equal(x, self._memo_x):
            return self._memo
        P, R = (np.asarray(v, dtype=float) for v in self._placements(x))
        n_shapes = P.shape[1]
        positions = P.T
        rotations = R.reshape(3, n_shapes, 3).transpose(1, 0, 2)
        values = np.full(self.n_rows, INACTIVE)
        n_obj = len(self.others)
        parts = []
        rows = np.flatnonzero(self.active[:n_obj])
        if rows.size:
            key = tuple(rows)
            if key not in self._object:
                shapes = [self.hand.collision_shapes[self.others[r]].geometry for r in rows]
                self._object[key] = self._HandObjectDistance(shapes, self.obj, cutoff=self.cutoff)
            idx = [self.others[r] for r in rows]
            q = self._object[key](positions=positions[idx], rotations=rotations[idx])
            values[rows] = q.distance
            parts.append(("object", rows, idx, q))
        prow = np.flatnonzero(self.active[n_obj:])
        if prow.size:
            key = tuple(prow)
            if key not in self._self:
                self._self[key] = self._SelfDistance(self.hand, pairs=self.pairs[prow], cutoff=self.cutoff)
            sd = self._self[key]
            q = sd(positions=positions, rotations=rotations)
            values[n_obj + prow] = q.distance
            parts.append(("self", n_obj + prow, sd.pairs, q))
        self._memo_x, self._memo = x, (values, positions, rotations, parts)
        return self._memo

    def _jacobian(self, x: np.ndarray) -> np.ndarray:
        """Coal's witness-point gradients chained with the shape-placement Jacobians."""
        from firmopt.robots.collision import pair_gradients

        values, positions, rotations, parts = self._query(x)
        x = np.asarray(x, dtype=float).ravel()
        n_shapes = positions.shape[0]
        Jp, JR = (np.asarray(v, dtype=float) for v in self._placement_jacobians(x))
        Jp = Jp.reshape(n_shapes, 3, self.n_x)  # row 3 s + a
        JR = JR.reshape(n_shapes, 3, 3, self.n_x).transpose(0, 2, 1, 3)  # row 9 s + 3 b + a -> (s, a, b)
        jac = np.zeros((self.n_rows, self.n_x))
        for kind, rows, idx, q in parts:
            if kind == "object":
                grad_t, grad_R = q.jacobians(positions[idx], rotations[idx])
                jac[rows] = np.einsum("ka,kan->kn", grad_t, Jp[idx]) + np.einsum("kab,kabn->kn", grad_R, JR[idx])
            else:
                grad_t, grad_R = pair_gradients(q, idx, positions, rotations)
                for side in (0, 1):
                    s = idx[:, side]
                    jac[rows] += (np.einsum("ka,kan->kn", grad_t[:, side], Jp[s])
                                  + np.einsum("kab,kabn->kn", grad_R[:, side], JR[s]))
        return jac
