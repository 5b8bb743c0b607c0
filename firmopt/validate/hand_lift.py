"""Full-hand lift: the real hand model at the palm pose, servos closing on the synthesized q, raise and pull.

What users ask ("does this hand pick it up?"), but **not a friction-exact test** (firmopt/ARCHITECTURE.md, decisions): the
servos squeeze with whatever torque their gains and the closing margin give (often saturating),
links other than the fingertips may touch the object, and the grip is not the grasp's balanced
internal force. Use :func:`firmopt.validate.lift` (contact pads) to test a certificate's friction.

Timeline: the hand is mounted (``robots.to_mjspec(hand, base="fixed")`` attached under the vertical lift
mount at the grasp's palm pose) with its joints at the synthesized ``q``; the object is welded in
place while the servo targets move ``close_margin`` further toward the closed preshape over
``close_time`` and settle; then the weld is released and the same raise and graded pull as the pad
lift follow. Fingers are grouped for the contact count (each fingertip's chain of links, and the
palm); the record's ``contacts`` lists which groups touch and their normal forces.
"""

from __future__ import annotations

import time
from typing import Any

import mujoco
import numpy as np

from ..grasp import Grasp
from .monitor import Observer, contact_stats, fingers_in_contact
from .pads import check_trial_mu, lift_verdict, raise_and_pull
from .physics import DEFAULT_PHYSICS, Physics
from .protocol import GRAVITY, LiftProtocol, min_jerk
from .records import TrialRecord
from .scene import (Rig, SimObject, add_monitor_sensors, add_mount, add_object, finger_gaps, finger_map, monitor_addresses,
                    new_spec, set_contact_params, sim_object)

__all__ = ["hand_lift", "build_hand_rig", "HAND_PREFIX"]

HAND_PREFIX = "hand/"


def _finger_groups(model: mujoco.MjModel, hand_bodies: list[int], tip_bodies: list[int]) -> dict[int, int]:
    """Group index of every hand body: the fingertip whose chain it lies on, else the palm group."""
    parent = model.body_parentid
    chains = []
    for tip in tip_bodies:
        chain, b = [], tip
        while b in hand_bodies:
            chain.append(b)
            b = parent[b]
        chains.append(chain)
    shared = {b for i, c in enumerate(chains) for b in c if any(b in o for j, o in enumerate(chains) if j != i)}
    palm = len(tip_bodies)
    groups = {b: palm for b in hand_bodies}
    for k, chain in enumerate(chains):
        for b in chain:
            if b not in shared:
                groups[b] = k
    return groups


def build_hand_rig(hand, palm_pose: np.ndarray, obj: SimObject, mu: float, physics: Physics, *, kp=None, kv=None,
                   gravity: float = GRAVITY) -> tuple[Rig, Any]:
    """Compile object + lift mount + hand (joint servos), with the monitor sensors on every hand body.

    Returns the rig (fingers: one group per fingertip chain, plus the palm) and the hand's MuJoCo
    names (``firmopt.robots.mjcf.MjNames`` with the ``hand/`` prefix).
    """
    from ..robots.mjcf import mj_names, to_mjspec

    gains = {k: v for k, v in (("kp", kp), ("kv", kv)) if v is not None}
    hand_spec = to_mjspec(hand, base="fixed", **gains)
    for geom in hand_spec.geoms:
        set_contact_params(geom, physics, mu)
    names = mj_names(hand, HAND_PREFIX, "fixed")
    spec = new_spec(physics, gravity)
    add_object(spec, obj, physics, mu)
    hand_mass = float(sum(hand.model.inertias[j].mass for j in range(hand.model.njoints)))
    mount = add_mount(spec, np.asarray(palm_pose, dtype=float), physics, physics.mount_mass + hand_mass + obj.mass)
    mount.add_frame().attach_body(hand_spec.body(hand_spec.worldbody.first_body().name), HAND_PREFIX, "")
    body_names = [b.name for b in spec.bodies if b.name.startswith(HAND_PREFIX)]
    add_monitor_sensors(spec, body_names)
    model = spec.compile()
    hand_bodies = [model.body(n).id for n in body_names]
    groups = _finger_groups(model, hand_bodies, [model.body(n).id for n in names.fingertip_bodies])
    n_groups = hand.n_tips + 1
    geoms_of = [[g for g in range(model.ngeom) if groups.get(int(model.geom_bodyid[g])) == k] for k in range(n_groups)]
    pose_adr, touch_adr = monitor_addresses(model, len(body_names))
    rig = Rig(
        model=model,
        object_body=model.body("object").id,
        hand_body=model.body("mount").id,
        object_geoms=np.array([g for g in range(model.ngeom) if model.geom_bodyid[g] == model.body("object").id]),
        finger_of_geom=finger_map(model, geoms_of),
        n_fingers=n_groups,
        lift_actuator=model.actuator("lift").id,
        finger_actuators=np.array([model.actuator(n).id for n in names.actuators]),
        weld=model.equality("hold").id,
        mount_pose=np.asarray(palm_pose, dtype=float),
        touch_margin=physics.touch_margin,
        pose_adr=pose_adr,
        touch_adr=touch_adr,
        touch_finger=np.array([groups[b] for b in hand_bodies]),
        finger_names=(*hand.fingertip_names, "palm"),
    )
    return rig, names


