"""Shared test cases of the wrench-space programs: named wrench matrices with reference answers.

Every case is a primitive wrench matrix ``W`` (6 x m) with its reference signed inscribed radius
``eps``, origin-to-hull distance ``dist`` and min-weight value ``l_star``, computed here by
implementations independent of :mod:`firmopt.programs`, :mod:`firmopt.inscribed` and
:mod:`firmopt.solvers`:

- the interior radius from a bare ``scipy.spatial.ConvexHull`` (no joggle);
- the outside distance by Wolfe's min-norm-point algorithm (written here, exact and finite),
  cross-checked by ``scipy.optimize.nnls`` on the augmented system in the tests;
- the min-weight and ray-shooting LPs by ``scipy.optimize.linprog`` (its own HiGHS build);
- rank and flatness by SVD.

``tests/test_solvers.py`` runs every case against every installed back end (qpsolvers' style);
``tests/test_metrics.py`` reuses the contact sets and the references.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linprog
from scipy.spatial import ConvexHull

from firmopt.examples import example
from firmopt.wrench import ContactSet

#: Below this a reference value counts as exactly 0 (the origin on the boundary).
REF_ZERO = 1e-12
#: The sign tolerance of the classification (firmopt's documented default, inscribed.DEFAULT_TOL).
CLASSIFY_TOL = 1e-10


# -- independent reference implementations ----------------------------------------------------

def min_norm_point(P: np.ndarray, tol: float = 1e-15, max_iter: int = 10_000) -> tuple[float, np.ndarray]:
    """Wolfe's algorithm: the point of ``conv(columns of P)`` nearest the origin.

    Returns ``(distance, weights)``. Major cycles add the column most violating optimality
    (``x'p_k < x'x``); minor cycles move to the affine minimizer of the current corral, stepping
    back to the corral's boundary while the affine minimizer has non-positive weights.
    """
    P = np.asarray(P, dtype=float)
    m = P.shape[1]
    scale = max(1.0, float(np.max(np.sum(P * P, axis=0))))
    S = [int(np.argmin(np.sum(P * P, axis=0)))]
    lam = np.array([1.0])
    for _ in range(max_iter):
        x = P[:, S] @ lam
        k = int(np.argmin(x @ P))
        if x @ x - x @ P[:, k] <= tol * scale or k in S:
            break
        S.append(k)
        lam = np.append(lam, 0.0)
        while True:  # minor cycle
            Q = P[:, S]
            n = len(S)
            K = np.zeros((n + 1, n + 1))
            K[:n, :n] = Q.T @ Q
            K[:n, n] = 1.0
            K[n, :n] = 1.0
            rhs = np.zeros(n + 1)
            rhs[n] = 1.0
            w = np.linalg.lstsq(K, rhs, rcond=None)[0][:n]
            if np.all(w > 1e-15):
                lam = w
                break
            neg = w <= 1e-15
            theta = min(1.0, float(np.min(lam[neg] / (lam[neg] - w[neg]))))
            lam = theta * w + (1 - theta) * lam
            keep = lam > 1e-15
            S = [s for s, kp in zip(S, keep) if kp]
            lam = lam[keep] / lam[keep].sum()
    a = np.zeros(m)
    a[S] = lam
    return float(np.linalg.norm(P @ a)), a


def ref_distance(W: np.ndarray) -> float:
    """Distance from the origin to ``conv(W)`` (0 when inside)."""
    d, _ = min_norm_point(W)
    return 0.0 if d <= REF_ZERO else d


def ref_signed_radius(W: np.ndarray) -> float:
    """Signed Ferrari-Canny radius: a bare qhull decides the sign of a full-dimensional hull and
    gives the interior radius; Wolfe's distance gives the outside value (at least the violated
    facet's offset); an affinely flat hull (dimension < 6) has no interior, so it is 0 inside and
    minus the distance outside."""
    Wu = np.unique(W, axis=1)
    centred = Wu - Wu.mean(axis=1, keepdims=True)
    if Wu.shape[1] < 7 or np.linalg.svd(centred, compute_uv=False)[-1] <= 1e-12:  # affinely flat
        return -ref_distance(Wu)
    worst = float(ConvexHull(Wu.T).equations[:, -1].max())
    if worst <= REF_ZERO:
        return 0.0 if abs(worst) <= REF_ZERO else -worst
    dist = ref_distance(Wu)
    assert dist >= worst - 1e-12, (dist, worst)  # a violated facet bounds the distance from below
    return -dist


def ref_min_weight(W: np.ndarray) -> float:
    """FRoGGeR's LP ``max l s.t. W a = 0, 1'a = 1, a >= l`` by scipy's linprog (-inf if infeasible)."""
    m = W.shape[1]
    c = np.zeros(m + 1)
    c[-1] = -1.0
    A_eq = np.zeros((7, m + 1))
    A_eq[:6, :m] = W
    A_eq[6, :m] = 1.0
    b_eq = np.zeros(7)
    b_eq[6] = 1.0
    A_ub = np.hstack([-np.eye(m), np.ones((m, 1))])
    res = linprog(c, A_ub=A_ub, b_ub=np.zeros(m), A_eq=A_eq, b_eq=b_eq, bounds=[(None, None)] * (m + 1),
                  method="highs")
    if res.status == 2:
        return -math.inf
    assert res.status == 0, res.message
    return float(res.x[-1])


