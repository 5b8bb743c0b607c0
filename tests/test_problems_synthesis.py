"""Grasp synthesis: accepted grasps re-checked by independent code, objectives, user terms, seeds.

The re-checks do not use the synthesis' own check module: fingertip centres come from Pinocchio's
``forwardKinematics`` directly, fingertip gaps from trimesh's signed distance to the object mesh,
collisions from ``coal.distance`` on the hand's shapes, and force closure from the certifier at
the contacts trimesh finds.
"""

from __future__ import annotations

import json

import casadi as ca
import coal
import numpy as np
import pinocchio as pin
import pytest
import trimesh

import firmopt as fo
from firmopt.problems import GraspSynthesis, synthesize_pool

PRIOR = fo.friction.ADVERSE


@pytest.fixture(scope="module")
def allegro():
    return fo.robots.load("allegro")


@pytest.fixture(scope="module")
def cylinder():
    return fo.objects.get("cylinder")


@pytest.fixture(scope="module")
def problem(allegro, cylinder):
    return GraspSynthesis(allegro, cylinder, prior=PRIOR, beta=0.9)


@pytest.fixture(scope="module")
def solved(problem):
    result = problem.solve(seed=0, max_attempts=10)
    assert result.status == "converged", result.message
    return result


def _tips_by_pinocchio(hand, q, palm_pose):
    """Fingertip sphere centres with Pinocchio's own forward kinematics (not firmopt's)."""
    model = hand.model
    data = model.createData()
    pin.forwardKinematics(model, data, hand.q_full(q))
    pin.updateFramePlacements(model, data)
    root = pin.SE3(palm_pose[:3, :3], palm_pose[:3, 3]) * hand.palm_frame.inverse()
    out = []
    for tip in hand.fingertips:
        M = root * data.oMf[model.getFrameId(tip.frame)]
        out.append(M.act(tip.offset))
    return np.array(out)


def _placement(hand, data, q, palm_pose, shape):
    model = hand.model
    pin.forwardKinematics(model, data, hand.q_full(q))
    pin.updateFramePlacements(model, data)
    root = pin.SE3(palm_pose[:3, :3], palm_pose[:3, 3]) * hand.palm_frame.inverse()
    M = root * data.oMf[model.getFrameId(shape.frame)] * shape.placement
    return coal.Transform3s(M.rotation, M.translation)


def _object_geometry(obj):
    """The object for coal.distance: the exact primitive, or the mesh's convex pieces."""
    if isinstance(obj, fo.objects.Cylinder):
        return [coal.Cylinder(obj.radius, obj.height)]
    return list(obj.collision_geometries)


def assert_feasible_by_independent_code(grasp, hand, obj, d_pen=0.002, mesh_tol=1e-3):
    """Every constraint of an accepted grasp, re-checked without the synthesis' check module."""
    assert grasp.hand == hand.name and grasp.object == obj.id and grasp.n_contacts == hand.n_tips
    q, T = grasp.q, grasp.palm_pose
    # joint limits
    assert np.all(q >= hand.lower - 1e-6) and np.all(q <= hand.upper + 1e-6)
    # fingertip spheres on the surface (trimesh's signed distance: positive inside)
    tips = _tips_by_pinocchio(hand, q, T)
    radii = np.array([t.radius for t in hand.fingertips])
    mesh = obj.mesh
    gap = -trimesh.proximity.signed_distance(mesh, tips) - radii
    # a primitive's mesh is a polygonal approximation: allow its chordal error
    assert np.all(gap <= mesh_tol) and np.all(gap >= -d_pen - mesh_tol), gap
    # contacts of the record: on the surface, inward normals, under the fingertips
    closest, dist, _ = trimesh.proximity.closest_point(mesh, grasp.contacts.points)
    assert np.max(dist) < mesh_tol
    assert np.all(np.linalg.norm(grasp.contacts.points - tips, axis=1) <= radii + d_pen + mesh_tol)
    assert np.all(np.sum(grasp.contacts.normals * (tips - grasp.contacts.points), axis=1) < 0)  # inward
    # no collision of the other shapes with the object, no self-collision (coal directly)
    data = hand.model.createData()
    request = coal.DistanceRequest()
    request.enable_signed_distance = True
    pieces = _object_geometry(obj)
    for s in hand.collision_shapes:
        if s.is_fingertip:
            continue
        d = min(coal.distance(s.geometry, _placement(hand, data, q, T, s), g, coal.Transform3s(), request,
                              coal.DistanceResult()) for g in pieces)
        assert d >= -2e-4, (s.name, d)
    for i, j in hand.self_collision_pairs:
        a, b = hand.collision_shapes[i], hand.collision_shapes[j]
        d = coal.distance(a.geometry, _placement(hand, data, q, T, a), b.geometry, _placement(hand, data, q, T, b),
                          request, coal.DistanceResult())
        assert d >= -2e-4, (a.name, b.name, d)
    # force-closed at the contacts trimesh finds (normals from the mesh faces)
    _, _, faces = trimesh.proximity.closest_point(mesh, tips)
    contacts = fo.ContactSet(closest, -mesh.face_normals[faces])
    assert fo.metrics.eps(contacts, 0.7) > 0


