"""The project's LEAP, RealHand L6 and Shadow descriptions against the reference descriptions.

The references (the ``hands`` folder of the test assets, ``FIRMOPT_SHARED_ASSETS``) are read here only (never at run time):

* every joint frame (position and orientation) of the project's model equals the reference's at
  50 random configurations, after one rigid alignment of the base (fitted once, on the first
  configuration), to 1e-6 m / 1e-6;
* joint limits and mimic/coupling ratios equal the reference's;
* each fingertip contact sphere sits on the reference fingertip geometry (see ``_check_sphere``).
"""

from conftest import SHARED_ASSETS
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import trimesh

import firmopt.robots as robots
from firmopt.studies.hand_reference import shadow_meshes

ASSETS = SHARED_ASSETS / "hands"
pytestmark = pytest.mark.usefixtures("shared_assets")  # skipped (and counted) where the assets are absent

N_CONFIGS = 50
TOL = 1e-6


def _kabsch(P, Q):
    """Rigid (R, t) minimising |R P_i + t - Q_i| (rows are points)."""
    cp, cq = P.mean(0), Q.mean(0)
    U, _, Vt = np.linalg.svd((P - cp).T @ (Q - cq))
    D = np.diag([1, 1, np.sign(np.linalg.det(Vt.T @ U.T))])
    R = Vt.T @ D @ U.T
    return R, cq - R @ cp


class UrdfReference:
    """Joint frames of a reference URDF through Pinocchio (all joints independent)."""

    def __init__(self, path):
        self.path = path
        self.model = pin.buildModelFromUrdf(str(path))
        self.data = self.model.createData()

    def joint_frames(self, q_by_name):
        q = pin.neutral(self.model)
        for name, value in q_by_name.items():
            q[self.model.joints[self.model.getJointId(name)].idx_q] = value
        pin.forwardKinematics(self.model, self.data, q)
        return {n: self.data.oMi[self.model.getJointId(n)] for n in q_by_name}

    def limits(self, name):
        j = self.model.joints[self.model.getJointId(name)].idx_q
        return self.model.lowerPositionLimit[j], self.model.upperPositionLimit[j]


class MjcfReference:
    """Joint frames of the Shadow MJCF through MuJoCo (joint anchors sit at their body origins)."""

    prefix = "robot0:"

    def __init__(self, path):
        import mujoco

        self.mujoco = mujoco
        self.model = mujoco.MjModel.from_xml_path(str(path))
        self.data = mujoco.MjData(self.model)

    def joint_frames(self, q_by_name):
        m, d = self.model, self.data
        for name, value in q_by_name.items():
            d.qpos[m.jnt_qposadr[m.joint(self.prefix + name).id]] = value
        self.mujoco.mj_kinematics(m, d)
        out = {}
        for name in q_by_name:
            j = m.joint(self.prefix + name).id
            assert np.allclose(m.jnt_pos[j], 0)
            b = m.jnt_bodyid[j]
            out[name] = pin.SE3(d.xmat[b].reshape(3, 3).copy(), d.xpos[b].copy())
        return out

    def limits(self, name):
        return tuple(self.model.jnt_range[self.model.joint(self.prefix + name).id])


REFERENCES = {
    "leap": lambda: UrdfReference(ASSETS / "leap_hand" / "leap_hand_right.urdf"),
    "realhand_l6": lambda: UrdfReference(ASSETS / "realhand_l6" / "realhand_l6_right.urdf"),
    "shadow": lambda: MjcfReference(ASSETS / "shadow_hand" / "hand.xml"),
}


@pytest.fixture(scope="module", params=sorted(REFERENCES))
def pair(request):
    return robots.load(request.param), REFERENCES[request.param]()


def test_joint_frames_match_reference(pair):
    hand, ref = pair
    data, rng = hand.data(), np.random.default_rng(11)
    alignment = None
    for _ in range(N_CONFIGS):
        q = hand.q_full(hand.random_q(rng))
        pin.forwardKinematics(hand.model, data, q)
        ours = {n: data.oMi[hand.model.getJointId(n)] for n in hand.joint_names}
        theirs = ref.joint_frames(dict(zip(hand.joint_names, q)))
        assert set(theirs) == set(ours), "same joint names"
        P = np.array([ours[n].translation for n in hand.joint_names])
        Q = np.array([theirs[n].translation for n in hand.joint_names])
        if alignment is None:  # one rigid alignment of the base, kept for all configurations
            alignment = _kabsch(P, Q)
        R, t = alignment
        np.testing.assert_allclose(P @ R.T + t, Q, atol=TOL, rtol=0)
        for n in hand.joint_names:
            np.testing.assert_allclose(R @ ours[n].rotation, theirs[n].rotation, atol=TOL, rtol=0)


