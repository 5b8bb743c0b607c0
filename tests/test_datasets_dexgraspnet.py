"""DexGraspNet importer: FK against MuJoCo, contacts on the mesh, COM frame, counts, policies, bad input.

The property tests run on two samples: the one the tests write in DexGraspNet's layout
(``_dexgraspnet_sample``, always) and the reference sample of the test assets, ``FIRMOPT_SHARED_ASSETS`` (through the
``shared_assets`` fixture: skipped, and counted in the run's one asset line, where it is absent).
The hand-checked bottle grasp and the whole-sample counts of NOTES.md need the reference sample.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull

from firmopt.datasets.dexgraspnet import (
    CRACK_CLOSING,
    DEFAULT_CONTACT_TOL,
    FINGERTIP_LINKS,
    ON_MESH_TOL,
    SKIP_REASONS,
    DexGraspNetError,
    DexGraspNetHand,
    euler_sxyz,
    load_dexgraspnet,
)
from firmopt.grasp import load_grasps, save_grasps

BOTTLE = "sem-Bottle-437678d4bc6be981c8724d5673a063a6"
MUG = "core-mug-8570d9a8d24cb0acbebd3c0c0c70fb03"
NOTES_COUNTS = {  # NOTES.md of the sample
    "core-mug-8570d9a8d24cb0acbebd3c0c0c70fb03": 246,
    "ddg-gd_banana_poisson_002": 205,
    "mujoco-Ecoforms_Plant_Plate_S11Turquoise": 236,
    "sem-Bottle-437678d4bc6be981c8724d5673a063a6": 248,
    "sem-Camera-7bff4fd4dc53de7496dece3f86cb5dd5": 206,
}


@dataclass(frozen=True)
class Case:
    """A sample to run the property tests on, and what is known about it independently."""

    root: Path
    counts: dict  # records per object code
    skipped: dict | None  # skips by reason (None: not known in advance)
    fk_cases: tuple  # (code, index) checked against MuJoCo's FK
    first: str  # the object code of the single-object tests
    second: str

    @property
    def mjcf(self) -> Path:
        return self.root / "mjcf" / "shadow_hand_wrist_free.xml"

    def records(self, code):
        return np.load(self.root / "data" / "dataset" / f"{code}.npy", allow_pickle=True)

    def mesh_file(self, code) -> Path:
        return self.root / "data" / "meshdata" / code / "coacd" / "decomposed.obj"


@pytest.fixture(scope="module", params=["generated", "reference"])
def case(request, dexgraspnet_sample):
    if request.param == "generated":
        s = dexgraspnet_sample
        return Case(s.root, s.counts, s.skipped, ((s.codes[0], 0), (s.codes[1], 3)), s.codes[1], s.codes[0])
    root = request.getfixturevalue("shared_assets") / "dexgraspnet_sample"
    return Case(root, NOTES_COUNTS, None, ((BOTTLE, 0), (MUG, 7)), BOTTLE, MUG)


@pytest.fixture(scope="module")
def reference(shared_assets):
    """The reference sample (the hand-checked numbers are about it)."""
    return Case(shared_assets / "dexgraspnet_sample", NOTES_COUNTS, None, ((BOTTLE, 0), (MUG, 7)), BOTTLE, MUG)


@pytest.fixture(scope="module")
def pool(case):
    return load_dexgraspnet(case.root)


# -- independent references ------------------------------------------------------------------


def _rot(axis, a):
    c, s = np.cos(a), np.sin(a)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    R = np.eye(3)
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    return R


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-np.pi, np.pi), min_size=3, max_size=3))
def test_euler_sxyz_is_static_xyz(angles):
    rx, ry, rz = angles
    np.testing.assert_allclose(euler_sxyz(angles), _rot(2, rz) @ _rot(1, ry) @ _rot(0, rx), atol=1e-12)


def test_euler_rejects_bad_input():
    with pytest.raises(ValueError, match="angles"):
        euler_sxyz([0.0, np.nan, 0.0])
    with pytest.raises(ValueError, match="angles"):
        euler_sxyz([0.0, 1.0])


def _mujoco_hand(mjcf, qpos):
    """MuJoCo model of the same MJCF with the palm mounted at the record's wrist pose.

    The XML text is patched only where MuJoCo rejects it (the obsolete ``apirate``, the unused mesh
    assets, actuators/sensors of the removed wrist joints); the wrist pose is given to MuJoCo as
    ``pos`` + ``euler`` with ``eulerseq="XYZ"`` (extrinsic x-y-z), so MuJoCo also checks the
    Euler convention.
    """
    import mujoco

    x = Path(mjcf).read_text()
    x = x.replace('apirate="200" ', "")
    x = re.sub(r"<mesh [^>]*/>\s*", "", x)
    x = re.sub(r'<general name="robot0:A_WRJ[^>]*/>\s*', "", x)
    x = re.sub(r'<jointpos joint="robot0:WRJ[^>]*/>\s*', "", x)
    x = x.replace('<compiler angle="radian"', '<compiler angle="radian" eulerseq="XYZ"')
    pos = " ".join(repr(float(qpos[k])) for k in ("WRJTx", "WRJTy", "WRJTz"))
    eul = " ".join(repr(float(qpos[k])) for k in ("WRJRx", "WRJRy", "WRJRz"))
    x = x.replace('<body name="robot0:palm">', f'<body name="mount" pos="{pos}" euler="{eul}"><body name="robot0:palm">', 1)
    x = x.replace("</worldbody>", "</body></worldbody>")
    m = mujoco.MjModel.from_xml_string(x)
    d = mujoco.MjData(m)
    for name, v in qpos.items():
        if name.startswith("robot0:"):
            d.qpos[m.jnt_qposadr[m.joint(name).id]] = v
    mujoco.mj_kinematics(m, d)
    return m, d


@pytest.mark.parametrize("which", [0, 1])
def test_fingertips_match_mujoco_fk(case, pool, which):
    """The hand-checked grasps: every fingertip candidate and the palm pose against MuJoCo's FK."""
    code, index = case.fk_cases[which]
    rec = case.records(code)[index]
    _, d = _mujoco_hand(case.mjcf, rec["qpos"])
    hand = DexGraspNetHand.load(case.mjcf)
    g = next(g for g in pool if g.id == f"dexgraspnet/{code}/{index}")
    com = np.asarray(g.provenance["conversion"]["com_in_mesh_frame"])
    palm = d.body("robot0:palm")
    np.testing.assert_allclose(g.palm_pose[:3, :3], palm.xmat.reshape(3, 3), atol=1e-9)
    np.testing.assert_allclose(g.palm_pose[:3, 3] + com, palm.xpos, atol=1e-9)
    for f, link in enumerate(FINGERTIP_LINKS):
        b = d.body(link)
        mj = hand.candidates[f] @ b.xmat.reshape(3, 3).T + b.xpos  # all candidates, mesh frame
        ours = hand.fingertip_candidates(hand.hand.data(), g.q, g.palm_pose)[f] + com
        np.testing.assert_allclose(ours, mj, atol=1e-9)
        np.testing.assert_allclose(np.asarray(g.meta["tip_points"])[f] + com, mj[g.meta["tip_candidate"][f]], atol=1e-9)