def test_accepted_grasp_satisfies_every_constraint_by_independent_code(solved, allegro, cylinder, problem):
    assert_feasible_by_independent_code(solved.grasp, allegro, cylinder, d_pen=problem.d_pen)
    # the stored certificate is the certifier's at the record's contacts
    again = fo.certify(solved.grasp, PRIOR, beta=0.9, q_beta_method=None)
    assert again.eps_nom == pytest.approx(solved.certificate.eps_nom, rel=1e-9)
    assert again.eps_beta == pytest.approx(solved.certificate.eps_beta, rel=1e-9)


def test_risk_objective_is_built_at_v_beta(allegro, cylinder):
    risk = GraspSynthesis(allegro, cylinder, prior=PRIOR, beta=0.9, objective="risk_min_weight")
    base = GraspSynthesis(allegro, cylinder, prior=PRIOR, beta=0.9, objective="min_weight")
    assert risk.mu_objective == pytest.approx(PRIOR.cvar(0.9)) == pytest.approx(0.12)
    assert base.mu_objective == pytest.approx(0.7)
    # the NLP's wrench matrix is W(v_beta): its tangential part scales with the parameter
    v = risk.variables
    x = ca.vertcat(v["palm_position"], v["palm_quaternion"], v["q"], ca.vec(v["tip_positions"]))
    f = ca.Function("W", [x, risk.mu, risk.reference_axes], [risk.W])
    tips = fo.robots.forward_kinematics(allegro, allegro.data(), allegro.q_open).tips + [0, 0, 0.15]
    x0 = np.concatenate([[0, 0, 0.15], [1, 0, 0, 0], allegro.q_open, tips.ravel()])
    axes = np.tile(np.array([[1.0], [0.0], [0.0]]), (1, allegro.n_tips))
    W1, W2 = np.asarray(f(x0, 0.12, axes)), np.asarray(f(x0, 0.24, axes))
    W0 = np.asarray(f(x0, 0.0, axes))
    np.testing.assert_allclose(W2 - W0, 2 * (W1 - W0), atol=1e-12)


def test_solution_l_matches_l_star_at_the_objective_friction(solved, problem):
    """The lifted min weight at the NLP optimum is the LP's l_star at v_beta (same contacts)."""
    g = solved.grasp
    l_lp = fo.metrics.l_star(g.contacts, problem.mu_objective)
    assert solved.certificate.l_star_beta == pytest.approx(l_lp, rel=1e-6)
    assert l_lp > 0


def test_slack_form_caps_the_normalized_min_weight_at_l_target(allegro, cylinder):
    """The NLP rewards m l up to l_target only (its optimum reads -m l = -l_target); the LP at the
    grasp's contacts, free of the cap, finds at least as much."""
    prob = GraspSynthesis(allegro, cylinder, prior=PRIOR, l_target=0.5)
    r = prob.solve(seed=0)
    assert r.status == "converged", r.message
    m_l = -r.grasp.provenance["nlp_objective"]
    assert m_l == pytest.approx(0.5, abs=1e-3)
    assert prob.m * r.certificate.l_star_beta >= m_l - 1e-3
    assert r.grasp.provenance["l_target"] == 0.5
    # the symbols: alpha = l + slack with l = (1 - sum slack) / m
    slack = np.linspace(0.0, 0.02, prob.m)
    f = ca.Function("w", [prob.slack], [prob.alpha, prob.l])
    alpha, l = (np.asarray(v).ravel() for v in f(slack))
    assert alpha.sum() == pytest.approx(1.0) and np.allclose(alpha - slack, l)