def test_limits_and_couplings_match_reference(pair):
    hand, ref = pair
    lo, hi = hand.model.lowerPositionLimit, hand.model.upperPositionLimit
    for k, name in enumerate(hand.joint_names):
        assert (lo[k], hi[k]) == pytest.approx(ref.limits(name), abs=1e-12), name
    if isinstance(ref, UrdfReference):
        mimics = {j.get("name"): j.find("mimic") for j in ET.parse(ref.path).getroot().iter("joint")}
        for j, name in enumerate(hand.joint_names):
            tag = mimics[name]
            k = int(np.flatnonzero(hand.coupling[j])[0])
            master = hand.actuated_joint_names[k]
            if tag is None:
                assert master == name and hand.coupling[j, k] == 1.0
            else:
                assert master == tag.get("joint")
                assert hand.coupling[j, k] == float(tag.get("multiplier"))
                assert hand.coupling_offset[j] == float(tag.get("offset", 0))
    else:  # Shadow: the xxJ1c tendons (coef J0, coef J1) fix q_J0 = -coef_J1 / coef_J0 * q_J1
        root = ET.parse(ASSETS / "shadow_hand" / "shared.xml").getroot()
        for tendon in root.iter("fixed"):
            if tendon.get("name").endswith("J1c"):
                coef = {j.get("joint")[len("robot0:"):]: float(j.get("coef")) for j in tendon}
                (j0, c0), (j1, c1) = sorted(coef.items())
                row = hand.coupling[hand.joint_names.index(j0)]
                assert row[hand.actuated_joint_names.index(j1)] == pytest.approx(-c1 / c0, rel=1e-12)
                assert np.count_nonzero(row) == 1


# ---------------------------------------------------------------------- fingertip spheres
def _urdf_link_mesh(path, link, kind):
    """The ``kind`` ('visual'/'collision') mesh of ``link``, in the link frame."""
    root = ET.parse(path).getroot()
    for node in root.iter("link"):
        if node.get("name") != link:
            continue
        for elem in node.findall(kind):
            mesh = elem.find("geometry/mesh")
            if mesh is None:
                continue
            origin = elem.find("origin")
            xyz = [float(v) for v in (origin.get("xyz", "0 0 0") if origin is not None else "0 0 0").split()]
            rpy = [float(v) for v in (origin.get("rpy", "0 0 0") if origin is not None else "0 0 0").split()]
            m = trimesh.load(Path(path).parent / mesh.get("filename"), force="mesh")
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = pin.rpy.rpyToMatrix(*rpy), xyz
            return m.apply_transform(T)
    raise LookupError(link)


def _sphere_in_link(hand, tip):
    """(centre, distal axis z, pad axis x) of a fingertip sphere in its link's frame."""
    model = hand.model
    f = model.frames[model.getFrameId(tip.frame)]
    link = next(fr for fr in model.frames if fr.type == pin.FrameType.BODY and fr.parentJoint == f.parentJoint)
    M = link.placement.inverse() * f.placement
    return link.name, M.act(tip.offset), M.rotation[:, 2], M.rotation[:, 0]


def _check_sphere(centre, r, z, x, solid):
    """The contact sphere touches the reference fingertip geometry ``solid`` (a watertight
    trimesh, or its convex hull) sensibly:

    1. its centre lies inside the reference tip, at least r/2 deep;
    2. it reaches the tip's distal end: along the distal axis z the sphere's pole is within
       1 mm of the reference geometry's extreme point;
    3. it reaches the pad: along the pad normal x the sphere's pole is within 2 mm of the reference
       surface near the sphere (vertices within 2 r of the centre);
    4. its contact side does not stick out: at least 90 % of the points of the pad-side hemisphere
       ((p - centre) . x >= 0) are inside the reference geometry or less than 1 mm outside it.
    """
    assert trimesh.proximity.signed_distance(solid, centre[None])[0] > r / 2
    v = solid.vertices
    assert abs(((v - centre) @ z).max() - r) < 1e-3
    near = v[np.linalg.norm(v - centre, axis=1) < 2 * r]
    assert abs(((near - centre) @ x).max() - r) < 2e-3
    pts = trimesh.sample.sample_surface_even(trimesh.creation.icosphere(3, r), 600, seed=0)[0]
    outside = -trimesh.proximity.signed_distance(solid, pts[pts @ x >= 0] + centre)
    assert np.mean(outside < 1e-3) >= 0.9


