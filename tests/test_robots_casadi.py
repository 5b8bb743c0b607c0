"""CasADi forward kinematics vs Pinocchio: values to 1e-10 and exact Jacobians."""

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

import firmopt.robots as robots
from firmopt.robots import fingertip_jacobians, forward_kinematics

N_CONFIGS = 50


@pytest.fixture(scope="module", params=robots.available_hands())
def hand(request):
    return robots.load(request.param)


def _stack(R_side_by_side):
    """3 x 3n -> (n, 3, 3)."""
    M = np.asarray(R_side_by_side)
    return M.reshape(3, -1, 3).transpose(1, 0, 2)


def test_signature(hand):
    f = robots.casadi_fk(hand)
    assert f is robots.casadi_fk(hand), "built once per Hand"
    assert f.name_in() == ["T_palm", "q_act"] and f.name_out() == ["tips", "tip_R", "shape_p", "shape_R"]
    n, m = hand.n_tips, len(hand.collision_shapes)
    assert [f.size_out(i) for i in range(4)] == [(3, n), (3, 3 * n), (3, m), (3, 3 * m)]
    assert f.size_in(0) == (4, 4) and f.size_in(1) == (hand.n_act, 1)
    assert not f.has_free()


def test_values_match_pinocchio(hand):
    f, data, rng = robots.casadi_fk(hand), hand.data(), np.random.default_rng(7)
    for _ in range(N_CONFIGS):
        q, palm = hand.random_q(rng), pin.SE3.Random().homogeneous
        P = forward_kinematics(hand, data, q, palm)
        tips, tip_R, shape_p, shape_R = (np.asarray(v) for v in f(palm, q))
        np.testing.assert_allclose(tips.T, P.tips, atol=1e-10, rtol=0)
        np.testing.assert_allclose(_stack(tip_R), P.tip_rotations, atol=1e-10, rtol=0)
        np.testing.assert_allclose(shape_p.T, P.shape_positions, atol=1e-10, rtol=0)
        np.testing.assert_allclose(_stack(shape_R), P.shape_rotations, atol=1e-10, rtol=0)


@pytest.fixture(scope="module")
def jacobian_functions(hand):
    f = robots.casadi_fk(hand)
    T, q = ca.SX.sym("T", 4, 4), ca.SX.sym("q", hand.n_act)
    tips, tip_R, shape_p, shape_R = f(T, q)
    return ca.Function(
        "fk_jacobians", [T, q],
        [ca.jacobian(ca.vec(tips), q), ca.jacobian(ca.vec(tip_R), q),
         ca.jacobian(ca.vec(shape_p), q), ca.jacobian(ca.vec(shape_R), q),
         ca.jacobian(ca.vec(shape_p), ca.vec(T))],
    )


def test_fingertip_jacobians_match_pinocchio(hand, jacobian_functions):
    """d tips/dq vs Pinocchio frame Jacobians; d tip_R/dq vs [omega_k]x R with Pinocchio's omega."""
    data, rng = hand.data(), np.random.default_rng(8)
    for _ in range(N_CONFIGS):
        q, palm = hand.random_q(rng), pin.SE3.Random().homogeneous
        J_pin = fingertip_jacobians(hand, data, q, palm)  # (n_tips, 6, n_act)
        J_tips, J_R = (np.asarray(J) for J in jacobian_functions(palm, q)[:2])
        R = forward_kinematics(hand, data, q, palm).tip_rotations
        for k in range(hand.n_tips):
            np.testing.assert_allclose(J_tips[3 * k:3 * k + 3], J_pin[k, :3], atol=1e-10, rtol=0)
            for a in range(hand.n_act):
                dR = pin.skew(J_pin[k, 3:, a]) @ R[k]
                dR_ca = J_R[:, a].reshape(3, -1, order="F")[:, 3 * k:3 * k + 3]
                np.testing.assert_allclose(dR_ca, dR, atol=1e-10, rtol=0)


def test_shape_jacobians_match_finite_differences(hand, jacobian_functions):
    data, rng, h = hand.data(), np.random.default_rng(9), 1e-6
    for _ in range(5):
        palm = pin.SE3.Random().homogeneous
        q = np.clip(hand.random_q(rng), hand.lower + 2 * h, hand.upper - 2 * h)
        J_p, J_R = (np.asarray(J) for J in jacobian_functions(palm, q)[2:4])
        for a in range(hand.n_act):
            dq = np.zeros(hand.n_act)
            dq[a] = h
            Pp, Pm = (forward_kinematics(hand, data, q + s * dq, palm) for s in (1, -1))
            np.testing.assert_allclose(J_p[:, a], ((Pp.shape_positions - Pm.shape_positions) / (2 * h)).ravel(),
                                       atol=1e-8)
            dR = (Pp.shape_rotations - Pm.shape_rotations) / (2 * h)  # (n, 3, 3)
            np.testing.assert_allclose(J_R[:, a], dR.transpose(1, 0, 2).reshape(3, -1).ravel(order="F"),
                                       atol=1e-8)


def test_palm_pose_jacobian_is_the_root_frame_geometry(hand, jacobian_functions):
    """Outputs are affine in T_palm: d p_world / d T[a, b] = (palm^-1 * p_root)[b] on row a."""
    rng = np.random.default_rng(10)
    q, palm = hand.random_q(rng), pin.SE3.Random().homogeneous
    J_T = np.asarray(jacobian_functions(palm, q)[4])  # (3 m, 16), vec() is column-major
    P_palm = forward_kinematics(hand, hand.data(), q, np.eye(4)).shape_positions  # in the palm frame
    m = len(hand.collision_shapes)
    for a in range(3):
        for b in range(4):
            expected = np.zeros((m, 3))
            expected[:, a] = P_palm[:, b] if b < 3 else 1.0
            np.testing.assert_allclose(J_T[:, 4 * b + a], expected.ravel(), atol=1e-12)


def test_symbolic_palm_pose_composes(hand):
    """Calling the Function on SX (as an NLP does) gives smooth expressions with no branches."""
    f = robots.casadi_fk(hand)
    x = ca.SX.sym("x", 3)
    T = ca.SX.eye(4)
    T[:3, 3] = x
    tips = f(T, ca.DM(hand.q_open))[0]
    g = ca.Function("g", [x], [ca.jacobian(ca.vec(tips), x)])
    np.testing.assert_allclose(np.asarray(g(np.zeros(3))), np.tile(np.eye(3), (hand.n_tips, 1)), atol=1e-15)
    assert "if_else" not in str(f(ca.SX.sym("T", 4, 4), ca.SX.sym("q", hand.n_act))[0])
