"""MjSpec scene building: the object body, the lift mount, the weld, and the contact-pad rig.

World frame = the object's frame at the start of a trial (origin at the centre of mass), gravity
along world -z, so a grasp record's object-frame contacts are used as they are. The object is a
free body with the object model's mass and inertia (``inertiafromgeom`` off: geometry only
collides); its collision shapes are :mod:`firmopt.geometry` shapes: primitives become MuJoCo's
native geoms (exact contact), a mesh object's convex pieces mesh geoms. The
mount is a body on a vertical prismatic joint at the grasp's palm pose, driven by a stiff,
critically damped position servo; pads (or a hand) hang from it.

Collision filtering: object geoms have ``contype = 1, conaffinity = 0``, pad geoms
``contype = 0, conaffinity = 1``, so pads touch only the object (never each other or the mount).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from ..geometry import ConvexMesh, Shape
from ..robots.mjcf import add_mesh_geom
from ..wrench import ContactSet
from .physics import Physics, apply_physics, geom_friction
from .protocol import GRAVITY

__all__ = ["SimObject", "sim_object", "Rig", "build_pad_rig", "mount_pose", "ScenePlacementError", "new_spec",
           "add_shape_geom", "add_mesh_geom", "add_object", "add_mount", "add_monitor_sensors", "monitor_addresses",
           "finger_gaps", "finger_map", "set_contact_params", "OBJECT_RGBA"]

OBJECT_RGBA = (0.85, 0.55, 0.3, 1.0)


class ScenePlacementError(ValueError):
    """A pad or hand cannot be placed as the grasp record says (e.g. a contact off the object)."""


@dataclass(frozen=True)
class SimObject:
    """What the simulator needs from an object: id, mass (kg), inertia about the COM (kg m^2, object axes),
    collision shapes (:mod:`firmopt.geometry` shapes in the object frame)."""

    id: str
    mass: float
    inertia: np.ndarray
    shapes: tuple[Shape, ...]

    def __post_init__(self):
        m = float(self.mass)
        if not math.isfinite(m) or m <= 0.0:
            raise ValueError(f"object mass must be a finite number > 0 kg, got {self.mass!r}")
        inertia = np.asarray(self.inertia, dtype=float)
        if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)) or not np.allclose(inertia, inertia.T, atol=1e-12):
            raise ValueError("object inertia must be a finite symmetric (3, 3) matrix about the centre of mass")
        eig = np.linalg.eigvalsh(inertia)
        if eig[0] <= 0.0 or eig[0] + eig[1] < eig[2] * (1 - 1e-9):
            raise ValueError(f"object inertia must be positive definite and satisfy the triangle inequality, eigenvalues {eig}")
        if not self.shapes or not all(isinstance(s, Shape) for s in self.shapes):
            raise ValueError("object needs at least one collision shape (a firmopt.geometry.Shape)")
        object.__setattr__(self, "mass", m)
        object.__setattr__(self, "inertia", inertia)
        object.__setattr__(self, "shapes", tuple(self.shapes))

    @property
    def weight(self) -> float:
        """``m g`` (N)."""
        return self.mass * GRAVITY


def sim_object(obj: Any) -> SimObject:
    """The simulation view of a ``firmopt.objects`` object (or a :class:`SimObject`, returned as is):
    its collision shapes (a primitive itself, a mesh's convex pieces)."""
    if isinstance(obj, SimObject):
        return obj
    if not all(hasattr(obj, a) for a in ("id", "mass", "inertia")):
        raise ValueError(f"obj must be a firmopt.objects object or a SimObject, got {type(obj).__name__}")
    return SimObject(id=str(obj.id), mass=obj.mass, inertia=np.asarray(obj.inertia),
                     shapes=tuple(getattr(obj, "collision_shapes", ())))


@dataclass(frozen=True)
class Rig:
    """A compiled validation model and the indices the protocols need (MjData is the scratch).

    Attributes
    ----------
    model : mujoco.MjModel
    object_body, hand_body : int
        Body ids of the object and of the mount (the hand frame slip is measured against).
    object_geoms : ndarray
        Geom ids of the object.
    finger_of_geom : ndarray (ngeom,)
        Finger (pad) index of each geom, ``-1`` for geoms that are not a finger.
    n_fingers : int
    lift_actuator : int
        Actuator of the vertical mount servo (ctrl = mount height, m).
    finger_actuators : ndarray
        Pad force motors (ctrl = N) or hand joint servos.
    weld : int
        Equality id of the weld holding the object while the grip closes.
    mount_pose : ndarray (4, 4)
        Mount pose in the object (world) frame at height 0.
    touch_margin : float
        A finger this close (m) to the object counts as touching it.
    pose_adr : int
        Sensor address of the object's position (3) then quaternion (4) in the mount frame.
    touch_adr, touch_finger : ndarray
        Sensor address of each body's object-contact count, and the finger that body belongs to.
    finger_names : tuple of str
        Name of each finger (``pad_<i>``; a hand's fingertip names and ``palm``).
    object_mask : ndarray of bool (ngeom,)
        True for the object's geoms (derived).
    """

    model: mujoco.MjModel
    object_body: int
    hand_body: int
    object_geoms: np.ndarray
    finger_of_geom: np.ndarray
    n_fingers: int
    lift_actuator: int
    finger_actuators: np.ndarray
    weld: int
    mount_pose: np.ndarray
    touch_margin: float
    pose_adr: int
    touch_adr: np.ndarray
    touch_finger: np.ndarray
    finger_names: tuple[str, ...]
    object_mask: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        mask = np.zeros(self.model.ngeom, dtype=bool)
        mask[self.object_geoms] = True
        object.__setattr__(self, "object_mask", mask)


def mount_pose(contacts: ContactSet, palm_pose: np.ndarray | None) -> np.ndarray:
    """The mount pose: the grasp's palm pose, else the contact centroid with the object's axes."""
    if palm_pose is not None:
        return np.asarray(palm_pose, dtype=float)
    T = np.eye(4)
    T[:3, 3] = contacts.points.mean(axis=0)
    return T


def _quat(R: np.ndarray) -> list[float]:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=float).ravel())
    return q.tolist()


