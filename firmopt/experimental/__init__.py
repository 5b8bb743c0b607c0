"""Experimental roads: **not on any production path**, kept as measured alternatives and test oracles.

Synthesis evaluates analytic or B-spline SDFs inside Ipopt and queries Coal only between solves
(numeric distances, linearized rows); nothing here runs in ``firmopt synthesize``, ``certify`` or
``validate``. What is here answers "what if Ipopt called Coal or the exact mesh field directly?":

- :func:`exact_mesh_sdf`: the exact signed distance of a mesh as a ``casadi.Callback``
  (compared with the B-spline in ``tests/benchmarks/test_bench_sdf.py``);
- :func:`self_distance_function`, :func:`hand_object_distance_function`: Coal distances as
  ``casadi.Callback`` s with exact sparse Jacobians (``tests/benchmarks/test_bench_collision.py``),
  built on :func:`placement_callback` and :class:`SparseJacobianCallback`.

Python callbacks are not owned by CasADi: keep every function returned here alive while any
expression built on it is in use.
"""

from .callbacks import LastCall, SparseJacobianCallback, triplet_sparsity
from .coal_functions import hand_object_distance_function, placement_callback, self_distance_function
from .mesh_sdf import exact_mesh_sdf

__all__ = [
    "exact_mesh_sdf",
    "self_distance_function",
    "hand_object_distance_function",
    "placement_callback",
    "SparseJacobianCallback",
    "triplet_sparsity",
    "LastCall",
]
