"""Benchmarks: mesh SDF + gradient per point, hand-object distances per hand configuration, and the
mesh SDFs inside Ipopt (projection onto the fingertip offset surface from many starts): the
B-spline of ``Mesh.casadi_sdf()`` against the exact field as a Callback
(``firmopt.experimental.exact_mesh_sdf``, named ``"exact"`` here), which is why the B-spline is
what synthesis uses.

Medians: ``python -m pytest tests/benchmarks/test_bench_sdf.py --benchmark-enable``. Targets:
SDF + gradient <= 50 us per point; all hand-object pairs of one configuration <= 0.5 ms.
The Ipopt comparison stores success rate / iterations / time per solve in ``extra_info``.
"""

from __future__ import annotations

from conftest import SHARED_ASSETS
import time

import casadi as ca
import numpy as np
import pytest

import firmopt.objects as fo_obj
from firmopt.experimental import exact_mesh_sdf, hand_object_distance_function
from firmopt.objects import HandObjectDistance

YCB = SHARED_ASSETS / "ycb"
pytestmark = pytest.mark.usefixtures("shared_assets")
N_POINTS = 500
TIP_RADIUS = 0.01  # m, a fingertip contact sphere


@pytest.fixture(scope="module")
def mustard():
    return fo_obj.ycb("006_mustard_bottle", root=YCB)


def near_surface_points(obj, n, seed):
    """Points from 2 mm inside to 25 mm outside the surface (where contact spheres live)."""
    import trimesh

    samples, _ = trimesh.sample.sample_surface(obj.mesh, n, seed=seed)
    rng = np.random.default_rng(seed)
    return samples + obj.normal(samples) * rng.uniform(-0.002, 0.025, (n, 1))


def mesh_sdf(mesh, backend: str) -> ca.Function:
    """The B-spline back end, or the experimental exact Callback (kept alive by the caller)."""
    return exact_mesh_sdf(mesh) if backend == "exact" else mesh.casadi_sdf(backend)


def value_and_gradient(f: ca.Function, n: int) -> ca.Function:
    p = ca.MX.sym("p", 3)
    d = f(p)
    return ca.Function("vg", [p], [d, ca.gradient(d, p)]).map(n)


@pytest.mark.slow  # a cold cache builds the mustard bottle's grid (~20-60 s)
@pytest.mark.parametrize("backend", ["bspline", "exact"])
def test_bench_mesh_sdf_and_gradient_per_point(benchmark, mustard, backend):
    f = mesh_sdf(mustard, backend)
    points = near_surface_points(mustard, N_POINTS, 0)
    batch = value_and_gradient(f, N_POINTS)
    d, g = benchmark(batch, points.T)
    benchmark.extra_info["points_per_call"] = N_POINTS
    exact = mustard.field.query(points)
    err = np.abs(np.asarray(d).ravel() - exact.distance)
    benchmark.extra_info["median_abs_error_m"] = float(np.median(err))
    assert np.median(err) < 1e-4 and np.isfinite(np.asarray(g)).all()


def test_bench_exact_mesh_query_per_point(benchmark, mustard):
    points = near_surface_points(mustard, N_POINTS, 1)
    q = benchmark(mustard.field.query, points)
    benchmark.extra_info["points_per_call"] = N_POINTS
    assert np.all(np.isfinite(q.distance))


@pytest.fixture(scope="module")
def allegro_placements():
    robots = pytest.importorskip("firmopt.robots")
    hand = robots.load("allegro")
    fk = robots.casadi_fk(hand)
    T = np.eye(4)
    T[:3, 3] = [0.0, -0.09, 0.0]  # palm in front of the object, fingers half closed around it
    _, _, shape_p, shape_R = (np.asarray(v) for v in fk(T, 0.5 * (hand.lower + hand.upper)))
    return hand, shape_p, shape_R


@pytest.mark.parametrize("target", ["mustard_mesh", "tomato_soup_can_primitive"])
def test_bench_hand_object_distance_one_configuration(benchmark, mustard, allegro_placements, target):
    hand, shape_p, shape_R = allegro_placements
    obj = mustard if target == "mustard_mesh" else fo_obj.get("tomato_soup_can")
    dist = HandObjectDistance([s.geometry for s in hand.collision_shapes], obj)
    q = benchmark(lambda: dist(positions=shape_p, rotations=shape_R))
    benchmark.extra_info["pairs"] = f"{dist.n_shapes} shapes x {len(dist.pieces)} pieces"
    assert np.all(np.isfinite(q.distance))


