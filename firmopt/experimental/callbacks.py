"""CasADi ``Callback`` for numeric functions with exact sparse Jacobians (Coal distances and the like).

Experimental (see :mod:`firmopt.experimental`): no production path runs a Python callback inside Ipopt.

A :class:`SparseJacobianCallback` wraps a numeric ``y = f(x_0, ..., x_{n-1})`` (``y`` a vector,
each ``x_i`` a dense matrix) whose first derivatives are known in closed form with a known
sparsity pattern, e.g. signed distances whose gradients come from witness points and normals.
Level 0 evaluates ``y``; its Jacobian (level 1) returns the sparse blocks ``dy/dvec(x_i)``
(column-major ``vec``, CasADi's order); second derivatives are reported as structurally zero (a
Gauss-Newton-like choice for distances, exact for a sphere against a flat face).

Inputs that contain NaN or inf give NaN outputs instead of an exception: a Python exception in a
callback aborts the evaluation with a traceback, whereas NaN lets Ipopt backtrack its trial step.

CasADi does not own Python callbacks: whoever builds one must keep it (and the object holding it)
alive while any ``casadi.Function`` using it is in use.
"""

from __future__ import annotations

from typing import Callable, Sequence

import casadi as ca
import numpy as np

__all__ = ["LastCall", "SparseJacobianCallback", "triplet_sparsity"]


class LastCall:
    """``fn(*arrays)``, recomputed only when the arrays differ from those of the previous call
    (Ipopt asks a callback's value and derivatives at one point: they share one query)."""

    def __init__(self, fn: Callable):
        self.fn, self.arrays, self.result = fn, None, None

    def __call__(self, *arrays: np.ndarray):
        if self.arrays is None or any(not np.array_equal(a, b) for a, b in zip(arrays, self.arrays)):
            self.arrays, self.result = tuple(np.array(a, copy=True) for a in arrays), self.fn(*arrays)
        return self.result


def triplet_sparsity(n_rows: int, n_cols: int, rows, cols) -> tuple[ca.Sparsity, np.ndarray]:
    """Sparsity of the entries ``(rows[k], cols[k])`` and where entry k lands among its nonzeros.

    Returns ``(sparsity, slot)``: values given in triplet order ``v`` become the nonzeros
    ``nz[slot] = v`` of a ``casadi.DM(sparsity, nz)``. Entries must be distinct.
    """
    rows, cols = np.asarray(rows, dtype=int).ravel(), np.asarray(cols, dtype=int).ravel()
    if rows.shape != cols.shape:
        raise ValueError(f"rows and cols must have the same length, got {rows.size} and {cols.size}")
    labels = ca.DM.triplet(rows.tolist(), cols.tolist(), ca.DM(np.arange(1.0, rows.size + 1)), n_rows, n_cols)
    if labels.nnz() != rows.size:
        raise ValueError("the (row, col) entries of a Jacobian pattern must be distinct")
    order = np.asarray(labels.nonzeros(), dtype=int) - 1  # triplet index of each nonzero
    slot = np.empty(rows.size, dtype=int)
    slot[order] = np.arange(rows.size)
    return labels.sparsity(), slot


