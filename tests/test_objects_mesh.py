"""Mesh objects: loading, repair choices, mass properties, exact SDF, CasADi back ends, YCB loader."""

from __future__ import annotations

from pathlib import Path

from conftest import SHARED_ASSETS
import casadi as ca
import numpy as np
import pytest
import trimesh

import firmopt.objects as fo_obj
from firmopt.objects import Mesh
from firmopt.objects.mesh import MeshError
from firmopt.objects.sdf import MeshDistanceField, _barycentric, _project_onto_triangles

YCB = SHARED_ASSETS / "ycb"
needs_ycb = pytest.mark.usefixtures("shared_assets")  # skipped (and counted) where the assets are absent


@pytest.fixture(autouse=True)
def _private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("FIRMOPT_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("FIRMOPT_DATA_DIR", str(tmp_path / "data"))  # no default YCB folder


def write(mesh: trimesh.Trimesh, path: Path) -> Path:
    mesh.export(path)
    return path


def annulus() -> trimesh.Trimesh:
    """A thick ring: concave (its hole), with sharp rims — exercises edge and vertex signs."""
    return trimesh.creation.annulus(r_min=0.02, r_max=0.04, height=0.03, sections=48)


# -- loading and mass properties ------------------------------------------------------------------
@pytest.mark.parametrize("suffix", [".obj", ".stl", ".ply"])
def test_load_box_mass_properties_and_centering(tmp_path, suffix):
    box = trimesh.creation.box(extents=(0.1, 0.2, 0.3))
    box.apply_translation([1.0, -2.0, 0.5])  # not centred in the file
    obj = Mesh.load(write(box, tmp_path / f"b{suffix}"), mass=3.0, collision="hull")
    np.testing.assert_allclose(obj.com_in_source, [1.0, -2.0, 0.5], atol=1e-6)
    np.testing.assert_allclose(obj.mesh.center_mass, 0.0, atol=1e-12)
    assert obj.volume == pytest.approx(0.006)
    assert obj.density == pytest.approx(500.0)
    expected = 3.0 / 12 * np.diag([0.04 + 0.09, 0.01 + 0.09, 0.01 + 0.04])
    np.testing.assert_allclose(obj.inertia, expected, rtol=2e-6)  # STL stores float32
    np.testing.assert_allclose(obj.extents, [0.1, 0.2, 0.3], atol=1e-6)


def test_mass_from_density_matches_trimesh(tmp_path):
    ring = annulus()
    obj = Mesh.load(write(ring, tmp_path / "ring.obj"), density=2700.0, collision="hull")
    assert obj.mass == pytest.approx(2700.0 * ring.volume, rel=1e-6)
    ring.density = 2700.0
    np.testing.assert_allclose(obj.inertia, ring.moment_inertia, rtol=1e-6, atol=1e-15)  # OBJ keeps ~8 digits


def test_open_mesh_needs_an_explicit_repair(tmp_path):
    box = trimesh.creation.box(extents=(0.1, 0.1, 0.1))
    open_box = trimesh.Trimesh(box.vertices, box.faces[:-2])  # one side removed
    path = write(open_box, tmp_path / "open.obj")
    with pytest.raises(MeshError, match="not watertight.*repair='fill'.*repair='hull'"):
        Mesh.load(path)
    filled = Mesh.load(path, repair="fill", collision="hull")
    assert filled.volume == pytest.approx(1e-3) and filled.repair == "fill"
    hull = Mesh.load(path, repair="hull", collision="hull")
    assert hull.volume == pytest.approx(1e-3) and hull.repair == "hull"
    with pytest.raises(ValueError, match="repair must be"):
        Mesh.load(path, repair="magic")


def test_hull_repair_is_explicit_about_concave_volume(tmp_path):
    ring = annulus()
    broken = trimesh.Trimesh(ring.vertices, ring.faces[3:])
    hull = Mesh.load(write(broken, tmp_path / "ring.obj"), repair="hull", collision="hull")
    assert hull.volume == pytest.approx(ring.convex_hull.volume, rel=1e-6)
    assert hull.volume > 1.3 * ring.volume  # the hull fills the hole: the caller chose that


def test_inside_out_mesh_is_reoriented(tmp_path):
    box = trimesh.creation.box(extents=(0.1, 0.1, 0.1))
    inverted = trimesh.Trimesh(box.vertices, box.faces[:, ::-1])
    obj = Mesh.load(write(inverted, tmp_path / "inv.obj"), collision="hull")
    assert obj.volume == pytest.approx(1e-3)
    assert obj.signed_distance([0.0, 0.0, 0.0]) == pytest.approx(-0.05)


def test_bad_files_raise_clear_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="not found"):
        Mesh.load(tmp_path / "missing.obj")
    (tmp_path / "cloud.xyz").write_text("0 0 0\n")
    with pytest.raises(ValueError, match="unsupported mesh format"):
        Mesh.load(tmp_path / "cloud.xyz")
    (tmp_path / "empty.obj").write_text("# nothing\nv 0 0 0\nv 1 0 0\n")
    with pytest.raises(MeshError, match="empty"):
        Mesh.load(tmp_path / "empty.obj")
    flat = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], [[0, 1, 2], [1, 3, 2], [0, 2, 1], [1, 2, 3]])
    with pytest.raises(MeshError, match="zero volume|not watertight"):
        Mesh.load(write(flat, tmp_path / "flat.obj"), collision="hull")
    box = write(trimesh.creation.box(extents=(0.1, 0.1, 0.1)), tmp_path / "box.obj")
    for bad in ({"mass": 0.0}, {"mass": -1.0}, {"density": 0.0}, {"density": float("nan")}):
        with pytest.raises(ValueError, match="mass|density"):
            Mesh.load(box, **bad)
    with pytest.raises(ValueError, match="collision"):
        Mesh.load(box, collision="vhacd")
    obj = Mesh.load(box, collision="hull")
    with pytest.raises(ValueError, match="NaN"):
        obj.signed_distance([[np.nan, 0.0, 0.0]])
    with pytest.raises(ValueError, match="backend"):
        obj.casadi_sdf("grid")


