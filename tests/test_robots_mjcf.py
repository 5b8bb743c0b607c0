"""MuJoCo export: compiles, same kinematics/limits/shapes as Pinocchio, couplings, servos, mounts."""

import mujoco
import numpy as np
import pinocchio as pin
import pytest

import firmopt.robots as robots
from firmopt.robots import forward_kinematics, pair_distances
from firmopt.robots import mj_names


@pytest.fixture(scope="module", params=robots.available_hands())
def hand(request):
    return robots.load(request.param)


def _set_q(model, data, hand, names, q_act):
    for name, value in zip(names.joints, hand.q_full(q_act)):
        data.qpos[model.jnt_qposadr[model.joint(name).id]] = value


@pytest.mark.parametrize("base", ["free", "slide", "fixed"])
def test_compiles_with_pinocchio_limits(hand, base):
    model = robots.to_mjspec(hand, base=base).compile()
    names = mj_names(hand, base=base)
    assert model.nu == hand.n_act and model.njnt == hand.model.nq + {"free": 1, "slide": 3, "fixed": 0}[base]
    for k, name in enumerate(names.joints):
        j = model.joint(name)
        assert j.limited[0] == 1
        np.testing.assert_array_equal(j.range, [hand.model.lowerPositionLimit[k], hand.model.upperPositionLimit[k]])
    for k, name in enumerate(names.actuators):
        np.testing.assert_array_equal(model.actuator(name).ctrlrange, [hand.lower[k], hand.upper[k]])
    for name in names.base_joints + names.fingertip_sites + names.fingertip_geoms + names.bodies:
        assert name in {model.joint(i).name for i in range(model.njnt)} | {model.site(i).name for i in range(model.nsite)} \
            | {model.geom(i).name for i in range(model.ngeom)} | {model.body(i).name for i in range(model.nbody)}
    n_coupled = sum(1 for j, n in enumerate(hand.joint_names) if n not in hand.actuated_joint_names)
    assert model.neq == n_coupled


def test_geoms_and_sites_match_pinocchio(hand):
    rng = np.random.default_rng(2)
    palm = pin.SE3.Random()
    model = robots.to_mjspec(hand, base="fixed", palm_pose=palm.homogeneous).compile()
    data, names = mujoco.MjData(model), mj_names(hand, base="fixed")
    for _ in range(5):
        q = hand.random_q(rng)
        _set_q(model, data, hand, names, q)
        mujoco.mj_kinematics(model, data)
        P = forward_kinematics(hand, hand.data(), q, palm.homogeneous)
        for k, name in enumerate(names.geoms):
            g = model.geom(name)
            np.testing.assert_allclose(data.geom(name).xpos, P.shape_positions[k], atol=1e-9)
            np.testing.assert_allclose(data.geom(name).xmat.reshape(3, 3), P.shape_rotations[k], atol=1e-9)
            s = hand.collision_shapes[k]
            if s.kind == "box":
                expected = np.asarray(s.size) / 2
            elif s.kind == "sphere":
                expected = [s.size[0], 0, 0]
            else:
                expected = [s.size[0], s.size[1] / 2, 0]
            np.testing.assert_allclose(g.size, expected, atol=1e-15)
        tips = np.array([data.site(n).xpos for n in names.fingertip_sites])
        np.testing.assert_allclose(tips, P.tips, atol=1e-9)


def test_servos_reach_preshapes_and_couplings_hold(hand):
    """Sane gains: 1 s of position control reaches q_closed within 0.02 rad, couplings hold."""
    model = robots.to_mjspec(hand, base="fixed").compile()
    data, names = mujoco.MjData(model), mj_names(hand, base="fixed")
    _set_q(model, data, hand, names, hand.q_open)
    data.ctrl[:] = hand.q_closed
    for _ in range(int(1.0 / model.opt.timestep)):
        mujoco.mj_step(model, data)
    q = np.array([data.joint(n).qpos[0] for n in names.joints])
    assert np.all(np.isfinite(q))
    np.testing.assert_allclose(q, hand.q_full(hand.q_closed), atol=0.02)
    np.testing.assert_allclose(q, hand.coupling @ q[[hand.joint_names.index(n) for n in hand.actuated_joint_names]]
                               + hand.coupling_offset, atol=2e-3)


def test_contacts_follow_the_self_collision_pairs(hand):
    """No contact at q_open; where Coal finds a penetrating checked pair, MuJoCo has a contact."""
    model = robots.to_mjspec(hand, base="fixed").compile()
    data, names = mujoco.MjData(model), mj_names(hand, base="fixed")
    _set_q(model, data, hand, names, hand.q_open)
    mujoco.mj_forward(model, data)
    assert data.ncon == 0
    rng = np.random.default_rng(6)
    for q in hand.random_q(rng, 40):
        d = pair_distances(hand, forward_kinematics(hand, hand.data(), q))
        if d.min() < -2e-3:
            _set_q(model, data, hand, names, q)
            mujoco.mj_forward(model, data)
            i, j = hand.self_collision_pairs[int(np.argmin(d))]
            pairs = {frozenset((model.geom(c.geom1).name, model.geom(c.geom2).name)) for c in data.contact[:data.ncon]}
            assert frozenset((hand.collision_shapes[i].name, hand.collision_shapes[j].name)) in pairs
            return
    pytest.fail("no penetrating configuration sampled")


def test_mounts():
    hand = robots.load("allegro")
    P = forward_kinematics(hand, hand.data(), hand.q_open).tips
    for base in ("slide", "free"):
        model = robots.to_mjspec(hand, base=base, prefix="h_").compile()
        data, names = mujoco.MjData(model), mj_names(hand, prefix="h_", base=base)
        _set_q(model, data, hand, names, hand.q_open)
        adr = model.jnt_qposadr[model.joint(names.base_joints[-1]).id]  # base_z, or the free joint's z
        data.qpos[adr + (2 if base == "free" else 0)] += 0.1
        mujoco.mj_kinematics(model, data)
        tips = np.array([data.site(n).xpos for n in names.fingertip_sites])
        np.testing.assert_allclose(tips, P + [0, 0, 0.1], atol=1e-12)


def test_bad_arguments():
    hand = robots.load("allegro")
    with pytest.raises(ValueError, match="base must be one of"):
        robots.to_mjspec(hand, base="floating")
    with pytest.raises(ValueError, match="kp"):
        robots.to_mjspec(hand, kp=-1.0)
    with pytest.raises(ValueError, match="palm_pose"):
        robots.to_mjspec(hand, palm_pose=np.eye(3))