def hand_lift(grasp: Grasp, obj: Any, mu: float, *, hand=None, protocol: LiftProtocol | None = None,
              physics: Physics | None = None, close_margin: float = 0.1, close_time: float = 0.3,
              kp=None, kv=None, observer: Observer | None = None) -> TrialRecord:
    """Lift with the real hand: joint servos close on ``grasp.q``, then the lift's raise and graded pull.

    Parameters
    ----------
    grasp : Grasp
        Needs ``q`` (actuated joint angles), ``palm_pose`` and a hand (``grasp.hand`` or ``hand=``).
    obj : firmopt.objects.Object or SimObject
    mu : float
        Coulomb friction of every hand geom and the object, > 0.
    hand : firmopt.robots.Hand or str, optional
        Default: ``firmopt.robots.load(grasp.hand)``.
    protocol : LiftProtocol, optional
        Raise, pull stages and tolerances (``grip`` is not used: the servos set the squeeze).
    close_margin : float
        How far (rad) past ``q`` the servo targets move, toward the closed preshape, joint by joint.
    close_time : float
        Duration (s) of the closing ramp (the object welded in place), followed by ``protocol.grip_hold``.
    kp, kv : float or array, optional
        Servo gains (default: the hand export's).

    Returns
    -------
    TrialRecord
        As :func:`firmopt.validate.lift`, ``protocol="hand_lift"``. ``contacts["start"]`` holds the
        signed distances (m, < 0: penetration) at the synthesized ``q`` before closing: ``gap`` of
        each finger group (fingertip chains, then the palm) and ``tip_gap`` of each fingertip
        sphere (does the fingertip reach the object?); ``contacts["grip"]`` / ``["final"]`` name
        the groups touching the object after closing and at the end, with their normal forces.
    """
    t0 = time.perf_counter()
    protocol = LiftProtocol() if protocol is None else protocol
    if not isinstance(protocol, LiftProtocol):
        raise ValueError(f"protocol must be a LiftProtocol, got {type(protocol).__name__}")
    physics = DEFAULT_PHYSICS if physics is None else physics
    mu = check_trial_mu(mu)
    if not isinstance(grasp, Grasp):
        raise ValueError(f"grasp must be a firmopt.Grasp with q and palm_pose, got {type(grasp).__name__}")
    margin = float(close_margin)
    if not np.isfinite(margin) or margin < 0 or not np.isfinite(close_time) or close_time <= 0:
        raise ValueError(f"close_margin must be >= 0 rad and close_time > 0 s, got {close_margin!r}, {close_time!r}")
    sim = sim_object(obj)
    settings = {"physics": physics.to_dict(), "protocol": protocol.to_dict(), "close_margin": margin,
                "close_time": float(close_time)}
    base = dict(protocol="hand_lift", grasp_id=grasp.id, object_id=sim.id, mu=mu, settings=settings)

    def invalid(reason: str) -> TrialRecord:
        return TrialRecord(outcome="invalid", reason=reason, wall_time=time.perf_counter() - t0, **base)

    if hand is None and not grasp.hand:
        return invalid("the grasp names no hand; pass hand=")
    if grasp.q is None or grasp.palm_pose is None:
        return invalid("a full-hand lift needs the grasp's joint angles q and palm_pose")
    if isinstance(hand, str) or hand is None:
        from .. import robots

        hand = robots.load(hand or grasp.hand)
    if grasp.q.shape != (hand.n_act,):
        return invalid(f"q has {grasp.q.size} values; {hand.name} has {hand.n_act} actuated joints")
    q = hand.clip(grasp.q)
    direction = np.sign(hand.q_closed - hand.q_open)
    target = hand.clip(q + margin * direction)
    settings["hand"], settings["q_target"] = hand.name, target.tolist()
    pull = protocol.resolve_pull_direction(grasp.contacts.normals)
    settings["pull_direction"], settings["a_max"] = pull.tolist(), protocol.a_max

    rig, names = build_hand_rig(hand, grasp.palm_pose, sim, mu, physics, kp=kp, kv=kv)
    model, data = rig.model, mujoco.MjData(rig.model)
    for joint, value in zip(names.joints, hand.q_full(q)):
        data.qpos[model.jnt_qposadr[model.joint(joint).id]] = value
    data.ctrl[rig.finger_actuators] = q
    mujoco.mj_forward(model, data)
    tips = [model.geom(n).id for n in names.fingertip_geoms]
    start = {"gap": finger_gaps(rig, data).tolist(), "tip_gap": finger_gaps(rig, data, tips)[:hand.n_tips].tolist()}
    n_close = max(1, int(round(close_time / model.opt.timestep)))
    for k in range(n_close):
        data.ctrl[rig.finger_actuators] = q + (target - q) * min_jerk((k + 1) / n_close)
        mujoco.mj_step(model, data)
    mujoco.mj_step(model, data, nstep=max(1, int(round(protocol.grip_hold / model.opt.timestep))))
    closed = contact_stats(rig, data, mu)
    data.eq_active[rig.weld] = 0

    def finish(**fields) -> TrialRecord:
        return TrialRecord(sim_time=float(data.time), wall_time=time.perf_counter() - t0, **base, **fields)

    if fingers_in_contact(rig, data) < protocol.min_pads:
        return finish(outcome="no_grip", contacts={"start": start, "grip": closed},
                      reason=f"fewer than {protocol.min_pads} finger groups touch the object after closing")
    phases = raise_and_pull(rig, data, protocol, sim.weight, pull, observer)
    return finish(phases=tuple(phases), contacts={"start": start, "grip": closed, "final": contact_stats(rig, data, mu)},
                  **lift_verdict(phases, protocol))
