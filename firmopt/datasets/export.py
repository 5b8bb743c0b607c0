"""Export grasp records for other benchmarks: the DexGraspBench / BODex replay format.

DexGraspBench (BODex's MuJoCo benchmark) replays one grasp per ``.npy`` file holding a dict with
the object (``obj_path``, ``obj_pose`` = position and quaternion ``w x y z``, ``obj_scale``) and
the hand's three servo stages ``pregrasp_qpos``, ``grasp_qpos``, ``squeeze_qpos``, each the
hand root's pose first (position, quaternion ``w x y z``, in the object's frame) followed by the
joint positions. :func:`export_dexgraspbench` writes ``DIR/<hand>/<object>/<k>.npy`` per record:

* the stages are the record's execution targets (:class:`firmopt.targets.ExecutionTargets`;
  computed from ``q``, ``palm_pose`` and the object's weight when the record has none);
* the joint positions are every joint of the hand in Pinocchio's order (couplings applied, so a
  mimic joint has its value), named by ``joint_names``;
* ``obj_path`` is the object's surface mesh, written once per object as
  ``DIR/objects/<object>.obj`` and named relative to ``DIR``; the mesh is in the object frame
  (our objects sit at their centre of mass, unscaled: ``obj_pose`` is the identity and
  ``obj_scale`` 1); ``firmopt_*`` keys carry the object id, the torques ``tau`` (actuated
  order), the contact forces and the grasp id.

A record without ``q`` or ``palm_pose`` is an error naming what it lacks (nothing is written for it).
"""

from __future__ import annotations

import dataclasses
import os
import re
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from ..geometry import rot_to_quat
from ..grasp import Grasp
from ..records import atomic_write_bytes
from ..targets import GRAVITY

__all__ = ["export_dexgraspbench", "dexgraspbench_entry", "FORMATS"]

FORMATS = ("dexgraspbench",)


def _stage(root_pose, q_full: np.ndarray) -> np.ndarray:
    return np.concatenate([root_pose.translation, rot_to_quat(root_pose.rotation), q_full])


def dexgraspbench_entry(grasp: Grasp, hand, obj, obj_path: str = "") -> dict[str, Any]:
    """The DexGraspBench dict of one grasp record (module docstring).

    ``obj`` gives the weight (only used when the record has no targets); ``obj_path`` is the
    object's mesh file as the replaying benchmark should find it.
    """
    from ..robots import execution_targets
    from ..robots.execution import require_pose

    require_pose(grasp, "the dexgraspbench export")
    targets = grasp.targets
    if targets is None:
        targets = execution_targets(hand, grasp, float(obj.mass) * GRAVITY)
        grasp = dataclasses.replace(grasp, targets=targets)
    root = hand.root_pose(grasp.palm_pose)
    return {
        "obj_path": str(obj_path),
        "obj_pose": np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]),
        "obj_scale": 1.0,
        "pregrasp_qpos": _stage(root, hand.q_full(targets.pregrasp_qpos)),
        "grasp_qpos": _stage(root, hand.q_full(targets.grasp_qpos)),
        "squeeze_qpos": _stage(root, hand.q_full(targets.squeeze_qpos)),
        "joint_names": np.array(hand.joint_names),
        "hand": hand.name,
        "firmopt_grasp_id": grasp.id,
        "firmopt_object_id": str(getattr(obj, "id", "") or grasp.object or ""),
        "firmopt_tau": targets.tau,
        "firmopt_forces": targets.forces,
    }


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name)


def export_dexgraspbench(grasps: Iterable[Grasp], out: str | os.PathLike, objects: Any = None) -> list[Path]:
    """Write every record as ``out/<hand>/<object>/<k>.npy`` (module docstring); returns the files.

    Parameters
    ----------
    grasps : iterable of Grasp
        Records with ``hand``, ``q`` and ``palm_pose``.
    out : path
        Output folder (created).
    objects : object, mapping or None
        The object of every grasp, a mapping id -> object, or None to rebuild each record's
        ``object`` id (:func:`firmopt.objects.from_id`): its mesh is written next to the grasps.

    Raises
    ------
    ValueError
        For a record without ``hand``, ``q`` or ``palm_pose`` (naming it and what it lacks), checked
        for every record before anything is written.
    """
    from .. import robots
    from ..objects import from_id
    from ..robots.execution import require_pose

    grasps = list(grasps)
    for g in grasps:
        if not isinstance(g, Grasp):
            raise ValueError(f"grasps must be firmopt.Grasp records, got {type(g).__name__}")
        if not g.hand:
            raise ValueError(f"the dexgraspbench export needs the record's hand; record {g.id!r} names none")
        require_pose(g, "the dexgraspbench export")
    hands: dict[str, Any] = {}
    cache: dict[str, Any] = {}

    def object_of(g: Grasp):
        if objects is not None and not isinstance(objects, dict):
            return objects
        if isinstance(objects, dict):
            if g.object not in objects:
                raise ValueError(f"record {g.id!r} names object {g.object!r}, which is not in objects= {sorted(objects)}")
            return objects[g.object]
        if not g.object:
            raise ValueError(f"record {g.id!r} has no object id, so its mesh cannot be exported; pass objects=")
        if g.object not in cache:
            cache[g.object] = from_id(g.object)
        return cache[g.object]

    out = Path(out)
    counts: dict[Path, int] = {}
    meshes: dict[str, str] = {}
    written = []
    for g in grasps:
        if g.hand not in hands:
            hands[g.hand] = robots.load(g.hand)
        hand = hands[g.hand]
        obj = object_of(g)
        name = _safe(getattr(obj, "id", "") or g.object or "object")
        if name not in meshes:
            mesh_file = out / "objects" / f"{name}.obj"
            mesh_file.parent.mkdir(parents=True, exist_ok=True)
            atomic_write_bytes(mesh_file, obj.mesh.export(file_type="obj").encode())
            meshes[name] = mesh_file.relative_to(out).as_posix()
        entry = dexgraspbench_entry(g, hand, obj, meshes[name])
        folder = out / _safe(hand.name) / name
        folder.mkdir(parents=True, exist_ok=True)
        k = counts.get(folder, 0)
        counts[folder] = k + 1
        path = folder / f"{k}.npy"
        np.save(path, entry, allow_pickle=True)
        written.append(path)
    return written