# -- exact signed distance ------------------------------------------------------------------------
@pytest.fixture(scope="module")
def ring_field():
    ring = annulus()
    return ring, MeshDistanceField(ring.vertices, ring.faces)


def test_field_matches_trimesh_signed_distance(ring_field):
    ring, field = ring_field
    rng = np.random.default_rng(0)
    p = rng.uniform(-0.05, 0.05, (400, 3)) * [1, 1, 0.8]
    q = field.query(p)
    assert (q.distance < 0).sum() > 50 and (q.distance > 0).sum() > 50
    # trimesh's signed distance (positive inside) agrees to its own accuracy (~1e-6 here) ...
    np.testing.assert_allclose(q.distance, -trimesh.proximity.signed_distance(ring, p), atol=1e-5)
    # ... the sign exactly with its ray-cast inside test, the magnitude with a brute-force minimum
    np.testing.assert_array_equal(q.distance < 0, ring.contains(p))
    tri = ring.triangles
    brute = [np.linalg.norm(_project_onto_triangles(np.repeat(x[None], len(tri), 0), tri) - x, axis=1).min() for x in p]
    np.testing.assert_allclose(np.abs(q.distance), brute, atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(q.closest - p, axis=1), brute, atol=1e-15)


def test_field_signs_at_edges_and_vertices(ring_field):
    """Points just outside/inside each rim vertex and edge get the right sign (pseudonormals)."""
    ring, field = ring_field
    normals = ring.vertex_normals
    for eps in (1e-4, -1e-4):
        d = field.query(ring.vertices + eps * normals).distance
        assert np.all(np.sign(d) == np.sign(eps)), eps
        mid = ring.vertices[ring.edges_unique].mean(axis=1)
        n = trimesh.unitize(normals[ring.edges_unique].sum(axis=1))
        d = field.query(mid + eps * n).distance
        assert np.all(np.sign(d) == np.sign(eps)), eps