@pytest.mark.parametrize("l_target", [0.0, 1.5, float("nan")])
def test_l_target_outside_its_range_is_refused(allegro, cylinder, l_target):
    with pytest.raises(ValueError, match="l_target"):
        GraspSynthesis(allegro, cylinder, prior=PRIOR, l_target=l_target)


def test_programs_are_built_once(problem, solved):
    assert problem.build() == 0.0
    r = problem.solve(seed=3, max_attempts=2)
    assert r.build_time == 0.0 and 0.0 <= r.certify_time <= r.wall_time


def test_collision_rounds_repair_colliding_first_solves(allegro):
    """Seeds whose first solve collides (the log counts re-solves) end as grasps that independent
    code finds collision-free."""
    box = fo.objects.get("box")
    # without the centring cost: centred contacts make first solves that collide rare on the box
    prob = GraspSynthesis(allegro, box, prior=PRIOR, centroid_weight=0.0)
    repaired = 0
    for seed in range(30):
        r = prob.solve(seed=seed, max_attempts=1)
        if r.status == "converged" and r.log[-1].rounds > 0:
            assert_feasible_by_independent_code(r.grasp, allegro, box)
            repaired += 1
            if repaired == 2:
                break
    assert repaired == 2


def test_risk_l1_enlarges_the_l1_ball_of_the_min_weight_grasp(allegro, cylinder):
    """risk_l1 starts from the risk_min_weight solution of the same attempt and keeps the polished
    grasp only when it passes the checks: its L1 ball at v_beta (ray-shooting LPs) is at least as large."""
    from firmopt.problems.nlp import l1_directions, l1_scale
    from firmopt.programs import ray_shoot

    def l1_radius(prob, grasp):
        W = fo.metrics.basis_of(grasp, prob.n_edges).W(prob.v_beta)
        D = l1_directions(l1_scale(prob.obj))
        return min(ray_shoot(W, D[:, k] / np.linalg.norm(D[:, k]), "daqp").t / np.linalg.norm(D[:, k])
                   for k in range(12))

    base = GraspSynthesis(allegro, cylinder, prior=PRIOR, objective="risk_min_weight")
    l1 = GraspSynthesis(allegro, cylinder, prior=PRIOR, objective="risk_l1")
    a, b = base.solve(seed=1), l1.solve(seed=1)
    assert a.status == b.status == "converged"
    assert b.grasp.provenance["objective"] == "risk_l1" and b.certificate.certified
    assert l1_radius(l1, b.grasp) >= l1_radius(base, a.grasp) - 1e-9
    assert_feasible_by_independent_code(b.grasp, allegro, cylinder)


@pytest.mark.parametrize("hand_name", ["allegro", "leap", "realhand_l6", "shadow"])
def test_every_hand_synthesizes_a_feasible_force_closed_grasp(hand_name, cylinder):
    hand = fo.robots.load(hand_name)
    r = GraspSynthesis(hand, cylinder, prior=PRIOR).solve(seed=0)
    assert r.status == "converged", r.message
    assert_feasible_by_independent_code(r.grasp, hand, cylinder)


def test_synthesis_on_a_ycb_mesh(allegro, shared_assets):
    """The real tennis-ball scan (B-spline SDF in the NLP, exact mesh distances in the checks)."""
    obj = fo.objects.ycb("056_tennis_ball", root=shared_assets / "ycb")
    r = GraspSynthesis(allegro, obj, prior=PRIOR).solve(seed=0)
    assert r.status == "converged", r.message
    assert_feasible_by_independent_code(r.grasp, allegro, obj, mesh_tol=2e-4)


@pytest.mark.slow
@pytest.mark.parametrize("hand_name, ycb_name", [("allegro", "006_mustard_bottle"), ("leap", "002_master_chef_can"),
                                                 ("realhand_l6", "010_potted_meat_can"),
                                                 ("shadow", "005_tomato_soup_can")])
