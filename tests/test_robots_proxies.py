"""Proxy spheres: inscribed in their shapes, honest coverage errors, CasADi centres and pair distances."""

import math

import numpy as np
import pytest

import firmopt.robots as robots
from firmopt.robots import SelfDistance, forward_kinematics, proxy_spheres
from firmopt.robots.proxies import primitive_proxies


def surface_points(kind, size, n, rng):
    """Points on a primitive's surface (its frame): uniform on each face/part plus the box corners
    and edge midpoints, the capsule's ends and the cylinder's rims, where errors peak."""
    if kind == "sphere":
        v = rng.standard_normal((n, 3))
        return size[0] * v / np.linalg.norm(v, axis=1, keepdims=True)
    if kind == "box":
        h = np.asarray(size) / 2
        p = rng.uniform(-h, h, (n, 3))
        axis = rng.integers(0, 3, n)
        p[np.arange(n), axis] = np.where(rng.random(n) < 0.5, -1.0, 1.0) * h[axis]
        signs = np.array(np.meshgrid([-1, 0, 1], [-1, 0, 1], [-1, 0, 1])).reshape(3, -1).T
        special = signs[np.abs(signs).sum(axis=1) >= 2] * h  # corners and edge midpoints
        return np.vstack([p, special])
    r, length = size
    phi = rng.uniform(0, 2 * np.pi, n)
    if kind == "capsule":
        z = rng.uniform(-length / 2, length / 2, n)
        side = np.column_stack([r * np.cos(phi), r * np.sin(phi), z])
        v = rng.standard_normal((n, 3))
        cap = r * v / np.linalg.norm(v, axis=1, keepdims=True)
        cap[:, 2] += np.sign(cap[:, 2]) * length / 2
        return np.vstack([side, cap])
    z = rng.uniform(-length / 2, length / 2, n)
    side = np.column_stack([r * np.cos(phi), r * np.sin(phi), z])
    u = r * np.sqrt(rng.random(n))
    caps = np.column_stack([u * np.cos(phi), u * np.sin(phi), np.where(rng.random(n) < 0.5, -1, 1) * length / 2])
    rims = np.column_stack([r * np.cos(phi), r * np.sin(phi), np.where(rng.random(n) < 0.5, -1, 1) * length / 2])
    return np.vstack([side, caps, rims])


def interior_points(kind, size, n, rng):
    """Uniform points inside a primitive (rejection from its bounding box)."""
    if kind == "box":
        h = np.asarray(size) / 2
        return rng.uniform(-h, h, (n, 3))
    r = size[0]
    half = np.array([r, r, r + (size[1] / 2 if kind == "capsule" else 0.0)]) if kind != "cylinder" else \
        np.array([r, r, size[1] / 2])
    p = rng.uniform(-half, half, (4 * n, 3))
    return p[inside(kind, size, p, np.zeros(len(p)))][:n]


def distance_to_union(points, centres, radii):
    """Distance of each point to the union of the balls (0 inside)."""
    gaps = np.linalg.norm(points[:, None, :] - centres[None], axis=2) - radii[None]
    return np.maximum(gaps.min(axis=1), 0.0)


def inside(kind, size, centres, radii, tol=1e-12):
    """Each ball lies in the primitive (closed-form containment of a ball in a convex primitive)."""
    if kind == "sphere":
        return np.linalg.norm(centres, axis=1) + radii <= size[0] + tol
    if kind == "box":
        return np.all(np.abs(centres) + radii[:, None] <= np.asarray(size) / 2 + tol, axis=1)
    r, length = size
    radial = np.linalg.norm(centres[:, :2], axis=1)
    if kind == "capsule":  # a ball in a capsule: its centre within r - rho of the axis segment
        along = np.maximum(np.abs(centres[:, 2]) - length / 2, 0.0)
        return np.hypot(radial, along) + radii <= r + tol
    return (radial + radii <= r + tol) & (np.abs(centres[:, 2]) + radii <= length / 2 + tol)


