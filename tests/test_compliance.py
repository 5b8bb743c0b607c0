"""The squeeze sized against the axis pushes (robots.compliance): closed forms, an independent
energy check, MuJoCo, and the synthesis post-check that refuses a grasp whose limits cannot give it.

The planar pinch of ``tests/test_execution.py`` (two one-joint fingers squeezing a ball along x,
joint axes y, links L, fingertip radius r): a contact point moves by ``j = (+-L, 0, -r)`` per
radian, so its stiffness is ``K = (j j^T / kp + c I)^-1``. By the mirror symmetry a push ``D``
(weights) splits evenly: along the pinch line (x) one contact keeps ``s/2 - D/2`` of normal force
(``s >= D``); across it along the joint axis (y) each carries ``D/2`` on ``s/2`` (``s >= D/mu``);
along the links (z) each carries ``D/2`` too, and the x-z coupling of ``K`` (Sherman-Morrison)
moves ``delta = (D/2) L r / (c kp + L^2)`` of normal force from one contact to the other, so
``s >= D/mu + 2 delta``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from test_execution import BALL, MASS, TIP_R, L, pinch_grasp, pinch_hand

import firmopt as fo
import firmopt.robots as robots
import firmopt.validate as fv
from firmopt.grip import grasp_matrix, internal_grip
from firmopt.robots.compliance import (AXIS_DISTURBANCES, CONTACT_COMPLIANCE, contact_stiffness, disturbance_grip,
                                       disturbance_response)
from firmopt.targets import DISTURBANCE_MARGIN, GRAVITY, GRIP_BUDGET


@pytest.fixture(scope="module")
def hand(tmp_path_factory):
    return pinch_hand(tmp_path_factory.mktemp("pinch"))


def _pinch_need(hand, mu, disturbance=1.0):
    grasp = pinch_grasp()
    weight = MASS * GRAVITY
    J = robots.contact_jacobians(hand, hand.data(), grasp.q, grasp.palm_pose, grasp.contacts.points)
    K = contact_stiffness(J, robots.actuation_of(hand).kp)
    unit = internal_grip(grasp.contacts).contact_forces(grasp.contacts, weight)
    response = disturbance_response(grasp.contacts, K, disturbance * weight * AXIS_DISTURBANCES)
    return disturbance_grip(grasp.contacts, unit, response, mu), response, weight


def pinch_closed_form(hand, mu: float, disturbance: float = 1.0) -> float:
    """The least squeeze (weights) of the module docstring."""
    kp = robots.actuation_of(hand).kp[0]
    shift = L * TIP_R / (CONTACT_COMPLIANCE * kp + L**2)  # 2 delta / D
    return disturbance * max(1.0, 1.0 / mu + shift)


@pytest.mark.parametrize("mu", [0.1, 0.3, 0.6, 1.5])
def test_the_pinch_needs_its_closed_form_squeeze(hand, mu):
    (need, direction, _), response, weight = _pinch_need(hand, mu)
    G = grasp_matrix(pinch_grasp().contacts)
    for push, df in zip(weight * AXIS_DISTURBANCES, response):  # every response balances its push
        np.testing.assert_allclose(G @ df.ravel(), -push, atol=1e-12)
    np.testing.assert_allclose(response[4:, :, 2], [[-weight / 2] * 2, [weight / 2] * 2], rtol=1e-9)  # +-z split evenly
    assert need == pytest.approx(pinch_closed_form(hand, mu), rel=1e-9)
    assert direction in ((4, 5) if mu < 1 else (0, 1))  # along the links when mu < 1, else along the pinch line


def test_execution_targets_raise_the_squeeze_to_the_push_and_say_so(hand):
    t = robots.execution_targets(hand, pinch_grasp(), MASS * GRAVITY, mu_disturbance=0.1)
    need = pinch_closed_form(hand, 0.1)
    assert DISTURBANCE_MARGIN * need < t.extras["grip_limit"]  # the limits do not cut it here
    assert t.grip == pytest.approx(DISTURBANCE_MARGIN * need, rel=1e-9) and t.resists_disturbance and need > GRIP_BUDGET
    assert t.extras["grip_disturbance"] == pytest.approx(need, rel=1e-9) and t.extras["grip_budget"] == GRIP_BUDGET
    assert t.extras["disturbance_margin"] == DISTURBANCE_MARGIN
    least = robots.execution_targets(hand, pinch_grasp(), MASS * GRAVITY, mu_disturbance=0.1, margin=1.0)
    assert least.grip == pytest.approx(need, rel=1e-9) and least.resists_disturbance
    plain = robots.execution_targets(hand, pinch_grasp(), MASS * GRAVITY)  # the budget already resists at 0.6
    assert DISTURBANCE_MARGIN * pinch_closed_form(hand, 0.6) < GRIP_BUDGET and plain.grip == pytest.approx(GRIP_BUDGET)
    assert plain.extras["grip_disturbance"] == pytest.approx(pinch_closed_form(hand, 0.6), rel=1e-9)
    off = robots.execution_targets(hand, pinch_grasp(), MASS * GRAVITY, disturbance=0.0, mu_disturbance=0.1)
    assert off.grip == pytest.approx(GRIP_BUDGET) and "grip_disturbance" not in off.extras and off.resists_disturbance
    with pytest.raises(ValueError, match="disturbance"):
        robots.execution_targets(hand, pinch_grasp(), 1.0, disturbance=-1.0)
    with pytest.raises(ValueError, match="mu_disturbance"):
        robots.execution_targets(hand, pinch_grasp(), 1.0, mu_disturbance=0.0)
    with pytest.raises(ValueError, match="margin"):
        robots.execution_targets(hand, pinch_grasp(), 1.0, margin=0.5)


def test_the_limits_cut_a_pushed_squeeze_and_the_targets_say_it_does_not_resist(tmp_path):
    weight = MASS * GRAVITY
    weak = pinch_hand(tmp_path, effort=f"{L * 8.0 * weight / 2:.6f}")  # allows 8 weights; the push at mu 0.1 needs 10.1
    t = robots.execution_targets(weak, pinch_grasp(), weight, mu_disturbance=0.1)
    assert t.within_limits and not t.resists_disturbance and t.grip == pytest.approx(8.0, rel=1e-5)
    # limits between the least pushed squeeze (10.1) and its margin: cut, but it still resists
    need = pinch_closed_form(weak, 0.1)
    (tmp_path / "between").mkdir()
    between = pinch_hand(tmp_path / "between", effort=f"{L * 1.5 * need * weight / 2:.6f}")
    t = robots.execution_targets(between, pinch_grasp(), weight, mu_disturbance=0.1)
    assert t.within_limits and t.resists_disturbance and t.grip == pytest.approx(1.5 * need, rel=1e-5)


def test_the_response_is_the_least_complementary_energy_distribution():
    """Independent characterization: the compliant force change minimizes ``df^T C df / 2`` subject to
    balancing the push (``G df = -w``), solved here as a KKT system on random contacts."""
    rng = np.random.default_rng(3)
    for _ in range(5):
        n = 4
        normals = rng.normal(size=(n, 3))
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        contacts = fo.ContactSet(-0.04 * normals, normals)
        B = rng.normal(size=(3 * n, 3 * n))
        C = B @ B.T * 1e-4 + 1e-4 * np.eye(3 * n)  # a positive definite compliance
        w = rng.normal(size=6)
        (df,) = disturbance_response(contacts, np.linalg.inv(C), w)
        G = grasp_matrix(contacts)
        kkt = np.block([[C, G.T], [G, np.zeros((6, 6))]])
        ref = np.linalg.solve(kkt, np.r_[np.zeros(3 * n), -w])[:3 * n]
        np.testing.assert_allclose(df.ravel(), ref, rtol=1e-6, atol=1e-9)


def test_the_least_squeeze_is_tight():
    """At the returned multiple every contact holds under every push; 1 % less and some contact fails."""
    hand = robots.load("shadow")
    # uncentred (centroid_weight 0): a grasp whose pushes need more squeeze than the weight budget
    prob = fo.problems.GraspSynthesis(hand, fo.objects.get("box"), prior="adverse", beta=0.9,
                                      objective="risk_min_weight", centroid_weight=0.0)
    grasp = prob.solve(seed=0).grasp
    weight = prob.obj.mass * GRAVITY
    C = grasp.contacts
    J = robots.contact_jacobians(hand, hand.data(), grasp.q, grasp.palm_pose, C.points,
                                 robots.execution.contact_fingertips(hand, grasp))
    unit = internal_grip(C).contact_forces(C, weight)
    response = disturbance_response(C, contact_stiffness(J, hand.actuation.kp), weight * AXIS_DISTURBANCES)
    need, *_ = disturbance_grip(C, unit, response, 0.6)
    assert grasp.targets.extras["grip_disturbance"] == pytest.approx(need)

    def all_hold(s):
        f = s * unit[None] + response
        fn = np.einsum("knj,nj->kn", f, C.normals)
        ft = np.hypot(np.einsum("knj,nj->kn", f, C.tx), np.einsum("knj,nj->kn", f, C.ty))
        return bool(np.all((fn >= 0) & (ft <= 0.6 * fn + 1e-12)))

    assert need > GRIP_BUDGET  # this grasp needs more than the weight budget: the sizing matters
    assert all_hold(need * (1 + 1e-6)) and not all_hold(need * 0.99)


def test_a_pushed_squeeze_holds_the_pinch_in_mujoco_where_the_budget_and_the_least_squeeze_slip(hand):
    """At mu 0.1 the budget's 6.67 weights carry at most 0.67 weights of friction across the pinch
    line (the push is one weight): it slips. The least quasi-static squeeze for mu 0.1 (10.1
    weights) leaves the contacts on their cones' boundary, and the push's fast ramp slips them too;
    with the safety factor ``DISTURBANCE_MARGIN`` it holds in every direction."""
    grasp = pinch_grasp()
    weight = MASS * GRAVITY
    sized = robots.execution_targets(hand, grasp, weight, mu_disturbance=0.1)
    least = robots.execution_targets(hand, grasp, weight, mu_disturbance=0.1, margin=1.0)
    plain = robots.execution_targets(hand, grasp, weight, disturbance=0.0)
    assert sized.grip == pytest.approx(DISTURBANCE_MARGIN * pinch_closed_form(hand, 0.1), rel=1e-9)
    held = fv.hand_shake(dataclasses.replace(grasp, targets=sized), BALL, 0.1, hand=hand)
    marginal = fv.hand_shake(dataclasses.replace(grasp, targets=least), BALL, 0.1, hand=hand)
    slipped = fv.hand_shake(dataclasses.replace(grasp, targets=plain), BALL, 0.1, hand=hand)
    assert held.success and held.directions_held == 6, held.summary()
    assert not marginal.success and marginal.directions_held <= 4, marginal.summary()
    assert not slipped.success and slipped.directions_held <= 2, slipped.summary()


def test_synthesis_looks_further_for_a_grasp_whose_limits_give_the_pushed_squeeze():
    from firmopt.problems.attempts import push_shortfall, with_targets

    shadow = robots.load("shadow")
    # uncentred (centroid_weight 0): the seed's grasp needs more than twice the least squeeze MIN_GRIP
    prob = fo.problems.GraspSynthesis(shadow, fo.objects.get("box"), prior="adverse", beta=0.9,
                                      objective="risk_min_weight", centroid_weight=0.0)
    grasp = prob.solve(seed=0).grasp
    limit, need = grasp.targets.extras["grip_limit"], grasp.targets.extras["grip_disturbance"]
    assert push_shortfall(grasp) == (1.0, "")
    # limits that allow the weight but only half this grasp's pushed squeeze
    scale = 0.5 * need / limit
    weak = dataclasses.replace(shadow, actuation=dataclasses.replace(shadow.actuation, effort=shadow.actuation.effort * scale))
    weak_prob = fo.problems.GraspSynthesis(weak, fo.objects.get("box"), prior="adverse", beta=0.9,
                                           objective="risk_min_weight", disturbance_retries=2,
                                           centroid_weight=0.0)
    short, failed = with_targets(weak_prob, dataclasses.replace(grasp, targets=None))
    assert failed == [] and short.targets.within_limits and not short.targets.resists_disturbance
    assert short.targets.grip == pytest.approx(0.5 * need, rel=1e-6)
    share, check = push_shortfall(short)
    assert share == pytest.approx(0.5, rel=1e-6) and check.startswith("squeeze cannot resist the disturbance")
    keep_first = fo.problems.GraspSynthesis(weak, fo.objects.get("box"), prior="adverse", beta=0.9,
                                            objective="risk_min_weight", disturbance_retries=0,
                                            centroid_weight=0.0)
    r0 = keep_first.solve(seed=0)
    assert r0.status == "converged" and r0.attempts == 1 and "no attempt resisted the axis pushes" in r0.message
    np.testing.assert_allclose(r0.grasp.q, grasp.q)  # the same first grasp, squeezed as hard as the limits allow
    r = weak_prob.solve(seed=0, max_attempts=10)
    assert r.status == "converged"
    shorts = [k for k, a in enumerate(r.log) if any(f.startswith("squeeze cannot resist") for f in a.failed_checks)]
    assert shorts[0] == 0 and r.attempts <= 3
    if r.grasp.targets.resists_disturbance:  # found one within the two more attempts
        assert r.message == "" and r.log[-1].accepted
    else:  # kept the closest of the short ones
        shares = [_share(f) for k in shorts for f in r.log[k].failed_checks if f.startswith("squeeze")]
        got = r.grasp.targets.grip / r.grasp.targets.extras["grip_disturbance"]
        assert got == pytest.approx(max(shares), rel=5e-3)
    with pytest.raises(ValueError, match="disturbance_retries"):
        fo.problems.GraspSynthesis(weak, fo.objects.get("box"), disturbance_retries=-1)


def _share(check: str) -> float:
    """allow / need from a 'squeeze cannot resist' check message."""
    import re

    need, allow = (float(v) for v in re.findall(r"need ([0-9.e+-]+) weights; the effort limits allow ([0-9.e+-]+)", check)[0])
    return allow / need
