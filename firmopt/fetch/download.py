"""Resumable HTTP downloads with a pinned sha256 and a progress bar.

``download(url, dest, sha256=...)`` writes ``dest`` atomically: bytes go to ``dest.part``; a rerun
after an interruption asks the server for the rest (``Range: bytes=<have>-``) and appends when it
answers ``206 Partial Content`` (a server that ignores ranges answers ``200`` and the file starts
over). The finished file's sha256 is compared with the pinned one: on a mismatch the partial file is
deleted and :class:`ChecksumError` says so; only a verified file is renamed to ``dest``.
"""

from __future__ import annotations

import hashlib
import http.client
import urllib.error
import urllib.request
from pathlib import Path

__all__ = ["download", "sha256_of", "ChecksumError", "DownloadError"]

CHUNK = 1 << 16


class ChecksumError(ValueError):
    """A downloaded file whose sha256 is not the pinned one (the partial file has been deleted)."""


class DownloadError(OSError):
    """A download that did not complete (the partial file is kept: rerun to resume)."""


def sha256_of(path: Path) -> str:
    """Hex sha256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _total(resp, start: int) -> int | None:
    rng = resp.headers.get("Content-Range")  # "bytes 100-999/1000"
    if rng and "/" in rng and rng.rsplit("/", 1)[1].strip().isdigit():
        return int(rng.rsplit("/", 1)[1])
    length = resp.headers.get("Content-Length")
    return start + int(length) if length and length.isdigit() else None


def download(url: str, dest: str | Path, *, sha256: str | None = None, progress: bool = True,
             desc: str | None = None, timeout: float = 60.0) -> str:
    """Download ``url`` to ``dest`` (resuming ``dest.part``) and return the file's sha256.

    Parameters
    ----------
    url : str
        An ``http(s)://`` (or ``file://``) address.
    dest : path
        The final file; its folder is created.
    sha256 : str, optional
        The pinned digest (hex). None accepts any content (the caller reports the digest).
    progress : bool
        Show a tqdm byte counter.

    Raises
    ------
    ChecksumError
        The content's sha256 is not ``sha256`` (``dest.part`` is deleted).
    DownloadError
        The server refused or the connection ended early (``dest.part`` is kept for a resume).
    """
    from tqdm.auto import tqdm

    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    part = dest.with_name(dest.name + ".part")
    start = part.stat().st_size if part.exists() else 0
    headers = {"User-Agent": "firmopt"} | ({"Range": f"bytes={start}-"} if start else {})
    try:
        resp = urllib.request.urlopen(urllib.request.Request(url, headers=headers), timeout=timeout)
    except urllib.error.HTTPError as exc:
        if exc.code != 416 or not start:  # 416: nothing left to send, the partial file is complete
            raise DownloadError(f"{url}: HTTP {exc.code} {exc.reason}") from None
        resp = None
    except (urllib.error.URLError, OSError) as exc:
        raise DownloadError(f"{url}: {getattr(exc, 'reason', exc)} (rerun to resume)") from None
    if resp is not None:
        with resp:
            resumed = start > 0 and getattr(resp, "status", 200) == 206
            start = start if resumed else 0
            total = _total(resp, start)
            bar = tqdm(total=total, initial=start, unit="B", unit_scale=True, unit_divisor=1024,
                       desc=desc or dest.name, disable=not progress, leave=False)
            with bar, open(part, "ab" if resumed else "wb") as out:
                try:
                    for block in iter(lambda: resp.read(CHUNK), b""):
                        out.write(block)
                        bar.update(len(block))
                except (OSError, http.client.HTTPException) as exc:
                    raise DownloadError(f"{url}: connection lost after {part.stat().st_size} bytes ({exc}); "
                                        f"rerun to resume from {part}") from None
        have = part.stat().st_size
        if total is not None and have < total:
            raise DownloadError(f"{url}: got {have} of {total} bytes; rerun to resume from {part}")
    digest = sha256_of(part)
    if sha256 is not None and digest != sha256.lower():
        part.unlink()
        raise ChecksumError(f"{url}: sha256 {digest} is not the pinned {sha256.lower()}; "
                            f"deleted the partial file {part}")
    part.replace(dest)
    return digest
