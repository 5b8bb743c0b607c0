"""How a position-servoed grip answers a disturbance: contact stiffness, force response, the squeeze it needs.

A hand holding an object with its servos is a set of springs: a servo of stiffness ``K`` (N m/rad,
:mod:`firmopt.robots.actuation`) moves its joints by ``K^-1 tau``, so the contact points move by
``J K^-1 J^T f`` under contact forces ``f`` (``J`` the contact-point Jacobians,
:func:`firmopt.robots.contact_jacobians`), and the fingertip pad adds a compliance ``c`` of its own
in series (:data:`CONTACT_COMPLIANCE`). The contact stiffness is

    K_c = (J K^-1 J^T + c I)^-1                          (3n x 3n, object frame).

A disturbance wrench ``w`` (force on the object at its centre of mass, and torque) moves the
object by ``dx = (G K_c G^T)^-1 w`` (``G`` the grasp matrix, torques about the centre), and the
contact forces change by ``df = -K_c G^T dx`` (so ``G df + w = 0``): the fingers on the side the
object moves towards press harder, the others unload. The squeeze ``s f*`` (``f*`` the balanced
internal force, :func:`firmopt.grip.internal_grip`) holds against ``w`` when every contact keeps
pressing inside its friction cone,

    n_i . (s f*_i + df_i) >= 0   and   |t_i . (s f*_i + df_i)| <= mu n_i . (s f*_i + df_i),

and :func:`disturbance_grip` returns the least such ``s`` over a set of disturbances (the
constraint set of each contact is an interval ``[s_i, inf)``: a second-order cone in the one
variable ``s``, found by bisection). ``df`` does not depend on the servo gains' common scale (both
the finger motion and the preload it must not undo scale with ``K^-1``), so stiffer servos alone do
not make a grip resist a push; a larger squeeze does.

The model is quasi-static and linear about the grasp: it ignores the change of the contact
geometry (rolling of the fingertip spheres, the rotation of the normals) and contacts of links
other than the fingertips.
"""

from __future__ import annotations

import numpy as np

from firmopt.grip import grasp_matrix
from firmopt.wrench import ContactSet

__all__ = ["AXIS_DISTURBANCES", "CONTACT_COMPLIANCE", "contact_stiffness", "disturbance_grip", "disturbance_response"]

#: Compliance (m/N) of a fingertip pad in series with its finger: 0.2 mm per newton (a stiffness of
#: 5 kN/m, the order of a rubber-covered fingertip and of MuJoCo's soft contact under the validation
#: physics, ``solref`` 10 ms on a finger's effective mass). It also makes the stiffness finite along
#: the directions a finger with fewer than three joints cannot move.
CONTACT_COMPLIANCE = 2e-4

#: Unit forces along +-x, +-y, +-z of the object frame, no torque (the six-direction test's pushes).
AXIS_DISTURBANCES = np.array([np.r_[s * np.eye(3)[k], np.zeros(3)] for k in range(3) for s in (1.0, -1.0)])


def contact_stiffness(jacobians: np.ndarray, kp: np.ndarray, contact_compliance: float = CONTACT_COMPLIANCE) -> np.ndarray:
    """``(3n, 3n)`` stiffness ``(J K^-1 J^T + c I)^-1`` (N/m) of the contact points.

    Parameters
    ----------
    jacobians : (n, 3, n_act) array
        Contact-point Jacobians (:func:`firmopt.robots.contact_jacobians`).
    kp : (n_act,) array
        Servo stiffness (N m/rad) of each actuated joint, > 0.
    contact_compliance : float
        Series compliance ``c`` (m/N) of each contact, > 0.
    """
    J = np.asarray(jacobians, dtype=float)
    kp = np.asarray(kp, dtype=float)
    if J.ndim != 3 or J.shape[1] != 3 or kp.shape != (J.shape[2],) or np.any(kp <= 0):
        raise ValueError(f"jacobians must be (n, 3, n_act) and kp (n_act,) > 0, got {J.shape} and {kp.shape}")
    if not contact_compliance > 0:
        raise ValueError(f"contact_compliance must be > 0 m/N, got {contact_compliance!r}")
    Jf = J.reshape(-1, J.shape[2])
    C = (Jf / kp) @ Jf.T + contact_compliance * np.eye(Jf.shape[0])
    return np.linalg.inv(C)


