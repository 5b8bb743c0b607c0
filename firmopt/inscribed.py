"""Signed inscribed radius of a wrench polytope: the certifier's engine.

For primitive wrenches ``W`` (6 x m) the signed Ferrari-Canny radius is

- ``+ min_facets dist(0, facet)`` when the origin is interior to ``conv(W)``,
- ``0`` when the origin is on the boundary (this includes every flat hull, ``rank(W) < 6``),
- ``- dist(0, conv(W))`` when the origin is outside.

Two methods compute it. Both start with the simplex-distance QP on the chosen back end
(``min ||W a||`` on the simplex): when its separating hyperplane certifies a distance above ``tol``
the origin is outside and no hull is built (most grasps of an adverse-prior pool). Flat inputs are
detected by SVD (the polytope's width along the last singular vector is at most ``sigma_6``, so
``sigma_6 <= tol`` means ``|eps| <= tol`` on the inside) and never reach qhull. Then:

``method="qhull"`` (default)
    Facets from qhull (scipy ``ConvexHull``, no joggle; wide merges allowed on a second try, see
    :data:`firmopt.hull.QHULL_OPTIONS`). All facet offsets ``<= 0``: the origin is
    inside and the radius is the smallest facet distance (0 on the boundary, within ``tol``); a
    positive offset is a certified lower bound of the outside distance (the QP gives its value).
    If qhull fails, the LP method takes over.
``method="lp"`` (facet-free, exact)
    The interior radius as the minimum of the
    radial function ``rho(d)`` over unit directions, by simplicial branch and bound on the
    sphere with ray-shooting LPs. A node (a spherical simplex of 6 directions) is bounded below
    by ``min_i rho(d_i) * min_i c'd_i`` (``c`` its unit centroid) and exactly by a facet distance
    once all its vertex rays hit one supporting hyperplane; the best facet found is the answer, so
    the gap closes exactly. Used when qhull cannot, and as a test oracle.

Every result records the method, the back ends, the certified interval and the classification.

**L-infinity** (``wrench_space="linf"``, :data:`firmopt.wrench.WRENCH_SPACES`): the polytope is the
Minkowski sum ``P = sum_i conv{0, w_i1, ..., w_ik}`` over the contacts (columns contact-major, one
block of ``k`` cone edges per contact), support function ``h(u) = sum_i max(0, max_j u'w_ij)``.
``P`` always contains the origin, and the origin is interior to ``P`` exactly when it is interior to
``conv(W)`` (``conv(W + 0) <= P <= n conv(W + 0)``, and ``P``'s conic hull is ``W``'s), so the
*signed convention for L-infinity* is: the inscribed radius of ``P`` when force-closed, **0
otherwise** (the origin is then on ``P``'s boundary; never a negative distance). Hence
``eps_l1 <= eps_linf <= n eps_l1`` when force-closed and ``eps_l1 <= 0 = eps_linf`` when not.
The sign is decided as for L1 (distance QP, flatness). ``P`` has orders of magnitude more facets
than ``conv(W)`` (its ``(k+1)^n`` vertex sums are never enumerated), so ``method="qhull"`` builds
the hull of an *inner* polytope grown at support points of ``P`` until its smallest facet offset
meets the smallest support value ``h(u)`` found (:func:`firmopt.minkowski.inner_hull_radius`, exact), and
``method="lp"`` runs the same branch and bound as L1 with one budget ``sum_j a_ij <= 1`` per
contact in the ray-shooting LPs (:func:`firmopt.programs.ray_shoot` with ``blocks = n``; the
fallback and test oracle, slow to close its gap on ``P``'s many small facets).
"""

from __future__ import annotations

import heapq
import itertools
from dataclasses import dataclass

import numpy as np

from .hull import facet_planes
from .minkowski import inner_hull_radius
from .programs import ray_shoot, simplex_distance
from .solvers import DEFAULT_QP_SOLVER, check_solver, default_lp_solver
from .validation import check_choice, check_positive
from .wrench import WRENCH_SPACES

__all__ = ["RadiusResult", "signed_radius", "classify", "check_generator_count", "METHODS", "DEFAULT_TOL", "RADIUS_STATUSES", "MAX_GENERATORS",
           "W_LIMIT"]

METHODS = ("qhull", "lp")
DEFAULT_TOL = 1e-10
#: Most primitive wrenches (``n_contacts x n_edges``) a signed radius is computed for: the 6-D hull
#: grows super-linearly (``studies/bench_limits.py`` times qhull and the LP method against m), so a
#: larger input is refused up front instead of running for minutes.
MAX_GENERATORS = 320
#: Largest magnitude of an entry of ``W`` (the documented ranges of friction, lever arms and
#: ``torque_scale`` in :mod:`firmopt.wrench` stay below it): beyond it the SVD and ``W'W`` lose
#: their meaning long before they overflow, so such input is refused.
W_LIMIT = 1e12

