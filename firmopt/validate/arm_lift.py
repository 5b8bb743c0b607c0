"""Arm lift: the hand on its arm executes the grasp, then the arm's joints raise the object.

The scene: the object (welded at the origin while the hand closes), an optional table plane, and
the whole assembly (``robots.to_mjspec(assembly.hand, base="fixed")`` at ``assembly.base_pose``:
the arm's joint servos with its gains and effort limits, the hand's servos, gravity compensation of
the robot's bodies, as a torque-controlled arm's controller provides). The arm starts at the
grasp's arm joints (``grasp.meta["arm"]["q_arm"]``, as :class:`problems.arm_synthesis.ArmGraspSynthesis`
records them, or ``q_arm=``) and holds them while the hand executes the grasp exactly as
:func:`firmopt.validate.hand_lift` does (:func:`firmopt.validate.hand_lift.closing_plan`: pregrasp ->
grasp -> squeeze). The weld is released; the raise is a joint-space minimum-jerk trajectory from the
grasp's arm joints to joints that move the flange ``protocol.raise_height`` straight up at the same
orientation (:meth:`firmopt.robots.Assembly.translated`), followed by the lift's graded lateral
pulls (:func:`firmopt.validate.pads.raise_and_pull`). The record is a
:class:`~firmopt.validate.records.TrialRecord` with ``protocol="arm_lift"``; like the full-hand lift
it answers "does the robot pick it up?", not a friction-exact test.
"""

from __future__ import annotations

import time
from typing import Any

import mujoco
import numpy as np

from ..grasp import Grasp
from .hand_lift import closing_plan, finger_groups, ramp
from .monitor import Observer, contact_stats, fingers_in_contact
from .pads import check_hand_trial, lift_verdict, raise_and_pull
from .physics import Physics
from .protocol import GRAVITY, LiftProtocol
from .records import TrialRecord
from .scene import Rig, add_monitor_sensors, add_object, finger_map, monitor_addresses, new_spec, set_contact_params, \
    sim_object

__all__ = ["ROBOT_PREFIX", "arm_lift", "build_arm_rig"]

ROBOT_PREFIX = "robot/"


def build_arm_rig(assembly, sim, mu: float, physics: Physics, table_height: float | None = None,
                  pedestal: tuple[float, float] | None = None, gravity: float = GRAVITY):
    """Compile object + table + robot; the monitor's ``mount`` frame is the canonical palm frame
    (a massless body on the flange's link). Returns the rig and the robot's MuJoCo names."""
    from ..robots.mjcf import mj_names, to_mjspec

    hand = assembly.hand
    robot = to_mjspec(hand, base="fixed", palm_pose=assembly.base_pose)
    for geom in robot.geoms:
        set_contact_params(geom, physics, mu)
    names = mj_names(hand, ROBOT_PREFIX, "fixed")
    spec = new_spec(physics, gravity)
    add_object(spec, sim, physics, mu)
    spec.worldbody.add_frame().attach_body(robot.body(robot.worldbody.first_body().name), ROBOT_PREFIX, "")
    flange_joint = hand.model.frames[assembly.flange_frame_id].parentJoint
    link = spec.body(names.bodies[flange_joint])
    palm = hand.model.frames[assembly.flange_frame_id].placement * assembly.palm_in_flange
    link.add_body(name="mount", pos=palm.translation.tolist(), quat=_quat(palm.rotation))  # the palm frame, massless
    if table_height is not None:
        table = spec.worldbody.add_geom(name="table", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[2.0, 2.0, 0.01],
                                        pos=[0.0, 0.0, float(table_height)], contype=0, conaffinity=1,
                                        rgba=[0.6, 0.55, 0.5, 1.0])
        set_contact_params(table, physics, mu)
        spec.add_exclude(bodyname1="world", bodyname2=names.bodies[0])  # the base stands on it
        if pedestal is not None:  # (radius, height) on the table under the object
            radius, height = (float(v) for v in pedestal)
            geom = spec.worldbody.add_geom(name="pedestal", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[radius, height / 2, 0],
                                           pos=[0.0, 0.0, float(table_height) + height / 2], contype=0, conaffinity=1,
                                           rgba=[0.5, 0.5, 0.55, 1.0])
            set_contact_params(geom, physics, mu)
    tool_bodies = sorted({flange_joint} | {j for j in range(assembly.n_arm + 1, hand.model.njoints)})
    body_names = [names.bodies[j] for j in tool_bodies]
    add_monitor_sensors(spec, body_names)
    model = spec.compile()
    ids = [model.body(n).id for n in body_names]
    groups = finger_groups(model, ids, [model.body(n).id for n in names.fingertip_bodies])
    n_groups = hand.n_tips + 1
    geoms_of = [[g for g in range(model.ngeom) if groups.get(int(model.geom_bodyid[g])) == k] for k in range(n_groups)]
    pose_adr, touch_adr = monitor_addresses(model, len(body_names))
    obj_body = model.body("object").id
    rig = Rig(model=model, object_body=obj_body, hand_body=model.body("mount").id,
              object_geoms=np.array([g for g in range(model.ngeom) if model.geom_bodyid[g] == obj_body]),
              finger_of_geom=finger_map(model, geoms_of), n_fingers=n_groups, lift_actuator=-1,
              finger_actuators=np.array([model.actuator(n).id for n in names.actuators[assembly.n_arm:]]),
              weld=model.equality("hold").id, mount_pose=np.eye(4), touch_margin=physics.touch_margin,
              pose_adr=pose_adr, touch_adr=touch_adr, touch_finger=np.array([groups[b] for b in ids]),
              finger_names=(*hand.fingertip_names, "palm"))
    return rig, names