PRIMITIVES = [
    ("sphere", (0.012,)),
    ("box", (0.0196, 0.0275, 0.054)),  # an Allegro phalanx
    ("box", (0.0408, 0.113, 0.095)),  # the Allegro palm
    ("box", (0.03, 0.03, 0.03)),
    ("box", (0.05, 0.04, 0.004)),  # a thin plate
    ("capsule", (0.0095, 0.041)),
    ("capsule", (0.006, 0.002)),
    ("cylinder", (0.02, 0.06)),
    ("cylinder", (0.01, 0.1)),
    ("cylinder", (0.03, 0.01)),  # a disc
]


@pytest.mark.parametrize("kind,size", PRIMITIVES)
@pytest.mark.parametrize("tolerance", [None, 0.006, 0.003])
def test_primitive_proxies_inscribed_and_error_honest(kind, size, tolerance):
    centres, radii, error = primitive_proxies(kind, size, tolerance)
    assert inside(kind, size, centres, radii).all()
    if tolerance is not None:
        assert error <= tolerance + 1e-12
    rng = np.random.default_rng(0)
    measured = distance_to_union(surface_points(kind, size, 4000, rng), centres, radii)
    assert measured.max() <= error + 1e-9
    assert distance_to_union(interior_points(kind, size, 4000, rng), centres, radii).max() <= error + 1e-9
    if kind in ("sphere", "box", "capsule"):  # the reported error is exact (attained), not just a bound
        assert measured.max() >= error - 1e-4


def test_box_error_is_the_corner_formula():
    """One layer in a 19.6 x 27.5 mm phalanx: (sqrt 3 - 1) 9.8 mm = 7.17 mm at the corners; a 3.6 mm
    tolerance takes two layers of 4.9 mm spheres."""
    c, r, e = primitive_proxies("box", (0.0196, 0.0275, 0.054))
    assert e == pytest.approx((math.sqrt(3) - 1) * 0.0098) and np.allclose(r, 0.0098) and len(r) == 6
    c, r, e = primitive_proxies("box", (0.0196, 0.0275, 0.054), tolerance=0.0036)
    assert np.allclose(r, 0.0049) and e == pytest.approx((math.sqrt(3) - 1) * 0.0049)


@pytest.mark.parametrize("name", robots.available_hands())
def test_hand_proxies_cover_every_shape_in_the_world(name):
    """At a random configuration, surface points of every shape (mapped to the world by the numeric
    FK) lie within the shape's coverage error of the union of its spheres placed by the CasADi
    function; and the spheres lie inside the shape."""
    hand = robots.load(name)
    proxies = proxy_spheres(hand)
    rng = np.random.default_rng(7)
    P = forward_kinematics(hand, hand.data(), hand.random_q(rng))
    centres, radii = proxies.world_function()(P.shape_positions.T, P.shape_rotations.transpose(1, 0, 2).reshape(3, -1))
    centres, radii = np.array(centres).T, np.array(radii).ravel()
    np.testing.assert_array_equal(radii, proxies.radii)
    for k, shape in enumerate(hand.collision_shapes):
        mine = proxies.of_shape(k)
        assert mine.size >= 1
        local = surface_points(shape.kind, shape.size, 1500, rng)
        world = local @ P.shape_rotations[k].T + P.shape_positions[k]
        assert distance_to_union(world, centres[mine], radii[mine]).max() <= proxies.coverage_error[k] + 1e-9
        back = (centres[mine] - P.shape_positions[k]) @ P.shape_rotations[k]  # into the shape frame
        np.testing.assert_allclose(back, proxies.centres[mine], atol=1e-12)
        assert inside(shape.kind, shape.size, proxies.centres[mine], proxies.radii[mine]).all()


