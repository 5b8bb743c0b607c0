"""The centring cost of synthesis (problems.nlp.centroid_cost): contacts around the centre of mass.

A push at the centre of mass exerts a moment about a grip whose contacts are centred elsewhere; on
the RealHand L6, whose thumb opposes all four fingers at its effort limit, the object then turns
about the opposition axis. Seed 3 of the L6 on the built-in box is such a grasp without the cost
(its contacts' centroid several centimetres off the centre, turning past 15 degrees under one
push); with the cost the same seed gives a grasp centred within the fingertips' spread that holds
every direction.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import firmopt as fo
import firmopt.validate as fv

#: The RealHand L6's default weight, from its description (robots/realhand_l6/hand.toml [synthesis]).
L6_WEIGHT = fo.robots.load("realhand_l6").centroid_weight


def _solve(weight: float, seed: int = 3):
    prob = fo.problems.GraspSynthesis("realhand_l6", "box", prior="adverse", beta=0.9, objective="risk_min_weight",
                                      centroid_weight=weight)
    result = prob.solve(seed=seed)
    assert result.status == "converged", result.message
    return prob, result


def _offset(grasp) -> float:
    """Distance (m) of the contacts' centroid from the centre of mass (the object frame's origin)."""
    return float(np.linalg.norm(grasp.contacts.points.mean(axis=0)))


def test_centred_l6_grasp_holds_the_six_direction_test_where_the_uncentred_one_turns():
    assert L6_WEIGHT > 0  # on by default for the L6, off for the others
    assert fo.problems.GraspSynthesis("realhand_l6", "box").centroid_weight == L6_WEIGHT
    for other in ("allegro", "leap", "shadow"):
        assert fo.problems.GraspSynthesis(other, "box").centroid_weight == 0.0
    prob, centred = _solve(L6_WEIGHT)
    _, plain = _solve(0.0)
    half = 0.5 * float(np.min(prob.obj.extents))
    assert _offset(centred.grasp) < 0.5 * _offset(plain.grasp) and _offset(centred.grasp) < half
    assert centred.certificate.eps_beta > centred.certificate.tol
    held = fv.hand_shake(centred.grasp, prob.obj, 0.6, hand=prob.hand)
    turned = fv.hand_shake(plain.grasp, prob.obj, 0.6, hand=prob.hand)
    assert held.success and held.directions_held == 6, held.summary()
    assert not turned.success, turned.summary()
    failed = [p for p in turned.phases if not p.held]
    assert all(p.rotation > 15.0 for p in failed)  # it turns past the tolerance, it does not slide out


def test_the_centring_cost_lowers_the_offset_on_other_seeds_and_hands():
    """Independent of the cost's formula: the contacts' centroid measured on the accepted records."""
    for hand, obj in (("realhand_l6", "cylinder"), ("allegro", "box")):
        offsets = {}
        for weight in (0.0, L6_WEIGHT):
            prob = fo.problems.GraspSynthesis(hand, obj, prior="adverse", beta=0.9, objective="risk_min_weight",
                                              centroid_weight=weight)
            runs = [prob.solve(seed=s) for s in range(3)]
            assert all(r.status == "converged" for r in runs)
            offsets[weight] = np.median([_offset(r.grasp) for r in runs])
        assert offsets[L6_WEIGHT] < offsets[0.0], (hand, obj, offsets)


def test_a_bad_synthesis_table_names_the_file_and_key(tmp_path):
    """``[synthesis]`` of a hand.toml: unknown keys list the allowed ones, a bad value names the key."""
    from firmopt.robots.description import load_description
    src = Path(fo.robots.__file__).parent / "realhand_l6"
    text = (src / "hand.toml").read_text()
    for table, match in (("centroid_weight = -1.0", "centroid_weight"), ("centroid_wieght = 1.0", "allowed")):
        for f in src.iterdir():
            if f.name != "hand.toml":
                (tmp_path / f.name).write_bytes(f.read_bytes())
        (tmp_path / "hand.toml").write_text(text.replace("centroid_weight = 1.0", table))
        with pytest.raises(ValueError, match=match):
            load_description(tmp_path / "hand.toml")


def test_a_bad_centroid_weight_is_refused():
    for bad in (-1.0, float("nan"), "heavy"):
        with pytest.raises(ValueError, match="centroid_weight"):
            fo.problems.GraspSynthesis("realhand_l6", "box", centroid_weight=bad)
