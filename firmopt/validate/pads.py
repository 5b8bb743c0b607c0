"""Contact-pad protocols: ``lift`` (gravity-on, graded lateral pull) and ``shake`` (gravity-off, six axes).

A small force-controlled pad sits at every certified contact of a grasp record and presses along
the inward normal with the grasp's balanced internal force (:mod:`firmopt.grip`), so
Coulomb friction alone retains the object: the trial tests the contacts and their friction, not a
hand's kinematics or servo gains (paper ``apx:drkexec``, ``sssec:gagraspsimtest``).

>>> import firmopt as fo
>>> trial = fo.validate.lift(grasp, fo.objects.get("cylinder"), mu=0.3)
>>> trial.outcome, trial.pull_held
"""

from __future__ import annotations

import copy
import time
from dataclasses import replace
from typing import Any

import mujoco
import numpy as np

from ..grasp import Grasp
from ..friction import MU_LIMIT
from ..validation import check_number
from ..wrench import ContactSet
from ..grip import Grip, internal_grip
from .monitor import Observer, Tracker, contact_stats, fingers_in_contact, run_phase
from .physics import DEFAULT_PHYSICS, Physics
from .protocol import GRAVITY, SHAKE_DIRECTIONS, LiftProtocol, Protocol, ShakeProtocol, min_jerk
from .records import PhaseResult, TrialRecord
from .scene import Rig, ScenePlacementError, SimObject, build_pad_rig, sim_object

__all__ = ["lift", "shake", "check_trial_mu", "check_hand_trial", "contacts_of", "pad_forces", "raise_and_pull", "lift_verdict", "push_each_direction"]


def check_trial_mu(mu: Any) -> float:
    """``mu`` as a float; a trial needs a finite friction coefficient in ``(0, MU_LIMIT]`` (zero
    friction holds nothing; :data:`firmopt.friction.MU_LIMIT` bounds every friction)."""
    return check_number(mu, "mu", low=0.0, high=MU_LIMIT, low_open=True)


def check_hand_trial(grasp: Any, mu: Any, protocol: Any, default: Protocol, physics: Physics | None) -> tuple[Any, Physics, float]:
    """The checked inputs of a full-hand trial of a grasp record: ``(protocol, physics, mu)``.

    ``protocol`` defaults to ``default`` and must be of its type; ``physics`` defaults to
    :data:`DEFAULT_PHYSICS`; ``mu`` as :func:`check_trial_mu`; ``grasp`` must be a :class:`Grasp`.
    """
    protocol = default if protocol is None else protocol
    if not isinstance(protocol, type(default)):
        raise ValueError(f"protocol must be a {type(default).__name__}, got {type(protocol).__name__}")
    physics = DEFAULT_PHYSICS if physics is None else physics
    mu = check_trial_mu(mu)
    if not isinstance(grasp, Grasp):
        raise ValueError(f"grasp must be a firmopt.Grasp with q and palm_pose, got {type(grasp).__name__}")
    return protocol, physics, mu


def contacts_of(grasp: Grasp | ContactSet) -> tuple[ContactSet, str, np.ndarray | None]:
    """The contacts, id and palm pose (None for bare contacts) of a grasp record or a ContactSet."""
    if isinstance(grasp, Grasp):
        return grasp.contacts, grasp.id, grasp.palm_pose
    if isinstance(grasp, ContactSet):
        return grasp, "contacts", None
    raise ValueError(f"grasp must be a firmopt.Grasp or a ContactSet, got {type(grasp).__name__}")


def pad_forces(grip: Grip, protocol: Protocol, obj: SimObject) -> np.ndarray:
    """Pad normal forces (N): the grip shares scaled so they sum to ``protocol.grip`` x the weight."""
    return grip.forces(protocol.grip * obj.weight)