@pytest.mark.parametrize("name", robots.available_hands())
def test_proxy_distances_bracket_the_exact_ones(name):
    """exact <= proxy (inscribed spheres) and proxy - e_i - e_j <= max(exact, 0) (coverage), per
    shape pair, at random configurations (deep penetrations included)."""
    hand = robots.load(name)
    proxies = proxy_spheres(hand, tolerance=0.008)
    centres_of = proxies.world_function()
    a, b = proxies.pairs.T
    exact = SelfDistance(hand)
    rng = np.random.default_rng(11)
    samples = [forward_kinematics(hand, hand.data(), q) for q in hand.random_q(rng, 40)]
    order = np.argsort([exact(P).distance.min() for P in samples])
    penetrating = 0
    for P in [samples[k] for k in (*order[:3], *order[-3:])]:  # the most colliding ones and clear ones
        centres = np.array(centres_of(P.shape_positions.T, P.shape_rotations.transpose(1, 0, 2).reshape(3, -1))[0]).T
        d_spheres = np.linalg.norm(centres[a] - centres[b], axis=1) - proxies.radii[a] - proxies.radii[b]
        proxy = np.full(len(proxies.shape_pairs), np.inf)
        np.minimum.at(proxy, proxies.pair_owner, d_spheres)
        d = exact(P).distance
        assert np.all(d <= proxy + 1e-9)
        assert np.all(proxy - proxies.pair_errors <= np.maximum(d, 0.0) + 1e-9)
        penetrating += np.sum(d < -0.001)
    assert penetrating > 0  # the bound was exercised on overlapping shapes


def test_pair_lists_and_soft_minimum():
    hand = robots.load("allegro")
    proxies = proxy_spheres(hand)
    pairs, owner = proxies.pairs, proxies.pair_owner
    assert len(pairs) == len(owner) == sum(len(proxies.of_shape(i)) * len(proxies.of_shape(j))
                                           for i, j in hand.self_collision_pairs)
    np.testing.assert_array_equal(proxies.shape[pairs], np.asarray(hand.self_collision_pairs)[owner])
    rng = np.random.default_rng(3)
    P = forward_kinematics(hand, hand.data(), hand.random_q(rng))
    layout = (P.shape_positions.T, P.shape_rotations.transpose(1, 0, 2).reshape(3, -1))
    centres = np.array(proxies.world_function()(*layout)[0]).T
    d = np.array(proxies.pair_distance_function()(*layout)).ravel()
    expected = np.linalg.norm(centres[pairs[:, 0]] - centres[pairs[:, 1]], axis=1) - proxies.radii[pairs].sum(axis=1)
    np.testing.assert_allclose(d, expected, atol=1e-9)
    tau = 1e-3
    soft = np.array(proxies.pair_distance_function(smoothing=tau)(*layout)).ravel()
    low = np.full(len(proxies.shape_pairs), np.inf)
    np.minimum.at(low, owner, d)
    counts = np.bincount(owner)
    assert soft.shape == (len(hand.self_collision_pairs),)
    assert np.all(soft <= low + 1e-12) and np.all(soft >= low - tau * np.log(counts) - 1e-12)
    tips = hand.fingertip_shape_indices  # one sphere pair: the soft minimum is the distance itself
    k = hand.self_collision_pairs.index(tuple(sorted((tips[0], tips[1]))))
    assert soft[k] == pytest.approx(low[k], abs=1e-12)


def test_per_shape_tolerance_and_bad_input():
    hand = robots.load("allegro")
    tolerances = [None] + [0.004] * (len(hand.collision_shapes) - 1)  # coarse palm, fine fingers
    proxies = proxy_spheres(hand, tolerance=tolerances)
    assert proxies.coverage_error[0] == pytest.approx(proxy_spheres(hand).coverage_error[0])
    assert np.all(proxies.coverage_error[1:] <= 0.004 + 1e-12)
    with pytest.raises(ValueError, match="tolerance must be None, a distance or"):
        proxy_spheres(hand, tolerance=[0.004, 0.004])
    for bad in (0.0, -0.001, np.nan, np.inf):
        with pytest.raises(ValueError, match="tolerance must be None or a finite distance"):
            proxy_spheres(hand, tolerance=bad)
    with pytest.raises(ValueError, match="smoothing"):
        proxy_spheres(hand).pair_distance_function(smoothing=0.0)
    with pytest.raises(ValueError, match="pairs must be pairs"):
        proxy_spheres(hand, pairs=[(0, 0)])
    with pytest.raises(ValueError, match="kind"):
        primitive_proxies("cone", (0.01, 0.02))
    with pytest.raises(ValueError, match="size"):
        primitive_proxies("box", (0.01, 0.02))
