"""The synthesis program's contact model against the numeric wrench code, and its declarations.

The SX wrench matrix is compared with ``firmopt.wrench.WrenchBasis`` (an independent, numeric
construction: ``W_n + mu W_t`` from a ``ContactSet``) for every convention; the tangent rule on
CasADi values with the numeric one; the program's kinematics with Pinocchio.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

import firmopt as fo
from firmopt.problems.contacts import contact_wrenches
from firmopt.problems.program import SynthesisProgram, palm_pose_guess
from firmopt.wrench import Convention, reference_axes, tangent_frames, tangent_from_reference


def _random_contact_inputs(rng, n_tips):
    c = rng.normal(size=(3, n_tips))
    d = rng.uniform(-0.01, 0.01, n_tips)
    g = rng.normal(size=(3, n_tips)) * rng.uniform(0.5, 2.0, n_tips)  # SDF gradients, not unit
    return c, d, g


@pytest.mark.parametrize("normalization", ["unit_normal", "unit_edge"])
@pytest.mark.parametrize("torque_scale", [1.0, 12.5])
@pytest.mark.parametrize("n_edges", [4, 8])
def test_sx_wrenches_match_the_numeric_basis(normalization, torque_scale, n_edges):
    """With the reference axes of the tangent rule, W(mu) is WrenchBasis's for the same contacts."""
    rng = np.random.default_rng(n_edges)
    n_tips, mu = 4, 0.37
    conv = Convention(n_edges, normalization, torque_scale)
    c, d, g = _random_contact_inputs(rng, n_tips)
    unit = g / np.linalg.norm(g, axis=0)
    points, normals = (c - d * unit).T, -unit.T  # the projection of each centre, inward normals
    axes = reference_axes(normals).T
    W, P, N = (np.asarray(v) for v in contact_wrenches(n_tips, conv)(c, d, g, mu, axes))
    np.testing.assert_allclose(P.T, points, atol=1e-14)
    np.testing.assert_allclose(N.T, normals, atol=1e-14)
    basis = fo.ContactSet(points, normals).basis(n_edges, normalization, torque_scale)
    np.testing.assert_allclose(W, basis.W(mu), atol=1e-12)


def test_sx_tangent_rule_is_the_numeric_one():
    rng = np.random.default_rng(3)
    n = rng.normal(size=(40, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    tx, _ = tangent_frames(n)
    a = reference_axes(n)
    a_sym, n_sym = ca.SX.sym("a", 3), ca.SX.sym("n", 3)
    f = ca.Function("t", [a_sym, n_sym], [tangent_from_reference(a_sym, n_sym, eps=1e-16)])
    for k in range(n.shape[0]):
        t = np.asarray(f(a[k], n[k])).ravel()
        np.testing.assert_allclose(t, tx[k], atol=1e-14)
        assert abs(t @ n[k]) < 1e-14 and abs(np.linalg.norm(t) - 1.0) < 1e-14
        # the reference axis is the world axis least aligned with the normal
        assert a[k, np.argmin(np.abs(n[k]))] == 1.0 and a[k].sum() == 1.0


def test_tangent_is_finite_with_eps_where_the_axis_is_the_normal():
    a_sym = ca.SX.sym("a", 3)
    n = ca.DM([0.0, 0.0, 1.0])
    t = tangent_from_reference(a_sym, n, eps=1e-16)
    J = ca.Function("J", [a_sym], [t, ca.jacobian(t, a_sym)])
    value, jac = (np.asarray(v) for v in J(np.array([0.0, 0.0, 1.0])))
    assert np.all(np.isfinite(value)) and np.all(np.isfinite(jac))


@pytest.fixture(scope="module")
def program():
    return SynthesisProgram(fo.robots.load("allegro"), fo.objects.get("cylinder"), Convention(8))


def test_program_kinematics_are_pinocchio_s(program):
    """``tips`` at a palm pose and q: Pinocchio's forward kinematics, placed by the palm."""
    hand = program.hand
    rng = np.random.default_rng(0)
    q = hand.lower + rng.uniform(size=hand.n_act) * (hand.upper - hand.lower)
    R = pin.rpy.rpyToMatrix(*rng.uniform(-1, 1, 3))
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, [0.01, -0.02, 0.15]
    guess = palm_pose_guess(T)
    f = ca.Function("tips", [program.palm_position, program.palm_quaternion, program.q], [program.tips])
    tips = np.asarray(f(guess["palm_position"], guess["palm_quaternion"], q)).T
    model = hand.model
    data = model.createData()
    pin.forwardKinematics(model, data, hand.q_full(q))
    pin.updateFramePlacements(model, data)
    root = pin.SE3(R, T[:3, 3]) * hand.palm_frame.inverse()
    expected = [(root * data.oMf[model.getFrameId(t.frame)]).act(t.offset) for t in hand.fingertips]
    np.testing.assert_allclose(tips, np.array(expected), atol=1e-12)


def test_program_symbols_and_bookkeeping(program):
    assert set(program.variables) == {"palm_position", "palm_quaternion", "q", "tip_positions", "slack"}
    assert set(program.parameters) == {"mu", "reference_axes"}
    assert program.m == program.hand.n_tips * 8 and program.W.shape == (6, program.m)
    assert program.n_lifted == 3 * program.hand.n_tips  # an SX SDF: no lifted SDF values
    # the built-in objective is -m l, l = (1 - sum slack) / m
    f = ca.Function("o", [program.slack], [program.builtin_objective])
    slack = np.linspace(0.0, 0.01, program.m)
    assert float(f(slack)) == pytest.approx(-(1.0 - slack.sum()))


def test_terms_with_foreign_symbols_are_refused(program):
    z = ca.SX.sym("z")
    before = program.revision
    with pytest.raises(ValueError, match="symbols.*z"):
        program.subject_to(program.q[0] + z >= 0)
    with pytest.raises(ValueError, match="symbols.*z"):
        program.add_cost(z * z)
    with pytest.raises(ValueError, match="SX"):
        program.minimize(ca.MX.sym("w"))
    with pytest.raises(ValueError, match="scalar"):
        program.add_cost(program.q)
    assert program.revision == before and program.constraints == () and program.costs == ()


def test_palm_pose_guess_round_trips_the_rotation():
    R = pin.rpy.rpyToMatrix(0.3, -1.2, 2.5)
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, [1.0, 2.0, 3.0]
    guess = palm_pose_guess(T)
    np.testing.assert_array_equal(guess["palm_position"], [1.0, 2.0, 3.0])
    np.testing.assert_allclose(fo.geometry.quat_to_rot_numeric(guess["palm_quaternion"]), R, atol=1e-14)
    with pytest.raises(ValueError, match="palm_pose"):
        palm_pose_guess(np.eye(3))
