"""The record file of a resumable run: append-only JSONL, keyed, stamped with a settings fingerprint.

A :class:`RunLog` holds the finished work of a run: one JSON record per line, appended (and
flushed to disk) as each unit of work finishes, so a killed run loses at most the unit in flight.
Opening it repairs a torn last line (:func:`firmopt.records.repair_torn_tail`), reads the
records, and

- **refuses a mismatch**: a record stamped with other settings than this run's (or with a
  fingerprint of an older scheme, :mod:`firmopt.runs.fingerprint`) raises :class:`RunMismatch`
  naming the file, instead of mixing two runs in one file;
- **skips what is finished**: ``key in log`` tells whether a unit's record is there (a later line
  supersedes an earlier one with the same key), so a rerun computes only the rest.

Logs that several settings share (``settings=None``; e.g. the certificates of several priors in
one ``--records`` file) put the fingerprint into each record's key instead, and still refuse an
older scheme. Without a path the log keeps its records in memory only.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Callable, Hashable, Iterable, Iterator, Mapping

from ..records import append_jsonl, read_jsonl, repair_torn_tail, to_jsonable
from .fingerprint import FINGERPRINT_SCHEME, is_current_fingerprint

__all__ = ["RunLog", "RunMismatch", "stored_fingerprint"]


class RunMismatch(ValueError):
    """A record file holds records made with other settings, or stamped by an older scheme."""


def stored_fingerprint(record: Mapping) -> Any:
    """The fingerprint a record carries (its ``"settings"`` field)."""
    return record.get("settings")


class RunLog:
    """The records of one resumable run (see the module docstring).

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
    mismatch : str
        What a refused file holds, for the error (e.g. ``"runs made with other settings"``).
    """

    def __init__(self, path: str | os.PathLike | None, key: Callable[[Mapping], Hashable], *,
                 settings: str | Callable[[Mapping], str] | None = None,
                 stamp: Callable[[Mapping], Any] = stored_fingerprint,
                 finished: Callable[[Mapping], bool] | None = None,
                 mismatch: str = "records made with other settings"):
        self.path = None if path is None else Path(path)
        self._key = key
        self._settings = settings
        self._stamp = stamp
        self._finished = finished or (lambda record: True)
        self._mismatch = mismatch
        self._done: dict[Hashable, dict] = {}
        self._read = False

    # ------------------------------------------------------------------ reading
    def open(self) -> "RunLog":
        """Repair the file's torn tail, read its records and check their fingerprints."""
        self._done = {}
        if self.path is not None and self.path.exists():
            repair_torn_tail(self.path)
            for line, record in enumerate(read_jsonl(self.path), start=1):
                self._check(record, line)
                if self._finished(record):
                    self._done[self._key(record)] = record
        self._read = True
        return self

    def _check(self, record: Mapping, line: int) -> None:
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

    # ------------------------------------------------------------------ queries
    def __contains__(self, key: Hashable) -> bool:
        return key in self._done

    def __len__(self) -> int:
        return len(self._done)

    def get(self, key: Hashable, default: Any = None) -> Any:
        """The finished record of ``key`` (``default`` if there is none)."""
        return self._done.get(key, default)

    def records(self) -> Iterator[dict]:
        """The finished records, one per key."""
        return iter(self._done.values())

    # ------------------------------------------------------------------ writing
    def append(self, records: Mapping | Iterable[Mapping]) -> list[dict]:
        """Write finished records (one, or several as one append) and count them as done.

        Returns them as plain JSON data (numpy values converted), as a resumed run reads them.
        """
        if not self._read:
            raise RuntimeError("open() the run log before appending to it")
        rows = [to_jsonable(dict(r)) for r in ([records] if isinstance(records, Mapping) else records)]
        if self.path is not None and rows:
            append_jsonl(self.path, rows)
        for r in rows:
            if self._finished(r):
                self._done[self._key(r)] = r
        return rows
