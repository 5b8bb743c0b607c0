"""One writer per record file: an exclusive ``flock`` on ``<file>.lock`` while a run writes it.

A second copy of a command on the same output refuses to start (:class:`RunLocked`, naming the
process that holds the file and its command line) instead of writing every record twice. The
lock belongs to the open file, so the kernel releases it when its holder dies, however it dies
(no stale lock after a kill); the ``.lock`` file itself stays behind, holding the last writer's
pid and command. Where ``fcntl`` does not exist (Windows) there is no lock.
"""

from __future__ import annotations

import json
import os
import socket
import sys
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None

__all__ = ["RunLocked", "lock_path", "acquire", "release", "holding", "release_inherited"]

# lock file descriptors this process holds; a forked worker closes its copies (release_inherited)
_held: dict[int, Path] = {}


class RunLocked(OSError):
    """Another process is writing this record file."""


def lock_path(path: str | os.PathLike) -> Path:
    """The lock file of a record file: ``<file>.lock`` beside it."""
    path = Path(path)
    return path.with_name(path.name + ".lock")


def acquire(path: str | os.PathLike) -> int | None:
    """Take the exclusive lock of record file ``path`` (the folder is created); returns its handle.

    Raises
    ------
    RunLocked
        Another process holds it (the message names its pid, host and command).
    """
    if fcntl is None:  # pragma: no cover
        return None
    lock = lock_path(path)
    lock.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(lock, os.O_RDWR | os.O_CREAT | getattr(os, "O_CLOEXEC", 0), 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        holder = _describe(os.pread(fd, 65536, 0))
        os.close(fd)
        raise RunLocked(f"{path} is being written by another run ({holder}); wait for it to finish or stop it, "
                        f"then rerun to resume") from None
    me = {"pid": os.getpid(), "host": socket.gethostname(), "command": " ".join(sys.argv),
          "since": time.strftime("%Y-%m-%d %H:%M:%S")}
    os.ftruncate(fd, 0)
    os.pwrite(fd, (json.dumps(me) + "\n").encode(), 0)
    _held[fd] = lock
    return fd


def _describe(raw: bytes) -> str:
    try:
        h = json.loads(raw.decode())
        return f"pid {h['pid']} on {h['host']} since {h['since']}: {h['command']}"
    except (ValueError, KeyError, TypeError):
        return "a process that has not yet written its pid"


def release(fd: int | None) -> None:
    """Give the lock back (the ``.lock`` file stays)."""
    if fd is None or fd not in _held:
        return
    del _held[fd]
    fcntl.flock(fd, fcntl.LOCK_UN)
    os.close(fd)


@contextmanager
def holding(path: str | os.PathLike) -> Iterator[None]:
    """Hold the lock of record file ``path`` for a ``with`` block (e.g. to delete the file for a restart)."""
    fd = acquire(path)
    try:
        yield
    finally:
        release(fd)


def release_inherited() -> None:
    """In a forked worker: close the lock descriptors copied from the parent (the parent keeps its lock;
    a worker that outlived it would otherwise hold the file for a dead run)."""
    for fd in list(_held):
        del _held[fd]
        try:
            os.close(fd)
        except OSError:
            pass
