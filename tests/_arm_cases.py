"""Shared check of the arm tests: the Panda's own collision meshes, placed independently of the
capsule proxies synthesis and the reachability gate use."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from firmopt.robots.description import package_file


def mesh_lowest_z(assembly, q_act) -> float:
    """Lowest world z of the Panda's collision meshes (links 1-7, the package's STL files), with the
    vertices placed by Pinocchio, independent of the capsule proxies the gate uses."""
    import trimesh

    model, data = assembly.hand.model, assembly.hand.data()
    pin.framesForwardKinematics(model, data, assembly.hand.q_full(q_act))
    meshes = Path(package_file("example-robot-data", "robots/panda_description/urdf/panda.urdf")).parents[1]
    low = np.inf
    for link in range(1, 8):
        vertices = np.asarray(trimesh.load(meshes / "meshes" / "collision" / f"link{link}.stl", force="mesh").vertices)
        M = assembly.base_pose * data.oMf[model.getFrameId(f"panda_link{link}")]
        low = min(low, float((vertices @ M.rotation.T + M.translation)[:, 2].min()))
    return low