class SparseJacobianCallback(ca.Callback):
    """``casadi.Callback`` ``(x_0, ..., x_{n-1}) -> y[m]`` with exact sparse Jacobians.

    Parameters
    ----------
    name : str
        Name of the CasADi function.
    input_shapes : sequence of (int, int)
        Shapes of the dense inputs ``x_i``.
    n_out : int
        Length ``m`` of the output vector.
    patterns : sequence of (rows, cols)
        One per input: the structural nonzeros of ``dy/dvec(x_i)`` (an ``m x numel(x_i)``
        matrix; ``vec`` is column-major, so entry ``(a, b)`` of a 3 x k input is column ``a + 3 b``).
    values : callable
        ``values(*arrays) -> (m,) ndarray`` with ``arrays`` the inputs as 2-D float arrays.
    jacobians : callable
        ``jacobians(*arrays) -> sequence of 1-D arrays``: the entries of each pattern, in the
        order its ``(rows, cols)`` lists them.
    order : {0, 1}
        0 = the function itself; 1 = its Jacobian (built by CasADi through :meth:`get_jacobian`).

    Notes
    -----
    ``values`` and ``jacobians`` are called at the same point by Ipopt: memoize the underlying
    query (:class:`LastCall`) so that it runs once per point.
    """

    def __init__(
        self,
        name: str,
        input_shapes: Sequence[tuple[int, int]],
        n_out: int,
        patterns: Sequence[tuple[Sequence[int], Sequence[int]]],
        values: Callable[..., np.ndarray],
        jacobians: Callable[..., Sequence[np.ndarray]],
        order: int = 0,
    ):
        ca.Callback.__init__(self)
        if len(patterns) != len(input_shapes):
            raise ValueError(f"one Jacobian pattern per input is needed, got {len(patterns)} for {len(input_shapes)}")
        if order not in (0, 1):
            raise ValueError(f"order must be 0 or 1, got {order!r}")
        self.input_shapes = [tuple(int(n) for n in s) for s in input_shapes]
        self.n_out, self.order = int(n_out), order
        self.patterns = [tuple(np.asarray(p, dtype=int) for p in pattern) for pattern in patterns]
        self.values, self.jacobians = values, jacobians
        blocks = [
            triplet_sparsity(self.n_out, r * c, *pattern) for (r, c), pattern in zip(self.input_shapes, self.patterns)
        ]
        self._sparsities = [s for s, _ in blocks]
        self._slots = [slot for _, slot in blocks]
        self._derivative = None  # keeps the next level alive while CasADi references it
        self.construct(name, {})

    # ------------------------------------------------------------------ signature
    def _inputs(self) -> list[ca.Sparsity]:
        dense = [ca.Sparsity.dense(r, c) for r, c in self.input_shapes]
        return dense + ([ca.Sparsity.dense(self.n_out, 1)] if self.order == 1 else [])  # + nominal output

    def _outputs(self) -> list[ca.Sparsity]:
        return [ca.Sparsity.dense(self.n_out, 1)] if self.order == 0 else list(self._sparsities)

    def get_n_in(self):
        return len(self._inputs())

    def get_n_out(self):
        return len(self._outputs())

    def get_sparsity_in(self, i):
        return self._inputs()[i]

    def get_sparsity_out(self, i):
        return self._outputs()[i]

    # ------------------------------------------------------------------ evaluation
    def has_eval_buffer(self):
        return True

    def eval_buffer(self, arg, res):
        """Copy-free evaluation on CasADi's nonzero buffers (column-major; no DM is built)."""
        arrays = [
            np.zeros(shape) if a is None else np.frombuffer(a, dtype=float).reshape(shape, order="F")
            for a, shape in zip(arg, self.input_shapes)
        ]
        finite = all(np.isfinite(a).all() for a in arrays)
        if self.order == 0:
            if res[0] is not None:
                np.frombuffer(res[0], dtype=float)[:] = self.values(*arrays) if finite else np.nan
            return 0
        entries = self.jacobians(*arrays) if finite else [np.nan] * len(self._slots)
        for out, slot, values in zip(res, self._slots, entries):
            if out is not None:
                np.frombuffer(out, dtype=float)[slot] = values
        return 0

    # ------------------------------------------------------------------ derivatives
    def has_jac_sparsity(self, oind, iind):
        return self.order == 0

    def get_jac_sparsity(self, oind, iind, symmetric):
        return self._sparsities[iind]

    def has_jacobian(self):
        return True

    def get_jacobian(self, name, inames, onames, opts):
        if self.order == 0:
            self._derivative = SparseJacobianCallback(
                name, self.input_shapes, self.n_out, self.patterns, self.values, self.jacobians, order=1
            )
        else:
            blocks = [(o.numel(), i.numel()) for o in self._outputs() for i in self._inputs()]
            self._derivative = _ZeroDerivative(name, self._inputs() + self._outputs(), blocks)
        return self._derivative


class _ZeroDerivative(ca.Callback):
    """Structurally zero derivatives of the Jacobian level (second derivatives reported as zero)."""

    def __init__(self, name: str, inputs: list[ca.Sparsity], blocks: list[tuple[int, int]]):
        ca.Callback.__init__(self)
        self.inputs, self.blocks = inputs, blocks
        self.construct(name, {})

    def get_n_in(self):
        return len(self.inputs)

    def get_n_out(self):
        return len(self.blocks)

    def get_sparsity_in(self, i):
        return self.inputs[i]

    def get_sparsity_out(self, i):
        return ca.Sparsity(*self.blocks[i])

    def eval(self, args):
        return [ca.DM(ca.Sparsity(*b)) for b in self.blocks]
