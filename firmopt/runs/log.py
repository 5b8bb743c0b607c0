"""The record file of a resumable run: append-only JSONL, keyed, stamped, locked, and its derived view.

A :class:`RunLog` holds the finished work of a run: one JSON record per line, appended (and
flushed to disk) as each unit of work finishes, so a killed run loses at most the unit in flight.
A unit's record is written in one append: it is either in the file, whole and ended by its
newline, or not at all. Opening the log

- **locks it** (:mod:`firmopt.runs.lock`): a second writer of the same file is refused, naming
  the first, until :meth:`RunLog.close`;
- **repairs a torn tail**: a last line without its newline was cut by a kill and is dropped, even
  when it parses (:func:`firmopt.records.repair_torn_tail`), so its unit is run again;
- **refuses a mismatch**: a record stamped with other settings than this run's (or with a
  fingerprint of an older scheme, :mod:`firmopt.runs.fingerprint`, or another record schema)
  raises :class:`RunMismatch` naming the file, instead of mixing two runs in one file;
- **skips what is finished**: ``key in log`` tells whether a unit's record is there (a later line
  supersedes an earlier one with the same key), so a rerun computes only the rest;
- **reconciles its view**: a :class:`LogView` is a second file listing one part of every finished
  record (a pool file: the grasps of the seeds' run records). It is written after the log and
  rebuilt from the log on open, so a kill between the two writes can neither lose nor duplicate
  a line of it.

Logs that several settings share (``settings=None``; e.g. the certificates of several priors in
one ``--records`` file) put the fingerprint into each record's key instead, and still refuse an
older scheme. Without a path the log keeps its records in memory only (no file, no lock).

A log with a file holds no records in memory, only the key and byte offset of each finished
record's line (its memory grows by one key per unit, not one record): :meth:`RunLog.get` reads
a record back from the file, :meth:`RunLog.records` streams them, and opening the log reads the
file line by line, so a run of ``10^5`` units resumes and appends in flat memory.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Hashable, Iterable, Iterator, Mapping

from ..records import (
    append_jsonl,
    atomic_file,
    jsonl_entries,
    jsonl_line,
    read_jsonl_at,
    repair_torn_tail,
    to_jsonable,
)
from .fingerprint import FINGERPRINT_SCHEME, is_current_fingerprint
from .lock import acquire, release

__all__ = ["RunLog", "RunMismatch", "LogView", "stored_fingerprint"]


class RunMismatch(ValueError):
    """A record file holds records made with other settings, or stamped by an older scheme."""


def stored_fingerprint(record: Mapping) -> Any:
    """The fingerprint a record carries (its ``"settings"`` field)."""
    return record.get("settings")


@dataclass(frozen=True)
class LogView:
    """A file derived from a log: ``line(record)`` of every finished record (``None``: no line), in log order.

    It is appended after each log append and rebuilt from the log when the log is opened (a kill
    can only leave it lagging the log, or torn). A view file without its log (another program's
    file, or a deleted log) is refused, not overwritten.
    """

    path: Path
    line: Callable[[Mapping], Mapping | None]


class RunLog:
    """The records of one resumable run (see the module docstring); use it as a context manager.

    Parameters
    ----------
    path : path or None
        The JSONL file (created on the first append); ``None`` keeps the records in memory.
    key : callable
        ``key(record)``: the unit of work a record finishes (hashable).
    settings : str, callable or None
        The fingerprint every record must carry, or ``settings(record)`` giving the one a record
        must carry (records of several kinds in one file); ``None``: records of any settings share
        the file (the key must then tell them apart).
    stamp : callable
        ``stamp(record)``: the fingerprint a record carries (default :func:`stored_fingerprint`).
    finished : callable, optional
        ``finished(record)``: whether a record counts as done (default: every record); the units
        of the others are run again and their new records supersede them.
    schema : str, optional
        The ``"schema"`` field every record must carry (another one is refused).
    view : LogView, optional
        A file kept equal to the finished records' lines (see :class:`LogView`).
    mismatch : str
        What a refused file holds, for the error (e.g. ``"runs made with other settings"``).
    """

    def __init__(self, path: str | os.PathLike | None, key: Callable[[Mapping], Hashable], *,
                 settings: str | Callable[[Mapping], str] | None = None,
                 stamp: Callable[[Mapping], Any] = stored_fingerprint,
                 finished: Callable[[Mapping], bool] | None = None,
                 schema: str | None = None,
                 view: LogView | None = None,
                 mismatch: str = "records made with other settings"):
        self.path = None if path is None else Path(path)
        self.view = view
        self._key = key
        self._settings = settings
        self._stamp = stamp
        self._finished = finished or (lambda record: True)
        self._schema = schema
        self._mismatch = mismatch
        # finished units: key -> byte offset of the record's line (a file), or the record (in memory)
        self._done: dict[Hashable, Any] = {}
        self._reader = None  # the file opened for reading records back
        self._lock: int | None = None
        self._open = False

    # ------------------------------------------------------------------ opening and closing
    def open(self) -> "RunLog":
        """Lock the file, repair its torn tail, read and check its records, reconcile the view."""
        self._done = {}
        if self.path is not None:
            self._lock = acquire(self.path)
        try:
            if self.path is not None and self.path.exists():
                repair_torn_tail(self.path)
                entries = jsonl_entries(self.path, committed_only=True)
                for count, (_, offset, record) in enumerate(entries, start=1):  # messages count records
                    if not isinstance(record, dict):
                        raise ValueError(f"{self.path}: line {count} must be a JSON object (a record), got "
                                         f"{type(record).__name__}")
                    self._check(record, count)
                    self._keep(record, offset)
            if self.view is not None and self.path is not None:
                self._reconcile()
        except BaseException:
            self.close()
            raise
        self._open = True
        return self

    def close(self) -> None:
        """Release the lock (appending needs :meth:`open` again)."""
        if self._reader is not None:
            self._reader.close()
            self._reader = None
        release(self._lock)
        self._lock = None
        self._open = False

    def __enter__(self) -> "RunLog":
        return self.open()

    def __exit__(self, *exc) -> None:
        self.close()

    def _check(self, record: Mapping, line: int) -> None:
        if self._schema is not None and record.get("schema") != self._schema:
            raise RunMismatch(f"{self.path}: line {line} is a record of schema {record.get('schema')!r}, not "
                              f"{self._schema!r} (written by an earlier firmopt); resume it with that version, or "
                              "start a new file")
        stamp = self._stamp(record)
        if not is_current_fingerprint(stamp):
            raise RunMismatch(
                f"{self.path}: line {line} carries the settings fingerprint {stamp!r}, not one of scheme "
                f"{FINGERPRINT_SCHEME!r} (the file was written by an earlier firmopt, whose fingerprints cannot be "
                f"compared with this one's); resume it with that version, or start a new file")
        expected = self._settings(record) if callable(self._settings) else self._settings
        if expected is not None and stamp != expected:
            raise RunMismatch(f"{self.path} holds {self._mismatch} (line {line}): resuming would mix two runs in one "
                              f"file; resume it with the same settings, or choose another file")

    def _keep(self, record: dict, offset: int | None) -> None:
        if self._finished(record):
            key = _compact(self._key(record))
            self._done.pop(key, None)  # a superseding record moves to its own line's place
            self._done[key] = record if offset is None else offset

    def _reconcile(self) -> None:
        path = self.view.path
        want = (jsonl_line(v).encode("utf-8") for v in map(self.view.line, self.records()) if v is not None)
        if _same_lines(path, want):
            return
        if path.exists() and path.read_bytes().strip() and not self.path.exists():
            raise RunMismatch(f"{path} exists without its run log {self.path} (another program's file, or its log was "
                              "deleted); choose another output, or move the file away")
        with atomic_file(path) as fh:  # the lines a kill kept the view from writing (or a torn one)
            for v in map(self.view.line, self.records()):
                if v is not None:
                    fh.write(jsonl_line(v).encode("utf-8"))

    # ------------------------------------------------------------------ queries
    def __contains__(self, key: Hashable) -> bool:
        return key in self._done

    def __len__(self) -> int:
        return len(self._done)

    def get(self, key: Hashable, default: Any = None) -> Any:
        """The finished record of ``key`` (``default`` if there is none), read back from the file."""
        if key not in self._done:
            return default
        entry = self._done[key]
        return entry if self.path is None else self._read(entry)

    def records(self) -> Iterator[dict]:
        """The finished records, one per key, in the order of their lines (streamed from the file)."""
        entries = list(self._done.values())  # in line order (a superseding line moved to its place)
        if self.path is None or not entries:
            yield from entries
            return
        with open(self.path, "rb") as fh:
            for offset in entries:
                yield read_jsonl_at(fh, offset)

    def _read(self, offset: int) -> dict:
        if not self._open:  # a closed log is still read (its file is append-only), without a lasting handle
            with open(self.path, "rb") as fh:
                return read_jsonl_at(fh, offset)
        if self._reader is None:
            self._reader = open(self.path, "rb")  # noqa: SIM115 (closed by close())
        return read_jsonl_at(self._reader, offset)

    # ------------------------------------------------------------------ writing
    def append(self, records: Mapping | Iterable[Mapping]) -> list[dict]:
        """Write finished records (one, or several as one append), then their view lines; count them as done.

        Returns them as plain JSON data (numpy values converted), as a resumed run reads them.
        """
        if not self._open:
            raise RuntimeError("open() the run log before appending to it")
        rows = [to_jsonable(dict(r)) for r in ([records] if isinstance(records, Mapping) else records)]
        offsets: list[int | None] = [None] * len(rows)
        if self.path is not None and rows:
            offset = append_jsonl(self.path, rows)
            for k, r in enumerate(rows):
                offsets[k] = offset
                offset += len(jsonl_line(r).encode("utf-8"))
            if self.view is not None:
                lines = [v for v in (self.view.line(r) for r in rows if self._finished(r)) if v is not None]
                if lines:
                    append_jsonl(self.view.path, lines)
        for r, offset in zip(rows, offsets):
            self._keep(r, offset)
        return rows


def _compact(key: Hashable) -> Hashable:
    """``key`` with its strings interned: a run's keys repeat their settings fingerprints unit after unit."""
    if isinstance(key, str):
        return sys.intern(key)
    if isinstance(key, tuple):
        return tuple(sys.intern(k) if isinstance(k, str) else k for k in key)
    return key


def _same_lines(path: Path, lines: Iterator[bytes]) -> bool:
    """Whether the file at ``path`` (missing: empty) holds exactly ``lines``, compared line by line."""
    if not path.exists():
        return next(lines, None) is None
    with open(path, "rb") as fh:
        for want in lines:
            if fh.readline() != want:
                return False
        return fh.read(1) == b""
