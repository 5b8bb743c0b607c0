"""Coal distances as CasADi functions: ``casadi.Callback`` s with exact sparse Jacobians.

Experimental (see :mod:`firmopt.experimental`). Synthesis does not call Coal inside Ipopt: it
linearizes Coal's distances at the witness points between solves (:mod:`firmopt.problems.collision`),
which ``tests/benchmarks/test_bench_collision.py`` and ``test_bench_synthesis.py`` time against
these callbacks.

The functions take the placements in the FK layout of :func:`firmopt.robots.casadi_fk`,
``(shape_p[3 x n], shape_R[3 x 3n])``. Row k depends on the placements of its own shapes only
(3 + 9 Jacobian entries per shape), second derivatives are zero, non-finite inputs give NaN
distances (:class:`~firmopt.experimental.callbacks.SparseJacobianCallback`). CasADi does not own
Python callbacks: keep the returned function alive while any expression built on it is in use
(it keeps the distance object it queries alive).
"""

from __future__ import annotations

import numpy as np

from firmopt.geometry import from_fk_layout

from .callbacks import LastCall, SparseJacobianCallback

__all__ = ["placement_callback", "self_distance_function", "hand_object_distance_function"]


def placement_callback(name: str, n_shapes: int, row_shapes: np.ndarray, query, gradients) -> SparseJacobianCallback:
    """``casadi.Callback`` ``(shape_p[3 x n], shape_R[3 x 3n]) -> d[m]`` on a numeric distance query.

    Parameters
    ----------
    name : str
    n_shapes : int
        ``n``: placements in the FK layout (:func:`firmopt.geometry.from_fk_layout`).
    row_shapes : (m, s) int ndarray
        Row k of ``d`` depends on the placements of the shapes ``row_shapes[k]`` only (the sparsity
        of its exact Jacobians: 3 + 9 entries per shape).
    query : callable
        ``query(positions (n, 3), rotations (n, 3, 3))`` -> a result with ``distance`` (m,);
        memoized, so values and Jacobians at one point share one query.
    gradients : callable
        ``gradients(result, positions, rotations)`` -> (m, s, 3) and (m, s, 3, 3) arrays (any shape
        with that C order): the derivatives of row k w.r.t. the positions and rotations of its shapes.
    """
    memo = LastCall(lambda p, R: query(*from_fk_layout(p, R)))

    def values(p, R):
        return memo(p, R).distance

    def jacobians(p, R):
        grad_t, grad_R = gradients(memo(p, R), *from_fk_layout(p, R))
        return grad_t.ravel(), grad_R.ravel()

    # vec(shape_p): entry (a, s) at 3 s + a; vec(shape_R): entry (a, 3 s + b) at 9 s + 3 b + a
    row_shapes = np.asarray(row_shapes, dtype=int)
    m, per_row = row_shapes.shape
    rows = np.repeat(np.arange(m), per_row)
    s = row_shapes.ravel()
    a, b = np.arange(3), np.arange(3)
    cols_p = (3 * s[:, None] + a[None, :]).ravel()  # (m, s, a): the order of grad_t
    cols_R = (9 * s[:, None, None] + 3 * b[None, None, :] + a[None, :, None]).ravel()  # (m, s, a, b)
    patterns = [(np.repeat(rows, 3), cols_p), (np.repeat(rows, 9), cols_R)]
    return SparseJacobianCallback(name, [(3, n_shapes), (3, 3 * n_shapes)], m, patterns, values, jacobians)


def self_distance_function(self_distance, name: str = "self_distance") -> SparseJacobianCallback:
    """The pair distances of a :class:`firmopt.robots.SelfDistance` as ``(shape_p, shape_R) -> d[m]``.

    >>> sd = SelfDistance(hand, cutoff=0.02)
    >>> f = self_distance_function(sd)                 # keep f alive while g is in use
    >>> g = f(*robots.casadi_fk(hand)(T_palm, q)[2:])
    """
    from firmopt.robots.collision import pair_gradients

    pairs = self_distance.pairs
    return placement_callback(
        name, self_distance.n_shapes, pairs,
        lambda t, R: self_distance(positions=t, rotations=R),
        lambda query, t, R: pair_gradients(query, pairs, t, R),
    )


def hand_object_distance_function(distance, name: str = "hand_object_distance") -> SparseJacobianCallback:
    """The distances of a :class:`firmopt.objects.HandObjectDistance` as ``(shape_p, shape_R) -> d[k]``
    (row i depends on shape i only: block-diagonal Jacobians)."""
    return placement_callback(
        name, distance.n_shapes, np.arange(distance.n_shapes)[:, None],
        lambda t, R: distance(positions=t, rotations=R),
        lambda query, t, R: query.jacobians(t, R),
    )