def ref_ray(W: np.ndarray, d: np.ndarray) -> float:
    """Radial function ``max{t : t d in conv(W)}`` by scipy's linprog."""
    m = W.shape[1]
    c = np.zeros(m + 1)
    c[-1] = -1.0
    A_eq = np.zeros((7, m + 1))
    A_eq[:6, :m] = W
    A_eq[:6, m] = -d
    A_eq[6, :m] = 1.0
    b_eq = np.zeros(7)
    b_eq[6] = 1.0
    res = linprog(c, A_eq=A_eq, b_eq=b_eq, bounds=[(0, None)] * m + [(None, None)], method="highs")
    assert res.status == 0, res.message
    return float(res.x[-1])


def sign(x: float, tol: float = 1e-10) -> int:
    return 0 if abs(x) <= tol else (1 if x > 0 else -1)


# -- contact sets with known geometry --------------------------------------------------------

def sphere_ring(elevation: float, n: int = 3, radius: float = 0.033, azimuth0: float = 0.0) -> ContactSet:
    """``n`` contacts on a sphere's circle of latitude ``elevation`` (radians), inward normals,
    first tangent along the meridian (upwards). The cone edge ``j = 0`` is then the steepest
    force, and the grasp is force-closed exactly for ``mu > tan(elevation)`` (``mu_star = tan e``):
    at ``mu = tan e`` those edges sum to zero force and, by symmetry, zero torque."""
    az = azimuth0 + 2 * np.pi * np.arange(n) / n
    ce, se = math.cos(elevation), math.sin(elevation)
    d = np.stack([ce * np.cos(az), ce * np.sin(az), np.full(n, se)], axis=1)
    up = np.stack([-se * np.cos(az), -se * np.sin(az), np.full(n, ce)], axis=1)
    return ContactSet(radius * d, -d, tangents=up)


def box_top_face(n: int = 4, half: float = 0.03) -> ContactSet:
    """All contacts on the top face of a box, pushing down: never force-closed."""
    rng = np.random.default_rng(11)
    pts = np.column_stack([rng.uniform(-half, half, (n, 2)), np.full(n, half)])
    return ContactSet(pts, np.tile([0.0, 0.0, -1.0], (n, 1)))


def single_contact() -> ContactSet:
    return ContactSet([[0.0, 0.0, 0.03]], [[0.0, 0.0, -1.0]])


def random_sphere_grasp(seed: int, n: int = 4, radius: float = 0.04, spread: float = 0.35) -> ContactSet:
    """Random contacts on a sphere with inward normals tilted by up to ``spread`` radians."""
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    tilt = rng.normal(size=(n, 3)) * spread
    nrm = -(d + tilt)  # mostly inward, not through the centre
    return ContactSet(radius * d, nrm, center=rng.normal(size=3) * 0.004)