class _Setup:
    """Everything a pad trial prepares before the graded phases (or the record of why it cannot run)."""

    def __init__(self, protocol_name: str, grasp, obj, mu, protocol: Protocol, physics: Physics, gravity: float,
                 grip: Grip | None, surface_tol: float):
        self.t0 = time.perf_counter()
        self.mu = check_trial_mu(mu)
        self.obj = sim_object(obj)
        self.contacts, grasp_id, palm_pose = contacts_of(grasp)
        self.base = TrialRecord(protocol_name, grasp_id, self.obj.id, self.mu, "invalid",
                                settings={"physics": physics.to_dict(), "protocol": protocol.to_dict()})
        self.invalid: TrialRecord | None = None
        if self.contacts.n < 2:
            self.invalid = self.finish(outcome="invalid",
                                       reason=f"a pad grasp needs at least 2 contacts, got {self.contacts.n}")
            return
        self.grip = grip if grip is not None else internal_grip(self.contacts)
        if self.grip.shares.shape != (self.contacts.n,):
            raise ValueError(f"grip must have one share per contact ({self.contacts.n}), got {self.grip.shares.shape}")
        self.forces = pad_forces(self.grip, protocol, self.obj)
        self.base = replace(self.base, grip={**self.grip.to_dict(), "forces": self.forces.tolist()})
        try:
            self.rig: Rig = build_pad_rig(self.contacts, self.obj, self.mu, physics, palm_pose=palm_pose,
                                          gravity=gravity, surface_tol=surface_tol)
        except ScenePlacementError as exc:
            self.invalid = self.finish(outcome="invalid", reason=str(exc))
            return
        except ValueError as exc:  # MuJoCo's compiler reports bad geometry as ValueError
            self.invalid = self.finish(outcome="invalid", reason=f"MuJoCo could not compile the scene: {exc}")
            return
        self.data = mujoco.MjData(self.rig.model)
        self._close_grip(protocol)

    def _close_grip(self, protocol: Protocol) -> None:
        """Ramp the pad forces with the object welded in place, then release the weld."""
        rig, data = self.rig, self.data
        act = rig.finger_actuators
        n_ramp = max(1, int(round(protocol.grip_ramp / rig.model.opt.timestep)))
        for k in range(n_ramp):
            data.ctrl[act] = self.forces * min_jerk((k + 1) / n_ramp)
            mujoco.mj_step(rig.model, data)
        n_hold = int(round(protocol.grip_hold / rig.model.opt.timestep))
        if n_hold:
            mujoco.mj_step(rig.model, data, nstep=n_hold)
        self.grip_contacts = contact_stats(rig, data, self.mu)
        data.eq_active[rig.weld] = 0

    def gripped(self, protocol: Protocol) -> bool:
        return fingers_in_contact(self.rig, self.data) >= protocol.min_pads

    def finish(self, **fields) -> TrialRecord:
        sim_time = float(self.data.time) if hasattr(self, "data") else 0.0
        return replace(self.base, sim_time=sim_time, wall_time=time.perf_counter() - self.t0, **fields)


