"""Contacts, linearized friction cones and the affine wrench basis ``W(mu) = W_n + mu W_t``.

Conventions (firmopt/ARCHITECTURE.md section 1; paper ``def:ctcforce``, ``eq:primwrench``):

- Contact ``i`` has a point ``p_i`` and an **inward** unit normal ``n_i`` in the object frame, and
  orthonormal tangents ``t_x, t_y`` (right-handed: ``t_x x t_y = n``).
- A cone with ``n_s`` edges has generators ``f_ij(mu) = n_i + mu t_ij`` with
  ``t_ij = cos(2 pi j / n_s) t_x + sin(2 pi j / n_s) t_y`` (*unit normal force* per generator, the
  paper's convention for ``eps_beta``). The *unit edge* convention divides each generator by
  ``sqrt(1 + mu^2)`` (Ferrari-Canny's unit contact force).
- The primitive wrench about the torque reference ``o`` (the object's centre of mass) is
  ``w_ij = [f_ij ; torque_scale * (p_i - o) x f_ij]``, so ``W(mu) = W_n + mu W_t`` with
  ``W_n`` the *normal wrench body* and ``W_t`` the *tangential wrench body*, both built once.
  Columns are contact-major (column ``i * n_s + j``).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .friction import check_friction
from .validation import check_choice, check_int, check_number

__all__ = [
    "ContactSet",
    "WrenchBasis",
    "Convention",
    "tangent_frames",
    "reference_axes",
    "tangent_from_reference",
    "NORMALIZATIONS",
    "WRENCH_SPACES",
    "LENGTH_LIMIT",
    "MAX_EDGES",
    "TORQUE_SCALE_LIMIT",
]

NORMALIZATIONS = ("unit_normal", "unit_edge")

#: The two grasp wrench spaces (GraspIt's): ``"l1"``, the convex hull of the primitive wrenches
#: ``conv{w_ij}`` (the contacts share one unit budget of normal force: one actuator squeezing), and
#: ``"linf"``, their Minkowski sum over contacts ``sum_i conv{0, w_i1, ..., w_ik}`` (every contact may
#: push with up to unit normal force at once: independent fingers, each limited). Force closure (the
#: origin interior) is the same for both; see :func:`firmopt.inscribed.signed_radius` for the radii.
WRENCH_SPACES = ("l1", "linf")

#: Documented ranges of the inputs (so that no finite input overflows a wrench matrix or stalls a
#: back end): contact points and the torque reference within ``LENGTH_LIMIT`` metres of the origin
#: of the object frame, at most ``MAX_EDGES`` cone edges, ``0 < torque_scale <= TORQUE_SCALE_LIMIT``.
LENGTH_LIMIT = 1e3
MAX_EDGES = 64
TORQUE_SCALE_LIMIT = 1e3

#: Rows already unit (or tangents already orthogonal) to within this are kept as given, so records
#: round-trip bit-exactly (re-normalizing moves them by an ulp and changes their content hash).
_UNIT_TOL = 8 * np.finfo(float).eps


def _as_points(value: Any, name: str, limit: float | None = None) -> np.ndarray:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an array of shape (n, 3) of numbers") from None
    if arr.ndim == 1 and arr.size == 3:
        arr = arr.reshape(1, 3)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"{name} must have shape (n, 3), got {arr.shape}")
    if arr.shape[0] < 1:
        raise ValueError(f"{name} must contain at least one contact (n >= 1)")
    if not np.all(np.isfinite(arr)):
        bad = int(np.flatnonzero(~np.all(np.isfinite(arr), axis=1))[0])
        raise ValueError(f"{name} must be finite; row {bad} is {arr[bad].tolist()}")
    if limit is not None and np.any(np.abs(arr) > limit):
        bad = int(np.flatnonzero(np.any(np.abs(arr) > limit, axis=1))[0])
        raise ValueError(f"{name} must lie within {limit:g} m of the object frame's origin (coordinates in m); "
                         f"row {bad} is {arr[bad].tolist()}")
    return arr


def reference_axes(normals: np.ndarray) -> np.ndarray:
    """The tangent rule's reference axis per normal: the world axis least aligned with it.

    Parameters
    ----------
    normals : (n, 3) array
        Unit normals (their sign does not matter).

    Returns
    -------
    (n, 3) ndarray
        One-hot rows: ``e_k`` with ``k = argmin_k |n_k|`` (the first such axis on a tie), a
        well-conditioned choice that is deterministic and constant away from ties.
    """
    n = np.asarray(normals, dtype=float)
    axis = np.zeros_like(n)
    axis[np.arange(n.shape[0]), np.argmin(np.abs(n), axis=1)] = 1.0
    return axis


def _row_dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.sum(a * b, axis=-1, keepdims=True)


def _row_sumsq(t: np.ndarray) -> np.ndarray:
    return _row_dot(t, t)


def tangent_from_reference(axis: Any, normal: Any, eps: float = 0.0) -> Any:
    """The first tangent ``t_x``: the reference ``axis`` projected onto the plane of the unit
    ``normal`` and normalized, ``t = a - (a . n) n``, ``t_x = t / sqrt(|t|^2 + eps)``.

    One formula for numbers and symbols: ``axis`` and ``normal`` are numpy arrays of shape (n, 3)
    (one contact a row), or CasADi 3-vectors (SX/MX/DM), where ``eps > 0`` keeps the expression and
    its gradient finite when the axis is parallel to the normal (a synthesis program fixes the
    axis per solve, :func:`reference_axes` at its initial normals, so ``t_x`` varies smoothly
    with the normal). ``t_y = n x t_x`` completes the right-handed frame.
    """
    ca = sys.modules.get("casadi")  # a CasADi value exists only once casadi is imported (the core does not)
    if ca is not None and isinstance(normal, (ca.SX, ca.MX, ca.DM)):
        dot, sqrt, sumsq = ca.dot, ca.sqrt, ca.sumsqr
    else:
        dot, sqrt, sumsq = _row_dot, np.sqrt, _row_sumsq
    t = axis - dot(axis, normal) * normal
    return t / sqrt(sumsq(t) + eps)


def tangent_frames(normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Right-handed orthonormal tangents ``(t_x, t_y)`` for unit normals of shape (n, 3).

    ``t_x`` is :func:`tangent_from_reference` of the :func:`reference_axes` of the normals,
    ``t_y = n x t_x``.
    """
    n = np.asarray(normals, dtype=float)
    tx = tangent_from_reference(reference_axes(n), n)
    ty = np.cross(n, tx)
    return tx, ty