def test_bench_hand_object_distance_with_jacobian(benchmark, mustard, allegro_placements):
    """What an NLP with the experimental Callback pays per iterate: distances plus their Jacobians."""
    hand, shape_p, shape_R = allegro_placements
    dist = HandObjectDistance([s.geometry for s in hand.collision_shapes], mustard)
    f = hand_object_distance_function(dist)
    k = dist.n_shapes
    x = ca.MX.sym("x", 12 * k)  # placements as one vector, as an NLP's chain rule sees them
    d = f(ca.reshape(x[: 3 * k], 3, k), ca.reshape(x[3 * k :], 3, 3 * k))
    both = ca.Function("dJ", [x], [d, ca.jacobian(d, x)])
    x0 = np.concatenate([shape_p.ravel(order="F"), shape_R.ravel(order="F")])
    out = benchmark(both, x0)
    assert np.all(np.isfinite(np.asarray(out[0]))) and out[1].nnz() == 12 * k


def solve_on_offset_surface(f: ca.Function, inits: np.ndarray, targets: np.ndarray, radius: float, hessian: str):
    """Ipopt: min |x - target|^2 s.t. sdf(x) = radius, from x = init; per-solve (success, iters, s, x)."""
    x = ca.MX.sym("x", 3)
    target = ca.MX.sym("target", 3)
    nlp = {"x": x, "p": target, "f": ca.sumsqr(x - target), "g": f(x) - radius}
    opts = {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes", "ipopt.max_iter": 200,
            "ipopt.hessian_approximation": hessian}  # fmt: skip
    solver = ca.nlpsol("offset", "ipopt", nlp, opts)
    rows = []
    for init, goal in zip(inits, targets):
        t0 = time.perf_counter()
        sol = solver(x0=init, p=goal, lbg=0, ubg=0)
        stats = solver.stats()
        rows.append((stats["success"], stats["iter_count"], time.perf_counter() - t0, np.asarray(sol["x"]).ravel()))
    return rows


@pytest.mark.slow
@pytest.mark.parametrize("task", ["project", "slide"])
@pytest.mark.parametrize(
    "backend,hessian", [("bspline", "exact"), ("exact", "exact"), ("exact", "limited-memory")], ids=str
)
def test_bench_sdf_backends_inside_ipopt(benchmark, mustard, backend, hessian, task):
    """Which mesh SDF back end Ipopt handles best.

    ``project``: start = target, uniform around the object (inside points included): a projection
    onto the fingertip offset surface {sdf = r}. ``slide``: target 2-4 cm outside the surface,
    start on the offset surface on the far side, so the iterates travel around the object across
    many faces. Success = converged onto the exact offset surface (0.5 mm) at the exact projection
    of the target (``project``: no farther than |sdf(target) - r| + 2 mm; ``slide``: within 2 mm of
    ``target - (sdf(target) - r) * normal(target)``).
    """
    f = mesh_sdf(mustard, backend)
    rng = np.random.default_rng(7)
    if task == "project":
        targets = rng.uniform(mustard.mesh.bounds[0] - 0.03, mustard.mesh.bounds[1] + 0.03, (40, 3))
        inits = targets
    else:
        anchors = near_surface_points(mustard, 40, 8)
        on = mustard.closest_point(anchors)
        targets = on + mustard.normal(on) * rng.uniform(0.02, 0.04, (40, 1))
        far = mustard.closest_point(-targets)  # the antipodal side through the centre of mass
        inits = far + TIP_RADIUS * mustard.normal(far)
    rows = benchmark.pedantic(
        solve_on_offset_surface, args=(f, inits, targets, TIP_RADIUS, hessian), rounds=1, iterations=1
    )
    ok, iters, times, xs = zip(*rows)
    xs = np.array(xs)
    on_surface = np.abs(mustard.signed_distance(xs) - TIP_RADIUS) < 5e-4
    d_target = mustard.signed_distance(targets)
    if task == "project":
        optimal = np.linalg.norm(xs - targets, axis=1) <= np.abs(d_target - TIP_RADIUS) + 2e-3
    else:
        expected = targets - (d_target - TIP_RADIUS)[:, None] * mustard.normal(targets)
        optimal = np.linalg.norm(xs - expected, axis=1) < 2e-3
    success = np.array(ok) & on_surface & optimal
    benchmark.extra_info.update(
        success_rate=float(success.mean()),
        converged_rate=float(np.mean(ok)),
        median_iterations=float(np.median(iters)),
        median_solve_ms=float(np.median(times) * 1e3),
    )
    if backend == "bspline" and task == "project":  # the default must be robust
        assert success.mean() >= 0.9