def test_leap_fingertip_spheres_touch_the_soft_pads():
    hand = robots.load("leap")
    path = ASSETS / "leap_hand" / "leap_hand_right.urdf"
    for tip in hand.fingertips:
        link, c, z, x = _sphere_in_link(hand, tip)
        pad = _urdf_link_mesh(path, link, "collision")  # the white pad (watertight)
        assert pad.is_watertight
        _check_sphere(c, tip.radius, z, x, pad)


def test_realhand_fingertip_spheres_touch_the_distal_phalanges():
    hand = robots.load("realhand_l6")
    path = ASSETS / "realhand_l6" / "realhand_l6_right.urdf"
    for tip in hand.fingertips:
        link, c, z, x = _sphere_in_link(hand, tip)
        distal = _urdf_link_mesh(path, link, "visual")
        v = distal.vertices
        near_tip = trimesh.convex.convex_hull(v[(v - c) @ z > -1.5 * tip.radius])  # the tip region
        _check_sphere(c, tip.radius, z, x, near_tip)


def test_shadow_fingertip_spheres_are_the_distal_capsule_caps():
    """The reference collision model of each distal phalanx is a capsule; the contact sphere is its
    distal cap (same radius, centre at the end of the capsule's segment)."""
    import mujoco

    hand = robots.load("shadow")
    m = mujoco.MjModel.from_xml_path(str(ASSETS / "shadow_hand" / "hand.xml"))
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    bodies = {"index": "ffdistal", "middle": "mfdistal", "ring": "rfdistal", "little": "lfdistal", "thumb": "thdistal"}
    for tip in hand.fingertips:
        link, c, z, x = _sphere_in_link(hand, tip)
        assert link == bodies[tip.name]
        g = m.geom("robot0:C_" + link)
        b = g.bodyid[0]
        Rb = d.xmat[b].reshape(3, 3)
        axis = Rb.T @ d.geom_xmat[g.id].reshape(3, 3)[:, 2]
        end = Rb.T @ (d.geom_xpos[g.id] - d.xpos[b]) + g.size[1] * axis
        assert tip.radius == pytest.approx(g.size[0], abs=1e-12)
        np.testing.assert_allclose(c, end, atol=1e-9)
        np.testing.assert_allclose(z, axis, atol=1e-9)


# ---------------------------------------------------------------------- primitive coverage
def _reference_link_meshes(name):
    if name == "shadow":
        return shadow_meshes(ASSETS / "shadow_hand" / "hand.xml")
    path = {"leap": ASSETS / "leap_hand" / "leap_hand_right.urdf",
            "realhand_l6": ASSETS / "realhand_l6" / "realhand_l6_right.urdf"}[name]
    links = [n.get("name") for n in ET.parse(path).getroot().iter("link") if n.find("visual/geometry/mesh") is not None]
    return {link: _urdf_link_mesh(path, link, "visual") for link in links}


# Links deliberately without a primitive: RealHand's thumb-yaw bracket sits in the palm's thumb
# socket; Shadow's knuckles (zero-length universal joints, no collision geometry in the reference
# either) sit inside the base caps of the proximal capsules.
UNCOVERED = {"thumb_metacarpals_base2", "ffknuckle", "mfknuckle", "rfknuckle", "lfknuckle"}


@pytest.mark.parametrize("name", sorted(REFERENCES))
def test_primitives_cover_the_reference_links(name):
    """>= 75 % of each reference link's surface (300 samples) lies within 3 mm of that link's
    primitives (collision shapes incl. the fingertip sphere): the shapes sit on the right links, in
    the right place, at roughly the right size."""
    import coal

    hand = robots.load(name)
    model = hand.model
    point, request = coal.Sphere(1e-9), coal.DistanceRequest()
    for link, mesh in _reference_link_meshes(name).items():
        if link in UNCOVERED:
            continue
        frame = model.frames[model.getFrameId(link)]
        shapes = [s for s in hand.collision_shapes
                  if model.frames[model.getFrameId(s.frame)].parentJoint == frame.parentJoint]
        assert shapes, f"{name}: link {link} has no collision primitive"
        pts = trimesh.sample.sample_surface(mesh, 300, seed=1)[0]
        gap = np.full(len(pts), np.inf)
        for s in shapes:
            M = frame.placement.inverse() * model.frames[model.getFrameId(s.frame)].placement * s.placement
            T = coal.Transform3s(M.rotation, M.translation)
            gap = np.minimum(gap, [coal.distance(s.geometry, T, point, coal.Transform3s(np.eye(3), x), request,
                                                 coal.DistanceResult()) for x in pts])
        assert np.mean(gap < 3e-3) >= 0.75, f"{name}: {link} covered {np.mean(gap < 3e-3):.0%}"