def test_every_hand_grasps_a_ycb_mesh(shared_assets, hand_name, ycb_name):
    """The other four paper meshes, one per hand (the mustard bottle is the non-watertight scan)."""
    hand = fo.robots.load(hand_name)
    obj = fo.objects.ycb(ycb_name, root=shared_assets / "ycb")
    r = GraspSynthesis(hand, obj, prior=PRIOR).solve(seed=0)
    assert r.status == "converged", r.message
    assert_feasible_by_independent_code(r.grasp, hand, obj, mesh_tol=2e-4)


def test_user_constraint_is_honoured(allegro, cylinder):
    prob = GraspSynthesis(allegro, cylinder, prior=PRIOR)
    prob.subject_to(prob.palm_position[2] >= 0.04)  # palm above the cylinder's upper half
    r = prob.solve(seed=1, max_attempts=15)
    assert r.status == "converged", r.message
    assert r.grasp.palm_pose[2, 3] >= 0.04 - 1e-6


def test_user_cost_changes_the_solution(allegro, cylinder, solved):
    prob = GraspSynthesis(allegro, cylinder, prior=PRIOR)
    prob.add_cost(10.0 * ca.sumsqr(prob.q - allegro.q_closed))
    r = prob.solve(seed=0, max_attempts=10)
    assert r.status == "converged"
    d_new = np.linalg.norm(r.grasp.q - allegro.q_closed)
    d_old = np.linalg.norm(solved.grasp.q - allegro.q_closed)
    assert d_new < d_old


def test_relation_and_bounds_forms_of_subject_to(problem):
    with pytest.raises(ValueError, match="relation"):
        problem.subject_to(problem.palm_position[0] + 1.0)
    with pytest.raises(ValueError, match="lower bound"):
        problem.subject_to(problem.palm_position[0], 1.0, 0.0)


def test_same_seed_same_grasp(problem, solved):
    again = problem.solve(seed=0, max_attempts=10)
    assert again.status == solved.status
    np.testing.assert_array_equal(again.grasp.q, solved.grasp.q)
    np.testing.assert_array_equal(again.grasp.palm_pose, solved.grasp.palm_pose)


def test_ipopt_is_silent_by_default(problem, capfd):
    problem.solve(seed=2, max_attempts=1)
    out, err = capfd.readouterr()
    assert "Ipopt" not in out and "EXIT" not in out and "iter" not in out


def test_time_limit_gives_budget_status(allegro, cylinder):
    """The budget is checked between attempts: when every attempt fails (the palm constrained 10 m
    above the object), the first attempt spends the 1 ms limit and the run stops as
    ``budget_exhausted`` after it, saying why, instead of trying all 50 seeds' attempts."""
    prob = GraspSynthesis(allegro, cylinder, prior=PRIOR)
    prob.subject_to(prob.palm_position[2] >= 10.0)
    r = prob.solve(seed=5, max_attempts=50, time_limit=1e-3)
    assert r.status == "budget_exhausted"
    assert r.attempts == 1 and len(r.log) == 1 and not r.log[0].accepted
    assert "time limit" in r.message and r.grasp is None and r.certificate is None


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"objective": "max_eps"}, "objective"),
        ({"beta": 1.0}, "beta"),
        ({"beta": 0.0}, "beta"),
        ({"d_min": -0.001}, "d_min"),
        ({"n_edges": 2}, "n_edges"),
    ],
)
def test_bad_options(allegro, cylinder, kwargs, match):
    with pytest.raises(ValueError, match=match):
        GraspSynthesis(allegro, cylinder, prior=PRIOR, **kwargs)


def test_unknown_names_and_too_large_object(allegro):
    with pytest.raises(ValueError, match="available|unknown|hand"):
        GraspSynthesis("robotiq", "cylinder")
    with pytest.raises(ValueError):
        GraspSynthesis(allegro, "teapot")
    with pytest.raises(ValueError, match="span"):
        GraspSynthesis(allegro, fo.objects.Box(extents=(0.4, 0.4, 0.4)))