@dataclass(frozen=True)
class ContactSet:
    """A set of point contacts with friction on a rigid object (object frame).

    Parameters
    ----------
    points : array_like, shape (n, 3)
        Contact points ``p_i`` in metres, object frame.
    normals : array_like, shape (n, 3)
        **Inward** surface normals ``n_i`` (pointing into the object); normalized on construction.
    center : array_like, shape (3,), optional
        Torque reference point ``o`` (the object's centre of mass); default the origin.
    tangents : array_like, shape (n, 3), optional
        First tangent ``t_x`` per contact (projected onto the tangent plane and normalized). By
        default :func:`tangent_frames` chooses one.

    Raises
    ------
    ValueError
        On wrong shapes, non-finite values, zero-length normals or an empty set.
    """

    points: np.ndarray
    normals: np.ndarray
    center: np.ndarray
    tx: np.ndarray = field(repr=False)
    ty: np.ndarray = field(repr=False)

    def __init__(self, points: Any, normals: Any, center: Any = None, tangents: Any = None):
        p = _as_points(points, "points", LENGTH_LIMIT)
        n = _as_points(normals, "normals")
        if n.shape != p.shape:
            raise ValueError(f"normals must have the same shape as points {p.shape}, got {n.shape}")
        big = np.abs(n).max(axis=1, keepdims=True)
        n = np.where(big > 1e100, n / np.maximum(big, 1.0), n)  # huge rows: scaled first, so the norm is finite
        norms = np.linalg.norm(n, axis=1)
        if np.any(norms < 1e-12):
            bad = int(np.flatnonzero(norms < 1e-12)[0])
            raise ValueError(f"normals must be non-zero vectors; row {bad} has length {norms[bad]:.3g}")
        n = np.where(np.abs(norms - 1.0)[:, None] <= _UNIT_TOL, n, n / norms[:, None])  # keep unit rows bit-exact
        c = np.zeros(3) if center is None else np.array(center, dtype=float).reshape(-1)
        if c.shape != (3,) or not np.all(np.isfinite(c)) or np.any(np.abs(c) > LENGTH_LIMIT):
            raise ValueError(f"center must be a finite 3-vector within {LENGTH_LIMIT:g} m of the origin, got {center!r}")
        if tangents is None:
            tx, ty = tangent_frames(n)
        else:
            t = _as_points(tangents, "tangents")
            if t.shape != p.shape:
                raise ValueError(f"tangents must have shape {p.shape}, got {t.shape}")
            dot = np.sum(t * n, axis=1, keepdims=True)
            t = np.where(np.abs(dot) <= _UNIT_TOL, t, t - dot * n)
            tn = np.linalg.norm(t, axis=1)
            if np.any(tn < 1e-9):
                raise ValueError("tangents must not be parallel to the normals")
            tx = np.where(np.abs(tn - 1.0)[:, None] <= _UNIT_TOL, t, t / tn[:, None])
            ty = np.cross(n, tx)
        for arr in (p, n, c, tx, ty):
            arr.setflags(write=False)
        object.__setattr__(self, "points", p)
        object.__setattr__(self, "normals", n)
        object.__setattr__(self, "center", c)
        object.__setattr__(self, "tx", tx)
        object.__setattr__(self, "ty", ty)

    def __len__(self) -> int:
        return self.points.shape[0]

    @property
    def n(self) -> int:
        """Number of contacts ``n_c``."""
        return self.points.shape[0]

    def basis(self, n_edges: int = 8, normalization: str = "unit_normal", torque_scale: float = 1.0,
              wrench_space: str = "l1") -> "WrenchBasis":
        """The affine wrench basis of this contact set (see :class:`WrenchBasis`)."""
        return WrenchBasis.build(self, n_edges=n_edges, normalization=normalization, torque_scale=torque_scale,
                                 wrench_space=wrench_space)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ContactSet):
            return NotImplemented
        return all(
            np.array_equal(getattr(self, a), getattr(other, a)) for a in ("points", "normals", "center", "tx")
        )

    __hash__ = None  # type: ignore[assignment]