def _distance_to_convex(H, x):
    """Euclidean distance from x to the polytope {y : A y + b <= 0} (H = [A | b]): a 3-variable QP."""
    import qpsolvers

    y = qpsolvers.solve_qp(np.eye(3), -x, G=H[:, :3], h=-H[:, 3], solver="quadprog")
    return float(np.linalg.norm(y - x))


def test_hand_checked_bottle_grasp(reference):
    """Bottle grasp 0, checked by hand against MuJoCo FK and exact distances to the convex pieces.

    All 50 fingertip candidates (MuJoCo FK) lie outside the object, so their distance to the union
    is the smallest distance to a convex piece (a small QP each). To the raw CoACD pieces the chosen
    candidates [2, 9, 9, 8, 1] are 0.597, 0.349, 8.422, 3.282, 1.406 mm away; the importer's solid
    is the pieces grown by CRACK_CLOSING (28.5 um at this scale), so its distances are that much
    smaller. The ring finger is 8.4 mm off the surface: kept with a flag (default policy).
    """
    pool = load_dexgraspnet(reference.root, objects=[BOTTLE], max_per_object=1)
    g = next(g for g in pool if g.id == f"dexgraspnet/{BOTTLE}/0")
    s = g.meta["scale"]
    assert g.contact_names == FINGERTIP_LINKS
    assert g.meta["tip_candidate"] == [2, 9, 9, 8, 1]
    dist = np.asarray(g.meta["tip_distance"])
    raw = _Pieces(reference.mesh_file(BOTTLE))
    grow = CRACK_CLOSING * raw.extent
    np.testing.assert_allclose((dist + grow * s) * 1000, [0.597, 0.349, 8.422, 3.282, 1.406], atol=1e-3)
    assert g.meta["off_surface"] == ["robot0:rfdistal"] and g.meta["flags"] == ["fingertip off the surface"]
    # the projection moved each fingertip by exactly its distance, against the inward normal
    moved = np.asarray(g.meta["tip_points"]) - g.contacts.points
    np.testing.assert_allclose(moved, dist[:, None] * -g.contacts.normals, atol=1e-9)

    rec = reference.records(BOTTLE)[0]
    _, d = _mujoco_hand(reference.mjcf, rec["qpos"])
    hand = DexGraspNetHand.load(reference.mjcf)
    grown = _Pieces(reference.mesh_file(BOTTLE), grow)
    for f, link in enumerate(FINGERTIP_LINKS):
        b = d.body(link)
        x = (hand.candidates[f] @ b.xmat.reshape(3, 3).T + b.xpos) / s
        assert np.all(grown.offsets(x).min(axis=1) > 0), link  # all outside
        sd = s * np.array([min(_distance_to_convex(H, xi) for H in grown.H) for xi in x])
        assert int(np.argmin(sd)) == g.meta["tip_candidate"][f], link
        assert abs(sd.min() - dist[f]) < 1e-8, link


