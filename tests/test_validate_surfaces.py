"""Synthesis and MuJoCo see one surface: the fingertip spheres, the object at the contacts, penetration.

Measured in MuJoCo (``mj_geomDistance`` on the compiled validation scenes), against Pinocchio's
forward kinematics and the grasp records; nothing here reuses synthesis' own distances.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import firmopt as fo
from firmopt.problems import GraspSynthesis
from firmopt.studies.bench_surfaces import measure_grasp
from firmopt.validate import DEFAULT_PHYSICS
from firmopt.validate.scene import build_pad_rig, finger_gaps, sim_object

PRIOR = fo.friction.ADVERSE


@pytest.mark.parametrize("name", ["allegro", "leap", "realhand_l6", "shadow"])
def test_simulated_fingertips_are_the_synthesis_spheres(name):
    """Each hand's MuJoCo fingertip geoms are spheres of the contact radii centred where Pinocchio
    puts the contact spheres (to 1 micrometre, at random configurations)."""
    hand = fo.robots.load(name)
    spec = fo.robots.to_mjspec(hand, base="fixed")
    names = fo.robots.mj_names(hand, "", "fixed")
    model = spec.compile()
    data = mujoco.MjData(model)
    rng = np.random.default_rng(3)
    for q in hand.random_q(rng, 5):
        for joint, value in zip(names.joints, hand.q_full(q)):
            data.qpos[model.jnt_qposadr[model.joint(joint).id]] = value
        mujoco.mj_forward(model, data)
        tips = fo.robots.forward_kinematics(hand, hand.data(), q).tips  # palm frame = MuJoCo's world here
        P = np.array([data.geom_xpos[model.geom(g).id] for g in names.fingertip_geoms])
        np.testing.assert_allclose(P, tips, atol=1e-6)
        for g, t in zip(names.fingertip_geoms, hand.fingertips):
            gid = model.geom(g).id
            assert model.geom_type[gid] == mujoco.mjtGeom.mjGEOM_SPHERE
            assert model.geom_size[gid][0] == pytest.approx(t.radius, abs=1e-12)


@pytest.fixture(scope="module")
def mustard_on_collision(shared_assets):
    return fo.objects.ycb("006_mustard_bottle", root=shared_assets / "ycb", contact_surface="collision")


def test_contacts_on_the_simulated_surface(mustard_on_collision):
    """Synthesis on the union of the collision pieces: every accepted grasp's contacts lie on
    MuJoCo's collision surface within 1 mm (the pad lift places its pads with a 1 mm tolerance),
    and no hand geometry penetrates the simulated object by more than d_pen + 0.2 mm."""
    obj = mustard_on_collision
    allegro = fo.robots.load("allegro")
    prob = GraspSynthesis(allegro, obj, prior=PRIOR)
    accepted = 0
    for seed in range(2):
        r = prob.solve(seed=seed)
        if r.status != "converged":
            continue
        accepted += 1
        rig = build_pad_rig(r.grasp.contacts, sim_object(obj), 0.5, DEFAULT_PHYSICS, palm_pose=r.grasp.palm_pose,
                            surface_tol=1e-3)  # raises ScenePlacementError beyond 1 mm
        assert np.all(np.abs(finger_gaps(rig)) < 1e-3)
        m = measure_grasp(allegro, obj, r.grasp)
        assert m["surface_mm"] < 1.0 and not m["invalid"]
        assert m["penetration_mm"] <= 1e3 * prob.d_pen + 0.2, m
    assert accepted >= 1