def _quat(R: np.ndarray) -> list[float]:
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.asarray(R, dtype=float).ravel())
    return quat.tolist()


def arm_lift(grasp: Grasp, obj: Any, mu: float, assembly, *, q_arm=None, table_height: float | None = None,
             pedestal: tuple[float, float] | None = None, protocol: LiftProtocol | None = None, physics: Physics | None = None, closing: str = "targets",
             close_margin: float = 0.1, close_time: float = 0.3, approach_time: float = 0.3,
             observer: Observer | None = None) -> TrialRecord:
    """Execute a grasp with the hand on its arm and lift the object with the arm (module docstring).

    Parameters
    ----------
    grasp : Grasp
        The carried hand's grasp (``q``, ``palm_pose``; the arm joints in ``meta["arm"]["q_arm"]``).
    obj : firmopt.objects.Object or SimObject
    mu : float
        Coulomb friction of every robot geom, the table and the object, > 0.
    assembly : firmopt.robots.Assembly
        The hand on its arm at the base pose the grasp was synthesized for.
    q_arm : (n_arm,) array, optional
        The arm joints (default the record's).
    table_height : float, optional
        z (object frame) of a table plane.
    pedestal : (radius, height), optional
        m: a cylinder on the table under the object (as synthesized, ``meta["arm"]["pedestal"]``).
    protocol, physics, closing, close_margin, close_time, approach_time, observer
        As :func:`firmopt.validate.hand_lift`.

    Returns
    -------
    TrialRecord
        ``protocol="arm_lift"``; ``invalid`` when the record lacks what the trial needs or the arm
        cannot raise the flange from ``q_arm``; ``settings["q_arm"]``, ``["q_raise"]`` hold the
        trajectory's ends.
    """
    t0 = time.perf_counter()
    protocol, physics, mu = check_hand_trial(grasp, mu, protocol, LiftProtocol(), physics)
    sim = sim_object(obj)
    settings = {"physics": physics.to_dict(), "protocol": protocol.to_dict(), "arm": assembly.arm.name}
    base = dict(protocol="arm_lift", grasp_id=grasp.id, object_id=sim.id, mu=mu, settings=settings)

    def invalid(reason: str) -> TrialRecord:
        return TrialRecord(outcome="invalid", reason=reason, wall_time=time.perf_counter() - t0, **base)

    if q_arm is None:
        q_arm = (grasp.meta.get("arm") or {}).get("q_arm")
        if q_arm is None:
            return invalid("the grasp has no arm joints (meta['arm']['q_arm']); pass q_arm=")
    plan = closing_plan(grasp, assembly.tool, sim.weight, closing=closing, close_margin=close_margin,
                        close_time=close_time, approach_time=approach_time)
    if plan.invalid:
        return invalid(plan.invalid)
    settings.update(plan.settings)
    n = assembly.n_arm
    q_grasp = assembly.q(np.clip(np.asarray(q_arm, dtype=float), assembly.hand.lower[:n], assembly.hand.upper[:n]),
                         plan.q)
    try:
        q_raise = assembly.translated(q_grasp, [0.0, 0.0, protocol.raise_height])[:n]
    except ValueError as exc:
        return invalid(f"the arm cannot raise the object: {exc}")
    settings.update(q_arm=q_grasp[:n].tolist(), q_raise=q_raise.tolist())
    rig, names = build_arm_rig(assembly, sim, mu, physics, table_height, pedestal)
    model, data = rig.model, mujoco.MjData(rig.model)
    joint_adr = [model.jnt_qposadr[model.joint(j).id] for j in names.joints]
    arm_act = np.array([model.actuator(a).id for a in names.actuators[:n]])
    start = assembly.q(q_grasp[:n], plan.start)
    data.qpos[joint_adr] = assembly.hand.q_full(start)
    data.ctrl[arm_act], data.ctrl[rig.finger_actuators] = q_grasp[:n], plan.start
    mujoco.mj_forward(model, data)
    for end, duration in plan.waypoints:
        ramp(model, data, rig.finger_actuators, data.ctrl[rig.finger_actuators].copy(), end, duration)
    mujoco.mj_step(model, data, nstep=max(1, int(round(protocol.grip_hold / model.opt.timestep))))
    contacts = {"grip": contact_stats(rig, data, mu), "commanded": plan.commanded.tolist()}
    pull = protocol.resolve_pull_direction(grasp.contacts.normals)
    settings["pull_direction"], settings["a_max"] = pull.tolist(), protocol.a_max
    data.eq_active[rig.weld] = 0

    def finish(**fields) -> TrialRecord:
        return TrialRecord(sim_time=float(data.time), wall_time=time.perf_counter() - t0, **base, **fields)

    if fingers_in_contact(rig, data) < protocol.min_pads:
        return finish(outcome="no_grip", contacts=contacts,
                      reason=f"fewer than {protocol.min_pads} finger groups touch the object after closing")
    q0 = q_grasp[:n]

    def raise_arm(d, s):
        d.ctrl[arm_act] = q0 + s * (q_raise - q0)

    phases = raise_and_pull(rig, data, protocol, sim.weight, pull, observer, raise_control=raise_arm)
    return finish(phases=tuple(phases), contacts={**contacts, "final": contact_stats(rig, data, mu)},
                  **lift_verdict(phases, protocol))