def test_field_normals_and_hessian_match_finite_differences(ring_field):
    ring, field = ring_field
    rng = np.random.default_rng(1)
    samples, _ = trimesh.sample.sample_surface(ring, 300, seed=2)
    p = samples + rng.normal(scale=0.004, size=samples.shape)
    q = field.query(p)
    h = 1e-7
    grad = np.stack([(field.query(p + h * e).distance - field.query(p - h * e).distance) / (2 * h) for e in np.eye(3)],
                    1)  # fmt: skip
    ok = np.abs(np.linalg.norm(grad, axis=1) - 1) < 1e-4  # away from kinks of the distance
    assert ok.mean() > 0.9
    np.testing.assert_allclose(q.normal[ok], grad[ok], atol=1e-5)
    h = 1e-6
    hess = np.stack([(field.query(p + h * e).normal - field.query(p - h * e).normal) / (2 * h) for e in np.eye(3)], 2)
    same = np.ones(len(p), bool)
    for e in np.eye(3):  # the closest feature must not change within the stencil
        for s in (1, -1):
            nb = field.query(p + s * h * e)
            same &= (nb.triangle == q.triangle) & (nb.feature == q.feature)
    same &= np.abs(q.distance) > 1e-3
    assert same.sum() > 100 and (q.feature[same] > 0).sum() > 5  # edges/vertices covered
    np.testing.assert_allclose(q.hessian()[same], hess[same], atol=1e-4 / np.abs(q.distance[same]).min())


def test_exact_triangle_projection_against_brute_force():
    rng = np.random.default_rng(3)
    corners = rng.normal(size=(200, 3, 3))
    points = rng.normal(size=(200, 3)) * 2
    proj = _project_onto_triangles(points, corners)
    # brute force over a fine barycentric lattice
    u, v = np.meshgrid(np.linspace(0, 1, 201), np.linspace(0, 1, 201))
    keep = u + v <= 1
    bary = np.stack([1 - u[keep] - v[keep], u[keep], v[keep]], 1)
    for i in range(0, 200, 10):
        cloud = bary @ corners[i]
        best = np.linalg.norm(cloud - points[i], axis=1).min()
        assert np.linalg.norm(proj[i] - points[i]) <= best + 1e-12
        assert np.linalg.norm(proj[i] - points[i]) >= best - 0.02  # lattice resolution


def test_mesh_object_matches_analytic_sphere(tmp_path):
    ico = trimesh.creation.icosphere(subdivisions=4, radius=0.05)
    obj = Mesh.load(write(ico, tmp_path / "ico.obj"), collision="hull")
    rng = np.random.default_rng(4)
    p = rng.uniform(-0.08, 0.08, (500, 3))
    np.testing.assert_allclose(obj.signed_distance(p), np.linalg.norm(p, axis=1) - 0.05, atol=3e-4)
    n = obj.normal(p)
    far = np.abs(np.linalg.norm(p, axis=1) - 0.05) > 0.01
    cos = (n[far] * p[far]).sum(1) / np.linalg.norm(p[far], axis=1)
    assert cos.min() > 0.99
    c = obj.closest_point(p)
    np.testing.assert_allclose(obj.signed_distance(c), 0.0, atol=1e-12)


# -- CasADi back ends -------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def ring_object(tmp_path_factory):
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("FIRMOPT_CACHE_DIR", str(tmp_path_factory.mktemp("cache")))
        path = tmp_path_factory.mktemp("ring") / "ring.obj"
        annulus().export(path)
        obj = Mesh.load(path, collision="hull")
        obj.casadi_sdf("bspline", spacing=0.003, margin=0.03)  # built (and cached) in the private dir
        yield obj


def band_points(obj, n, seed, low=0.0, high=0.02):
    samples, _ = trimesh.sample.sample_surface(obj.mesh, n, seed=seed)
    rng = np.random.default_rng(seed)
    return samples + obj.normal(samples) * rng.uniform(low, high, (n, 1))


