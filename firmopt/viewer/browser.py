"""Headless Chromium for the viewer's pages: a screenshot, or the DOM after the scripts ran.

Chromium is not a Python dependency: Debian's ``chromium`` package (``apt-get install chromium``),
``chromium-browser`` or Google Chrome on the PATH. WebGL runs on SwiftShader (software), so no GPU
or display is needed.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

__all__ = ["find_chromium", "screenshot", "dump_dom", "BROWSERS"]

#: Executable names tried, in order.
BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
_FLAGS = ("--headless=new", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader", "--use-angle=swiftshader",
          "--hide-scrollbars")


def find_chromium() -> str | None:
    """The first browser of :data:`BROWSERS` on the PATH, or None."""
    return next((path for name in BROWSERS if (path := shutil.which(name))), None)


def _run(page: Path, args: list[str], width: int, height: int, wait_ms: int, timeout: float) -> str:
    browser = find_chromium()
    if browser is None:
        raise FileNotFoundError(f"no Chromium found (looked for {', '.join(BROWSERS)}); Debian: apt-get install chromium")
    cmd = [browser, *_FLAGS, f"--window-size={width},{height}", f"--virtual-time-budget={wait_ms}", *args,
           Path(page).resolve().as_uri()]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    if proc.returncode != 0:
        raise RuntimeError(f"{browser} exited with code {proc.returncode}: {proc.stderr.strip()[-300:]}")
    return proc.stdout


def screenshot(page: str | Path, png: str | Path, *, width: int = 1400, height: int = 850, wait_ms: int = 20000,
               timeout: float = 180.0) -> Path:
    """A PNG of ``page`` as headless Chromium draws it after ``wait_ms`` of (virtual) time."""
    png = Path(png).resolve()
    png.parent.mkdir(parents=True, exist_ok=True)
    _run(Path(page), [f"--screenshot={png}"], width, height, wait_ms, timeout)
    if not png.is_file():
        raise RuntimeError(f"Chromium wrote no screenshot of {page}")
    return png


def dump_dom(page: str | Path, *, width: int = 1400, height: int = 850, wait_ms: int = 20000,
             timeout: float = 180.0) -> str:
    """The page's DOM (HTML text) after its scripts ran for ``wait_ms`` of (virtual) time."""
    return _run(Path(page), ["--dump-dom"], width, height, wait_ms, timeout)