def disturbance_response(contacts: ContactSet, stiffness: np.ndarray, wrenches: np.ndarray) -> np.ndarray:
    """Contact-force changes ``(k, n, 3)`` (N, on the object) that balance each disturbance wrench.

    ``wrenches`` is ``(k, 6)`` (force N, torque N m about the centre) or one ``(6,)`` wrench.
    A wrench the grip cannot balance at all (outside the range of ``G K_c G^T``: the contacts leave
    the object free to move that way) gives ``inf`` entries.
    """
    W = np.atleast_2d(np.asarray(wrenches, dtype=float))
    G = grasp_matrix(contacts)
    GK = G @ stiffness
    dx, *_ = np.linalg.lstsq(GK @ G.T, W.T, rcond=1e-12)
    df = -(stiffness @ G.T @ dx)  # (3n, k)
    balanced = np.linalg.norm(G @ df + W.T, axis=0) <= 1e-6 * np.maximum(np.linalg.norm(W, axis=1), 1e-12)
    out = df.T.reshape(W.shape[0], contacts.n, 3)
    out[~balanced] = np.inf
    return out


def disturbance_grip(contacts: ContactSet, unit_forces: np.ndarray, response: np.ndarray, mu: float,
                     iterations: int = 60) -> tuple[float, int, int]:
    """Least multiple ``s`` of ``unit_forces`` whose contacts keep pressing within the friction cones
    under every response (module docstring).

    Parameters
    ----------
    contacts : ContactSet
    unit_forces : (n, 3) array
        The internal force ``f*`` at unit scale (N, on the object).
    response : (k, n, 3) array
        Contact-force changes of each disturbance (:func:`disturbance_response`).
    mu : float
        Friction coefficient the grip must hold at, > 0.

    Returns
    -------
    (s, direction, contact)
        ``s`` (``inf`` when no squeeze holds: the internal force needs more friction than ``mu``, or a
        disturbance cannot be balanced) and the disturbance and contact that need it (``-1, -1``
        when every contact holds without squeeze).
    """
    if not mu > 0:
        raise ValueError(f"mu must be > 0, got {mu!r}")
    axes = np.stack([contacts.normals, contacts.tx, contacts.ty], axis=2)  # (n, 3, 3): columns n, tx, ty
    fu = np.einsum("nj,njc->nc", np.asarray(unit_forces, dtype=float), axes)  # (n, 3)
    df = np.einsum("knj,njc->knc", np.asarray(response, dtype=float), axes)  # (k, n, 3)

    def holds(s):
        f = s[..., None] * fu + df
        return (f[..., 0] >= 0) & (np.hypot(f[..., 1], f[..., 2]) <= mu * f[..., 0])

    if not np.all(np.isfinite(df)):
        k, i, _ = np.argwhere(~np.isfinite(df))[0]
        return float("inf"), int(k), int(i)
    shape = df.shape[:2]
    hi = np.ones(shape)
    for _ in range(60):  # grow the bracket until every contact holds (feasible for large s iff f* is inside the cone)
        bad = ~holds(hi)
        if not bad.any():
            break
        hi[bad] *= 2.0
    if not np.all(holds(hi)):
        k, i = np.argwhere(~holds(hi))[0]
        return float("inf"), int(k), int(i)
    lo = np.zeros(shape)
    at_zero = holds(lo)
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        ok = holds(mid)
        hi, lo = np.where(ok, mid, hi), np.where(ok, lo, mid)
    need = np.where(at_zero, 0.0, hi)
    if not np.any(need > 0):
        return 0.0, -1, -1
    k, i = np.unravel_index(int(np.argmax(need)), shape)
    return float(need[k, i]), int(k), int(i)