#: Classification of a signed radius from its certified interval (:func:`classify`):
#: ``"interior"`` (the whole interval above ``tol``), ``"exterior"`` (below ``-tol``),
#: ``"boundary"`` (inside ``[-tol, tol]``, reported as 0) or ``"uncertain"`` (the interval
#: straddles the band: the back end could not certify the sign).
RADIUS_STATUSES = ("interior", "boundary", "exterior", "uncertain")


@dataclass(frozen=True)
class RadiusResult:
    """A signed inscribed radius with its provenance.

    Attributes
    ----------
    value : float
        The signed radius ``eps``.
    lower, upper : float
        Certified interval containing the exact value (``lower == upper`` when exact).
    status : str
        One of :data:`RADIUS_STATUSES`: ``"interior"`` (value > tol), ``"boundary"``
        (``|eps| <= tol``, reported as 0), ``"exterior"`` (value < -tol) or ``"uncertain"`` (the
        back end could not certify the sign: the interval straddles the tolerance band).
    accurate : bool
        Whether ``upper - lower <= accuracy`` (the back end reached the accuracy asked for).
    method, qp_solver, lp_solver : str
        How it was computed (``lp_solver`` only matters for ``method="lp"``).
    rank : int
        Numerical rank of ``W`` (singular values above ``tol``).
    """

    value: float
    lower: float
    upper: float
    status: str
    accurate: bool
    method: str
    qp_solver: str
    lp_solver: str
    rank: int
    n_lps: int = 0

    @property
    def sign(self) -> int | None:
        """+1 interior, 0 boundary, -1 exterior, None uncertain."""
        return {"interior": 1, "boundary": 0, "exterior": -1}.get(self.status)


def _unique_columns(W: np.ndarray) -> np.ndarray:
    return np.unique(np.round(W, 15), axis=1)


def classify(lower: float, upper: float, tol: float) -> str:
    """The :data:`RADIUS_STATUSES` entry of a certified interval ``[lower, upper]`` at tolerance ``tol``."""
    if lower > tol:
        return "interior"
    if upper < -tol:
        return "exterior"
    if lower >= -tol and upper <= tol:
        return "boundary"
    return "uncertain"


def check_generator_count(m: int) -> int:
    """``m`` primitive wrenches, refused above :data:`MAX_GENERATORS` (a clear error before any
    program is built: a dense LP or hull over thousands of generators would exhaust memory)."""
    if m > MAX_GENERATORS:
        raise ValueError(f"W has {m} primitive wrenches (contacts x cone edges); the signed radius is "
                         f"computed for at most MAX_GENERATORS = {MAX_GENERATORS}: use fewer contacts or n_edges")
    return m