def lift(grasp: Grasp | ContactSet, obj: Any, mu: float, *, protocol: LiftProtocol | None = None,
         physics: Physics | None = None, grip: Grip | None = None, surface_tol: float = 2e-3,
         observer: Observer | None = None) -> TrialRecord:
    """Contact-pad lift with a graded lateral pull (paper ``apx:drkexec``).

    Parameters
    ----------
    grasp : Grasp or ContactSet
        Contacts (object frame, inward normals); the record's palm pose places the mount.
    obj : firmopt.objects.Object or SimObject
        The object (its mass and inertia are used as they are).
    mu : float
        Coulomb friction coefficient of pads and object, > 0.
    protocol : LiftProtocol, optional
        Timeline, grip level, pull stages and tolerances (defaults: the paper's).
    physics : Physics, optional
        Simulator settings (default :data:`DEFAULT_PHYSICS`).
    grip : Grip, optional
        Pad force shares (default: :func:`internal_grip` of the contacts).
    surface_tol : float
        Largest distance (m) of a contact from the object's collision surface.
    observer : callable ``(phase, model, data)``, optional
        Called at every check of the graded phases (see :func:`firmopt.validate.render.render_trial`).

    Returns
    -------
    TrialRecord
        ``outcome`` ``"held"`` (the raise held; ``pull_held`` grades the pull), ``"dropped"``,
        ``"no_grip"`` or ``"invalid"`` (fewer than 2 contacts, a contact off the object).

    Raises
    ------
    ValueError
        For ``mu <= 0``, an object with non-positive mass, or a malformed grasp/protocol.
    """
    protocol = LiftProtocol() if protocol is None else protocol
    if not isinstance(protocol, LiftProtocol):
        raise ValueError(f"protocol must be a LiftProtocol, got {type(protocol).__name__}")
    physics = DEFAULT_PHYSICS if physics is None else physics
    s = _Setup("lift", grasp, obj, mu, protocol, physics, GRAVITY, grip, surface_tol)
    if s.invalid is not None:
        return s.invalid
    direction = protocol.resolve_pull_direction(s.contacts.normals)
    s.base = replace(s.base, settings={**s.base.settings, "pull_direction": direction.tolist(),
                                       "a_max": protocol.a_max})
    if not s.gripped(protocol):
        return s.finish(outcome="no_grip", contacts={"grip": s.grip_contacts},
                        reason=f"fewer than {protocol.min_pads} pads touch the object after the grip closed")
    phases = raise_and_pull(s.rig, s.data, protocol, s.obj.weight, direction, observer)
    stats = {"grip": s.grip_contacts, "final": contact_stats(s.rig, s.data, s.mu)}
    return s.finish(phases=tuple(phases), contacts=stats, **lift_verdict(phases, protocol))


def raise_and_pull(rig: Rig, data: mujoco.MjData, protocol: LiftProtocol, weight: float, direction: np.ndarray,
                   observer: Observer | None = None, raise_control=None) -> list[PhaseResult]:
    """The graded phases of a lift, from a gripped, released object: raise, then each pull stage.

    Stops after the first phase that drops the object (the rest is then known to fail). The object's
    reference pose in the hand is taken now. ``raise_control(data, s)`` sets the inputs at the
    raise's progress ``s`` in [0, 1] (minimum jerk applied); default the lift mount's servo to
    ``s * protocol.raise_height`` (an arm's joint trajectory: :func:`firmopt.validate.arm_lift`).
    """
    tracker = Tracker(rig, data)
    lift_act, body = rig.lift_actuator, rig.object_body
    h, T = protocol.raise_height, protocol.raise_time
    move = raise_control

    def raise_control(d, t):
        if move is None:
            d.ctrl[lift_act] = h * min_jerk(t / T)
        else:
            move(d, min_jerk(t / T))

    phases = [run_phase(rig, data, tracker, protocol, "raise", T + protocol.dwell, raise_control, T, observer)]
    previous = 0.0
    for k in protocol.pull_multiples:
        if not phases[-1].held:
            break
        start, ramp = previous, protocol.pull_ramp

        def pull_control(d, t, start=start, k=k, ramp=ramp):
            blend = min_jerk(t / ramp) if ramp > 0 else 1.0
            d.xfrc_applied[body, :3] = direction * weight * (start + (k - start) * blend)

        phases.append(run_phase(rig, data, tracker, protocol, f"pull x{k:g}", protocol.pull_ramp + protocol.pull_hold,
                                pull_control, max(ramp, rig.model.opt.timestep), observer))
        previous = k
    return phases



