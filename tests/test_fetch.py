"""``firmopt data fetch ycb`` end to end against a local HTTP server serving archives the test builds.

The server (127.0.0.1, a thread) speaks HTTP/1.1 ranges the way S3 does (``206`` with
``Content-Range``), can cut a response after some bytes (an interrupted download) and can ignore
ranges (a server that always answers ``200``); it logs every request's ``Range`` header and the
bytes it sent, so the tests see what a resume asked for. No network is needed.
"""

from __future__ import annotations

import hashlib
import http.server
import io
import json
import math
import tarfile
import threading
from pathlib import Path

import numpy as np
import pytest
import trimesh

import firmopt.objects as fo_obj
from firmopt.cli import main
from firmopt.fetch import ChecksumError, DownloadError, download, fetch_ycb, ycb_sources
from firmopt.objects.remesh import RemeshError, watertight_remesh

RADIUS, HEIGHT = 0.03, 0.19  # the stand-in "mustard bottle": a cylinder scan open at the top


def _open_cylinder() -> trimesh.Trimesh:
    """A closed cylinder with its top cap's triangles removed (a scan with a hole, like YCB's)."""
    cyl = trimesh.creation.cylinder(radius=RADIUS, height=HEIGHT, sections=48)
    cyl.apply_translation([0.01, -0.02, HEIGHT / 2])  # YCB scans are not centred
    top = np.isclose(cyl.triangles_center[:, 2], HEIGHT) & np.isclose(cyl.face_normals[:, 2], 1.0)
    return trimesh.Trimesh(cyl.vertices, cyl.faces[~top], process=True)


def _archive(name: str, mesh: trimesh.Trimesh, extra: dict[str, bytes] | None = None) -> bytes:
    """An official-layout archive: ``<name>/google_16k/textured.obj`` (+ ``extra`` members)."""
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w:gz") as tar:
        members = {f"{name}/google_16k/textured.obj": mesh.export(file_type="obj").encode(),
                   f"{name}/google_16k/kinbody.xml": b"<KinBody/>"} | (extra or {})
        for path, data in members.items():
            info = tarfile.TarInfo(path)
            info.size = len(data)
            tar.addfile(info, io.BytesIO(data))
    return buf.getvalue()