def signed_radius(
    W: np.ndarray,
    method: str = "qhull",
    qp_solver: str = DEFAULT_QP_SOLVER,
    lp_solver: str | None = None,
    tol: float = DEFAULT_TOL,
    accuracy: float = 1e-9,
    max_lps: int = 5000,
    wrench_space: str = "l1",
    n_contacts: int | None = None,
    expect_interior: bool = False,
) -> RadiusResult:
    """Signed inscribed radius of the wrench space of ``W`` about the origin: ``conv(columns of W)``
    (L1), or their Minkowski sum over contacts (L-infinity; 0 outside force closure, see the module).

    Parameters
    ----------
    W : ndarray, shape (6, m)
        Primitive wrenches.
    method : {"qhull", "lp"}
        Facet enumeration by qhull, or the facet-free exact LP method.
    qp_solver : str
        Back end of the simplex-distance QP (exterior case, membership).
    lp_solver : str, optional
        Back end of the ray-shooting LPs (``method="lp"``); default :func:`default_lp_solver`.
    tol : float
        Sign tolerance: ``|eps| <= tol`` is classified as boundary (0).
    accuracy : float
        Largest certified-interval width reported as accurate.
    max_lps : int
        LP budget of the branch and bound (``method="lp"``).
    wrench_space : {"l1", "linf"}
        The wrench space (:data:`firmopt.wrench.WRENCH_SPACES`).
    n_contacts : int, optional
        Number of contacts (equal contact-major column blocks), required for ``"linf"``.
    expect_interior : bool
        Order of the work only, never the answer: True builds the hull before the
        simplex-distance QP (L1, ``method="qhull"``), which the QP is then spared when the hull
        contains the origin. For callers that already know the origin is very likely inside (e.g.
        a positive min-weight LP at this friction); the QP still runs whenever the hull does not
        settle the case.
    """
    check_choice(method, "method", METHODS)
    check_choice(wrench_space, "wrench_space", WRENCH_SPACES)
    check_choice(expect_interior, "expect_interior", (True, False))
    tol = check_positive(tol, "tol")
    qp = check_solver(qp_solver)
    lp = default_lp_solver(qp) if lp_solver is None else check_solver(lp_solver)
    W = np.asarray(W, dtype=float)
    if W.ndim != 2 or W.shape[0] != 6 or W.shape[1] < 1:
        raise ValueError(f"W must have shape (6, m) with m >= 1, got {W.shape}")
    check_generator_count(W.shape[1])
    if not np.all(np.isfinite(W)):
        raise ValueError("W must be finite")
    if np.max(np.abs(W)) > W_LIMIT:
        raise ValueError(f"W must have entries of magnitude <= W_LIMIT = {W_LIMIT:g}, got {np.max(np.abs(W)):.3g}")
    if wrench_space == "linf" and (isinstance(n_contacts, bool) or not isinstance(n_contacts, (int, np.integer))
                                   or n_contacts < 1 or W.shape[1] % n_contacts):
        raise ValueError(f"n_contacts must be a positive integer dividing the {W.shape[1]} columns of W for "
                         f"wrench_space='linf' (one block of cone edges per contact), got {n_contacts!r}")
    Wu = _unique_columns(W)
    sv = np.linalg.svd(Wu, compute_uv=False)
    rank = int(np.sum(sv > tol))
    sigma6 = float(sv[5]) if sv.size == 6 else 0.0

    def result(lower: float, upper: float, value: float, method_used: str, n_lps: int = 0) -> RadiusResult:
        status = classify(lower, upper, tol)
        return RadiusResult(0.0 if status == "boundary" else float(value), float(lower), float(upper), status,
                            bool(upper - lower <= accuracy), method_used, qp, lp, rank, n_lps)

    def exterior(d, method_used: str, known_lower: float = 0.0, inside_upper: float = np.inf) -> RadiusResult:
        """eps = -dist from the simplex-distance QP; if the origin may be inside, eps <= inside_upper."""
        lower_dist = max(d.lower, known_lower)
        upper = -lower_dist if lower_dist > 0.0 else inside_upper
        return result(min(-d.distance, upper), upper, -d.distance, method_used)  # round-off may cross them

    def interior(eq: np.ndarray) -> RadiusResult:
        """eps = the smallest facet distance (the origin inside the closed hull: offsets <= 0)."""
        worst = float(eq[:, -1].max())
        return result(-worst, -worst, -worst, "qhull")

    hull_first = expect_interior and wrench_space == "l1" and method == "qhull" and sigma6 > tol
    eq = facet_planes(Wu) if hull_first else None
    if eq is not None and eq[:, -1].max() <= 0.0:  # origin inside the closed hull: no QP needed
        return interior(eq)
    # The QP first: a separating hyperplane certifies the exterior case without any hull.
    d = simplex_distance(Wu, qp)
    if wrench_space == "linf":
        return _linf_radius(W, int(n_contacts), d, sigma6, result, method, lp, tol, max_lps)
    if sigma6 <= tol:
        # Flat hull: no interior, and inside it |eps| <= width/2 <= sigma_6 <= tol.
        return exterior(d, method, inside_upper=sigma6)
    if d.lower > tol:
        return exterior(d, method)

    if method == "qhull":
        if not hull_first:  # (built already, and not inside, when hull_first)
            eq = facet_planes(Wu)
        if eq is not None:
            worst = float(eq[:, -1].max())
            if worst <= 0.0:
                return interior(eq)
            # outside: the violated facet certifies dist >= worst; the QP gives the value
            return exterior(d, "qhull", known_lower=worst, inside_upper=-worst)
        method = "lp"  # qhull could not build the hull: fall back to the facet-free method

    if d.distance > tol:  # the back end could not show that the origin is inside (nor outside)
        return exterior(d, "lp")
    lower, upper, n_lps = _bnb_inradius(Wu, lp, tol, max_lps)
    return result(max(lower, -d.distance), upper, upper, "lp", n_lps)