# -- geometry of the imported contacts -------------------------------------------------------


class _Pieces:
    """The convex pieces of a decomposed.obj as half-spaces (an independent description of the union).

    ``grow`` pushes every face out by that distance (file units), as the importer does to close cracks.
    """

    def __init__(self, path, grow=0.0):
        mesh = trimesh.load(path, force="mesh", process=False)
        self.pieces = mesh.split(only_watertight=False)
        self.H = [ConvexHull(p.vertices).equations - [0, 0, 0, grow] for p in self.pieces]
        self.extent = float(np.ptp(mesh.vertices, axis=0).max())

    def offsets(self, x):
        """(n, pieces): max facet offset of each point in each piece (< 0 strictly inside)."""
        return np.stack([(x @ H[:, :3].T + H[:, 3]).max(axis=1) for H in self.H], axis=1)

    def com(self):
        v = np.array([p.volume for p in self.pieces])
        return (v[:, None] * np.array([p.center_mass for p in self.pieces])).sum(0) / v.sum()


def test_contacts_lie_on_the_scaled_mesh_with_inward_normals(case, pool):
    for code in sorted(case.counts):
        _check_contacts_on_mesh(case, pool, code)


def _check_contacts_on_mesh(case, pool, code):
    raw = _Pieces(case.mesh_file(code))
    grow = CRACK_CLOSING * raw.extent
    grown = _Pieces(case.mesh_file(code), grow)
    grasps = [g for g in pool if g.object == f"dexgraspnet:{code}"]
    assert grasps
    for g in grasps:
        s = g.meta["scale"]
        com = np.asarray(g.provenance["conversion"]["com_in_mesh_frame"])
        assert g.provenance["conversion"]["piece_growth"] == pytest.approx(grow * s)
        x = (g.contacts.points + com) / s  # file units
        # on the boundary of the union of the grown pieces: in the closure of one, inside none
        off = grown.offsets(x).min(axis=1) * s  # metres (facet normals are unit)
        assert np.all(np.abs(off) <= ON_MESH_TOL), g.id
        # and within the growth of the decomposition's own surface
        assert np.all(np.abs(raw.offsets(x).min(axis=1)) <= grow * (1 + 1e-6)), g.id
        # inward normals: a step of 0.1 mm along n enters the object, against n leaves it
        step = 1e-4 / s
        assert np.all(grown.offsets(x + step * g.contacts.normals).min(axis=1) < 0), g.id
        assert np.all(grown.offsets(x - step * g.contacts.normals).min(axis=1) > 0), g.id


