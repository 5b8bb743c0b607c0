"""Analytic validation cases with closed-form needed friction (shared by the tests/test_validate_*.py files).

Each case is a contact set on a primitive whose pad forces are known (the grip QP gives equal
shares by symmetry), so Coulomb statics gives the friction it needs in closed form.
"""

from __future__ import annotations

import math

import numpy as np

from firmopt.objects import Box, Sphere
from firmopt.validate.protocol import GRAVITY
from firmopt.wrench import ContactSet

HALF = 0.03  # box half side / sphere radius, m
MASS = 0.1  # kg

BOX = Box((2 * HALF, 2 * HALF, 2 * HALF), mass=MASS)
BALL = Sphere(HALF, mass=MASS)


def pinch() -> ContactSet:
    """Two pads squeezing the box's +-x faces through the centre of mass."""
    return ContactSet([[HALF, 0, 0], [-HALF, 0, 0]], [[-1, 0, 0], [1, 0, 0]])


def ring(latitude_deg: float = 0.0, k: int = 3) -> ContactSet:
    """``k`` pads evenly around the sphere on a circle of latitude (inward radial normals)."""
    th = math.radians(latitude_deg)
    a = 2 * np.pi * np.arange(k) / k
    p = HALF * np.stack([math.cos(th) * np.cos(a), math.cos(th) * np.sin(a), np.full(k, math.sin(th))], axis=1)
    return ContactSet(p, -p / HALF)


def pinch_mu(grip: float, g_eff: float = GRAVITY, pull: float = 0.0) -> float:
    """Needed friction of the pinch: ``W' sqrt(1 + k^2) / (2 F)`` with ``F = grip W / 2`` per pad and
    weight ``W' = m g_eff`` (``g_eff = g + a`` while the hand accelerates upward)."""
    weight = MASS * g_eff
    force = grip * MASS * GRAVITY / 2
    return math.hypot(weight, pull * MASS * GRAVITY) / (2 * force)


def ring_mu(latitude_deg: float, grip: float, g_eff: float, k: int = 3) -> float:
    """Needed friction of the ring: each pad presses ``F = grip W / k`` along its inward normal; the
    friction along the meridians must balance the weight plus the pads' vertical push.

    Vertical balance per pad: ``T cos(th) = F sin(th) + W'/k`` (``th`` > 0 above the equator, where
    the pads push the ball down), so ``mu* = |tan(th) + W' / (k F cos(th))|``.
    """
    th = math.radians(latitude_deg)
    force = grip * MASS * GRAVITY / k
    return abs(math.tan(th) + MASS * g_eff / (k * force * math.cos(th)))


def ring_mu_worst(latitude_deg: float, grip: float, a_max: float, k: int = 3) -> float:
    """The ring's needed friction over the raise: the worst of ``g + a_max`` and ``g - a_max``."""
    return max(ring_mu(latitude_deg, grip, GRAVITY + a_max, k), ring_mu(latitude_deg, grip, GRAVITY - a_max, k))


# -- a full-hand grasp: Allegro index, middle and thumb fingertips on a 3 cm sphere -------------------
# Found once by least squares on the fingertip-sphere distances (Pinocchio FK); the test re-checks
# that every used fingertip sphere touches the ball (within 0.1 mm) before trusting it.
ALLEGRO_Q = [-0.0295, 0.655, 0.6152, 0.4761, 0.085, 0.6954, 0.6382, 0.4845,
             0.0, 0.55, 0.55, 0.45, 1.1805, 0.4198, 0.5836, 0.4684]
ALLEGRO_BALL_CENTRE = [0.07324, -0.03081, 0.09011]  # in the canonical palm frame, m
ALLEGRO_FINGERS = (0, 1, 3)  # index, middle, thumb


def allegro_pinch():
    """(hand, grasp, fingertip gaps) of the Allegro three-finger pinch on ``BALL``."""
    import firmopt.robots as robots
    from firmopt.grasp import Grasp

    hand = robots.load("allegro")
    q = np.array(ALLEGRO_Q)
    c = np.array(ALLEGRO_BALL_CENTRE)
    tips = robots.forward_kinematics(hand, hand.data(), q).tips
    radii = np.array([t.radius for t in hand.fingertips])
    gaps = np.linalg.norm(tips - c, axis=1) - HALF - radii
    points = np.array([HALF * (tips[k] - c) / np.linalg.norm(tips[k] - c) for k in ALLEGRO_FINGERS])
    palm_pose = np.eye(4)
    palm_pose[:3, 3] = -c  # palm frame in the object (ball) frame
    grasp = Grasp(ContactSet(points, -points / HALF), hand="allegro", q=q, palm_pose=palm_pose,
                  object=BALL.id, contact_names=tuple(hand.fingertip_names[k] for k in ALLEGRO_FINGERS),
                  id="allegro-three-finger-pinch")
    return hand, grasp, gaps
