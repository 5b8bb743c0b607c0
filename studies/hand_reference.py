"""How far are the hands' collision shapes from their reference descriptions? Fingertips first.

For every fingertip, rays from the contact-sphere centre within the pad cone (``pad_angle`` of
synthesis about the pad axis, 200 directions) meet the reference fingertip surface at ``t``; the
*pad deviation* is ``t - r`` (mm; > 0: the real pad lies outside our sphere, so the real finger
touches that much earlier). For every link with a reference mesh, the share of the reference
surface within 1 mm and 3 mm of that link's primitives and the median distance. References (read
from ``--hands-root``, the folder of the reference descriptions; never copied): LEAP's dex-urdf
(collision pads), the RealHand L6 ROS 2 description (visual meshes: its collision geometry is the
same meshes), the gymnasium-robotics Shadow MJCF (visual meshes; its distal collision capsules are
our fingertip spheres exactly); Allegro's shapes are its reference URDF's own (deviation 0).

    python -m firmopt.studies.hand_reference --hands-root DIR --out hand_reference
"""

from __future__ import annotations

import argparse
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

__all__ = ["main", "pad_deviation", "link_coverage", "reference_meshes", "shadow_meshes"]

URDFS = {"leap": ("leap_hand", "leap_hand_right.urdf", "collision"),
         "realhand_l6": ("realhand_l6", "realhand_l6_right.urdf", "visual")}
SHADOW_BODIES = {"index": "ffdistal", "middle": "mfdistal", "ring": "rfdistal", "little": "lfdistal",
                 "thumb": "thdistal"}


def _urdf_meshes(path: Path, kind: str) -> dict:
    """Each link's ``kind`` meshes (trimesh, link frame), concatenated."""
    import pinocchio as pin
    import trimesh

    out = {}
    for node in ET.parse(path).getroot().iter("link"):
        parts = []
        for elem in node.findall(kind):
            mesh = elem.find("geometry/mesh")
            if mesh is None:
                continue
            origin = elem.find("origin")
            xyz = [float(v) for v in (origin.get("xyz", "0 0 0") if origin is not None else "0 0 0").split()]
            rpy = [float(v) for v in (origin.get("rpy", "0 0 0") if origin is not None else "0 0 0").split()]
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = pin.rpy.rpyToMatrix(*rpy), xyz
            parts.append(trimesh.load(path.parent / mesh.get("filename"), force="mesh").apply_transform(T))
        if parts:
            out[node.get("name")] = trimesh.util.concatenate(parts)
    return out


def shadow_meshes(path: Path) -> dict:
    """Each body's visual meshes of the Shadow MJCF at ``path`` (trimesh, body frames; names without
    the ``robot0:`` prefix)."""
    import mujoco
    import trimesh

    m = mujoco.MjModel.from_xml_path(str(path))
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    out = {}
    for g in range(m.ngeom):
        if m.geom_type[g] != mujoco.mjtGeom.mjGEOM_MESH or m.geom_contype[g] != 0:  # visual meshes
            continue
        b, k = m.geom_bodyid[g], m.geom_dataid[g]
        Rb = d.xmat[b].reshape(3, 3)
        R, p = Rb.T @ d.geom_xmat[g].reshape(3, 3), Rb.T @ (d.geom_xpos[g] - d.xpos[b])
        v = m.mesh_vert[m.mesh_vertadr[k]:m.mesh_vertadr[k] + m.mesh_vertnum[k]]
        f = m.mesh_face[m.mesh_faceadr[k]:m.mesh_faceadr[k] + m.mesh_facenum[k]]
        out[m.body(b).name[len("robot0:"):]] = trimesh.Trimesh(v @ R.T + p, f, process=False)
    return out


def reference_meshes(name: str, root: Path) -> dict:
    """The reference description's meshes of ``name``, per link (link frames)."""
    if name == "shadow":
        return shadow_meshes(root / "shadow_hand" / "hand.xml")
    folder, file, kind = URDFS[name]
    return _urdf_meshes(root / folder / file, kind)


def _tip_in_link(hand, tip):
    """(link name, sphere centre, pad axis) of a fingertip in its link's frame."""
    import pinocchio as pin

    model = hand.model
    f = model.frames[model.getFrameId(tip.frame)]
    link = next(fr for fr in model.frames if fr.type == pin.FrameType.BODY and fr.parentJoint == f.parentJoint)
    M = link.placement.inverse() * f.placement
    return link.name, M.act(tip.offset), M.rotation @ tip.pad_axis


