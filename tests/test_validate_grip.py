"""Balanced internal grip forces: closed forms and an independent zero-net-wrench check."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from _validate_cases import pinch, ring
from firmopt.grip import internal_grip
from firmopt.wrench import ContactSet


def net_wrench(contacts: ContactSet, grip) -> np.ndarray:
    """Independent check: sum of the contact forces c_i n_i + u_i and their moments about the centre."""
    f = grip.shares[:, None] * contacts.normals + grip.tangential[:, :1] * contacts.tx + grip.tangential[:, 1:] * contacts.ty
    r = contacts.points - contacts.center
    return np.r_[f.sum(axis=0), np.cross(r, f).sum(axis=0)]


def test_pinch_and_equatorial_ring_balance_with_equal_normal_forces():
    for contacts in (pinch(), ring(0.0), ring(0.0, k=5)):
        g = internal_grip(contacts)
        assert g.status == "balanced" and g.mu_grip == 0.0
        np.testing.assert_allclose(g.shares, 1.0, atol=1e-7)


def test_thumb_against_two_fingers_presses_twice_as_hard():
    c = ContactSet([[0.03, 0.01, 0], [0.03, -0.01, 0], [-0.03, 0, 0]], [[-1, 0, 0], [-1, 0, 0], [1, 0, 0]])
    g = internal_grip(c)
    assert g.status == "balanced"
    np.testing.assert_allclose(g.shares, [0.75, 0.75, 1.5], atol=1e-6)
    assert g.forces(3.0).sum() == pytest.approx(3.0)


@pytest.mark.parametrize("latitude", [20.0, -35.0])
def test_ring_off_the_equator_needs_friction_tan_latitude(latitude):
    """The internal force squeezes horizontally toward the axis: it needs mu = |tan(latitude)|."""
    c = ring(latitude)
    g = internal_grip(c)
    assert g.status == "friction"
    assert g.mu_grip == pytest.approx(abs(math.tan(math.radians(latitude))), rel=1e-5)
    np.testing.assert_allclose(net_wrench(c, g), 0.0, atol=1e-7)


def test_contacts_on_one_side_have_no_internal_force():
    c = ContactSet([[0.03, 0, 0], [0.03, 0.01, 0], [0.03, 0, 0.01]], [[-1, 0, 0]] * 3)
    g = internal_grip(c)
    assert g.status == "unbalanced" and math.isinf(g.mu_grip)
    np.testing.assert_allclose(g.shares, 1.0)


def test_bad_arguments():
    with pytest.raises(ValueError, match="floor"):
        internal_grip(pinch(), floor=1.0)
    with pytest.raises(ValueError, match="ContactSet"):
        internal_grip([[0, 0, 0]])


unit = st.floats(-1.0, 1.0, allow_nan=False)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(unit, unit, unit), min_size=3, max_size=6), st.integers(0, 2**31 - 1))
def test_internal_forces_have_zero_net_wrench_and_respect_the_floor(directions, seed):
    """Random contacts on a sphere (radial normals, jittered): a balanced or friction solution is a
    true internal force (zero net wrench) with every share >= the floor and shares summing to n."""
    d = np.array(directions)
    if np.any(np.linalg.norm(d, axis=1) < 1e-3):
        return
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    rng = np.random.default_rng(seed)
    normals = -d + 0.2 * rng.normal(size=d.shape)  # not exactly radial: moments do not vanish
    c = ContactSet(0.04 * d, normals)
    g = internal_grip(c, floor=0.2)
    if g.status == "unbalanced":
        return
    assert g.shares.sum() == pytest.approx(c.n, abs=1e-6)
    assert g.shares.min() >= 0.2 - 1e-8
    np.testing.assert_allclose(net_wrench(c, g), 0.0, atol=1e-6)
    tangential = np.linalg.norm(g.tangential, axis=1)
    assert g.mu_grip == pytest.approx(float(np.max(tangential / g.shares)), abs=1e-9)