def near_pinch(offset: float) -> ContactSet:
    """An antipodal pinch along x plus a third contact pushing -y at ``offset`` from the pinch
    axis: its friction resists rotation about the axis with a lever of ``offset`` only."""
    return ContactSet([[0.03, 0, 0], [-0.03, 0, 0], [0, offset, 0]], [[-1.0, 0, 0], [1.0, 0, 0], [0, -1.0, 0]])


def plateau_grasp(entry: float, exit_: float, half: float = 0.03, lever: float = 0.03) -> ContactSet:
    """A grasp whose margin is exactly 0 over the friction plateau ``[entry, exit_]``.

    Two contacts at ``(+-half, 0, 0)`` on the x axis with normals tilted by ``alpha = atan(entry)``
    from it in the xy plane (``n = (-+cos a, sin a, 0)``), first tangent ``(-+sin a, -cos a, 0)``,
    and a third contact at ``(0, lever, 0)`` with normal ``(0, -cos t, sin t)``, ``t = atan(exit_)``,
    first tangent ``(0, -sin t, -cos t)``. By hand:

    - every force at the two axis points has zero torque about x, and the only balanced pair of
      forces at two points is equal, opposite and along the line joining them, so the pair balances
      (in the 5-D space of the other wrench components) iff ``-x`` is in cone 1, i.e.
      ``mu >= tan a = entry`` (edge 0 is ``n + mu t_x``, which is ``(-1/cos a, 0, 0)`` at
      ``mu = tan a``), and strictly (the pair's cone is that whole 5-D space) iff ``mu > entry``;
    - the third contact's generators have x-torque ``lever (sin t - mu cos t cos phi_j)``, all
      positive for ``mu < tan t = exit_`` (the minimum at edge 0): below ``exit_`` no balanced
      combination uses it, so the origin is in the hull iff the pair balances, and then it lies on
      the supporting hyperplane ``tau_x = 0``: ``eps = 0``;
    - above ``exit_`` its edge 0 has negative x-torque: with the pair's 5-D cone, every wrench is a
      non-negative combination, so the origin is interior.

    Hence ``eps < 0`` on ``[0, entry)``, ``eps = 0`` on ``[entry, exit_]``, ``eps > 0`` beyond:
    ``mu_star = exit_`` (not ``entry``, where the distance to the hull first reaches 0). ``entry = 0``
    is the plain pinch (the plateau starts at 0: the normals balance). Needs ``entry < exit_``.
    """
    ca, sa = 1.0 / math.sqrt(1.0 + entry * entry), entry / math.sqrt(1.0 + entry * entry)
    ct, st = 1.0 / math.sqrt(1.0 + exit_ * exit_), exit_ / math.sqrt(1.0 + exit_ * exit_)
    points = [[half, 0.0, 0.0], [-half, 0.0, 0.0], [0.0, lever, 0.0]]
    normals = [[-ca, sa, 0.0], [ca, sa, 0.0], [0.0, -ct, st]]
    tangents = [[-sa, -ca, 0.0], [sa, -ca, 0.0], [0.0, -st, -ct]]
    return ContactSet(points, normals, tangents=tangents)


#: name -> (contacts, exact critical friction by hand): the analytic ring (``tan e``) and the
#: plateau grasps (``exit_``, see :func:`plateau_grasp`), over the plateau lengths seen on real
#: pools (FRoGGeR Allegro grasps: mu_star off by 0.005-0.11 when the plateau's left end is taken).
CRITICAL_FRICTION = {
    "ring_0.3": (lambda: sphere_ring(math.atan(0.3)), 0.3),
    "plateau_pinch_0_to_0.5": (lambda: plateau_grasp(0.0, 0.5), 0.5),
    "plateau_0.3_to_0.5": (lambda: plateau_grasp(0.3, 0.5), 0.5),
    "plateau_0.12_to_0.2": (lambda: plateau_grasp(0.12, 0.2), 0.2),
    "plateau_0.33_to_0.48": (lambda: plateau_grasp(0.33, 0.48), 0.48),
    "plateau_0.45_to_0.455": (lambda: plateau_grasp(0.45, 0.455), 0.455),
    "plateau_0.05_to_1.2": (lambda: plateau_grasp(0.05, 1.2), 1.2),
}

