"""Six-direction test with the real hand, the protocol MuJoCo grasp benchmarks use (BODex, DexGraspBench).

Gravity off, the hand's root held fixed at the grasp's palm pose; the object welded while the
servos close on the grasp (:func:`firmopt.validate.hand_lift.close_hand`: pregrasp -> grasp ->
squeeze by default); then, from that gripped state and one direction at a time, a force of
``accel`` times the object's mass (10 m N by default, about its weight) pushes the object along
+-x, +-y, +-z (object axes) for ``ramp + hold`` seconds. A direction holds when the object moves
less than 5 cm and turns less than 15 degrees (:data:`HAND_SHAKE`'s standard tolerance) with at
least ``min_pads`` finger groups touching it; the grasp succeeds when every direction holds.

>>> trial = fo.validate.hand_shake(grasp, obj, mu=0.6)   # directions_held out of 6
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Any


from ..grasp import Grasp
from .hand_lift import check_closing, close_hand
from .monitor import Observer, fingers_in_contact
from .pads import check_hand_trial, push_each_direction
from .physics import Physics
from .protocol import ShakeProtocol, Tolerance
from .records import TrialRecord
from .scene import sim_object

__all__ = ["hand_shake", "HAND_SHAKE"]

#: The benchmark protocol: 10 m N for 2 s per direction, success under 5 cm and 15 degrees.
HAND_SHAKE = ShakeProtocol(accel=10.0, ramp=0.05, hold=1.95, standard=Tolerance(0.05, 15.0))


def hand_shake(grasp: Grasp, obj: Any, mu: float, *, hand=None, protocol: ShakeProtocol | None = None,
               physics: Physics | None = None, closing: str = "targets", close_margin: float = 0.1,
               close_time: float = 0.3, approach_time: float = 0.3, kp=None, kv=None,
               observer: Observer | None = None) -> TrialRecord:
    """Six-direction disturbance test with the real hand (module docstring).

    Parameters
    ----------
    grasp, obj, mu, hand, physics, closing, close_margin, close_time, approach_time, kp, kv, observer
        As :func:`firmopt.validate.hand_lift`.
    protocol : ShakeProtocol, optional
        Disturbance (``accel``: force per unit mass, m/s^2), its ramp and hold, directions and
        tolerances (default :data:`HAND_SHAKE`); ``grip`` is not used (the servos set the squeeze).

    Returns
    -------
    TrialRecord
        ``protocol="hand_shake"``, ``directions_held`` (standard verdict) and
        ``directions_held_strict``; ``outcome`` ``"held"`` (all), ``"partial"``, ``"dropped"``,
        ``"no_grip"`` or ``"invalid"`` (the reason names what the record lacks).
    """
    t0 = time.perf_counter()
    protocol, physics, mu = check_hand_trial(grasp, mu, protocol, HAND_SHAKE, physics)
    margin = check_closing(closing, close_margin, close_time, approach_time)
    sim = sim_object(obj)
    settings = {"physics": physics.to_dict(), "protocol": protocol.to_dict()}
    base = TrialRecord("hand_shake", grasp.id, sim.id, mu, "invalid", settings=settings)
    closed = close_hand(grasp, sim, mu, hand, physics, closing=closing, hold=protocol.grip_hold, close_margin=margin,
                        close_time=close_time, approach_time=approach_time, gravity=0.0, kp=kp, kv=kv)
    settings.update(closed.settings)
    if closed.invalid:
        return replace(base, reason=closed.invalid, wall_time=time.perf_counter() - t0)
    rig, gripped = closed.rig, closed.data
    gripped.eq_active[rig.weld] = 0
    if fingers_in_contact(rig, gripped) < protocol.min_pads:
        return replace(base, outcome="no_grip", contacts=closed.contacts, sim_time=float(gripped.time),
                       wall_time=time.perf_counter() - t0,
                       reason=f"fewer than {protocol.min_pads} finger groups touch the object after closing")
    body, magnitude = rig.object_body, sim.mass * protocol.accel
    phases, sim_time = push_each_direction(rig, gripped, protocol, body, magnitude, observer)
    held = sum(p.held for p in phases)
    held_strict = sum(p.held_strict for p in phases)
    return replace(base, outcome="held" if held == len(phases) else ("partial" if held else "dropped"),
                   success=held == len(phases), success_strict=held_strict == len(phases), directions_held=held,
                   directions_held_strict=held_strict, phases=tuple(phases), contacts=closed.contacts,
                   sim_time=sim_time, wall_time=time.perf_counter() - t0)
