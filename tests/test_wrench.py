"""Contact sets, tangent frames and the affine wrench basis W(mu) = W_n + mu W_t, by hand."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from firmopt.wrench import (
    NORMALIZATIONS,
    WRENCH_SPACES,
    ContactSet,
    Convention,
    WrenchBasis,
    tangent_frames,
)


def random_contacts(rng: np.random.Generator, n: int, center=None) -> ContactSet:
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return ContactSet(0.04 * d + (0 if center is None else center), -d * rng.uniform(0.5, 2.0, (n, 1)), center=center)


def hand_wrench(p, n, tx, ty, o, mu, j, n_s, scale=1.0, unit_edge=False):
    """The primitive wrench w_ij = [f; s (p - o) x f] written out component by component."""
    ang = 2 * math.pi * j / n_s
    t = [math.cos(ang) * tx[k] + math.sin(ang) * ty[k] for k in range(3)]
    f = [n[k] + mu * t[k] for k in range(3)]
    if unit_edge:
        f = [fk / math.sqrt(1 + mu * mu) for fk in f]
    r = [p[k] - o[k] for k in range(3)]
    tau = [r[1] * f[2] - r[2] * f[1], r[2] * f[0] - r[0] * f[2], r[0] * f[1] - r[1] * f[0]]
    return np.array(f + [scale * x for x in tau])


# -- ContactSet --------------------------------------------------------------------------------

def test_normals_are_normalized_and_arrays_frozen():
    cs = ContactSet([[0.0, 0.0, 0.05], [0.0, 0.0, -0.05]], [[0.0, 0.0, -3.0], [0.0, 0.0, 0.5]])
    np.testing.assert_allclose(cs.normals, [[0, 0, -1], [0, 0, 1]])
    assert cs.n == len(cs) == 2
    np.testing.assert_array_equal(cs.center, np.zeros(3))
    for arr in (cs.points, cs.normals, cs.center, cs.tx, cs.ty):
        with pytest.raises(ValueError):
            arr[0] = 1.0  # read-only
    with pytest.raises(dataclasses.FrozenInstanceError):
        cs.points = np.zeros((2, 3))  # type: ignore[misc]


def test_single_contact_as_a_flat_vector():
    cs = ContactSet([0.0, 0.0, 0.05], [0.0, 0.0, -1.0])
    assert cs.points.shape == (1, 3)


@pytest.mark.parametrize("seed", range(5))
def test_tangent_frames_orthonormal_right_handed(seed):
    rng = np.random.default_rng(seed)
    n = rng.normal(size=(50, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    # include the axes and ties between axes, where the "least aligned axis" choice switches
    n = np.vstack([n, np.eye(3), -np.eye(3), np.ones((1, 3)) / math.sqrt(3), [[1, 1, 0]] / np.sqrt(2)])
    tx, ty = tangent_frames(n)
    for a, b in ((tx, tx), (ty, ty), (n, n)):
        np.testing.assert_allclose(np.sum(a * b, axis=1), 1.0, atol=1e-14)
    for a, b in ((tx, ty), (tx, n), (ty, n)):
        np.testing.assert_allclose(np.sum(a * b, axis=1), 0.0, atol=1e-14)
    np.testing.assert_allclose(np.cross(tx, ty), n, atol=1e-14)  # right-handed: t_x x t_y = n


def test_given_tangents_are_projected_and_right_handed():
    n = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    cs = ContactSet(np.zeros((2, 3)), n, tangents=[[1.0, 0.0, 0.7], [0.2, 0.0, 2.0]])
    np.testing.assert_allclose(cs.tx, [[1, 0, 0], [0, 0, 1]], atol=1e-15)
    np.testing.assert_allclose(cs.ty, np.cross(n, cs.tx), atol=1e-15)
    np.testing.assert_allclose(np.cross(cs.tx, cs.ty), n, atol=1e-15)


def test_equality_compares_geometry():
    a = ContactSet([[0, 0, 1.0]], [[0, 0, -1.0]])
    assert a == ContactSet([[0, 0, 1.0]], [[0, 0, -2.0]])
    assert a != ContactSet([[0, 0, 1.0]], [[0, 0, -1.0]], center=[0, 0, 0.1])
    np.testing.assert_allclose(a.tx, [[1.0, 0, 0]])  # least-aligned axis of (0, 0, -1) is x
    assert a != ContactSet([[0, 0, 1.0]], [[0, 0, -1.0]], tangents=[[0, 1.0, 0]])


@pytest.mark.parametrize("points, normals, kwargs, match", [
    ([[0, 0, float("nan")]], [[0, 0, 1.0]], {}, "points must be finite; row 0"),
    ([[0, 0, 0.0], [0, 0, float("inf")]], [[0, 0, 1.0]] * 2, {}, "points must be finite; row 1"),
    ([[0, 0, 0.0]], [[0, float("nan"), 1.0]], {}, "normals must be finite"),
    ([[0, 0, 0.0], [1, 0, 0]], [[0, 0, 1.0], [0, 0, 0]], {}, "normals must be non-zero; row 1"),
    ([[0, 0, 0.0]], [[0, 0, 1e-14]], {}, "normals must be non-zero"),
    ([[0, 0, 0.0]], [[0, 0, 1.0], [0, 0, 1.0]], {}, "normals must have the same shape"),
    (np.zeros((0, 3)), np.zeros((0, 3)), {}, "at least one contact"),
    ([[0, 0]], [[0, 1]], {}, r"points must have shape \(n, 3\)"),
    ([["a", 0, 0]], [[0, 0, 1.0]], {}, "points must be an array"),
    ([[0, 0, 0.0]], [[0, 0, 1.0]], {"center": [0, 0]}, "center"),
    ([[0, 0, 0.0]], [[0, 0, 1.0]], {"center": [0, 0, float("nan")]}, "center"),
    ([[0, 0, 0.0]], [[0, 0, 1.0]], {"tangents": [[0, 0, 2.0]]}, "tangents must not be parallel"),
    ([[0, 0, 0.0]], [[0, 0, 1.0]], {"tangents": [[1.0, 0, 0], [0, 1.0, 0]]}, "tangents must have shape"),
])
def test_contact_set_rejects(points, normals, kwargs, match):
    with pytest.raises(ValueError, match=match.replace("non-zero; row", "non-zero vectors; row")):
        ContactSet(points, normals, **kwargs)


# -- WrenchBasis -------------------------------------------------------------------------------

@pytest.mark.parametrize("n_edges", [3, 4, 8, 16])
@pytest.mark.parametrize("mu", [0.0, 0.3, 1.7])
def test_primitive_wrenches_by_hand(n_edges, mu):
    rng = np.random.default_rng(n_edges)
    center = np.array([0.01, -0.02, 0.005])
    cs = random_contacts(rng, 3, center=center)
    B = cs.basis(n_edges)
    W = B.W(mu)
    assert W.shape == (6, 3 * n_edges) and B.m == 3 * n_edges and B.n_contacts == 3
    for i in range(3):
        for j in range(n_edges):  # contact-major column order: i * n_s + j
            ref = hand_wrench(cs.points[i], cs.normals[i], cs.tx[i], cs.ty[i], center, mu, j, n_edges)
            np.testing.assert_allclose(W[:, i * n_edges + j], ref, atol=1e-15)


def test_affine_in_mu():
    cs = random_contacts(np.random.default_rng(1), 4)
    B = cs.basis()
    np.testing.assert_array_equal(B.W(0.0), B.W_n)
    for mu in (0.1, 0.7, 2.5):
        np.testing.assert_allclose(B.W(mu), B.W_n + mu * B.W_t, atol=1e-16)
    # W_n: every column of a contact is its normal wrench; W_t: the tangents' wrenches sum to zero
    for i in range(4):
        cols = slice(8 * i, 8 * i + 8)
        np.testing.assert_allclose(B.W_n[:3, cols], np.repeat(cs.normals[i][:, None], 8, axis=1), atol=1e-16)
        np.testing.assert_allclose(B.W_t[:, cols].sum(axis=1), 0.0, atol=1e-15)
        np.testing.assert_allclose(np.linalg.norm(B.W_t[:3, cols], axis=0), 1.0, atol=1e-15)
    assert not B.W_n.flags.writeable and not B.W_t.flags.writeable


def test_torque_rows_are_lever_arm_cross_force():
    # contact at (0, 0, 0.05) pushing -z, center at the origin: no torque from the normal force;
    # tangent t_x gives (p x t_x)
    cs = ContactSet([[0.0, 0.0, 0.05]], [[0.0, 0.0, -1.0]], tangents=[[1.0, 0.0, 0.0]])
    B = cs.basis(4)
    np.testing.assert_allclose(cs.ty, [[0.0, -1.0, 0.0]], atol=1e-16)  # n x t_x = -z x x = -y
    W = B.W(0.5)
    # edge 0: f = (0.5, 0, -1), torque = (0, 0, 0.05) x f = (0, 0.025, 0)
    np.testing.assert_allclose(W[:, 0], [0.5, 0.0, -1.0, 0.0, 0.025, 0.0], atol=1e-16)
    # edge 1 (90 deg): f = (0, -0.5, -1), torque = (0.025, 0, 0)
    np.testing.assert_allclose(W[:, 1], [0.0, -0.5, -1.0, 0.025, 0.0, 0.0], atol=1e-16)


def test_torques_about_the_center():
    a = ContactSet([[0.1, 0.0, 0.0]], [[-1.0, 0.0, 0.0]], center=[0.1, 0.0, 0.0])
    np.testing.assert_allclose(a.basis().W(0.8)[3:], 0.0, atol=1e-16)  # contact at the center
    b = ContactSet([[0.0, 0.1, 0.0]], [[-1.0, 0.0, 0.0]])
    np.testing.assert_allclose(b.basis().W_n[3:, 0], [0.0, 0.0, 0.1], atol=1e-16)  # (0, .1, 0) x (-1, 0, 0)


@pytest.mark.parametrize("mu", [0.0, 0.4, 3.0])
def test_unit_edge_scaling(mu):
    cs = random_contacts(np.random.default_rng(2), 3)
    un, ue = cs.basis(8, "unit_normal"), cs.basis(8, "unit_edge")
    np.testing.assert_allclose(ue.W(mu), un.W(mu) / math.sqrt(1 + mu * mu), atol=1e-16)
    np.testing.assert_allclose(np.linalg.norm(ue.W(mu)[:3], axis=0), 1.0, atol=1e-14)  # unit edge forces
    assert ue.scale(mu) == pytest.approx(1 / math.sqrt(1 + mu * mu), abs=1e-16) and un.scale(mu) == 1.0
    # the unit-normal convention: the normal component of every generator is 1
    n_rep = np.repeat(cs.normals, 8, axis=0)
    np.testing.assert_allclose(np.sum(un.W(mu)[:3].T * n_rep, axis=1), 1.0, atol=1e-14)


def test_torque_scale():
    cs = random_contacts(np.random.default_rng(3), 3)
    a, b = cs.basis(6), cs.basis(6, torque_scale=25.0)
    np.testing.assert_allclose(b.W(0.5)[:3], a.W(0.5)[:3], atol=0)
    np.testing.assert_allclose(b.W(0.5)[3:], 25.0 * a.W(0.5)[3:], rtol=1e-15)


def test_convention_recorded():
    cs = random_contacts(np.random.default_rng(4), 2)
    B = cs.basis(6, "unit_edge", 2.0)
    assert B.convention == Convention(6, "unit_edge", 2.0)
    assert B.convention.to_dict() == {"n_edges": 6, "normalization": "unit_edge", "torque_scale": 2.0,
                                      "wrench_space": "l1"}
    assert WrenchBasis.build(cs).convention.to_dict() == {"n_edges": 8, "normalization": "unit_normal",
                                                          "torque_scale": 1.0, "wrench_space": "l1"}
    assert NORMALIZATIONS == ("unit_normal", "unit_edge")
    linf = cs.basis(6, wrench_space="linf")
    assert linf.convention.wrench_space == "linf" and linf.blocks == 2 and B.blocks is None
    np.testing.assert_array_equal(linf.W(0.4), cs.basis(6).W(0.4))  # the same generators, another space
    # a record written before the wrench space was recorded reads as L1; the round trip is exact
    assert Convention.from_dict({"n_edges": 6, "normalization": "unit_edge", "torque_scale": 2.0}) == B.convention
    assert Convention.from_dict(linf.convention.to_dict()) == linf.convention


def test_unknown_wrench_space_lists_both():
    cs = random_contacts(np.random.default_rng(4), 2)
    for bad in ("l2", "L1", None, 1):
        with pytest.raises(ValueError, match=r"wrench_space must be one of 'l1', 'linf'"):
            cs.basis(6, wrench_space=bad)
    assert WRENCH_SPACES == ("l1", "linf")


def test_cone_generators_nest_in_mu():
    """Every generator at mu' <= mu is a convex combination of the opposed pair at mu (paper
    sec:bkgd), which is why the wrench spaces nest; needs an even number of edges."""
    cs = random_contacts(np.random.default_rng(5), 3)
    B = cs.basis(8)
    mu, mu2 = 0.9, 0.35
    W, W2 = B.W(mu), B.W(mu2)
    lam = 0.5 * (1 + mu2 / mu)
    for i in range(3):
        for j in range(8):
            k, k_opp = 8 * i + j, 8 * i + (j + 4) % 8
            np.testing.assert_allclose(W2[:, k], lam * W[:, k] + (1 - lam) * W[:, k_opp], atol=1e-15)


@pytest.mark.parametrize("kwargs, match", [
    ({"n_edges": 2}, "n_edges"),
    ({"n_edges": 4.5}, "n_edges"),
    ({"normalization": "unit"}, "normalization"),
    ({"torque_scale": 0.0}, "torque_scale"),
    ({"torque_scale": float("nan")}, "torque_scale"),
    ({"torque_scale": -1.0}, "torque_scale"),
])
def test_convention_rejects(kwargs, match):
    cs = random_contacts(np.random.default_rng(6), 2)
    with pytest.raises(ValueError, match=match):
        cs.basis(**kwargs)


@pytest.mark.parametrize("mu", [-0.1, float("nan"), float("inf"), "x"])
def test_W_rejects_bad_mu(mu):
    B = random_contacts(np.random.default_rng(7), 2).basis()
    with pytest.raises(ValueError, match="mu"):
        B.W(mu)
