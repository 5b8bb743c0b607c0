"""Watching a trial: object motion relative to the hand, fingers in contact, graded phases.

:class:`Tracker` is the scratch state of a trial (the object's reference pose in the hand frame,
taken when the grip closes); :func:`run_phase` steps the simulation for one phase, checks the pose
and the contacts every ``check_every`` steps and stops as soon as the object leaves the standard
tolerance (the outcome is then known); :func:`contact_stats` summarizes the contact forces.
"""

from __future__ import annotations

import math
from typing import Callable

import mujoco
import numpy as np

from .protocol import Protocol
from .records import PhaseResult
from .scene import Rig

__all__ = ["Tracker", "run_phase", "fingers_in_contact", "contact_stats", "Observer"]


class Tracker:
    """The object's pose in the hand frame at the reference instant, and the motion since.

    Reads the rig's frame sensors (object position and orientation in the mount frame, computed by
    MuJoCo at each step).

    Parameters
    ----------
    rig : Rig
    data : mujoco.MjData
        Data at the reference instant (the grip has closed).
    """

    def __init__(self, rig: Rig, data: mujoco.MjData):
        self.adr = rig.pose_adr
        self.pose0 = data.sensordata[self.adr:self.adr + 7].copy()

    def error(self, data: mujoco.MjData) -> tuple[float, float]:
        """(slip m, rotation degrees) of the object relative to the hand since the reference."""
        pose = data.sensordata[self.adr:self.adr + 7]
        dp = pose[:3] - self.pose0[:3]
        c = abs(float(pose[3:] @ self.pose0[3:]))  # |cos(angle / 2)| of the relative rotation
        return math.sqrt(float(dp @ dp)), math.degrees(2.0 * math.acos(min(1.0, c)))


def _finger_contacts(rig: Rig, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the contacts between a finger and the object, and the finger of each."""
    ncon = data.ncon
    if ncon == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    g = data.contact.geom[:ncon]
    f = rig.finger_of_geom[g]
    o = rig.object_mask[g]
    hit = ((f[:, 0] >= 0) & o[:, 1]) | ((f[:, 1] >= 0) & o[:, 0])
    idx = np.flatnonzero(hit)
    return idx, np.maximum(f[idx, 0], f[idx, 1])


def fingers_in_contact(rig: Rig, data: mujoco.MjData) -> int:
    """How many distinct fingers (pads, or hand links grouped by finger) touch the object.

    A finger without a contact this step still counts when one of its geoms is within
    ``rig.touch_margin`` of the object (a sliding contact flickers; see ``Physics.touch_margin``).
    """
    touching = np.zeros(rig.n_fingers, dtype=bool)
    touching[rig.touch_finger[data.sensordata[rig.touch_adr] > 0]] = True
    count = int(touching.sum())
    if count < rig.n_fingers:
        for g in np.flatnonzero(rig.finger_of_geom >= 0):
            finger = rig.finger_of_geom[g]
            if touching[finger]:
                continue
            for o in rig.object_geoms:
                if mujoco.mj_geomDistance(rig.model, data, int(g), int(o), rig.touch_margin, None) < rig.touch_margin:
                    touching[finger] = True
                    count += 1
                    break
    return count


def contact_stats(rig: Rig, data: mujoco.MjData, mu: float) -> dict:
    """Pads (fingers) in contact and their names, normal force per pad (N), peak friction use
    ``|f_t| / (mu f_n)`` and deepest penetration (m) over the current contacts."""
    idx, fingers = _finger_contacts(rig, data)
    normal = np.zeros(rig.n_fingers)
    use, depth = 0.0, 0.0
    f6 = np.zeros(6)
    for c, i in zip(idx, fingers):
        if data.contact.efc_address[c] < 0:  # reported within the touch margin, exerts no force
            continue
        mujoco.mj_contactForce(rig.model, data, int(c), f6)
        normal[i] += f6[0]
        if f6[0] > 1e-9:
            use = max(use, math.hypot(f6[1], f6[2]) / (mu * f6[0]))
        depth = max(depth, -float(data.contact.dist[c]))
    touching = np.unique(fingers)
    return {
        "pads_in_contact": int(touching.size),
        "touching": [rig.finger_names[i] for i in touching],
        "normal_force": normal.tolist(),
        "friction_use": float(use),
        "penetration": depth,
    }


Observer = Callable[[str, mujoco.MjModel, mujoco.MjData], None]


def run_phase(rig: Rig, data: mujoco.MjData, tracker: Tracker, protocol: Protocol, name: str, duration: float,
              control: Callable[[mujoco.MjData, float], None], control_time: float,
              observer: Observer | None = None) -> PhaseResult:
    """Simulate one graded phase; stop early once the object is dropped under the standard tolerance.

    Parameters
    ----------
    duration : float
        Length of the phase (s).
    control : callable ``(data, t)``
        Sets ``data.ctrl`` / ``data.xfrc_applied`` before each step (``t``: phase time at the end of
        the step) while ``t <= control_time``; afterwards the inputs stay as the last call left them
        (a ramp followed by a hold), and steps run in chunks.
    observer : callable ``(phase name, model, data)``, optional
        Called at every check (e.g. to record frames for rendering); must not modify ``data``.
    """
    model = rig.model
    dt = model.opt.timestep
    n = max(1, int(round(duration / dt)))
    n_control = min(n, int(round(control_time / dt)))
    slip_max, rot_max, pads_min = 0.0, 0.0, rig.n_fingers
    strict_ok = True
    k = 0
    while k < n:
        chunk = min(protocol.check_every, n - k)
        if k >= n_control:
            mujoco.mj_step(model, data, nstep=chunk)
        else:
            chunk = min(chunk, n_control - k)
            for j in range(chunk):
                control(data, (k + j + 1) * dt)
                mujoco.mj_step(model, data)
        k += chunk
        if observer is not None:
            observer(name, model, data)
        slip, rot = tracker.error(data)
        pads = fingers_in_contact(rig, data)
        slip_max, rot_max, pads_min = max(slip_max, slip), max(rot_max, rot), min(pads_min, pads)
        touching = pads >= protocol.min_pads
        strict_ok = strict_ok and touching and protocol.strict.holds(slip, rot)
        if not (touching and protocol.standard.holds(slip, rot)) or not np.isfinite(slip):
            return PhaseResult(name, False, False, slip_max, rot_max, pads_min, k * dt)
    return PhaseResult(name, True, strict_ok, slip_max, rot_max, pads_min, n * dt)