def _linf_radius(W, n_contacts, d, sigma6, result, method, lp, tol, max_lps) -> RadiusResult:
    """The L-infinity radius: 0 outside force closure (the origin is on ``P``'s boundary), else
    the inner hull (``method="qhull"``) or the branch and bound with per-contact budgets (``"lp"``,
    and whenever qhull fails)."""
    flat = n_contacts * sigma6  # P <= n conv(W + 0), whose width along the last singular vector is <= sigma_6
    if d.lower > tol:  # origin outside conv(W): not force-closed, so exactly on P's boundary
        return result(0.0, 0.0, 0.0, method)
    if flat <= tol:
        return result(0.0, flat, 0.0, method)
    if method == "qhull":
        found = inner_hull_radius(W, n_contacts, tol)
        if found is not None:
            lower, upper, _ = found
            return result(max(lower, 0.0), upper, upper, "qhull")
    lower, upper, n_lps = _bnb_inradius(W, lp, tol, max_lps, blocks=n_contacts)
    return result(max(lower, 0.0), upper, upper, "lp", n_lps)


def _cross_polytope_simplices():
    """The 64 orthant simplices of S^5 (vertex indices into the 12 directions +-e_i)."""
    for signs in itertools.product((0, 1), repeat=6):
        yield tuple(2 * i + s for i, s in enumerate(signs))


def _bnb_inradius(W: np.ndarray, lp_solver: str, tol: float, max_lps: int,
                  blocks: int | None = None) -> tuple[float, float, int]:
    """Branch and bound for ``min_{|d|=1} rho(d)`` of the wrench space with generator structure
    ``blocks`` (:func:`firmopt.programs.ray_shoot`); returns (lower, upper, LPs used). Only
    convexity of the space and the origin inside it are used, so one search serves every space."""
    dirs: list[np.ndarray] = []
    rho: list[float] = []
    best_upper = np.inf

    def shoot(d: np.ndarray) -> int:
        nonlocal best_upper
        r = ray_shoot(W, d, lp_solver, blocks)
        t = max(r.t, 0.0) if np.isfinite(r.t) else 0.0
        dirs.append(d)
        rho.append(t)
        best_upper = min(best_upper, r.offset, t)
        return len(dirs) - 1

    for i in range(6):
        for s in (1.0, -1.0):
            e = np.zeros(6)
            e[i] = s
            shoot(e)

    def bound(verts: tuple[int, ...]) -> float:
        """Lower bound of rho on the spherical simplex spanned by the vertex directions.

        The boundary points x_i = rho(d_i) d_i lie in conv(W), so every ray in the cone hits
        conv{x_i} first: rho(u) >= 1/(a'u) >= 1/|a| with a'x_i = 1 (the distance of the chord
        hyperplane; exact once all x_i lie on one facet). Fallback when the x_i are degenerate:
        t conv{d_i} is inside conv(W) with t = min rho(d_i), so rho(u) >= t min_i c'd_i.
        """
        V = np.array([dirs[v] for v in verts])
        t_min = min(rho[v] for v in verts)
        if t_min <= 0.0:
            return 0.0
        c = V.sum(axis=0)
        c /= np.linalg.norm(c)
        fallback = t_min * max(0.0, float(np.min(V @ c)))
        try:
            a = np.linalg.solve(np.array([rho[v] * dirs[v] for v in verts]), np.ones(6))
        except np.linalg.LinAlgError:
            return fallback
        if not np.all(np.isfinite(a)) or np.any(V @ a <= 0.0):
            return fallback
        return max(fallback, 1.0 / float(np.linalg.norm(a)))

    counter = itertools.count()
    heap = [(bound(verts), next(counter), verts) for verts in _cross_polytope_simplices()]
    heapq.heapify(heap)
    midpoints: dict[tuple[int, int], int] = {}
    pairs = list(itertools.combinations(range(6), 2))
    while heap:
        lb, _, verts = heap[0]
        if lb >= best_upper - max(tol, 1e-10 * best_upper) or len(dirs) >= max_lps:
            break
        heapq.heappop(heap)
        # bisect the longest edge (smallest cosine between vertex directions)
        i, j = min(pairs, key=lambda p: dirs[verts[p[0]]] @ dirs[verts[p[1]]])
        key = (min(verts[i], verts[j]), max(verts[i], verts[j]))
        if key not in midpoints:
            mid = dirs[verts[i]] + dirs[verts[j]]
            midpoints[key] = shoot(mid / np.linalg.norm(mid))
        k = midpoints[key]
        for r in (i, j):
            child = tuple(k if idx == r else v for idx, v in enumerate(verts))
            heapq.heappush(heap, (max(lb, bound(child)), next(counter), child))
    lower = heap[0][0] if heap else best_upper
    return min(lower, best_upper), best_upper, len(dirs)