def test_bspline_backend_accuracy_and_jacobian(ring_object):
    f = ring_object.casadi_sdf("bspline", spacing=0.003, margin=0.03)
    pts = band_points(ring_object, 400, 6)
    exact = ring_object.signed_distance(pts)
    values = np.asarray(f.map(len(pts))(pts.T)).ravel()
    err = np.abs(values - exact)
    assert np.median(err) < 5e-5 and np.percentile(err, 90) < 5e-4 and err.max() < 3e-3  # rims are rounded
    p = ca.MX.sym("p", 3)
    g = ca.Function("g", [p], [ca.gradient(f(p), p), ca.hessian(f(p), p)[0]])
    h = 1e-6
    for x in pts[:40]:
        fd = np.array([(float(f(x + h * e)) - float(f(x - h * e))) / (2 * h) for e in np.eye(3)])
        grad, hess = (np.asarray(v) for v in g(x))
        np.testing.assert_allclose(grad.ravel(), fd, atol=1e-6)
        assert np.isfinite(hess).all()
    x = ca.SX.sym("x", 3)  # callable from SX graphs too
    assert float(ca.Function("s", [x], [f(x)])(pts[0])) == pytest.approx(values[0])


def test_bspline_extrapolates_c1_outside_the_grid(ring_object):
    f = ring_object.casadi_sdf("bspline", spacing=0.003, margin=0.03)
    p = ca.MX.sym("p", 3)
    g = ca.Function("g", [p], [f(p), ca.gradient(f(p), p)])
    grid_end_x = ring_object.mesh.bounds[1, 0] + 0.03 + 2 * 0.003  # mesh bound + margin + 2 cells
    rows = [[np.asarray(v).ravel() for v in g(np.array([x, 0.001, 0.002]))] for x in np.linspace(0.06, 0.2, 141)]
    values, grads = zip(*rows)
    values, grads = np.array(values).ravel(), np.array(grads)
    assert np.all(np.isfinite(values)) and np.all(np.diff(values) > 0)  # grows outward, no jump
    assert np.abs(np.diff(grads, axis=0)).max() < 0.05  # gradient continuous across the box face
    assert values[-1] == pytest.approx(0.2 - 0.04, abs=2e-3)
    assert 0.06 < grid_end_x < 0.2  # the sampled line does cross the grid box face


def test_bspline_grid_is_cached_on_disk(tmp_path, monkeypatch):
    monkeypatch.setenv("FIRMOPT_CACHE_DIR", str(tmp_path / "c"))
    box = Mesh.load(write(trimesh.creation.box(extents=(0.04, 0.05, 0.06)), tmp_path / "box.obj"), collision="hull")
    f1 = box.casadi_sdf(spacing=0.004)
    files = list((tmp_path / "c" / "sdf").glob("*.npz"))
    assert len(files) == 1
    stamp = files[0].stat().st_mtime_ns
    again = Mesh.load(tmp_path / "box.obj", collision="hull").casadi_sdf(spacing=0.004)
    assert files[0].stat().st_mtime_ns == stamp
    x = np.array([0.031, 0.004, -0.002])
    assert float(f1(x)) == float(again(x)) == pytest.approx(0.011, abs=1e-4)


# -- collision pieces -------------------------------------------------------------------------------
def test_coacd_pieces_are_convex_cover_the_shape_and_are_cached(tmp_path, monkeypatch):
    monkeypatch.setenv("FIRMOPT_CACHE_DIR", str(tmp_path / "c"))
    ring = Mesh.load(write(annulus(), tmp_path / "ring.obj"))
    pieces = ring.collision_meshes
    assert len(pieces) >= 3  # a ring is not convex
    assert all(p.is_convex and p.is_watertight for p in pieces)
    total = sum(p.volume for p in pieces)
    assert ring.volume * 0.9 < total < ring.volume * 1.5
    assert len(ring.collision_geometries) == len(pieces)
    assert list((tmp_path / "c" / "convex").glob("*.npz"))
    # the hole stays empty: the centre is outside every piece
    assert all(not p.contains([[0.0, 0.0, 0.0]])[0] for p in pieces)


