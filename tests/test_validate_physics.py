"""The physics settings make Coulomb friction faithful: analytic cases flip where statics says.

Every case has a closed-form needed friction ``mu*`` (see ``_validate_cases``); a trial must hold
above it and drop below it. During the raise the hand accelerates by up to ``a_max``, so the lift
compares against ``mu*`` at ``g + a_max`` (and ``g - a_max`` where the pads push the object up).
"""

from __future__ import annotations

import pytest

import firmopt.validate as fv
from _validate_cases import BALL, BOX, pinch, pinch_mu, ring, ring_mu_worst

NO_PULL = dict(pull_multiples=())


# -- the two-pad pinch ---------------------------------------------------------------------
def test_box_pinch_needing_half_holds_at_07_and_drops_at_03():
    grip = 2.0  # F = W per pad: mu* = W / (2F) = 0.5
    assert pinch_mu(grip) == pytest.approx(0.5)
    protocol = fv.LiftProtocol(grip=grip, **NO_PULL)
    held = fv.lift(pinch(), BOX, 0.7, protocol=protocol)
    dropped = fv.lift(pinch(), BOX, 0.3, protocol=protocol)
    assert held.outcome == "held" and held.success and held.success_strict
    assert held.phases[0].slip < 1e-3 and held.phases[0].min_pads == 2
    assert dropped.outcome == "dropped" and not dropped.success
    assert dropped.phases[0].slip > 0.02  # it really fell, it did not just flicker


def test_pinch_strict_verdict_flips_at_the_dynamic_mu_star():
    protocol = fv.LiftProtocol(grip=2.0, **NO_PULL)
    mu_dyn = pinch_mu(2.0, 9.81 + protocol.a_max)
    below = fv.lift(pinch(), BOX, 0.95 * mu_dyn, protocol=protocol)
    above = fv.lift(pinch(), BOX, 1.03 * mu_dyn, protocol=protocol)
    assert not below.success_strict
    assert above.success_strict


# -- three pads around a sphere ---------------------------------------------------------------------
@pytest.mark.parametrize("latitude", [0.0, 25.0])
def test_three_pad_ring_flips_within_ten_percent_of_mu_star(latitude):
    protocol = fv.LiftProtocol(grip=3.0, **NO_PULL)
    mu_star = ring_mu_worst(latitude, 3.0, protocol.a_max)
    low = fv.lift(ring(latitude), BALL, 0.9 * mu_star, protocol=protocol)
    high = fv.lift(ring(latitude), BALL, 1.1 * mu_star, protocol=protocol)
    assert low.outcome == "dropped", low.summary()
    assert high.outcome == "held" and high.success_strict, high.summary()


def test_contacts_above_and_below_the_equator_need_very_different_friction():
    """Above the equator the pads push the ball down (mu* > 0.8); below they push it up (mu* < 0.2)."""
    protocol = fv.LiftProtocol(grip=3.0, **NO_PULL)
    above, below = ring_mu_worst(25.0, 3.0, protocol.a_max), ring_mu_worst(-25.0, 3.0, protocol.a_max)
    assert above > 0.8 and below < 0.2
    mu = 0.5  # between the two
    assert fv.lift(ring(25.0), BALL, mu, protocol=protocol).outcome == "dropped"
    assert fv.lift(ring(-25.0), BALL, mu, protocol=protocol).outcome == "held"
    assert fv.lift(ring(-25.0), BALL, 0.8 * below, protocol=protocol).outcome == "dropped"
    assert fv.lift(ring(25.0), BALL, 1.1 * above, protocol=protocol).outcome == "held"


# -- the graded lateral pull ------------------------------------------------------------------------
@pytest.mark.parametrize("stage", [0, 1, 2])
def test_each_pull_stage_holds_exactly_when_mu_exceeds_its_closed_form(stage):
    """Stage k of the pinch holds iff mu > W sqrt(1 + k^2) / (2F) (pull along the pinch's tangent)."""
    protocol = fv.LiftProtocol(grip=5.0)
    k = protocol.pull_multiples[stage]
    threshold = pinch_mu(5.0, pull=k)
    below = fv.lift(pinch(), BOX, 0.95 * threshold, protocol=protocol)
    above = fv.lift(pinch(), BOX, 1.05 * threshold, protocol=protocol)
    previous = protocol.pull_multiples[stage - 1] if stage else 0.0
    assert below.pull_held == previous, below.summary()
    assert above.pull_held == k, above.summary()
    assert above.pull_held_strict == k
    assert below.settings["pull_direction"] == pytest.approx([0.0, 1.0, 0.0])  # in the contact plane