def test_pool_resumes(tmp_path, allegro, cylinder):
    out = tmp_path / "pool.jsonl"
    first = synthesize_pool(allegro, cylinder, prior=PRIOR, n=1, out=out, progress=False)
    assert len(first.runs) == 1
    second = synthesize_pool(allegro, cylinder, prior=PRIOR, n=2, out=out, progress=False)
    assert [r["seed"] for r in second.runs] == [0, 1]
    from firmopt.problems.pool import read_runs

    assert len(read_runs(out)) == 2  # seed 0 was not solved again
    assert all(g.meta["certificate"]["eps_nom"] > 0 for g in second.grasps)
    assert len(fo.load_grasps(out)) == sum(r["status"] == "converged" for r in second.runs)


def test_a_finished_pool_is_read_without_building_its_problem(tmp_path, allegro, cylinder, monkeypatch):
    from firmopt.problems import pool

    out = tmp_path / "pool.jsonl"
    first = synthesize_pool(allegro, cylinder, prior=PRIOR, n=1, out=out, progress=False)

    def refuse(spec):
        raise AssertionError("built a problem")

    monkeypatch.setattr(pool, "_build", refuse)
    again = synthesize_pool(allegro, cylinder, prior=PRIOR, n=1, out=out, progress=False)
    assert [g.id for g in again.grasps] == [g.id for g in first.grasps] and again.runs == first.runs
    with pytest.raises(AssertionError, match="built a problem"):  # a seed left to solve needs the problem
        synthesize_pool(allegro, cylinder, prior=PRIOR, n=2, out=out, progress=False)


def test_pool_resume_redoes_errors_dedupes_and_refuses_other_settings(tmp_path, allegro, cylinder):
    from firmopt.problems.pool import read_runs, runs_path

    out = tmp_path / "pool.jsonl"
    first = synthesize_pool(allegro, cylinder, prior=PRIOR, n=1, out=out, progress=False)
    assert first.runs[0]["status"] == "converged"
    # a kill between the grasp line and its run line, then an error logged for that seed
    grasp_line = out.read_text().splitlines(keepends=True)[0]
    out.write_text(grasp_line * 2)
    run = dict(read_runs(out)[0], status="error")
    runs_path(out).write_text(json.dumps(run) + "\n")
    again = synthesize_pool(allegro, cylinder, prior=PRIOR, n=1, out=out, progress=False)
    assert [r["status"] for r in read_runs(out)] == ["error", "converged"]  # the error seed was solved again
    assert len(again.grasps) == 1 and again.grasps[0].id == first.grasps[0].id
    np.testing.assert_array_equal(again.grasps[0].q, first.grasps[0].q)  # the same seed, the same grasp
    for other in ({"objective": "min_weight"}, {"max_attempts": 3}, {"prior": "nominal"}, {"d_min": 0.004}):
        kw = {"prior": PRIOR, **other}
        with pytest.raises(ValueError, match="other settings"):
            synthesize_pool(allegro, cylinder, n=1, out=out, progress=False, **kw)


def test_cli_synthesize(tmp_path, capsys):
    from firmopt.cli import main

    out = tmp_path / "g.jsonl"
    assert main(["synthesize", "--hand", "allegro", "--object", "cylinder", "-n", "1", "--out", str(out), "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "eps_beta" in text and "certified" in text
    pool = fo.load_grasps(out)
    assert len(pool) == 1 and pool[0].hand == "allegro"
    with pytest.raises(SystemExit):
        main(["synthesize", "--objective", "nope"])


def test_cli_bad_object(capsys):
    from firmopt.cli import main

    assert main(["synthesize", "--object", "no_such_object", "--quiet"]) == 1
    assert "error" in capsys.readouterr().err


def test_table_plane_is_honoured(allegro, cylinder):
    """A table through the cylinder, 1 cm below its centre: every hand shape stays above it (Coal
    against a half-space), from the first attempt (the program has the plane, not only the check)."""
    table = -0.01
    r = GraspSynthesis(allegro, cylinder, prior=PRIOR, table_height=table).solve(seed=0, max_attempts=2)
    assert r.status == "converged", r.message
    data = allegro.model.createData()
    request = coal.DistanceRequest()
    request.enable_signed_distance = True
    floor = coal.Halfspace(np.array([0.0, 0.0, 1.0]), table)  # {z <= table}
    for s in allegro.collision_shapes:
        d = coal.distance(s.geometry, _placement(allegro, data, r.grasp.q, r.grasp.palm_pose, s), floor,
                          coal.Transform3s(), request, coal.DistanceResult())
        assert d >= -2e-4, (s.name, d)