# -- records ------------------------------------------------------------------------------------
def test_mesh_records_round_trip(tmp_path):
    path = write(annulus(), tmp_path / "ring.obj")
    obj = Mesh.load(path, mass=0.2, collision="hull")
    again = fo_obj.from_dict(obj.to_dict())
    assert again.id == obj.id == f"mesh:{path.resolve()}"
    assert again.mass == 0.2 and again.volume == pytest.approx(obj.volume)
    assert fo_obj.from_id(obj.id).volume == pytest.approx(obj.volume)


# -- YCB --------------------------------------------------------------------------------------------
PAPER = {  # folder: (primitive stand-in or None, rough volume range cm^3)
    "056_tennis_ball": (140, 170),
    "002_master_chef_can": (950, 1200),
    "010_potted_meat_can": (320, 400),
    "006_mustard_bottle": (560, 680),
    "005_tomato_soup_can": (300, 360),
}


@needs_ycb
@pytest.mark.parametrize("name", list(PAPER))
def test_paper_ycb_objects_load_with_sane_mass_properties(name):
    obj = fo_obj.ycb(name, root=YCB)
    assert obj.id == f"ycb:{name}" and not obj.stand_in
    lo, hi = PAPER[name]
    assert lo < obj.volume * 1e6 < hi
    assert obj.mass == fo_obj.YCB_MASSES[name]
    np.testing.assert_allclose(obj.mesh.center_mass, 0.0, atol=1e-9)
    eig = np.linalg.eigvalsh(obj.inertia)
    assert np.all(eig > 0) and eig[2] <= eig[0] + eig[1] + 1e-12  # triangle inequality of a body
    # the inertia of the solid lies between those of a hollow shell and a point mass at the COM
    assert np.trace(obj.inertia) < obj.mass * 2 * np.mean(np.sum(obj.mesh.vertices**2, axis=1)) * 1.2
    assert len(obj.collision_meshes) == 16  # the shipped convex pieces
    pieces = trimesh.util.concatenate(obj.collision_meshes)
    np.testing.assert_allclose(pieces.bounds, obj.mesh.bounds, atol=4e-3)  # same frame as the surface
    assert obj.signed_distance([0.0, 0.0, 0.0]) < 0  # the COM of these objects is inside them


@needs_ycb
def test_ycb_prefers_clean_meshes_and_refuses_open_scans(tmp_path):
    assert fo_obj.ycb_surface_file("mustard_bottle", YCB).name == "006_mustard_bottle_clean.obj"
    assert fo_obj.ycb_surface_file("056", YCB).name == "056_tennis_ball.obj"
    with pytest.raises(MeshError, match="not watertight"):
        Mesh.load(YCB / "005_tomato_soup_can" / "005_tomato_soup_can.obj")
    with pytest.raises(ValueError, match="no YCB object 'banana'.*006_mustard_bottle"):
        fo_obj.ycb("banana", root=YCB)


