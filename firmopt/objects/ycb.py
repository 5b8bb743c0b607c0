"""YCB objects from a local directory (this module never downloads: ``firmopt data fetch ycb`` does).

Two layouts are recognised under a root directory, per object folder ``<id>_<name>``:

- flat (the FRoGGeR data layout): ``<id>_<name>.obj`` (scan),
  ``<id>_<name>_clean.obj`` (watertight remesh, preferred when present), ``collisions/*.obj``
  (convex pieces, used for collision when present);
- official YCB: ``google_16k/textured.obj`` (or ``nontextured.ply|stl``), else ``poisson/...``,
  else ``tsdf/...``.

The root is the ``root`` argument, else the ``FIRMOPT_YCB_DIR`` environment variable, else the
default data folder :func:`default_ycb_dir` (``$FIRMOPT_DATA_DIR/ycb``, by default
``$XDG_DATA_HOME/firmopt/ycb`` or ``~/.local/share/firmopt/ycb``), where ``firmopt data fetch ycb``
puts the scans. A scan that is not watertight is never used silently: the fetcher writes the
``_clean`` remesh beside it, or pass ``repair="fill"`` or ``repair="hull"``.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from .mesh import Mesh
from .presets import YCB_MASSES

__all__ = ["ycb", "ycb_surface_file", "available_ycb", "default_ycb_dir", "data_dir", "YCBDataMissing", "FETCH_COMMAND"]

#: The command that puts the paper's YCB scans into the default folder.
FETCH_COMMAND = "firmopt data fetch ycb"

_OFFICIAL = [
    f"{kind}/{file}"
    for kind in ("google_16k", "poisson", "tsdf")
    for file in ("textured.obj", "nontextured.ply", "nontextured.stl")
]
_FOLDER = re.compile(r"^(?P<number>\d{3})(-[a-z])?_(?P<name>.+)$")


class YCBDataMissing(FileNotFoundError, ValueError):
    """No YCB folder where one was looked for (the message names the fetch command)."""


def data_dir() -> Path:
    """firmopt's data folder: ``$FIRMOPT_DATA_DIR``, else ``$XDG_DATA_HOME/firmopt`` or ``~/.local/share/firmopt``."""
    if os.environ.get("FIRMOPT_DATA_DIR"):
        return Path(os.environ["FIRMOPT_DATA_DIR"]).expanduser()
    base = os.environ.get("XDG_DATA_HOME") or Path.home() / ".local" / "share"
    return Path(base).expanduser() / "firmopt"


def default_ycb_dir() -> Path:
    """Where :func:`ycb` looks without ``root``: ``$FIRMOPT_YCB_DIR``, else ``data_dir() / "ycb"``."""
    env = os.environ.get("FIRMOPT_YCB_DIR")
    return Path(env).expanduser() if env else data_dir() / "ycb"


def _root(root) -> Path:
    if root is None:
        path = default_ycb_dir()
        if not path.is_dir():
            raise YCBDataMissing(
                f"no YCB data at {path}: run '{FETCH_COMMAND}' to download the paper's scans there, "
                "or set FIRMOPT_YCB_DIR (or pass root=...) to a folder that has them")
        return path
    path = Path(root).expanduser()
    if not path.is_dir():
        raise FileNotFoundError(f"YCB directory not found: {path}")
    return path


def available_ycb(root=None) -> tuple[str, ...]:
    """Object folder names (``<id>_<name>``) found under the YCB root."""
    return tuple(sorted(p.name for p in _root(root).iterdir() if p.is_dir() and _FOLDER.match(p.name)))


def _folder(name: str, root: Path) -> Path:
    for folder in available_ycb(root):
        match = _FOLDER.match(folder)
        if name in (folder, match["name"], match["number"]):
            return root / folder
    raise ValueError(f"no YCB object {name!r} under {root}; found: {', '.join(available_ycb(root)) or 'none'}")


def ycb_surface_file(name: str, root=None) -> Path:
    """The surface file :func:`ycb` uses for ``name`` (clean remesh > scan > official layouts)."""
    return _surface_file(_folder(name, _root(root)))


def _surface_file(folder: Path) -> Path:
    candidates = [f"{folder.name}_clean.obj", f"{folder.name}.obj", *_OFFICIAL]
    for candidate in candidates:
        if (folder / candidate).is_file():
            return folder / candidate
    raise FileNotFoundError(f"no mesh file in {folder}; looked for {', '.join(candidates)}")


def ycb(
    name: str,
    root=None,
    *,
    mass: float | None = None,
    density: float | None = None,
    repair: str | None = None,
    collision: str | tuple | None = None,
    contact_surface: str = "scan",
) -> Mesh:
    """Load YCB object ``name`` as a :class:`Mesh` with id ``"ycb:<id>_<name>"``.

    Parameters
    ----------
    name : str
        Folder name (``"006_mustard_bottle"``), short name (``"mustard_bottle"``) or number (``"006"``).
    root : path, optional
        YCB directory; default :func:`default_ycb_dir` (``$FIRMOPT_YCB_DIR`` or the data folder).
    mass, density : float, optional
        Default: the YCB-listed mass (:data:`firmopt.objects.YCB_MASSES`) when known, else 1000 kg/m^3.
    repair : {None, "fill", "hull"}
        Fallback for a non-watertight scan (None raises; the ``_clean`` remesh is used when present).
    collision : optional
        Default: the folder's ``collisions/*.obj`` pieces when present, else CoACD.
    contact_surface : {"scan", "collision"}
        The surface synthesis puts contacts on: the scan, or the union of the collision pieces
        (what MuJoCo collides with; :class:`Mesh`).
    """
    root = _root(root)
    folder = _folder(name, root)
    surface_file = _surface_file(folder)
    if collision is None:
        pieces = sorted(
            (folder / "collisions").glob("*.obj"), key=lambda p: [int(t) for t in re.findall(r"\d+", p.stem)]
        )
        collision = tuple(pieces) if pieces else "coacd"
    if mass is None and density is None:
        mass = YCB_MASSES.get(folder.name)
    return Mesh.load(
        surface_file,
        mass=mass,
        density=1000.0 if density is None else density,
        repair=repair,
        collision=collision,
        name=folder.name,
        id=f"ycb:{folder.name}",
        note=f"YCB {folder.name} from {surface_file.relative_to(root)}",
        contact_surface=contact_surface,
    )
