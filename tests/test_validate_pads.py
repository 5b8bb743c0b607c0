"""Pad protocols: bad input never reaches MuJoCo, records carry what they must, objects map to geoms."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import firmopt.validate as fv
from _validate_cases import BOX, HALF, pinch
from firmopt.grasp import Grasp
from firmopt.objects import Capsule, Cylinder, Sphere
from firmopt.records import to_jsonable
from firmopt.validate.scene import sim_object
from firmopt.wrench import ContactSet

FAST = fv.LiftProtocol(grip=5.0, pull_multiples=(1.0,), pull_hold=0.3, raise_time=0.5, dwell=0.1)


# -- bad input ------------------------------------------------------------------------------------
@pytest.mark.parametrize("mu", [0.0, -0.2, float("nan"), float("inf"), "high"])
def test_non_positive_or_non_finite_mu_is_a_value_error(mu):
    with pytest.raises(ValueError, match=r"mu must be a finite number in \(0, 10000\]"):
        fv.lift(pinch(), BOX, mu)
    with pytest.raises(ValueError, match="mu must be"):
        fv.shake(pinch(), BOX, mu)


class _Massless:
    """A duck-typed sphere record with a non-positive mass (the objects package refuses to build one)."""

    kind, radius, id = "sphere", HALF, "bad"

    def __init__(self, mass):
        self.mass = mass
        self.inertia = np.eye(3) * 1e-5


@pytest.mark.parametrize("mass", [0.0, -1.0])
def test_non_positive_mass_is_a_value_error(mass):
    with pytest.raises(ValueError, match="object mass must be a finite number > 0 kg"):
        fv.lift(pinch(), _Massless(mass), 0.5)


def test_fewer_than_two_contacts_is_an_invalid_outcome():
    one = ContactSet([[HALF, 0, 0]], [[-1, 0, 0]])
    for protocol in (fv.lift, fv.shake):
        r = protocol(one, BOX, 0.5)
        assert r.outcome == "invalid" and not r.success
        assert "at least 2 contacts" in r.reason and r.sim_time == 0.0


@pytest.mark.parametrize(
    "points, normals, words",
    [
        ([[HALF + 0.01, 0, 0], [-HALF, 0, 0]], [[-1, 0, 0], [1, 0, 0]], "outside"),  # 1 cm off the face
        ([[HALF - 0.008, 0, 0], [-HALF, 0, 0]], [[-1, 0, 0], [1, 0, 0]], "inside"),  # inside the box
        ([[HALF, 0, 0], [-HALF, 0, 0]], [[1, 0, 0], [1, 0, 0]], "inside"),  # outward normal: pad inside
    ],
)
def test_contacts_not_on_the_object_are_an_invalid_outcome(points, normals, words):
    r = fv.lift(ContactSet(points, normals), BOX, 0.5)
    assert r.outcome == "invalid"
    assert "contact 0 is not on the object" in r.reason and words in r.reason


def test_small_offsets_within_the_tolerance_still_run_and_touch():
    c = ContactSet([[HALF + 0.0015, 0, 0], [-HALF + 0.001, 0, 0]], [[-1, 0, 0], [1, 0, 0]])
    r = fv.lift(c, BOX, 0.7, protocol=FAST)
    assert r.outcome == "held" and r.contacts["grip"]["pads_in_contact"] == 2
    np.testing.assert_allclose(r.contacts["grip"]["normal_force"], r.grip["forces"], rtol=1e-3)


def test_wrong_protocol_type_and_bad_settings():
    with pytest.raises(ValueError, match="LiftProtocol"):
        fv.lift(pinch(), BOX, 0.5, protocol=fv.ShakeProtocol())
    with pytest.raises(ValueError, match="ShakeProtocol"):
        fv.shake(pinch(), BOX, 0.5, protocol=fv.LiftProtocol())
    with pytest.raises(ValueError, match="grip"):
        fv.LiftProtocol(grip=0.0)
    with pytest.raises(ValueError, match="pull_multiples"):
        fv.LiftProtocol(pull_multiples=(3.0, 1.0))
    with pytest.raises(ValueError, match="pull_direction"):
        fv.LiftProtocol(pull_direction=(0.0, 0.0, 1.0))
    with pytest.raises(ValueError, match="directions"):
        fv.ShakeProtocol(directions=("+w",))
    with pytest.raises(ValueError, match="cone"):
        fv.Physics(cone="round")
    with pytest.raises(ValueError, match="solref"):
        fv.Physics(solref=(0.001, 1.0))
    with pytest.raises(ValueError, match="unknown Physics settings"):
        fv.DEFAULT_PHYSICS.replace(stiffness=3)
    with pytest.raises(ValueError, match="Grasp or a ContactSet"):
        fv.lift([[0, 0, 0]], BOX, 0.5)


# -- records ----------------------------------------------------------------------------------------
def test_lift_record_carries_settings_verdicts_stages_and_contact_stats():
    grasp = Grasp(pinch(), object="cube")
    r = fv.lift(grasp, BOX, 0.7, protocol=FAST)
    assert r.protocol == "lift" and r.grasp_id == grasp.id and r.object_id == BOX.id and r.mu == 0.7
    assert r.outcome == "held" and r.success and r.success_strict and r.pull_held == 1.0
    assert [p.name for p in r.phases] == ["raise", "pull x1"]
    assert r.settings["physics"]["cone"] == "elliptic" and r.settings["physics"]["noslip_iterations"] == 10
    assert r.settings["protocol"]["standard"] == {"slip": 0.03, "rotation": 30.0}
    assert r.settings["protocol"]["strict"] == {"slip": 0.002, "rotation": 2.0}
    assert r.settings["a_max"] == pytest.approx(FAST.a_max)
    weight = BOX.mass * 9.81
    assert sum(r.grip["forces"]) == pytest.approx(5.0 * weight)
    assert r.grip["status"] == "balanced"
    stats = r.contacts["grip"]
    assert stats["pads_in_contact"] == 2 and 0 < stats["penetration"] < 1e-3
    assert r.contacts["final"]["friction_use"] < 1.0  # nothing slides at the end
    assert r.sim_time > 1.0 and r.wall_time > 0.0
    # plain data: JSON round trip
    back = fv.TrialRecord.from_dict(json.loads(json.dumps(to_jsonable(r.to_dict()))))
    assert back.phases == r.phases and back.pull_held == r.pull_held and back.settings == to_jsonable(r.settings)


def test_a_dropped_lift_stops_early_and_has_no_graded_pull():
    r = fv.lift(pinch(), BOX, 0.1, protocol=FAST)
    assert r.outcome == "dropped" and r.pull_held is None and r.pull_held_strict is None
    assert len(r.phases) == 1 and r.sim_time < FAST.raise_time  # early exit: stopped during the raise


def test_strict_verdict_is_stricter_than_standard():
    """Just below the dynamic mu* the pinch slips a little during the acceleration peak: the raise
    holds under the standard verdict (3 cm) but not the strict one (2 mm)."""
    protocol = fv.LiftProtocol(grip=2.0, pull_multiples=())
    r = fv.lift(pinch(), BOX, 0.54, protocol=protocol)
    assert r.success and not r.success_strict
    assert 2e-3 < r.phases[0].slip < 3e-2


def test_palm_pose_places_the_mount_without_changing_the_outcome():
    R = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1.0]])
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = R, [0.0, 0.0, 0.08]
    a = fv.lift(Grasp(pinch(), palm_pose=pose), BOX, 0.7, protocol=FAST)
    b = fv.lift(Grasp(pinch()), BOX, 0.7, protocol=FAST)
    assert a.outcome == b.outcome == "held" and a.pull_held == b.pull_held
    assert a.phases[0].slip == pytest.approx(b.phases[0].slip, abs=1e-4)


# -- objects ------------------------------------------------------------------------------------------
def test_primitives_map_to_native_geoms_with_the_model_mass_and_inertia():
    for obj, kind, size in [
        (Sphere(0.03, mass=0.2), "sphere", (0.03,)),
        (BOX, "box", (HALF, HALF, HALF)),
        (Cylinder(0.03, 0.1), "cylinder", (0.03, 0.05)),
        (Capsule(0.02, 0.06), "capsule", (0.02, 0.03)),
    ]:
        sim = sim_object(obj)
        assert sim.mass == obj.mass and sim.id == obj.id
        np.testing.assert_allclose(sim.inertia, obj.inertia)
        assert [s.kind for s in sim.shapes] == [kind]
        np.testing.assert_allclose(sim.shapes[0].mj_size[:len(size)], size)


def test_cylinder_pinch_across_the_axis_lifts():
    cyl = Cylinder(0.03, 0.1, mass=0.2)
    c = ContactSet([[0.03, 0, 0], [-0.03, 0, 0]], [[-1, 0, 0], [1, 0, 0]])
    r = fv.lift(c, cyl, 0.8, protocol=FAST)
    assert r.outcome == "held" and r.success_strict, r.summary()
    assert math.isclose(sum(r.grip["forces"]), 5.0 * 0.2 * 9.81, rel_tol=1e-9)


def test_mesh_object_uses_its_convex_pieces_and_checks_contacts_against_them(shared_assets):
    import firmopt.objects as fo

    can = fo.ycb("005_tomato_soup_can", root=shared_assets / "ycb")
    sim = sim_object(can)
    assert len(sim.shapes) == len(can.collision_meshes) > 1 and {s.kind for s in sim.shapes} == {"mesh"}
    assert sim.mass == pytest.approx(0.349)
    points = can.closest_point(np.array([[0.1, 0.0, 0.0], [-0.1, 0.0, 0.0]]))
    contacts = ContactSet(points, -can.normal(points))
    r = fv.lift(contacts, can, 0.7, protocol=FAST)
    assert r.outcome == "held" and r.success_strict, r.summary()
    off = ContactSet(points + [[0.01, 0, 0], [0, 0, 0]], contacts.normals)
    assert "not on the object" in fv.lift(off, can, 0.7).reason


def test_a_certified_grasp_lifts_at_the_nominal_friction():
    """Four pads on two opposite faces of the box, certified under the nominal prior, lift at mu = 0.7
    and hold the graded pull (a hand-built stand-in until synthesized grasps are available)."""
    import firmopt as fo

    h = HALF / 2
    contacts = ContactSet([[HALF, h, h], [HALF, -h, -h], [-HALF, h, -h], [-HALF, -h, h]],
                          [[-1, 0, 0]] * 2 + [[1, 0, 0]] * 2)
    cert = fo.certify(contacts, fo.friction.NOMINAL, beta=0.9)
    assert cert.certified and cert.eps_beta > 0
    r = fv.lift(Grasp(contacts, object="cube"), BOX, 0.7)
    assert r.outcome == "held" and r.success_strict and r.pull_held >= 3.0, r.summary()