class _Server:
    """Serves ``files`` (name -> bytes); see the module docstring."""

    def __init__(self, files: dict[str, bytes]):
        self.files, self.log, self.cut_after, self.ranges = files, [], None, True
        owner = self

        class Handler(http.server.BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.1"

            def log_message(self, *args):
                pass

            def do_GET(self):
                data = owner.files.get(self.path.rsplit("/", 1)[-1])
                if data is None:
                    self.send_error(404)
                    return
                rng, start = self.headers.get("Range"), 0
                if rng and owner.ranges:
                    start = int(rng.split("=")[1].split("-")[0])
                    if start >= len(data):
                        self.send_response(416)
                        self.send_header("Content-Range", f"bytes */{len(data)}")
                        self.send_header("Content-Length", "0")
                        self.end_headers()
                        owner.log.append((rng, 416, 0))
                        return
                    self.send_response(206)
                    self.send_header("Content-Range", f"bytes {start}-{len(data) - 1}/{len(data)}")
                else:
                    self.send_response(200)
                body = data[start:]
                self.send_header("Content-Length", str(len(body)))
                self.end_headers()
                if owner.cut_after is not None:
                    body, owner.cut_after = body[: owner.cut_after], None
                    self.close_connection = True
                self.wfile.write(body)
                owner.log.append((rng, 206 if start else 200, len(body)))

        self.httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.url = f"http://127.0.0.1:{self.httpd.server_address[1]}/data/google/"
        self.thread = threading.Thread(target=self.httpd.serve_forever, daemon=True)
        self.thread.start()

    def close(self):
        self.httpd.shutdown()
        self.httpd.server_close()


@pytest.fixture(scope="module")
def archives():
    ball = trimesh.creation.icosphere(subdivisions=3, radius=0.032)
    ball.apply_translation([0.05, 0.0, 0.03])
    return {"006_mustard_bottle_google_16k.tgz": _archive("006_mustard_bottle", _open_cylinder()),
            "056_tennis_ball_google_16k.tgz": _archive("056_tennis_ball", ball)}


@pytest.fixture()
def server(archives):
    s = _Server(dict(archives))
    yield s
    s.close()


def _table(tmp_path, server, archives, pins=None) -> Path:
    """A download table for the local server, every archive pinned to its sha256 (unless ``pins``)."""
    pins = pins or {}
    objects = {}
    for file, data in archives.items():
        name = file.removesuffix("_google_16k.tgz")
        objects[name] = {"file": file, "sha256": pins.get(name, hashlib.sha256(data).hexdigest())}
    path = tmp_path / "sources.json"
    path.write_text(json.dumps({"base_url": server.url, "objects": objects}))
    return path


@pytest.fixture(autouse=True)
def _private_folders(tmp_path, monkeypatch):
    monkeypatch.setenv("FIRMOPT_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("FIRMOPT_DATA_DIR", str(tmp_path / "data"))
    monkeypatch.delenv("FIRMOPT_YCB_DIR", raising=False)
    monkeypatch.delenv("FIRMOPT_YCB_URL", raising=False)


def test_fetch_then_load_with_no_argument(tmp_path, server, archives, capsys):
    """The user's path: the error names the command; the command fetches; ycb(name) then works."""
    from firmopt.problems.cli import resolve_object  # what `firmopt synthesize --object NAME` loads

    with pytest.raises(fo_obj.YCBDataMissing, match="firmopt data fetch ycb"):
        fo_obj.ycb("006_mustard_bottle")
    with pytest.raises(ValueError, match="run 'firmopt data fetch ycb'"):
        resolve_object("006_mustard_bottle")
    table = _table(tmp_path, server, archives)
    assert main(["data", "fetch", "ycb", "mustard_bottle", "056", "--sources", str(table), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "006_mustard_bottle: verified scan" in out and "remeshed to 006_mustard_bottle_clean.obj" in out
    assert "056_tennis_ball: verified scan" in out and "056_tennis_ball: verified scan in" in out
    root = tmp_path / "data" / "ycb"
    assert fo_obj.default_ycb_dir() == root and fo_obj.available_ycb() == ("006_mustard_bottle", "056_tennis_ball")
    assert not list((root / ".downloads").iterdir())  # archives removed once unpacked

    bottle = fo_obj.ycb("006_mustard_bottle", collision="hull")  # the open scan: its watertight remesh
    assert fo_obj.ycb_surface_file("006") == root / "006_mustard_bottle" / "006_mustard_bottle_clean.obj"
    assert bottle.volume == pytest.approx(math.pi * RADIUS**2 * HEIGHT, rel=0.01)  # the hole closed flat
    assert bottle.mass == fo_obj.YCB_MASSES["006_mustard_bottle"]
    ball = fo_obj.ycb("056_tennis_ball", collision="hull")  # a closed scan is used as it is
    assert resolve_object("056_tennis_ball").id == ball.id == "ycb:056_tennis_ball"  # no FIRMOPT_YCB_DIR needed
    assert fo_obj.ycb_surface_file("056").relative_to(root).as_posix() == "056_tennis_ball/google_16k/textured.obj"
    assert ball.volume == pytest.approx(trimesh.creation.icosphere(subdivisions=3, radius=0.032).volume, rel=1e-9)
    manifest = json.loads((root / "006_mustard_bottle" / "fetch.json").read_text())
    assert manifest["remeshed"] and manifest["pinned"]
    assert manifest["sha256"] == hashlib.sha256(archives["006_mustard_bottle_google_16k.tgz"]).hexdigest()

    n_requests = len(server.log)
    assert main(["data", "fetch", "ycb", "--sources", str(table), "--quiet"]) == 0  # all: both already there
    assert "006_mustard_bottle: already in" in capsys.readouterr().out and len(server.log) == n_requests


def test_interrupted_download_resumes_with_a_range_request(tmp_path, server, archives):
    data = archives["006_mustard_bottle_google_16k.tgz"]
    table = _table(tmp_path, server, archives)
    server.cut_after = len(data) // 3
    with pytest.raises(DownloadError, match="rerun to resume"):
        fetch_ycb(["006"], tmp_path / "ycb", sources=table, progress=False, log=lambda _: None)
    part = tmp_path / "ycb" / ".downloads" / "006_mustard_bottle_google_16k.tgz.part"
    assert part.stat().st_size == len(data) // 3
    (done,) = fetch_ycb(["006"], tmp_path / "ycb", sources=table, progress=False, log=lambda _: None)
    assert server.log[-1] == (f"bytes={len(data) // 3}-", 206, len(data) - len(data) // 3)  # only the rest
    assert done.sha256 == hashlib.sha256(data).hexdigest() and done.pinned and not part.exists()


def test_a_server_that_ignores_ranges_restarts_the_file(tmp_path, server, archives):
    data = archives["056_tennis_ball_google_16k.tgz"]
    part = tmp_path / "dl" / "ball.tgz.part"
    part.parent.mkdir()
    part.write_bytes(b"garbage from an older attempt")
    server.ranges = False
    digest = download(server.url + "056_tennis_ball_google_16k.tgz", tmp_path / "dl" / "ball.tgz",
                      sha256=hashlib.sha256(data).hexdigest(), progress=False)
    assert server.log[-1][1:] == (200, len(data)) and (tmp_path / "dl" / "ball.tgz").read_bytes() == data
    assert digest == hashlib.sha256(data).hexdigest()


def test_checksum_mismatch_deletes_the_partial_file_and_says_so(tmp_path, server, archives, capsys):
    table = _table(tmp_path, server, archives, pins={"006_mustard_bottle": "0" * 64})
    with pytest.raises(ChecksumError, match="deleted the partial file"):
        fetch_ycb(["006"], tmp_path / "ycb", sources=table, progress=False, log=lambda _: None)
    assert not list((tmp_path / "ycb" / ".downloads").glob("*")) and not (tmp_path / "ycb" / "006_mustard_bottle").exists()
    assert main(["data", "fetch", "ycb", "006", "--dir", str(tmp_path / "ycb"), "--sources", str(table), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert "checksum mismatch" in err and "deleted the partial file" in err and "0" * 64 in err


def test_unpinned_archives_are_reported_not_trusted_silently(tmp_path, server, archives):
    table = json.loads(_table(tmp_path, server, archives).read_text())
    table["objects"]["056_tennis_ball"]["sha256"] = None
    lines = []
    (done,) = fetch_ycb(["056"], tmp_path / "ycb", sources=table, progress=False, log=lines.append)
    digest = hashlib.sha256(archives["056_tennis_ball_google_16k.tgz"]).hexdigest()
    assert not done.pinned and any("no pinned sha256" in line and digest in line for line in lines)


def test_bad_input(tmp_path, server, archives, capsys):
    table = _table(tmp_path, server, archives)
    assert main(["data", "fetch", "ycb", "banana", "--sources", str(table)]) == 1
    err = capsys.readouterr().err
    assert "unknown YCB object 'banana'" in err and "006_mustard_bottle, 056_tennis_ball" in err
    packaged = ycb_sources()  # the packaged table: the paper's five objects, from the YCB distribution
    assert sorted(packaged) == ["002_master_chef_can", "005_tomato_soup_can", "006_mustard_bottle",
                                "010_potted_meat_can", "056_tennis_ball"]
    assert all(s.url.endswith(f"/data/google/{n}_google_16k.tgz") for n, s in packaged.items())
    with pytest.raises(ValueError, match="base_url"):
        ycb_sources({"objects": {}})
    evil = _archive("056_tennis_ball", trimesh.creation.box(), extra={"../escape.txt": b"x"})
    server.files["056_tennis_ball_google_16k.tgz"] = evil
    table = _table(tmp_path, server, {"056_tennis_ball_google_16k.tgz": evil})
    with pytest.raises(ValueError, match="unexpected member '../escape.txt'"):
        fetch_ycb(["056"], tmp_path / "ycb", sources=table, progress=False, log=lambda _: None)
    assert not (tmp_path / "escape.txt").exists()
    with pytest.raises(DownloadError, match="HTTP 404"):
        download(server.url + "nothing.tgz", tmp_path / "x.tgz", progress=False)


def test_watertight_remesh_of_an_open_box_is_the_box():
    box = trimesh.creation.box(extents=(0.1, 0.06, 0.04))
    open_box = trimesh.Trimesh(box.vertices, box.faces[2:], process=True)  # one face (two triangles) gone
    assert not open_box.is_watertight
    closed = watertight_remesh(open_box)
    assert closed.is_watertight and closed.is_winding_consistent
    assert closed.volume == pytest.approx(0.1 * 0.06 * 0.04, rel=1e-9)
    with pytest.raises(ValueError, match="bounds_tol"):
        watertight_remesh(open_box, bounds_tol=-1.0)
    with pytest.raises(ValueError, match="trimesh"):
        watertight_remesh("box.obj")
    assert issubclass(RemeshError, ValueError)
