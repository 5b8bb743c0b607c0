"""``fetch_ycb``: the paper's YCB scans from the YCB object set's own distribution.

For each object: download ``<base_url><id>_<name>_google_16k.tgz`` (resumable, sha256 checked against
``ycb_sources.json`` when pinned), unpack it into ``<root>/<id>_<name>/google_16k/`` (the official
layout :func:`firmopt.objects.ycb` reads), and where the scan is not watertight (the mustard bottle
and the tomato soup can) write the watertight remesh ``<id>_<name>_clean.obj`` beside it, which
:func:`firmopt.objects.ycb` prefers. A ``fetch.json`` manifest per object records the source, the
digest and what was done; an object with a manifest is not fetched again (``force=True`` does).
"""

from __future__ import annotations

import json
import os
import shutil
import tarfile
import time
from dataclasses import asdict, dataclass
from importlib import resources
from pathlib import Path, PurePosixPath
from typing import Callable, Iterable, Mapping

from ..objects.remesh import watertight_remesh
from ..objects.ycb import default_ycb_dir, ycb_surface_file
from .download import download

__all__ = ["fetch_ycb", "ycb_sources", "YCBSource", "Fetched", "MANIFEST"]

MANIFEST = "fetch.json"


@dataclass(frozen=True)
class YCBSource:
    """Where one object's archive is and its pinned sha256 (None: not pinned yet)."""

    name: str
    url: str
    sha256: str | None


@dataclass(frozen=True)
class Fetched:
    """What :func:`fetch_ycb` did for one object."""

    name: str
    folder: str
    surface: str
    url: str
    sha256: str
    pinned: bool
    remeshed: bool
    already_present: bool = False


def ycb_sources(table: str | os.PathLike | Mapping | None = None, base_url: str | None = None) -> dict[str, YCBSource]:
    """The download table: the packaged ``ycb_sources.json``, a JSON file of the same form, or a mapping.

    ``base_url`` (else ``$FIRMOPT_YCB_URL``, else the table's) replaces the table's base address,
    e.g. for a mirror.
    """
    if table is None:
        data = json.loads(resources.files(__package__).joinpath("ycb_sources.json").read_text(encoding="utf-8"))
    elif isinstance(table, Mapping):
        data = dict(table)
    else:
        data = json.loads(Path(table).read_text(encoding="utf-8"))
    try:
        base = base_url or os.environ.get("FIRMOPT_YCB_URL") or data["base_url"]
        objects = data["objects"]
        base = base if base.endswith("/") else base + "/"
        return {name: YCBSource(name, base + entry["file"], entry.get("sha256")) for name, entry in objects.items()}
    except (KeyError, TypeError) as exc:
        raise ValueError(f"a YCB source table needs 'base_url' and 'objects' {{name: {{'file', 'sha256'}}}}: {exc}") from None


def _resolve(names: Iterable[str] | None, sources: Mapping[str, YCBSource]) -> list[str]:
    if names is None or not list(names):
        return list(sources)
    out = []
    for name in names:
        match = [k for k in sources if name in (k, k.split("_", 1)[1], k[:3])]
        if not match:
            raise ValueError(f"unknown YCB object {name!r}; the objects that can be fetched are: {', '.join(sources)}")
        out.append(match[0])
    return list(dict.fromkeys(out))


def _unpack(archive: Path, root: Path, name: str) -> None:
    """Extract an official archive (members under ``<name>/`` only, regular files and folders)."""
    try:
        with tarfile.open(archive, "r:*") as tar:
            members = tar.getmembers()
            for m in members:
                parts = PurePosixPath(m.name).parts
                if not parts or parts[0] != name or ".." in parts or m.name.startswith("/") or not (m.isfile() or m.isdir()):
                    raise ValueError(f"{archive.name}: unexpected member {m.name!r} (expected files under {name}/)")
            kwargs = {"filter": "data"} if hasattr(tarfile, "data_filter") else {}
            tar.extractall(root, members=members, **kwargs)
    except tarfile.TarError as exc:
        raise ValueError(f"{archive.name}: not a readable archive ({exc})") from None