# -- the shake ----------------------------------------------------------------------------------------
def test_shake_directions_in_the_contact_plane_are_retained_only_above_their_mu_star():
    """Pinch along x: a disturbance m g along y or z needs mu > m g / (2F) = 0.5 at grip 2; along x
    the pushed pad meets its stop, whatever the friction."""
    protocol = fv.ShakeProtocol(grip=2.0)
    low = fv.shake(pinch(), BOX, 0.45, protocol=protocol)
    high = fv.shake(pinch(), BOX, 0.55, protocol=protocol)
    held_low = {p.name for p in low.phases if p.held}
    assert held_low == {"+x", "-x"} and low.outcome == "partial" and low.directions_held == 2
    assert high.directions_held == 6 and high.outcome == "held" and high.success
    assert high.directions_held_strict == 6  # the normal push moves the object < 2 mm (pad stop)


# -- the settings matter ------------------------------------------------------------------------------
def test_mujoco_defaults_are_not_faithful():
    """Pyramidal cone, impratio 1, no noslip: the ring drops well above its mu* and the pinch creeps."""
    defaults = fv.DEFAULT_PHYSICS.replace(cone="pyramidal", impratio=1.0, noslip_iterations=0)
    protocol = fv.LiftProtocol(grip=3.0, **NO_PULL)
    mu = 1.25 * ring_mu_worst(0.0, 3.0, protocol.a_max)
    assert fv.lift(ring(0.0), BALL, mu, protocol=protocol).success_strict
    assert not fv.lift(ring(0.0), BALL, mu, protocol=protocol, physics=defaults).success_strict
    pinch_protocol = fv.LiftProtocol(grip=2.0, **NO_PULL)
    creep = fv.lift(pinch(), BOX, 0.7, protocol=pinch_protocol, physics=defaults)
    assert creep.phases[0].slip > 5e-3  # > 5 mm although mu is 1.25 x mu*
    faithful = fv.lift(pinch(), BOX, 0.7, protocol=pinch_protocol)
    assert faithful.phases[0].slip < 1e-3


# -- where exactly does each case flip? -----------------------------------------------------------------
def _critical_mu(holds, mu_star: float, steps: int = 7) -> float:
    """Bisect the friction at which ``holds(mu)`` turns true, in [0.7, 1.3] x mu_star."""
    lo, hi = 0.7 * mu_star, 1.3 * mu_star
    assert not holds(lo) and holds(hi)
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if holds(mid) else (mid, hi)
    return 0.5 * (lo + hi)


def _cases():
    lift2, lift3 = (fv.LiftProtocol(grip=g, pull_multiples=()) for g in (2.0, 3.0))
    a = lift2.a_max
    pulls = fv.LiftProtocol(grip=5.0)
    shake_y = fv.ShakeProtocol(grip=2.0, directions=("+y",))
    yield "pinch raise", pinch_mu(2.0, 9.81 + a), 0.03, lambda mu: fv.lift(pinch(), BOX, mu, protocol=lift2).success_strict
    for lat, tol in ((0.0, 0.03), (25.0, 0.03), (-25.0, 0.12)):
        # below the equator mu* = tan(25) - W'/(3F cos 25) is a small difference of large terms, and
        # the pads' own inertia while the hand decelerates adds to their push: a wider tolerance
        yield (f"ring {lat:+g} deg", ring_mu_worst(lat, 3.0, a), tol,
               lambda mu, lat=lat: fv.lift(ring(lat), BALL, mu, protocol=lift3).success_strict)
    for k in pulls.pull_multiples:
        yield (f"pull x{k:g}", pinch_mu(5.0, pull=k), 0.02,
               lambda mu, k=k: (fv.lift(pinch(), BOX, mu, protocol=pulls).pull_held or 0.0) >= k)
    yield "shake +y", 0.5, 0.04, lambda mu: fv.shake(pinch(), BOX, mu, protocol=shake_y).directions_held == 1


CASES = list(_cases())


@pytest.mark.parametrize("name, mu_star, tol, holds", CASES, ids=[c[0] for c in CASES])
def test_simulated_critical_friction_matches_the_closed_form(name, mu_star, tol, holds):
    """Strict verdict for the raises, standard for pulls and shake; the deviation is printed
    (``pytest -rP``) because :mod:`firmopt.validate.physics` points here for it."""
    simulated = _critical_mu(holds, mu_star)
    print(f"{name}: closed form {mu_star:.4f}, simulated {simulated:.4f} ({simulated / mu_star - 1:+.1%})")
    assert simulated == pytest.approx(mu_star, rel=tol)