@pytest.mark.parametrize("which", [0, 1])
def test_torques_are_about_the_centre_of_mass(case, pool, which):
    """Object frame at the COM of the scaled object: center 0, COM offset = volume-weighted piece COM.

    The pieces' own COM (their overlaps are ~1e-5 of the volume) differs from the COM of the
    crack-closed solid by the growth of the pieces (~1e-4 file units)."""
    code = (case.first, case.second)[which]
    pieces = _Pieces(case.mesh_file(code))
    com_file = pieces.com()  # overlaps of the pieces are ~1e-5 of the volume
    assert np.linalg.norm(com_file) > 0.05  # the mesh origin is not the COM: the test can fail
    for g in [g for g in pool if g.object == f"dexgraspnet:{code}"][:20]:
        s = g.meta["scale"]
        np.testing.assert_array_equal(g.contacts.center, np.zeros(3))
        np.testing.assert_allclose(g.provenance["conversion"]["com_in_mesh_frame"], s * com_file, atol=3e-4 * s)
        # the wrench basis' torque rows are (p - COM) x f in the mesh frame
        W = g.contacts.basis(n_edges=4).W(0.5)
        p_mesh = g.contacts.points + s * com_file
        f = W[:3]
        r = np.repeat(p_mesh - s * com_file, 4, axis=0)
        np.testing.assert_allclose(W[3:], np.cross(r, f.T).T, atol=1e-7 * s)


# -- the whole sample ------------------------------------------------------------------------


def test_whole_sample_counts(case, pool):
    rep = pool.report
    assert rep.records == sum(case.counts.values())
    assert rep.imported == len(pool)
    assert rep.imported + len(rep.skips) == rep.records
    for code, n in case.counts.items():
        e = rep.per_object[f"dexgraspnet:{code}"]
        assert e["records"] == n and e["imported"] + sum(e["skipped"].values()) == n
    assert set(rep.skipped_by_reason()) <= set(SKIP_REASONS)
    if case.skipped is None:  # the reference sample (1141 records in NOTES.md)
        assert rep.records == 1141 and len(pool) > 1100  # nearly every grasp has a fingertip on the mesh
    else:  # the generated one: every skip made on purpose, for its reason
        assert rep.skipped_by_reason() == case.skipped
    ids = [g.id for g in pool]
    assert len(set(ids)) == len(ids)


def test_flags_agree_with_distances(pool):
    n_flagged = 0
    for g in pool:
        off = np.abs(np.asarray(g.meta["tip_distance"])) > DEFAULT_CONTACT_TOL
        assert g.meta["off_surface"] == [FINGERTIP_LINKS[i] for i in np.flatnonzero(off)]
        assert (g.meta["flags"] == ["fingertip off the surface"]) == bool(off.any())
        assert g.contacts.n == 5
        n_flagged += bool(off.any())
    assert n_flagged == pool.report.flags["fingertip off the surface"] > 0
    for s in pool.report.skips:
        assert s.reason in SKIP_REASONS
        assert f"grasp {s.index}" in str(s) and s.file.endswith(".npy")


def test_pool_round_trips_through_jsonl(pool, tmp_path):
    path = save_grasps(tmp_path / "pool.jsonl", pool[:50])
    back = load_grasps(path)
    assert [g.id for g in back] == [g.id for g in pool[:50]]
    for a, b in zip(back, pool[:50]):
        np.testing.assert_array_equal(a.contacts.points, b.contacts.points)
        # ContactSet re-normalizes normals and tangents when a record is read back
        np.testing.assert_allclose(a.contacts.normals, b.contacts.normals, atol=1e-15)
        np.testing.assert_allclose(a.contacts.tx, b.contacts.tx, atol=1e-15)
        np.testing.assert_array_equal(a.q, b.q)
        np.testing.assert_array_equal(a.palm_pose, b.palm_pose)
        assert a.meta["tip_candidate"] == b.meta["tip_candidate"]