def _cone_directions(axis: np.ndarray, half_angle: float, n: int = 200) -> np.ndarray:
    """``n`` unit vectors spread over the cone of ``half_angle`` about ``axis`` (a Fibonacci cap)."""
    k = np.arange(n) + 0.5
    cos = 1.0 - k / n * (1.0 - np.cos(half_angle))
    phi = np.pi * (1 + 5 ** 0.5) * k
    sin = np.sqrt(1.0 - cos**2)
    local = np.column_stack([sin * np.cos(phi), sin * np.sin(phi), cos])
    helper = np.eye(3)[int(np.argmin(np.abs(axis)))]
    u = np.cross(axis, helper)
    u /= np.linalg.norm(u)
    return local @ np.array([u, np.cross(axis, u), axis])


def pad_deviation(hand, meshes: dict, half_angle: float) -> list[dict]:
    """Per fingertip: the pad deviation (mm) over the pad cone (median, min, max), or none when the
    reference has no mesh on its link or no ray meets it."""
    rows = []
    for tip in hand.fingertips:
        link, c, axis = _tip_in_link(hand, tip)
        row = {"hand": hand.name, "fingertip": tip.name, "link": link, "radius_mm": 1e3 * tip.radius}
        mesh = meshes.get(link)
        if mesh is not None:
            dirs = _cone_directions(axis, half_angle)
            locations, index, _ = mesh.ray.intersects_location(np.repeat(c[None], len(dirs), 0), dirs)
            t = np.full(len(dirs), np.nan)
            for i, loc in zip(index, locations):
                t[i] = np.nanmax([t[i], np.linalg.norm(loc - c)])
            dev = 1e3 * (t[np.isfinite(t)] - tip.radius)
            if dev.size:
                row.update(rays=int(dev.size), median_mm=float(np.median(dev)), min_mm=float(dev.min()),
                           max_mm=float(dev.max()))
        rows.append(row)
    return rows


def link_coverage(hand, meshes: dict, samples: int = 300) -> list[dict]:
    """Per reference link: share of its surface within 1 / 3 mm of the link's primitives, median (mm)."""
    import coal
    import trimesh

    model, rows = hand.model, []
    point, request = coal.Sphere(1e-9), coal.DistanceRequest()
    for link, mesh in sorted(meshes.items()):
        if not model.existFrame(link):
            continue
        frame = model.frames[model.getFrameId(link)]
        shapes = [s for s in hand.collision_shapes if model.frames[model.getFrameId(s.frame)].parentJoint == frame.parentJoint]
        if not shapes:
            continue
        pts = trimesh.sample.sample_surface(mesh, samples, seed=1)[0]
        gap = np.full(len(pts), np.inf)
        for s in shapes:
            M = frame.placement.inverse() * model.frames[model.getFrameId(s.frame)].placement * s.placement
            T = coal.Transform3s(M.rotation, M.translation)
            for k, p in enumerate(pts):
                d = coal.distance(s.geometry, T, point, coal.Transform3s(np.eye(3), p), request, coal.DistanceResult())
                gap[k] = min(gap[k], abs(d))
        rows.append({"hand": hand.name, "link": link, "within_1mm": float(np.mean(gap < 1e-3)),
                     "within_3mm": float(np.mean(gap < 3e-3)), "median_mm": float(1e3 * np.median(gap))})
    return rows


def main(argv: list[str] | None = None) -> int:
    import firmopt.robots as robots
    from firmopt.problems import DEFAULT_PAD_ANGLE
    from firmopt.records import write_table

    parser = argparse.ArgumentParser(prog="python -m firmopt.studies.hand_reference", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--hands-root", type=Path, required=True, help="folder of the reference hand descriptions")
    parser.add_argument("--hands", default="leap,realhand_l6,shadow")
    parser.add_argument("--out", type=Path, default=Path("hand_reference"), help="output stem (.md, .csv)")
    args = parser.parse_args(argv)
    pads, links = [], []
    for name in [h for h in args.hands.split(",") if h]:
        hand = robots.load(name)
        meshes = reference_meshes(name, args.hands_root)
        pads += pad_deviation(hand, meshes, DEFAULT_PAD_ANGLE)
        links += link_coverage(hand, meshes)
    md, _ = write_table(args.out.with_name(args.out.name + "_pads"), pads,
                        ("hand", "fingertip", "link", "radius_mm", "rays", "median_mm", "min_mm", "max_mm"),
                        title="Fingertip pads: reference surface minus contact sphere along the pad cone (mm)")
    print(md.read_text())
    md, _ = write_table(args.out.with_name(args.out.name + "_links"), links,
                        ("hand", "link", "within_1mm", "within_3mm", "median_mm"),
                        title="Reference link surfaces near the link's primitives")
    print(md.read_text())
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
