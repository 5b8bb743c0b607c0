"""The exact signed distance of a mesh as a ``casadi.Callback`` (an alternative to the B-spline).

Experimental (see :mod:`firmopt.experimental`): exact distance, exact Jacobian (the outward
normal from the witness point) and the exact piecewise Hessian of
:meth:`firmopt.objects.sdf.FieldQuery.hessian` (0 on faces, ``(I - u u' - e e')/d`` near edges,
``(I - u u')/d`` near vertices), but only C0 across triangle boundaries: the normal of a faceted
mesh jumps from face to face. Inside Ipopt the B-spline of ``Mesh.casadi_sdf()`` did better
(``tests/benchmarks/test_bench_sdf.py`` compares them), so synthesis uses that.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .callbacks import LastCall

__all__ = ["exact_mesh_sdf"]


class _FieldCallback(ca.Callback):
    """Shares one exact query per point between the levels (Ipopt asks f, J and H at one point).

    Derivative level ``order`` of the exact field: 0 value, 1 Jacobian, 2 Hessian (+ zero block)."""

    def __init__(self, name: str, query: LastCall, order: int):
        ca.Callback.__init__(self)
        self.query, self.order = query, order
        self._derivative = None  # keeps the next level alive while CasADi references it
        self.construct(name, {})

    def get_n_in(self):
        return 1 + self.order  # p, then the nominal outputs of the lower levels

    def get_n_out(self):
        return 1 if self.order < 2 else 2

    def get_sparsity_in(self, i):
        return [ca.Sparsity.dense(3, 1), ca.Sparsity.dense(1, 1), ca.Sparsity.dense(1, 3)][i]

    def get_sparsity_out(self, i):
        if self.order == 0:
            return ca.Sparsity.dense(1, 1)
        if self.order == 1:
            return ca.Sparsity.dense(1, 3)
        return [ca.Sparsity.dense(3, 3), ca.Sparsity.dense(3, 1)][i]

    def eval(self, args):
        q = self.query(np.asarray(args[0], dtype=float).reshape(1, 3))
        if self.order == 0:
            return [ca.DM(q.distance[0])]
        if self.order == 1:
            return [ca.DM(q.normal.reshape(1, 3))]
        return [ca.DM(q.hessian()[0]), ca.DM.zeros(3, 1)]

    def has_jacobian(self):
        return self.order < 2

    def get_jacobian(self, name, inames, onames, opts):
        self._derivative = _FieldCallback(name, self.query, self.order + 1)
        return self._derivative


def exact_mesh_sdf(mesh, name: str = "sdf_exact") -> ca.Function:
    """``casadi.Callback`` ``name(p[3]) -> sdf`` on the exact field of a :class:`firmopt.objects.Mesh`
    (``mesh.field``; any object with a ``query(points)`` returning a ``FieldQuery`` works).

    CasADi does not own Python callbacks: keep the returned function alive while it is in use.
    """
    field = getattr(mesh, "field", mesh)
    return _FieldCallback(name, LastCall(field.query), 0)