def set_contact_params(geom: mujoco.MjsGeom, physics: Physics, mu: float) -> None:
    """Friction (Coulomb ``mu``), contact dimension and soft-contact parameters of a colliding geom."""
    geom.friction = geom_friction(physics, mu)
    geom.condim = physics.condim
    geom.solref = list(physics.solref)
    geom.solimp = list(physics.solimp)


def new_spec(physics: Physics, gravity: float) -> mujoco.MjSpec:
    """An empty spec with the physics options, explicit inertias and a light for rendering."""
    spec = mujoco.MjSpec()
    spec.modelname = "firmopt_validate"
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    apply_physics(spec, physics, gravity)
    spec.worldbody.add_light(pos=[0.0, 0.0, 1.0], dir=[0.0, 0.0, -1.0], diffuse=[0.8, 0.8, 0.8])
    return spec


def add_shape_geom(spec: mujoco.MjSpec, body: mujoco.MjsBody, name: str, shape: Shape, **geom) -> mujoco.MjsGeom:
    """A geom ``name`` of ``body`` for a :mod:`firmopt.geometry` shape (a convex mesh adds its mesh
    asset ``<name>_mesh``).

    ``geom`` keyword arguments (``contype``, ``rgba`` ...) are passed to ``MjsBody.add_geom``.
    """
    if isinstance(shape, ConvexMesh):
        return add_mesh_geom(spec, body, name, shape.vertices, shape.faces, **geom)
    g = body.add_geom(name=name, type=shape.mj_type, **geom)
    g.size = shape.mj_size.tolist()
    return g


def add_object(spec: mujoco.MjSpec, obj: SimObject, physics: Physics, mu: float) -> None:
    """The object as a free body named ``object`` at the world origin, with its weld ``hold``."""
    body = spec.worldbody.add_body(name="object")
    body.add_freejoint(name="object")
    body.mass = obj.mass
    I = obj.inertia
    body.fullinertia = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]
    body.explicitinertial = True
    for k, shape in enumerate(obj.shapes):
        geom = add_shape_geom(spec, body, f"object_{k}", shape, contype=1, conaffinity=0, rgba=OBJECT_RGBA)
        set_contact_params(geom, physics, mu)
    weld = spec.add_equality(name="hold", type=mujoco.mjtEq.mjEQ_WELD, objtype=mujoco.mjtObj.mjOBJ_BODY,
                             name1="object")
    # anchor, relative position, relative quaternion (identity: the object stays at the origin), torque scale
    weld.data = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0] + [0.0] * (len(weld.data) - 11)