def push_each_direction(rig: Rig, gripped: mujoco.MjData, protocol: ShakeProtocol, body: int, magnitude: float,
                        observer: Observer | None = None) -> tuple[list[PhaseResult], float]:
    """The shake: from the gripped state, a force of ``magnitude`` on ``body`` along each of
    ``protocol.directions`` (min-jerk ramp, then hold), each from a fresh copy of ``gripped``.

    Returns the phases and the simulated time (the gripping time plus every direction's)."""
    phases, sim_time = [], float(gripped.time)
    for name in protocol.directions:
        data = copy.copy(gripped)
        tracker = Tracker(rig, data)
        direction = np.asarray(SHAKE_DIRECTIONS[name])

        def push(d, t, direction=direction):
            d.xfrc_applied[body, :3] = direction * magnitude * min_jerk(t / protocol.ramp)

        phases.append(run_phase(rig, data, tracker, protocol, name, protocol.ramp + protocol.hold, push, protocol.ramp,
                                observer))
        sim_time += float(data.time - gripped.time)
    return phases, sim_time


def lift_verdict(phases: list[PhaseResult], protocol: LiftProtocol) -> dict:
    """Outcome, verdicts and graded pull of a lift from its phases (the raise first)."""
    raised = phases[0]
    return {
        "outcome": "held" if raised.held else "dropped",
        "success": raised.held,
        "success_strict": raised.held_strict,
        "pull_held": _highest(phases, protocol, strict=False) if raised.held else None,
        "pull_held_strict": _highest(phases, protocol, strict=True) if raised.held_strict else None,
    }


def _highest(phases: list[PhaseResult], protocol: LiftProtocol, strict: bool) -> float:
    """Highest pull multiple whose stage (and every earlier one) held."""
    held = 0.0
    for phase, k in zip(phases[1:], protocol.pull_multiples):
        if not (phase.held_strict if strict else phase.held):
            break
        held = k
    return held


def shake(grasp: Grasp | ContactSet, obj: Any, mu: float, *, protocol: ShakeProtocol | None = None,
          physics: Physics | None = None, grip: Grip | None = None, surface_tol: float = 2e-3,
          observer: Observer | None = None) -> TrialRecord:
    """Gravity-off six-axis shake with contact pads (paper ``sssec:gagraspsimtest``).

    After the grip closes, a force ``mass * accel`` along each direction (+-x, +-y, +-z in object
    axes) ramps up and is held, each direction from the same gripped state. Parameters as in
    :func:`lift`.

    Returns
    -------
    TrialRecord
        ``directions_held`` (standard) and ``directions_held_strict``; ``outcome`` ``"held"`` (all
        directions), ``"partial"``, ``"dropped"`` (none), ``"no_grip"`` or ``"invalid"``.
    """
    protocol = ShakeProtocol() if protocol is None else protocol
    if not isinstance(protocol, ShakeProtocol):
        raise ValueError(f"protocol must be a ShakeProtocol, got {type(protocol).__name__}")
    physics = DEFAULT_PHYSICS if physics is None else physics
    s = _Setup("shake", grasp, obj, mu, protocol, physics, 0.0, grip, surface_tol)
    if s.invalid is not None:
        return s.invalid
    if not s.gripped(protocol):
        return s.finish(outcome="no_grip", contacts={"grip": s.grip_contacts},
                        reason=f"fewer than {protocol.min_pads} pads touch the object after the grip closed")
    rig, gripped = s.rig, s.data
    body = rig.object_body
    magnitude = s.obj.mass * protocol.accel
    phases, sim_time = push_each_direction(rig, gripped, protocol, body, magnitude, observer)
    held = sum(p.held for p in phases)
    held_strict = sum(p.held_strict for p in phases)
    outcome = "held" if held == len(phases) else ("partial" if held else "dropped")
    record = s.finish(
        outcome=outcome,
        success=held == len(phases),
        success_strict=held_strict == len(phases),
        directions_held=held,
        directions_held_strict=held_strict,
        phases=tuple(phases),
        contacts={"grip": s.grip_contacts},
    )
    return replace(record, sim_time=sim_time)