#: (entry, exit_) of the plateau grasp in the case matrix, and the frictions sampled on it with the
#: sign class by hand: outside before the entry, 0 at the entry, inside and at the exit, interior after.
PLATEAU = (0.3, 0.5)
PLATEAU_KINDS = {
    "plateau_before_entry": (0.27, "exterior"),
    "plateau_at_entry": (0.3, "boundary"),
    "plateau_inside": (0.4, "boundary"),
    "plateau_near_exit": (0.5 - 1e-6, "boundary"),
    "plateau_at_exit": (0.5, "boundary"),
    "plateau_past_exit": (0.505, "interior"),
}


def duplicated(cs: ContactSet) -> ContactSet:
    return ContactSet(np.vstack([cs.points, cs.points]), np.vstack([cs.normals, cs.normals]), cs.center,
                      tangents=np.vstack([cs.tx, cs.tx]))


# -- the case matrix ---------------------------------------------------------------------------

@dataclass(frozen=True)
class Case:
    """A wrench matrix with reference answers (``kind`` is the expected sign class)."""

    name: str
    W: np.ndarray
    kind: str  # "interior", "boundary" (|eps| <= CLASSIFY_TOL), "exterior"
    eps: float
    dist: float
    l_star: float

    @property
    def sign(self) -> int:
        return {"interior": 1, "boundary": 0, "exterior": -1}[self.kind]


E_RING = math.radians(20.0)


def contacts_and_mu() -> dict[str, tuple]:
    """name -> (contacts, mu, n_edges[, torque_scale])."""
    ring = sphere_ring(E_RING)
    t = math.tan(E_RING)
    return {
        "tripod_interior": (example("sphere_tripod").contacts, 0.5, 8),
        "ring_above_exterior": (example("sphere_ring_above").contacts, 0.3, 8),
        "ring_at_critical_friction": (ring, t, 8),  # origin exactly on the boundary, full rank
        "ring_just_above_critical": (ring, t + 1e-6, 8),  # tiny positive radius
        "ring_just_below_critical": (ring, t - 1e-6, 8),  # tiny negative radius
        "pinch_flat": (example("box_pinch").contacts, 0.7, 8),  # rank 5: eps = 0
        "tripod_mu_zero": (example("sphere_tripod").contacts, 0.0, 8),  # rank 3, origin inside: 0
        "single_contact": (single_contact(), 0.5, 8),  # outside its affine hull
        "one_side": (box_top_face(), 0.5, 8),  # all contacts on one face
        "cylinder_duplicated": (duplicated(example("cylinder_opposed").contacts), 0.7, 8),
        # closed for every mu > 0 (mu_star = 0); at mu = 3e-7: eps ~ 6.5e-9, l_star ~ 7.5e-8
        "cylinder_tiny_friction": (example("cylinder_opposed").contacts, 3e-7, 8),
        "cube_five": (example("cube_five").contacts, 0.7, 8),
        "random_4x8_a": (random_sphere_grasp(0), 0.6, 8),
        "random_4x8_b": (random_sphere_grasp(1), 0.3, 8),
        "random_3x4": (random_sphere_grasp(2, n=3), 0.8, 4),
        "random_5x6": (random_sphere_grasp(3, n=5), 0.4, 6),
        # a third contact 1e-9 m off the pinch axis: rank 6, eps ~ 2.5e-10 (just above the tolerance)
        "nearly_flat_above_tol": (near_pinch(1e-9), 0.7, 8),
        # 1e-11 m off the axis: eps ~ 2.5e-12, inside the tolerance band: boundary
        "nearly_flat_within_tol": (near_pinch(1e-11), 0.7, 8),
        # torques scaled by 1e-4: a thin hull (sigma_6 ~ 1e-6), interior, eps ~ 6.5e-7
        "thin_torque_scaled": (example("cube_five").contacts, 0.7, 8, 1e-4),
        # the origin on the hull's boundary over a range of friction (plateau_grasp, by hand)
        **{name: (plateau_grasp(*PLATEAU), mu, 8) for name, (mu, _) in PLATEAU_KINDS.items()},
        # the same with 4 edges (the entry and exit edges are in every cone): the plateau's inside
        "plateau_inside_4_edges": (plateau_grasp(*PLATEAU), 0.4, 4),
        # random sets outside force closure where DAQP's simplex-distance QP alone stops far from
        # the minimum (3.1e-4 for 9.2e-5; 1.02e-3 for 1.01e-3; 5.2e-4 for 4.9e-4)
        "exterior_daqp_a": (random_sphere_grasp(9, n=3), 0.5, 8),
        "exterior_daqp_b": (random_sphere_grasp(46, n=4), 0.2, 8),
        "exterior_daqp_c": (random_sphere_grasp(118, n=4), 0.5, 8),
    }


