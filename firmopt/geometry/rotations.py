"""Rotations as unit quaternions ``(w, x, y, z)``: one formula for CasADi symbols and numbers.

:func:`quat_to_rot` works on any CasADi type (SX, MX, DM) and, through ``casadi.DM``, on numbers
(:func:`quat_to_rot_numeric`), so a synthesis program and the code that reads its answer agree to
the last bit. :func:`rot_to_quat` inverts it (Shepperd's method, numerically stable for every
rotation).
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

__all__ = ["quat_to_rot", "quat_to_rot_numeric", "rot_to_quat"]

#: Added to ``|q|^2`` before normalizing, so the formula stays finite (with a finite gradient) at q = 0.
_NORM_EPS = 1e-12


def quat_to_rot(q):
    """Rotation matrix (3 x 3 CasADi expression) of the quaternion ``q = (w, x, y, z)``, normalized first."""
    q = q / ca.sqrt(ca.sumsqr(q) + _NORM_EPS)
    w, x, y, z = q[0], q[1], q[2], q[3]
    return ca.vertcat(
        ca.horzcat(1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        ca.horzcat(2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        ca.horzcat(2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)),
    )


def quat_to_rot_numeric(q) -> np.ndarray:
    """:func:`quat_to_rot` of a numeric quaternion, as a (3, 3) ndarray (the same arithmetic)."""
    return np.asarray(ca.DM(quat_to_rot(ca.DM(np.asarray(q, dtype=float)))), dtype=float)


def rot_to_quat(R: np.ndarray) -> np.ndarray:
    """Unit quaternion ``(w, x, y, z)`` of a rotation matrix (Shepperd's method)."""
    R = np.asarray(R, dtype=float)
    tr = np.trace(R)
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        q = np.zeros(4)
        q[0] = (R[k, j] - R[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (R[j, i] + R[i, j]) / s
        q[1 + k] = (R[k, i] + R[i, k]) / s
    q = np.asarray(q, dtype=float)
    return q / np.linalg.norm(q)