@dataclass(frozen=True)
class Convention:
    """How a wrench space was built; recorded with every metric result.

    Attributes
    ----------
    n_edges : int
        Edges of the linearized friction cone ``n_s``.
    normalization : str
        ``"unit_normal"`` (unit normal force per generator, default) or ``"unit_edge"``.
    torque_scale : float
        Factor on the torque rows (1.0: unscaled torques in N m per unit force).
    wrench_space : str
        One of :data:`WRENCH_SPACES` (``"l1"``, the default, for records written before it existed).
    """

    n_edges: int = 8
    normalization: str = "unit_normal"
    torque_scale: float = 1.0
    wrench_space: str = "l1"

    def __post_init__(self):
        object.__setattr__(self, "n_edges", check_int(self.n_edges, "n_edges", low=3, high=MAX_EDGES))
        if self.normalization not in NORMALIZATIONS:
            raise ValueError(f"normalization must be one of {NORMALIZATIONS}, got {self.normalization!r}")
        ts = check_number(self.torque_scale, "torque_scale", low=0.0, high=TORQUE_SCALE_LIMIT, low_open=True)
        object.__setattr__(self, "torque_scale", ts)
        check_choice(self.wrench_space, "wrench_space", WRENCH_SPACES)

    def to_dict(self) -> dict:
        return {"n_edges": self.n_edges, "normalization": self.normalization, "torque_scale": self.torque_scale,
                "wrench_space": self.wrench_space}

    @classmethod
    def from_dict(cls, d: dict) -> "Convention":
        """Inverse of :meth:`to_dict`; a record without ``wrench_space`` (written before it existed) is L1."""
        return cls(d["n_edges"], d["normalization"], d["torque_scale"], d.get("wrench_space", "l1"))