def add_mount(spec: mujoco.MjSpec, pose: np.ndarray, physics: Physics, moving_mass: float) -> mujoco.MjsBody:
    """The gravity-compensated mount on a vertical slide ``lift`` with a critically damped servo ``lift``."""
    mount = spec.worldbody.add_body(name="mount", pos=pose[:3, 3].tolist(), quat=_quat(pose[:3, :3]), gravcomp=1.0)
    mount.mass = physics.mount_mass
    mount.inertia = [1e-3, 1e-3, 1e-3]
    mount.explicitinertial = True
    axis = pose[:3, :3].T @ np.array([0.0, 0.0, 1.0])  # world z in the mount frame
    mount.add_joint(name="lift", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=axis.tolist())
    mount.add_geom(name="mount", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.01, 0.01, 0.005], contype=0, conaffinity=0,
                   group=1, rgba=[0.4, 0.4, 0.45, 0.6])
    omega = 2.0 * math.pi * physics.servo_frequency
    servo = spec.add_actuator(name="lift", target="lift", trntype=mujoco.mjtTrn.mjTRN_JOINT)
    servo.set_to_position(kp=moving_mass * omega**2, kv=2.0 * moving_mass * omega)
    return mount


def build_pad_rig(contacts: ContactSet, obj: SimObject, mu: float, physics: Physics, *, palm_pose=None,
                  gravity: float = GRAVITY, surface_tol: float = 2e-3) -> Rig:
    """Compile the contact-pad rig: object, mount at the palm pose, one force-controlled pad per contact.

    Pad ``i`` is a sphere touching the object at ``p_i`` (centre ``p_i - r n_i``, then moved along
    ``n_i`` by its measured gap so it touches the collision surface exactly) on a prismatic joint
    along ``n_i`` with travel ``[-pad_retract, pad_advance]``, driven by a motor ``pad_i`` (ctrl = N).

    Raises
    ------
    ScenePlacementError
        If a pad does not touch the object's collision geometry within ``surface_tol`` (m) — a
        contact off the object, inside it, or with a wrong normal.
    """
    spec = new_spec(physics, gravity)
    add_object(spec, obj, physics, mu)
    pose = mount_pose(contacts, palm_pose)
    R, t = pose[:3, :3], pose[:3, 3]
    moving = physics.mount_mass + contacts.n * physics.pad_mass + obj.mass
    mount = add_mount(spec, pose, physics, moving)
    r = physics.pad_radius
    for i, (p, n) in enumerate(zip(contacts.points, contacts.normals)):
        pad = mount.add_body(name=f"pad_{i}", pos=(R.T @ (p - r * n - t)).tolist(), gravcomp=1.0)
        pad.mass = physics.pad_mass
        pad.inertia = [0.4 * physics.pad_mass * r * r] * 3
        pad.explicitinertial = True
        pad.add_joint(name=f"pad_{i}", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=(R.T @ n).tolist(),
                      range=[-physics.pad_retract, physics.pad_advance], limited=mujoco.mjtLimited.mjLIMITED_TRUE,
                      solref_limit=list(physics.solref), solimp_limit=list(physics.solimp))
        geom = pad.add_geom(name=f"pad_{i}", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[r, 0.0, 0.0], contype=0,
                            conaffinity=1, rgba=[0.2, 0.45, 0.85, 1.0])
        set_contact_params(geom, physics, mu)
        motor = spec.add_actuator(name=f"pad_{i}", target=f"pad_{i}", trntype=mujoco.mjtTrn.mjTRN_JOINT)
        motor.set_to_motor()
    add_monitor_sensors(spec, [f"pad_{i}" for i in range(contacts.n)])
    model = spec.compile()
    pose_adr, touch_adr = monitor_addresses(model, contacts.n)
    rig = Rig(
        model=model,
        object_body=model.body("object").id,
        hand_body=model.body("mount").id,
        object_geoms=np.array([model.geom(f"object_{k}").id for k in range(len(obj.shapes))]),
        finger_of_geom=finger_map(model, [model.geom(f"pad_{i}").id for i in range(contacts.n)]),
        n_fingers=contacts.n,
        lift_actuator=model.actuator("lift").id,
        finger_actuators=np.array([model.actuator(f"pad_{i}").id for i in range(contacts.n)]),
        weld=model.equality("hold").id,
        mount_pose=pose,
        touch_margin=physics.touch_margin,
        pose_adr=pose_adr,
        touch_adr=touch_adr,
        touch_finger=np.arange(contacts.n),
        finger_names=tuple(f"pad_{i}" for i in range(contacts.n)),
    )
    gaps = finger_gaps(rig)
    worst = int(np.argmax(np.abs(gaps)))
    if abs(gaps[worst]) > surface_tol:
        where = "outside" if gaps[worst] > 0 else "inside"
        raise ScenePlacementError(
            f"contact {worst} is not on the object: its pad is {abs(gaps[worst]) * 1e3:.2f} mm {where} the surface "
            f"(allowed {surface_tol * 1e3:g} mm); check the contact point and its inward normal"
        )
    # start every pad exactly touching: move it along its axis by its gap (a recorded contact may
    # sit a fraction of a millimetre off the collision surface)
    for i in range(contacts.n):
        body = model.body(f"pad_{i}").id
        model.body_pos[body] += gaps[i] * model.jnt_axis[model.joint(f"pad_{i}").id]
    return rig


