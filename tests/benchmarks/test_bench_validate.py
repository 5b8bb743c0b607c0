"""MuJoCo validation speed: one pad lift, one six-axis shake, one full-hand lift, a friction sweep, pictures.

Medians: ``python -m pytest tests/benchmarks/test_bench_validate.py --benchmark-enable``.
Targets (issue 6): <= 0.1 s per lift and per shake trial; a 100-grasp x 4-friction sweep (lift and
shake, 800 trials) on 2 workers <= 60 s. The lift and shake benchmarks run the longest timeline
(every stage and every direction held: no early exit). The sweep runs with the early exit across
frictions (``infer_lower``, the default) and without it. With ``--benchmark-disable`` (the normal
suite) the sweep runs once on 10 grasps as a smoke test.
"""

from __future__ import annotations

import itertools
import math
import sys
from pathlib import Path

import numpy as np
import pytest

import firmopt.validate as fv

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/: the shared analytic cases
from _validate_cases import BALL, BOX, allegro_pinch, pinch, ring  # noqa: E402
from firmopt.grasp import Grasp  # noqa: E402
from firmopt.objects import Cylinder, Sphere  # noqa: E402
from firmopt.solvers import available_solvers  # noqa: E402
from firmopt.wrench import ContactSet  # noqa: E402


def test_lift_trial(benchmark):
    r = benchmark(fv.lift, pinch(), BOX, 1.5)
    assert r.pull_held == 6.0  # the full timeline: raise and all three pull stages


def test_shake_trial(benchmark):
    r = benchmark(fv.shake, pinch(), BOX, 1.0)
    assert r.directions_held == 6


def test_hand_lift_trial(benchmark):
    hand, grasp, _ = allegro_pinch()
    r = benchmark(fv.hand_lift, grasp, BALL, 0.7, hand=hand)
    assert r.outcome == "held"


def test_hand_shake_trial(benchmark):
    hand, grasp, _ = allegro_pinch()
    r = benchmark(fv.hand_shake, grasp, BALL, 1.0, hand=hand)
    assert r.protocol == "hand_shake" and r.outcome in ("held", "partial", "dropped")


def test_execution_targets(benchmark):
    """The per-grasp cost synthesis adds for its effort check (grip QP, Jacobians, targets)."""
    import firmopt.robots as robots

    hand, grasp, _ = allegro_pinch()
    t = benchmark(robots.execution_targets, hand, grasp, BALL.mass * 9.81)
    assert t.within_limits


#: Grasps that need friction (the first grip QP is infeasible, the least-friction QP runs).
GRIP_CASES = {"three axes": ContactSet(np.eye(3) * 0.03, -np.eye(3)), "ring 20 deg": ring(20.0)}


@pytest.mark.parametrize("case", list(GRIP_CASES))
@pytest.mark.parametrize("solver", available_solvers)
def test_grip_forces(benchmark, solver, case):
    """Both grip QPs on every back end: the measurement behind
    :data:`firmopt.grip.GRIP_QP_SOLVER`."""
    benchmark.group = f"grip QPs: {case}"
    g = benchmark(fv.internal_grip, GRIP_CASES[case], solver=solver)
    assert g.status == "friction" and g.solver == solver


def random_pool(n: int, seed: int = 0) -> tuple[list[Grasp], dict]:
    """Mixed pool: off-centre box pinches, tilted three-pad rings on a sphere, cylinder grasps."""
    rng = np.random.default_rng(seed)
    ball, cyl = Sphere(0.035, mass=0.06, id="ball"), Cylinder(0.03, 0.1, mass=0.3, id="can")
    objects = {BOX.id: BOX, "ball": ball, "can": cyl}
    grasps = []
    for k in range(n):
        kind = k % 3
        if kind == 0:  # pinch across the box, off the centre of mass
            y, z = rng.uniform(-0.02, 0.02, 2)
            c = ContactSet([[0.03, y, z], [-0.03, y, z]], [[-1, 0, 0], [1, 0, 0]])
            obj = BOX.id
        elif kind == 1:  # three pads on a random small circle of the sphere
            axis = rng.normal(size=3)
            axis /= np.linalg.norm(axis)
            u = np.cross(axis, [1.0, 0, 0] if abs(axis[0]) < 0.9 else [0, 1.0, 0])
            u /= np.linalg.norm(u)
            v = np.cross(axis, u)
            tilt = rng.uniform(0.0, 0.5)
            a = 2 * np.pi * np.arange(3) / 3 + rng.uniform(0, 0.3, 3)
            d = math.cos(tilt) * (np.cos(a)[:, None] * u + np.sin(a)[:, None] * v) + math.sin(tilt) * axis
            c = ContactSet(0.035 * d, -d)
            obj = "ball"
        else:  # thumb against two fingers across the can
            z = rng.uniform(-0.03, 0.03)
            a = rng.uniform(0.3, 0.8)
            p = np.array([[0.03 * math.cos(a), 0.03 * math.sin(a), z], [0.03 * math.cos(a), -0.03 * math.sin(a), z],
                          [-0.03, 0.0, z]])
            n = -p.copy()
            n[:, 2] = 0.0
            c = ContactSet(p, n)
            obj = "can"
        grasps.append(Grasp(c, object=obj, id=f"bench-{k}"))
    return grasps, objects


@pytest.mark.slow
@pytest.mark.parametrize("infer_lower", [True, False], ids=["infer", "simulate-all"])
def test_sweep_100_grasps_4_frictions_2_workers(benchmark, tmp_path, infer_lower):
    n = 10 if benchmark.disabled else 100
    grasps, objects = random_pool(n)
    mus = (0.2, 0.3, 0.4, 0.7)

    rounds = itertools.count()

    def run():  # a fresh output file per round: nothing resumed
        return fv.sweep(grasps, objects, mus, out=tmp_path / f"t{next(rounds)}.jsonl", workers=2, infer_lower=infer_lower,
                        progress=False)

    records = benchmark.pedantic(run, rounds=1, iterations=1)
    assert len(records) == n * len(mus) * 2
    assert not any(r.outcome == "invalid" for r in records)
    wall = np.array([r.wall_time for r in records])
    benchmark.extra_info.update(
        trials=len(records),
        inferred=sum(r.inferred for r in records),
        median_trial_s=float(np.median(wall)),
        median_lift_s=float(np.median([r.wall_time for r in records if r.protocol == "lift"])),
        median_shake_s=float(np.median([r.wall_time for r in records if r.protocol == "shake"])),
        held={f"{p} mu={m:g}": float(np.mean([r.success for r in records if r.protocol == p and r.mu == m]))
              for p in ("lift", "shake") for m in mus},
    )


@pytest.mark.parametrize("backend", ["auto", "matplotlib"])
def test_grasp_picture(benchmark, tmp_path, backend):
    """A 640x480 picture of the Allegro pinch (``auto``: MuJoCo offscreen where a GL backend works)."""
    from firmopt.validate.render import render_grasp

    hand, grasp, _ = allegro_pinch()
    picture = benchmark(render_grasp, grasp, BALL, tmp_path / "grasp.png", hand=hand, backend=backend)
    benchmark.extra_info["backend"] = picture.backend
    assert picture.path.is_file()