def _needs_remesh(path: Path) -> bool:
    import trimesh

    loaded = trimesh.load(path, force="mesh", process=False)
    merged = trimesh.Trimesh(loaded.vertices, loaded.faces, process=True)  # texture seams split vertices
    return not (merged.is_watertight and merged.is_winding_consistent)


def _remesh(path: Path, out: Path) -> None:
    import trimesh

    loaded = trimesh.load(path, force="mesh", process=False)
    watertight_remesh(trimesh.Trimesh(loaded.vertices, loaded.faces, process=True)).export(out)


def fetch_ycb(
    names: Iterable[str] | None = None,
    root: str | os.PathLike | None = None,
    *,
    sources: str | os.PathLike | Mapping | None = None,
    base_url: str | None = None,
    force: bool = False,
    progress: bool = True,
    log: Callable[[str], None] = print,
) -> list[Fetched]:
    """Download, verify, unpack and (where needed) remesh YCB objects into ``root``.

    Parameters
    ----------
    names : iterable of str, optional
        Objects (``"006_mustard_bottle"``, ``"mustard_bottle"`` or ``"006"``); default all in the table.
    root : path, optional
        Default :func:`firmopt.objects.default_ycb_dir` (where :func:`firmopt.objects.ycb` looks).
    sources, base_url
        The download table and base address (:func:`ycb_sources`).
    force : bool
        Fetch again even where a manifest says the object is present.
    progress : bool
        tqdm progress bars for the downloads.
    log : callable
        Receives one line per object (and a warning line per unpinned checksum).

    Raises
    ------
    ValueError
        An unknown name (the message lists the valid ones), a bad table, an archive with members
        outside ``<name>/``.
    firmopt.fetch.ChecksumError
        A digest that is not the pinned one (the partial file is deleted).
    firmopt.fetch.DownloadError
        A failed or cut download (the partial file is kept: rerun to resume).
    """
    table = ycb_sources(sources, base_url)
    chosen = _resolve(names, table)
    root = Path(root).expanduser() if root is not None else default_ycb_dir()
    root.mkdir(parents=True, exist_ok=True)
    done = []
    for name in chosen:
        src = table[name]
        folder = root / name
        manifest = folder / MANIFEST
        if manifest.is_file() and not force:
            record = json.loads(manifest.read_text(encoding="utf-8"))
            fields = {k: record[k] for k in Fetched.__dataclass_fields__ if k in record and k != "already_present"}
            done.append(Fetched(**fields, already_present=True))
            log(f"{name}: already in {folder}")
            continue
        archive = root / ".downloads" / PurePosixPath(src.url).name
        digest = download(src.url, archive, sha256=src.sha256, progress=progress, desc=name)
        if src.sha256 is None:
            log(f"{name}: warning: no pinned sha256 for this archive; got sha256 {digest} (not verified)")
        if folder.exists() and force:
            shutil.rmtree(folder)
        _unpack(archive, root, name)
        surface = ycb_surface_file(name, root)
        remeshed = _needs_remesh(surface)
        if remeshed:
            _remesh(surface, folder / f"{name}_clean.obj")
            surface = ycb_surface_file(name, root)
        archive.unlink()
        result = Fetched(name, str(folder), str(surface.relative_to(root)), src.url, digest, src.sha256 is not None,
                         remeshed)
        record = {k: v for k, v in asdict(result).items() if k != "already_present"}
        record["fetched"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
        manifest.write_text(json.dumps(record, indent=1), encoding="utf-8")
        done.append(result)
        log(f"{name}: {'verified' if src.sha256 else 'unverified'} scan in {folder}"
            + (f" (not watertight: remeshed to {name}_clean.obj)" if remeshed else ""))
    return done