def add_monitor_sensors(spec: mujoco.MjSpec, bodies: list[str]) -> None:
    """Sensors the monitor reads at each check: the object's position and orientation in the mount
    frame (``object_pos``, ``object_quat``: consecutive), and for each finger body the number of its
    contacts with the object (``touch_<k>``)."""
    for kind, name in ((mujoco.mjtSensor.mjSENS_FRAMEPOS, "object_pos"), (mujoco.mjtSensor.mjSENS_FRAMEQUAT, "object_quat")):
        spec.add_sensor(name=name, type=kind, objtype=mujoco.mjtObj.mjOBJ_XBODY, objname="object",
                        reftype=mujoco.mjtObj.mjOBJ_XBODY, refname="mount")
    found = 1 << int(mujoco.mjtConDataField.mjCONDATA_FOUND)
    for k, body in enumerate(bodies):
        spec.add_sensor(name=f"touch_{k}", type=mujoco.mjtSensor.mjSENS_CONTACT, objtype=mujoco.mjtObj.mjOBJ_BODY,
                        objname=body, reftype=mujoco.mjtObj.mjOBJ_BODY, refname="object", intprm=[found, 0, 1])


def monitor_addresses(model: mujoco.MjModel, n_bodies: int) -> tuple[int, np.ndarray]:
    """Sensor addresses of the object pose and of the ``n_bodies`` touch sensors."""
    touch = np.array([model.sensor_adr[model.sensor(f"touch_{k}").id] for k in range(n_bodies)], dtype=np.int64)
    return int(model.sensor_adr[model.sensor("object_pos").id]), touch


def finger_map(model: mujoco.MjModel, finger_geoms) -> np.ndarray:
    """``(ngeom,)`` finger index of each geom: ``finger_geoms[i]`` (an id or ids) belong to finger ``i``."""
    out = np.full(model.ngeom, -1, dtype=np.int64)
    for i, g in enumerate(finger_geoms):
        out[np.atleast_1d(np.asarray(g, dtype=np.int64))] = i  # a finger group may have no geom (a bare palm)
    return out


def finger_gaps(rig: Rig, data: mujoco.MjData | None = None, geoms=None, distmax: float = 0.1) -> np.ndarray:
    """Signed distance (m) from each finger to the object (> 0: a gap; ``distmax`` when farther).

    Parameters
    ----------
    data : mujoco.MjData, optional
        The state to measure (default: the initial configuration).
    geoms : sequence of int, optional
        Which finger geoms count (default: every geom of every finger); a finger without one of
        them gets ``nan``.
    """
    if data is None:
        data = mujoco.MjData(rig.model)
        mujoco.mj_forward(rig.model, data)
    finger = rig.finger_of_geom
    geoms = np.flatnonzero(finger >= 0) if geoms is None else np.asarray(geoms, dtype=np.int64)
    gaps = np.full(rig.n_fingers, np.inf)
    gaps[np.setdiff1d(np.arange(rig.n_fingers), finger[geoms])] = np.nan
    for g in geoms:
        for o in rig.object_geoms:
            d = mujoco.mj_geomDistance(rig.model, data, int(g), int(o), distmax, None)
            gaps[finger[g]] = min(gaps[finger[g]], d)
    return gaps