def test_policies_drop_and_omit(case, pool):
    flagged = {g.id for g in pool if g.meta["flags"]}
    drop = load_dexgraspnet(case.root, objects=[case.first], off_surface="drop")
    omit = load_dexgraspnet(case.root, objects=[case.first], off_surface="omit")
    bottle = [g for g in pool if g.object == f"dexgraspnet:{case.first}"]
    assert flagged & {g.id for g in bottle}  # the policies have something to act on
    assert {g.id for g in drop} == {g.id for g in bottle} - flagged
    assert drop.report.skipped_by_reason().get("fingertip off the surface", 0) == len(flagged & {g.id for g in bottle})
    by_id = {g.id: g for g in bottle}
    assert [g.id for g in omit] == [g.id for g in bottle]
    for g in omit:
        full = by_id[g.id]
        keep = [i for i, n in enumerate(FINGERTIP_LINKS) if n not in full.meta["off_surface"]]
        assert g.contact_names == tuple(FINGERTIP_LINKS[i] for i in keep)
        np.testing.assert_array_equal(g.contacts.points, full.contacts.points[keep])


def test_max_per_object_and_tolerance(case):
    small = load_dexgraspnet(case.root, objects=[case.first, case.second], max_per_object=4, contact_tol=0.02)
    assert small.report.records == 8
    assert [g.id for g in small][:4] == [f"dexgraspnet/{case.first}/{k}" for k in range(4)]
    assert all(np.all(np.abs(g.meta["tip_distance"]) <= 0.02) for g in small if not g.meta["flags"])


# -- bad input -------------------------------------------------------------------------------


def _fake_root(sample, tmp_path, records, code=None, mesh: Path | None = None):
    """A DexGraspNet root with our own grasp file and the sample's hand (and mesh, unless given)."""
    code = code or sample.codes[0]
    root = tmp_path / "dgn"
    (root / "data" / "dataset").mkdir(parents=True)
    np.save(root / "data" / "dataset" / f"{code}.npy", np.array(records, dtype=object), allow_pickle=True)
    mdir = root / "data" / "meshdata" / code / "coacd"
    mdir.mkdir(parents=True)
    if mesh is None:
        (mdir / "decomposed.obj").symlink_to(sample.mesh_file(code))
    elif mesh.exists():
        (mdir / "decomposed.obj").symlink_to(mesh)
    (root / "mjcf").symlink_to(sample.root / "mjcf")
    return root


def _good(sample, k=0):
    rec = sample.records(sample.codes[0])[k]
    return {"qpos": dict(rec["qpos"]), "scale": rec["scale"]}


def test_missing_files_name_the_path(dexgraspnet_sample, tmp_path):
    with pytest.raises(FileNotFoundError, match="nowhere"):
        load_dexgraspnet(tmp_path / "nowhere")
    root = _fake_root(dexgraspnet_sample, tmp_path, [_good(dexgraspnet_sample)], mesh=tmp_path / "missing.obj")
    with pytest.raises(FileNotFoundError, match=r"decomposed\.obj") as exc:
        load_dexgraspnet(root)
    assert f"{dexgraspnet_sample.codes[0]}.npy" in str(exc.value)
    (root / "mjcf").unlink()
    with pytest.raises(FileNotFoundError, match=r"hand model not found.*shadow_hand_wrist_free\.xml"):
        load_dexgraspnet(root)