@functools.lru_cache(maxsize=None)
def cases() -> dict[str, Case]:
    """All named cases with their reference answers (computed once per session)."""
    out = {}
    for name, (cs, mu, n_s, *ts) in contacts_and_mu().items():
        W = cs.basis(n_s, torque_scale=ts[0] if ts else 1.0).W(mu)
        W.setflags(write=False)
        eps = ref_signed_radius(W)
        kind = {1: "interior", 0: "boundary", -1: "exterior"}[sign(eps, CLASSIFY_TOL)]
        out[name] = Case(name, W, kind, eps, max(0.0, -eps), ref_min_weight(W))
    return out


CASE_NAMES = tuple(contacts_and_mu())


# -- the L-infinity wrench space ---------------------------------------------------------------

def minkowski_vertex_sums(W: np.ndarray, n_contacts: int) -> np.ndarray:
    """Every sum ``x_1 + ... + x_n`` with ``x_i`` one of ``0, w_i1, ..., w_ik``: the ``(k+1)^n`` points
    whose hull is the L-infinity wrench space (brute force, small ``n`` and ``k`` only)."""
    pts = np.zeros((6, 1))
    for block in np.split(W, n_contacts, axis=1):
        g = np.hstack([np.zeros((6, 1)), block])
        pts = (pts[:, :, None] + g[:, None, :]).reshape(6, -1)
    return pts


def ref_linf_radius(W: np.ndarray, n_contacts: int) -> float:
    """Inscribed radius of the Minkowski sum ``sum_i conv{0, w_i.}`` by a bare qhull of all vertex
    sums; 0 when the origin is on its boundary (outside force closure) or the sum is flat."""
    pts = minkowski_vertex_sums(W, n_contacts)
    centred = pts - pts.mean(axis=1, keepdims=True)
    if np.linalg.svd(centred, compute_uv=False)[-1] <= 1e-12:
        return 0.0
    r = -float(ConvexHull(pts.T).equations[:, -1].max())
    return 0.0 if r <= REF_ZERO else r


def ref_linf_ray(W: np.ndarray, n_contacts: int, d: np.ndarray) -> float:
    """Radial function of the Minkowski sum along ``d``: ``max t s.t. W a = t d, a >= 0`` with one
    budget ``sum_j a_ij <= 1`` per contact, by scipy's linprog."""
    m = W.shape[1]
    c = np.zeros(m + 1)
    c[-1] = -1.0
    A_ub = np.hstack([np.kron(np.eye(n_contacts), np.ones(m // n_contacts)), np.zeros((n_contacts, 1))])
    res = linprog(c, A_ub=A_ub, b_ub=np.ones(n_contacts), A_eq=np.hstack([W, -d[:, None]]), b_eq=np.zeros(6),
                  bounds=[(0, None)] * m + [(None, None)], method="highs")
    assert res.status == 0, res.message
    return float(res.x[-1])
