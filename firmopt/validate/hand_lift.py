"""Full-hand lift: the real hand model at the palm pose, its servos executing the grasp, raise and pull.

What users ask ("does this hand pick it up?"), but **not a friction-exact test** (firmopt/ARCHITECTURE.md,
decisions): the servos saturate at the hand's effort limits, links other than the fingertips may
touch the object, and the hand's compliance moves the contacts. Use :func:`firmopt.validate.lift`
(contact pads) to test a certificate's friction.

Timeline: the hand is mounted (``robots.to_mjspec(hand, base="fixed")`` attached under the vertical
lift mount at the grasp's palm pose); the object is welded in place while the hand closes, then the
weld is released and the same raise and graded pull as the pad lift follow. How it closes
(``closing``):

``"targets"`` (default)
    the grasp's execution targets (:class:`firmopt.targets.ExecutionTargets`, computed by
    :func:`firmopt.robots.execution_targets` when the record has none): joints start at the
    pregrasp, the servo targets move pregrasp -> grasp over ``approach_time`` and grasp -> squeeze
    over ``close_time``, so the servos press the contacts with the grasp's balanced internal forces.
``"preshape"``
    the earlier rule, kept for comparison: joints start at ``q`` and the targets move
    ``close_margin`` further toward the closed preshape over ``close_time``.

Fingers are grouped for the contact count (each fingertip's chain of links, and the palm); the
record's ``contacts`` lists which groups touch and their normal forces, and ``contacts["commanded"]``
the normal force the targets command at each fingertip (N, the palm 0).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from ..grasp import Grasp
from ..robots.execution import contact_fingertips, require_pose
from ..validation import check_choice, check_positive
from .monitor import Observer, contact_stats, fingers_in_contact
from .pads import check_hand_trial, lift_verdict, raise_and_pull
from .physics import Physics
from .protocol import GRAVITY, LiftProtocol, min_jerk
from .records import TrialRecord
from .scene import (Rig, SimObject, add_monitor_sensors, add_mount, add_object, finger_gaps, finger_map, monitor_addresses,
                    new_spec, set_contact_params, sim_object)

__all__ = ["hand_lift", "build_hand_rig", "close_hand", "closing_plan", "finger_groups", "ramp", "Closed", "ClosingPlan",
           "HAND_PREFIX", "CLOSINGS"]

HAND_PREFIX = "hand/"
#: How :func:`hand_lift` and :func:`firmopt.validate.hand_shake` close the hand (module docstring).
CLOSINGS = ("targets", "preshape")


def finger_groups(model: mujoco.MjModel, hand_bodies: list[int], tip_bodies: list[int]) -> dict[int, int]:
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
    groups = finger_groups(model, hand_bodies, [model.body(n).id for n in names.fingertip_bodies])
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


@dataclass
class Closed:
    """A hand closed on the welded object (:func:`close_hand`), or why it could not be (``invalid``)."""

    invalid: str = ""
    rig: Rig | None = None
    data: Any = None
    settings: dict = field(default_factory=dict)
    contacts: dict = field(default_factory=dict)


def ramp(model, data, actuators, start: np.ndarray, end: np.ndarray, duration: float) -> None:
    """Step while the servo targets of ``actuators`` move ``start`` -> ``end`` (minimum jerk) over ``duration`` s."""
    n = max(1, int(round(duration / model.opt.timestep)))
    for k in range(n):
        data.ctrl[actuators] = start + (end - start) * min_jerk((k + 1) / n)
        mujoco.mj_step(model, data)


@dataclass
class ClosingPlan:
    """How a hand closes on a grasp (:func:`closing_plan`): the servo targets' start and
    ``(target, duration)`` waypoints, the normal force commanded per finger group (N; the palm 0)
    and the settings to record; ``invalid`` says why there is none."""

    invalid: str = ""
    q: np.ndarray | None = None
    start: np.ndarray | None = None
    waypoints: list = field(default_factory=list)
    commanded: np.ndarray | None = None
    settings: dict = field(default_factory=dict)


def closing_plan(grasp: Grasp, hand, weight: float, *, closing: str, close_margin: float, close_time: float,
                 approach_time: float) -> ClosingPlan:
    """The servo plan of ``closing`` (module docstring) for the Hand ``hand`` on ``grasp``; the
    execution targets are computed for ``weight`` (N) when the record has none."""
    try:
        require_pose(grasp, "a full-hand trial")
    except ValueError as exc:
        return ClosingPlan(str(exc))
    if grasp.q.shape != (hand.n_act,):
        return ClosingPlan(f"q has {grasp.q.size} values; {hand.name} has {hand.n_act} actuated joints")
    q = hand.clip(grasp.q)
    settings: dict = {"hand": hand.name, "closing": closing}
    commanded = np.zeros(hand.n_tips + 1)
    if closing == "targets":
        targets = grasp.targets
        if targets is None or targets.grasp_qpos.shape != q.shape:
            from ..robots import execution_targets

            try:
                targets = execution_targets(hand, grasp, weight)
            except ValueError as exc:
                return ClosingPlan(f"no execution targets: {exc}")
        start, waypoints = targets.pregrasp_qpos, [(q, approach_time), (targets.squeeze_qpos, close_time)]
        tips = contact_fingertips(hand, grasp)
        np.add.at(commanded, tips, np.einsum("ni,ni->n", targets.forces, grasp.contacts.normals))
        settings.update(q_pre=start.tolist(), q_squeeze=targets.squeeze_qpos.tolist(), tau=targets.tau.tolist(),
                        clipped=list(targets.clipped), approach_time=float(approach_time))
        target = targets.squeeze_qpos
    else:
        target = hand.clip(q + close_margin * np.sign(hand.q_closed - hand.q_open))
        start, waypoints = q, [(target, close_time)]
        settings["close_margin"] = float(close_margin)
    settings.update(q_target=target.tolist(), close_time=float(close_time))
    return ClosingPlan("", q, start, waypoints, commanded, settings)


def close_hand(grasp: Grasp, sim: SimObject, mu: float, hand, physics: Physics, *, closing: str, hold: float,
               close_margin: float, close_time: float, approach_time: float, gravity: float,
               kp=None, kv=None) -> Closed:
    """Mount the hand at the grasp's palm pose and close it on the welded object (``closing`` as in
    the module docstring); the weld is still active on return."""
    if isinstance(hand, str) or hand is None:
        if hand is None and not grasp.hand:
            return Closed("the grasp names no hand; pass hand=")
        from .. import robots

        hand = robots.load(hand or grasp.hand)
    plan = closing_plan(grasp, hand, sim.weight, closing=closing, close_margin=close_margin, close_time=close_time,
                        approach_time=approach_time)
    if plan.invalid:
        return Closed(plan.invalid)
    q, start = plan.q, plan.start
    rig, names = build_hand_rig(hand, grasp.palm_pose, sim, mu, physics, kp=kp, kv=kv, gravity=gravity)
    model, data = rig.model, mujoco.MjData(rig.model)
    joint_adr = [model.jnt_qposadr[model.joint(j).id] for j in names.joints]
    data.qpos[joint_adr] = hand.q_full(q)
    mujoco.mj_forward(model, data)
    tip_geoms = [model.geom(n).id for n in names.fingertip_geoms]
    contacts = {"start": {"gap": finger_gaps(rig, data).tolist(),
                          "tip_gap": finger_gaps(rig, data, tip_geoms)[:hand.n_tips].tolist()}}
    data.qpos[joint_adr] = hand.q_full(start)
    data.ctrl[rig.finger_actuators] = start
    mujoco.mj_forward(model, data)
    for end, duration in plan.waypoints:
        ramp(model, data, rig.finger_actuators, data.ctrl[rig.finger_actuators].copy(), end, duration)
    mujoco.mj_step(model, data, nstep=max(1, int(round(hold / model.opt.timestep))))
    contacts["grip"] = contact_stats(rig, data, mu)
    contacts["commanded"] = plan.commanded.tolist()
    return Closed("", rig, data, plan.settings, contacts)


def check_closing(closing: str, close_margin: float, close_time: float, approach_time: float) -> float:
    """Validate the closing options (ValueError naming the bad one); returns ``close_margin``."""
    check_choice(closing, "closing", CLOSINGS)
    margin = float(close_margin)
    if not np.isfinite(margin) or margin < 0 or not np.isfinite(close_time) or close_time <= 0:
        raise ValueError(f"close_margin must be >= 0 rad and close_time > 0 s, got {close_margin!r}, {close_time!r}")
    check_positive(approach_time, "approach_time", "s")
    return margin


def hand_lift(grasp: Grasp, obj: Any, mu: float, *, hand=None, protocol: LiftProtocol | None = None,
              physics: Physics | None = None, closing: str = "targets", close_margin: float = 0.1,
              close_time: float = 0.3, approach_time: float = 0.3, kp=None, kv=None,
              observer: Observer | None = None) -> TrialRecord:
    """Lift with the real hand: its servos close on the grasp, then the lift's raise and graded pull.

    Parameters
    ----------
    grasp : Grasp
        Needs ``q`` (actuated joint angles), ``palm_pose`` and a hand (``grasp.hand`` or ``hand=``);
        its ``targets`` when ``closing="targets"`` (computed from the object's weight when missing).
    obj : firmopt.objects.Object or SimObject
    mu : float
        Coulomb friction of every hand geom and the object, > 0.
    hand : firmopt.robots.Hand or str, optional
        Default: ``firmopt.robots.load(grasp.hand)``.
    protocol : LiftProtocol, optional
        Raise, pull stages and tolerances (``grip`` is not used: the servos set the squeeze).
    closing : {"targets", "preshape"}
        How the hand closes (module docstring).
    close_margin : float
        ``closing="preshape"``: how far (rad) past ``q`` the servo targets move, toward the closed preshape.
    close_time, approach_time : float
        Durations (s) of the squeeze (or preshape) ramp and of the pregrasp -> grasp ramp, followed
        by ``protocol.grip_hold``.
    kp, kv : float or array, optional
        Servo gains (default: the hand's, :func:`firmopt.robots.actuation_of`).

    Returns
    -------
    TrialRecord
        As :func:`firmopt.validate.lift`, ``protocol="hand_lift"``; ``"invalid"`` (nothing simulated)
        when the record lacks q, palm_pose or a hand (the reason names what is missing).
        ``contacts["start"]`` holds the signed distances (m, < 0: penetration) at the synthesized
        ``q``: ``gap`` of each finger group (fingertip chains, then the palm) and ``tip_gap`` of
        each fingertip sphere; ``contacts["grip"]`` / ``["final"]`` name the groups touching the
        object after closing and at the end, with their normal forces; ``contacts["commanded"]``
        the normal forces the targets command.
    """
    t0 = time.perf_counter()
    protocol, physics, mu = check_hand_trial(grasp, mu, protocol, LiftProtocol(), physics)
    margin = check_closing(closing, close_margin, close_time, approach_time)
    sim = sim_object(obj)
    settings = {"physics": physics.to_dict(), "protocol": protocol.to_dict()}
    base = dict(protocol="hand_lift", grasp_id=grasp.id, object_id=sim.id, mu=mu, settings=settings)
    closed = close_hand(grasp, sim, mu, hand, physics, closing=closing, hold=protocol.grip_hold, close_margin=margin,
                        close_time=close_time, approach_time=approach_time, gravity=GRAVITY, kp=kp, kv=kv)
    settings.update(closed.settings)
    if closed.invalid:
        return TrialRecord(outcome="invalid", reason=closed.invalid, wall_time=time.perf_counter() - t0, **base)
    rig, data = closed.rig, closed.data
    pull = protocol.resolve_pull_direction(grasp.contacts.normals)
    settings["pull_direction"], settings["a_max"] = pull.tolist(), protocol.a_max
    data.eq_active[rig.weld] = 0

    def finish(**fields) -> TrialRecord:
        return TrialRecord(sim_time=float(data.time), wall_time=time.perf_counter() - t0, **base, **fields)

    if fingers_in_contact(rig, data) < protocol.min_pads:
        return finish(outcome="no_grip", contacts=closed.contacts,
                      reason=f"fewer than {protocol.min_pads} finger groups touch the object after closing")
    phases = raise_and_pull(rig, data, protocol, sim.weight, pull, observer)
    return finish(phases=tuple(phases), contacts={**closed.contacts, "final": contact_stats(rig, data, mu)},
                  **lift_verdict(phases, protocol))