def test_unknown_and_missing_qpos_keys_raise_with_file_and_index(dexgraspnet_sample, tmp_path):
    bad = _good(dexgraspnet_sample, 1)
    bad["qpos"]["robot0:WRJ1"] = 0.0
    root = _fake_root(dexgraspnet_sample, tmp_path, [_good(dexgraspnet_sample, 0), bad])
    with pytest.raises(DexGraspNetError, match=r"grasp 1: qpos keys .* unknown \['robot0:WRJ1'\]") as exc:
        load_dexgraspnet(root)
    assert f"{dexgraspnet_sample.codes[0]}.npy" in str(exc.value)
    missing = _good(dexgraspnet_sample, 2)
    del missing["qpos"]["WRJRz"]
    root2 = _fake_root(dexgraspnet_sample, tmp_path / "b", [missing])
    with pytest.raises(DexGraspNetError, match=r"grasp 0: .*missing \['WRJRz'\]"):
        load_dexgraspnet(root2)


def test_malformed_records_raise(dexgraspnet_sample, tmp_path):
    root = _fake_root(dexgraspnet_sample, tmp_path, [_good(dexgraspnet_sample), {"pose": [1, 2, 3]}])
    with pytest.raises(DexGraspNetError, match=r"grasp 1: expected a dict with 'qpos' and 'scale'"):
        load_dexgraspnet(root)
    root2 = tmp_path / "c"
    _fake_root(dexgraspnet_sample, root2, [_good(dexgraspnet_sample)])
    (root2 / "dgn" / "data" / "dataset" / f"{dexgraspnet_sample.codes[0]}.npy").write_bytes(b"not numpy")
    with pytest.raises(DexGraspNetError, match="not a readable numpy file"):
        load_dexgraspnet(root2 / "dgn")


def test_nan_and_bad_scale_are_counted_skips(dexgraspnet_sample, tmp_path):
    nan = _good(dexgraspnet_sample, 1)
    nan["qpos"]["robot0:FFJ2"] = float("nan")
    neg = _good(dexgraspnet_sample, 2)
    neg["scale"] = -0.1
    root = _fake_root(dexgraspnet_sample, tmp_path, [_good(dexgraspnet_sample, 0), nan, neg, _good(dexgraspnet_sample, 3)])
    out = load_dexgraspnet(root)
    assert [g.id for g in out] == [f"dexgraspnet/{dexgraspnet_sample.codes[0]}/0", f"dexgraspnet/{dexgraspnet_sample.codes[0]}/3"]
    skips = {s.index: s for s in out.report.skips}
    assert skips[1].reason == "non-finite qpos or scale" and "robot0:FFJ2" in skips[1].detail
    assert skips[2].reason == "scale not positive"
    assert out.report.records == 4


def test_mesh_that_does_not_match_the_records(dexgraspnet_sample, tmp_path):
    """A mesh the hand never touches: every grasp is a counted skip, none is imported."""
    far = trimesh.creation.box(extents=[0.2, 0.2, 0.2])
    far.apply_translation([5.0, 0.0, 0.0])
    path = tmp_path / "far.obj"
    far.export(path)
    root = _fake_root(dexgraspnet_sample, tmp_path, [_good(dexgraspnet_sample, k) for k in range(5)], mesh=path)
    out = load_dexgraspnet(root)
    assert len(out) == 0
    assert out.report.skipped_by_reason() == {"no fingertip on the mesh": 5}


def test_invalid_arguments(dexgraspnet_sample, tmp_path):
    with pytest.raises(ValueError, match="off_surface"):
        load_dexgraspnet(dexgraspnet_sample.root, off_surface="keep")
    with pytest.raises(ValueError, match="contact_tol"):
        load_dexgraspnet(dexgraspnet_sample.root, contact_tol=-1.0)
    with pytest.raises(ValueError, match="max_per_object"):
        load_dexgraspnet(dexgraspnet_sample.root, max_per_object=0)
    with pytest.raises(ValueError, match="no grasp file.*available"):
        load_dexgraspnet(dexgraspnet_sample.root, objects=["sem-Nothing"])


def test_unreadable_mesh_names_the_file(dexgraspnet_sample, tmp_path):
    bad = tmp_path / "garbage.obj"
    bad.write_text("this is not a mesh\n")
    root = _fake_root(dexgraspnet_sample, tmp_path, [_good(dexgraspnet_sample)], mesh=bad)
    with pytest.raises(DexGraspNetError, match=r"decomposed\.obj: (the mesh has no faces|cannot read the mesh)"):
        load_dexgraspnet(root)