@dataclass(frozen=True)
class WrenchBasis:
    """The affine primitive-wrench basis ``W(mu) = s(mu) (W_n + mu W_t)`` of a contact set.

    ``s(mu) = 1`` for the unit-normal convention and ``1/sqrt(1 + mu^2)`` for unit edges. Built once
    per contact set; :meth:`W` assembles the ``6 x m`` matrix (``m = n_c n_s``) at any friction.
    The convention's ``wrench_space`` says which polytope the columns generate (:data:`WRENCH_SPACES`;
    :attr:`blocks` is its generator structure for :mod:`firmopt.programs`).
    """

    W_n: np.ndarray
    W_t: np.ndarray
    convention: Convention
    n_contacts: int

    @classmethod
    def build(
        cls, contacts: ContactSet, n_edges: int = 8, normalization: str = "unit_normal", torque_scale: float = 1.0,
        wrench_space: str = "l1",
    ) -> "WrenchBasis":
        conv = Convention(n_edges, normalization, torque_scale, wrench_space)
        ang = 2.0 * np.pi * np.arange(conv.n_edges) / conv.n_edges
        # tangent directions t_ij, shape (n, n_s, 3)
        t = np.cos(ang)[None, :, None] * contacts.tx[:, None, :] + np.sin(ang)[None, :, None] * contacts.ty[:, None, :]
        r = contacts.points - contacts.center  # lever arms (n, 3)
        nrm = np.broadcast_to(contacts.normals[:, None, :], t.shape)
        fn = nrm.reshape(-1, 3)
        ft = t.reshape(-1, 3)
        rr = np.repeat(r, conv.n_edges, axis=0)
        W_n = _wrench_rows(rr, fn, conv.torque_scale)
        W_t = _wrench_rows(rr, ft, conv.torque_scale)
        return cls(W_n=W_n, W_t=W_t, convention=conv, n_contacts=contacts.n)

    @property
    def blocks(self) -> int | None:
        """Generator structure of the wrench space: None for L1 (the hull of all columns), the number
        of contacts for L-infinity (one block of cone edges per contact)."""
        return None if self.convention.wrench_space == "l1" else self.n_contacts

    @property
    def m(self) -> int:
        """Number of primitive wrenches ``m = n_c n_s``."""
        return self.W_n.shape[1]

    def scale(self, mu: float) -> float:
        """The normalization factor ``s(mu)``."""
        return 1.0 if self.convention.normalization == "unit_normal" else 1.0 / math.sqrt(1.0 + mu * mu)

    def W(self, mu: float) -> np.ndarray:
        """Primitive wrench matrix ``W(mu)`` of shape (6, m) at friction ``mu >= 0``."""
        mu = check_mu(mu)
        return self.scale(mu) * (self.W_n + mu * self.W_t)


def _wrench_rows(r: np.ndarray, f: np.ndarray, s: float) -> np.ndarray:
    """The read-only ``(6, k)`` wrenches ``[f; s (r x f)]`` of forces ``f`` at lever arms ``r`` (``(k, 3)`` each).

    The cross product is ``numpy.cross``'s products and differences in its order (the same bits),
    without its axis handling, which cost more than the arithmetic on a certificate's 32 columns.
    """
    W = np.empty((6, f.shape[0]))
    W[:3] = f.T
    (r0, r1, r2), (f0, f1, f2) = r.T, f.T
    W[3] = r1 * f2 - r2 * f1
    W[4] = r2 * f0 - r0 * f2
    W[5] = r0 * f1 - r1 * f0
    W[3:] *= s
    W.setflags(write=False)
    return W


def check_mu(mu: Any, name: str = "mu") -> float:
    """Return the friction coefficient ``mu`` as a float after checking it is finite and ``>= 0``."""
    return check_friction(mu, name)
