"""A small DexGraspNet sample the tests write themselves, in DexGraspNet's own layout.

``write_sample(root)`` lays out what the importer reads from a DexGraspNet checkout:

- ``mjcf/shadow_hand_wrist_free.xml``: a Shadow-like hand with DexGraspNet's body and joint names
  (``robot0:palm`` the root, 22 revolute joints ``robot0:FFJ3 .. robot0:THJ0``), capsule links;
- ``mjcf/contact_points.json``: contact candidates per ``<link>_child`` frame;
- ``data/meshdata/<code>/coacd/decomposed.obj``: the object as convex pieces in one OBJ (two boxes that
  touch, CoACD-style; one faceted ball), its origin away from the centre of mass;
- ``data/dataset/<code>.npy``: a pickled object array of ``{"qpos": {...}, "scale": s}`` dicts.

The grasps are made with MuJoCo's forward kinematics (not the importer's Pinocchio): random joint
angles and wrist rotations, and the wrist translation chosen so that one fingertip candidate sits
within 1 mm of a known surface point of the scaled object, far from its edges. The pad candidates
of a finger lie within 3.6 mm of each other, so every such grasp has a fingertip touching (within the
importer's 5 mm default). Three records at the end of the first object's file are made to be skipped
for known reasons: a NaN joint, a negative scale, and a hand 5 m away from the object.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

FINGERS = ("ff", "mf", "rf", "lf")
# (body, joint, axis, range, position in the parent) per finger chain, after the palm
_LENGTHS = {"proximal": 0.045, "middle": 0.025, "distal": 0.026}
_KNUCKLE_X = {"ff": 0.033, "mf": 0.011, "rf": -0.011, "lf": -0.033}
_PAD = [[-0.0015, -0.008, 0.010], [0.0015, -0.008, 0.010], [-0.0015, -0.008, 0.012], [0.0015, -0.008, 0.012],
        [0.0, -0.008, 0.011]]
_KNOB = '<geom type="sphere" size="0.006"/>'  # bodies without a link of their own need a mass
SKIPPED = {"non-finite qpos or scale": 1, "scale not positive": 1, "no fingertip on the mesh": 1}


def _capsule(length: float, radius: float = 0.009) -> str:
    return f'<geom type="capsule" fromto="0 0 0 0 0 {length}" size="{radius}"/>'


def _joint(name: str, axis: str, lo: float, hi: float) -> str:
    return f'<joint name="robot0:{name}" pos="0 0 0" axis="{axis}" range="{lo} {hi}"/>'


def _finger(f: str) -> str:
    flex = "1 0 0"
    chain = (
        f'<body name="robot0:{f}knuckle" pos="0 0 {0.070 if f == "lf" else 0.095}">'
        + _joint(f"{f.upper()}J3", "0 1 0", -0.349, 0.349) + _KNOB
        + f'<body name="robot0:{f}proximal">' + _joint(f"{f.upper()}J2", flex, 0, 1.571) + _capsule(_LENGTHS["proximal"])
        + f'<body name="robot0:{f}middle" pos="0 0 {_LENGTHS["proximal"]}">' + _joint(f"{f.upper()}J1", flex, 0, 1.571)
        + _capsule(_LENGTHS["middle"])
        + f'<body name="robot0:{f}distal" pos="0 0 {_LENGTHS["middle"]}">' + _joint(f"{f.upper()}J0", flex, 0, 1.571)
        + _capsule(_LENGTHS["distal"], 0.008)
        + "</body></body></body></body>"
    )
    if f == "lf":
        return (f'<body name="robot0:lfmetacarpal" pos="{_KNUCKLE_X[f]} 0 0.025">'
                + _joint("LFJ4", "0.570977 0 0.820966", 0, 0.785) + _KNOB + chain + "</body>")
    return chain.replace(f'<body name="robot0:{f}knuckle" pos="0 0 0.095">',
                         f'<body name="robot0:{f}knuckle" pos="{_KNUCKLE_X[f]} 0 0.095">', 1)


def _thumb() -> str:
    return (
        '<body name="robot0:thbase" pos="0.034 -0.009 0.029">' + _joint("THJ4", "0 0 -1", -1.047, 1.047) + _KNOB
        + '<body name="robot0:thproximal">' + _joint("THJ3", "1 0 0", 0, 1.222) + _capsule(0.038)
        + '<body name="robot0:thhub" pos="0 0 0.038">' + _joint("THJ2", "1 0 0", -0.209, 0.209) + _KNOB
        + '<body name="robot0:thmiddle">' + _joint("THJ1", "0 1 0", -0.524, 0.524) + _capsule(0.032)
        + '<body name="robot0:thdistal" pos="0 0 0.032">' + _joint("THJ0", "0 1 0", -1.571, 0) + _capsule(0.026, 0.008)
        + "</body></body></body></body></body>"
    )


def mjcf_text() -> str:
    """The generated hand (22 revolute joints under ``robot0:palm``)."""
    body = "".join(_finger(f) for f in FINGERS) + _thumb()
    return (
        '<mujoco model="generated_shadow">\n<compiler angle="radian" />\n<worldbody>\n'
        '<body name="robot0:palm">'
        '<geom type="box" pos="0 0 0.05" size="0.045 0.01 0.05"/>'
        f"{body}</body>\n</worldbody>\n</mujoco>\n"
    )


def contact_points() -> dict[str, list]:
    table: dict[str, list] = {"robot0:palm": []}
    for f in (*FINGERS, "th"):
        if f != "th":
            table[f"robot0:{f}proximal_child"] = [[0.0, -0.009, z] for z in (0.01, 0.02, 0.03)]
        table[f"robot0:{f}distal_child"] = _PAD
    return table


@dataclass
class _Shape:
    """One object: its convex pieces (file units) and where the tests put fingertips on it."""

    pieces: list
    point: object  # rng -> (surface point, outward normal), file units, far from edges

    def mesh(self) -> trimesh.Trimesh:
        return trimesh.util.concatenate(self.pieces)


def _blocks() -> _Shape:
    a = trimesh.creation.box(extents=(1.0, 0.6, 0.5))
    a.apply_translation((0.25, 0.1, 0.0))
    b = trimesh.creation.box(extents=(0.4, 0.4, 0.4))
    b.apply_translation((0.25, 0.1, 0.45))  # rests on a's top face (the pieces touch)

    def point(rng):  # on a's face x = -0.25, at least 0.1 from its edges and away from b
        return np.array([-0.25, rng.uniform(0.0, 0.2), rng.uniform(-0.1, 0.1)]), np.array([-1.0, 0.0, 0.0])

    return _Shape([a, b], point)


def _ball() -> _Shape:
    center = np.array([0.1, -0.2, 0.05])
    ball = trimesh.creation.icosphere(subdivisions=3, radius=0.5)
    ball.apply_translation(center)

    def point(rng):
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        return center + 0.5 * n, n

    return _Shape([ball], point)


SHAPES = {"gen-blocks": _blocks, "gen-ball": _ball}


def _mujoco_tips(model, data, joint_names, q, table) -> dict[str, np.ndarray]:
    """Distal-pad candidates (palm frame) by MuJoCo's kinematics: the generator's own FK."""
    import mujoco

    for name, v in zip(joint_names, q):
        data.qpos[model.jnt_qposadr[model.joint(name).id]] = v
    mujoco.mj_kinematics(model, data)
    out = {}
    for f in (*FINGERS, "th"):
        b = data.body(f"robot0:{f}distal")
        out[f] = np.asarray(table[f"robot0:{f}distal_child"]) @ b.xmat.reshape(3, 3).T + b.xpos
    return out


@dataclass
class Sample:
    """Where a written sample is and what it holds (records per object code, skips by reason)."""

    root: Path
    counts: dict[str, int]
    skipped: dict[str, int] = field(default_factory=lambda: dict(SKIPPED))

    @property
    def mjcf(self) -> Path:
        return self.root / "mjcf" / "shadow_hand_wrist_free.xml"

    @property
    def codes(self) -> list[str]:
        return sorted(self.counts)

    def records(self, code: str) -> np.ndarray:
        return np.load(self.root / "data" / "dataset" / f"{code}.npy", allow_pickle=True)

    def mesh_file(self, code: str) -> Path:
        return self.root / "data" / "meshdata" / code / "coacd" / "decomposed.obj"


def write_sample(root: Path, per_object: int = 10, seed: int = 0) -> Sample:
    """Write the sample under ``root`` (see the module docstring) and describe it."""
    import mujoco

    root = Path(root)
    (root / "mjcf").mkdir(parents=True, exist_ok=True)
    (root / "mjcf" / "shadow_hand_wrist_free.xml").write_text(mjcf_text())
    table = contact_points()
    (root / "mjcf" / "contact_points.json").write_text(json.dumps(table, indent=1))
    model = mujoco.MjModel.from_xml_string(mjcf_text())
    data = mujoco.MjData(model)
    joints = [model.joint(j).name for j in range(model.njnt)]
    lo, hi = model.jnt_range[:, 0], model.jnt_range[:, 1]
    rng = np.random.default_rng(seed)
    counts = {}
    for o, (code, make) in enumerate(SHAPES.items()):
        shape = make()
        mdir = root / "data" / "meshdata" / code / "coacd"
        mdir.mkdir(parents=True, exist_ok=True)
        shape.mesh().export(mdir / "decomposed.obj")
        records = []
        for k in range(per_object):
            q = rng.uniform(lo, hi)
            R = Rotation.random(random_state=rng)
            s = float(rng.choice([0.06, 0.08, 0.1]))
            tips = _mujoco_tips(model, data, joints, q, table)
            finger = (*FINGERS, "th")[k % 5]
            p, n = shape.point(rng)
            t = s * p + rng.uniform(-1e-3, 1e-3) * n - R.as_matrix() @ tips[finger][4]
            qpos = {name: float(v) for name, v in zip(joints, q)}
            qpos.update(dict(zip(("WRJTx", "WRJTy", "WRJTz"), map(float, t))))
            qpos.update(dict(zip(("WRJRx", "WRJRy", "WRJRz"), map(float, R.as_euler("xyz")))))
            records.append({"qpos": qpos, "scale": s})
        if o == 0:  # the known skips, at the end of the file
            nan = {"qpos": dict(records[0]["qpos"]), "scale": records[0]["scale"]}
            nan["qpos"]["robot0:FFJ2"] = float("nan")
            neg = {"qpos": dict(records[1]["qpos"]), "scale": -0.1}
            far = {"qpos": dict(records[2]["qpos"]), "scale": records[2]["scale"]}
            far["qpos"]["WRJTx"] += 5.0
            records += [nan, neg, far]
        ddir = root / "data" / "dataset"
        ddir.mkdir(parents=True, exist_ok=True)
        arr = np.empty(len(records), dtype=object)
        arr[:] = records
        np.save(ddir / f"{code}.npy", arr, allow_pickle=True)
        counts[code] = len(records)
    return Sample(root, counts)