def test_ycb_official_layout_and_env_root(tmp_path, monkeypatch):
    root = tmp_path / "ycb"
    (root / "077_rubiks_cube" / "google_16k").mkdir(parents=True)
    (root / "057_racquetball" / "poisson").mkdir(parents=True)
    trimesh.creation.box(extents=(0.057, 0.057, 0.057)).export(root / "077_rubiks_cube" / "google_16k" / "textured.obj")
    trimesh.creation.icosphere(3, radius=0.028).export(root / "057_racquetball" / "poisson" / "nontextured.ply")
    monkeypatch.setenv("FIRMOPT_YCB_DIR", str(root))
    assert fo_obj.available_ycb() == ("057_racquetball", "077_rubiks_cube")
    cube = fo_obj.ycb("rubiks_cube", collision="hull")
    assert cube.volume == pytest.approx(0.057**3) and cube.mass == pytest.approx(1000 * 0.057**3)
    ball = fo_obj.ycb("057_racquetball", density=500.0, collision="hull")
    assert ball.id == "ycb:057_racquetball" and ball.density == 500.0
    assert fo_obj.from_id(ball.id).volume == pytest.approx(ball.volume)
    monkeypatch.delenv("FIRMOPT_YCB_DIR")
    with pytest.raises(ValueError, match="run 'firmopt data fetch ycb'.*FIRMOPT_YCB_DIR"):
        fo_obj.ycb("rubiks_cube")
    monkeypatch.setenv("FIRMOPT_DATA_DIR", str(tmp_path))  # the default folder: <data dir>/ycb
    assert fo_obj.default_ycb_dir() == root and fo_obj.ycb("rubiks_cube", collision="hull").id == "ycb:077_rubiks_cube"
    with pytest.raises(FileNotFoundError, match="not found"):
        fo_obj.ycb("rubiks_cube", root=tmp_path / "nowhere")


def test_ycb_records_reload_from_their_own_root_with_their_collision(tmp_path, monkeypatch):
    """A record of a YCB object loaded with root=... reloads without FIRMOPT_YCB_DIR (worker processes
    rebuild objects from records) and keeps its collision choice."""
    root = tmp_path / "ycb"
    (root / "077_rubiks_cube" / "google_16k").mkdir(parents=True)
    trimesh.creation.box(extents=(0.057, 0.057, 0.057)).export(root / "077_rubiks_cube" / "google_16k" / "textured.obj")
    monkeypatch.delenv("FIRMOPT_YCB_DIR", raising=False)
    cube = fo_obj.ycb("rubiks_cube", root=root, collision="hull", mass=0.1)
    again = fo_obj.from_dict(cube.to_dict())
    assert again.id == cube.id and again.collision == "hull" and again.mass == 0.1
    assert again.to_dict() == cube.to_dict()
    moved = dict(cube.to_dict(), source=str(tmp_path / "elsewhere" / "077_rubiks_cube" / "textured.obj"))
    with pytest.raises(ValueError, match="FIRMOPT_YCB_DIR"):  # a record from another machine needs the variable
        fo_obj.from_dict(moved)


def test_needle_triangles_keep_the_field_finite():
    """A tetrahedron whose front face is split at a vertex 1e-10 outside edge 0-1: the gap is
    closed by a needle triangle (0, 1, 4) with collinear-to-1e-10 corners; the field stays exact."""
    v = np.array([[0, 0, 0], [0.05, 0, 0], [0, 0.05, 0], [0, 0, 0.05], [0.025, -1e-10, 0]], dtype=float)
    faces = np.array([[0, 2, 1], [0, 4, 3], [4, 1, 3], [0, 1, 4], [0, 3, 2], [1, 2, 3]])
    needle = trimesh.Trimesh(v, faces, process=False)
    assert needle.is_watertight and needle.is_winding_consistent
    obj = Mesh.from_trimesh(needle, name="needle", collision="hull")
    tet = trimesh.Trimesh(v[:4], [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]], process=False)
    tet.apply_translation(-obj.com_in_source)  # the object frame
    rng = np.random.default_rng(8)
    edge_middle = v[4] - obj.com_in_source
    p = np.vstack([rng.uniform(-0.05, 0.05, (300, 3)), edge_middle + rng.normal(scale=1e-3, size=(100, 3))])
    q = obj.field.query(p)
    assert (q.triangle == 3).any()  # the needle is the closest triangle (ties with its neighbours)
    assert np.isfinite(q.distance).all() and np.isfinite(q.normal).all()
    np.testing.assert_allclose(q.distance, -trimesh.proximity.signed_distance(tet, p), atol=1e-9)
    corners = obj.mesh.vertices[faces[3]][None]  # the needle alone: barycentrics are ill-posed,
    np.testing.assert_array_equal(_barycentric(corners[:, 1], corners), [[0.0, 1.0, 0.0]])  # nearest corner
