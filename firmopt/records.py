"""Durable record files: atomic writes, append-only JSONL logs and plain tables.

Long runs (pools, sweeps, studies) append one JSON object per line and flush it to disk, so an
interrupted run loses at most the line being written. A record is *committed* by its newline: a
last line without one was cut by a kill, even when it happens to parse. :func:`append_jsonl` and
:func:`repair_torn_tail` drop such a line, and ``read_jsonl(..., committed_only=True)`` (how run
logs are read) skips it, so a record never counts as done and is then deleted.
Whole files (tables, summaries, figures) are written to a temporary file and renamed into place.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any, Iterable, Iterator, Mapping, Sequence

import numpy as np

__all__ = [
    "atomic_write_text",
    "atomic_write_bytes",
    "jsonl_line",
    "append_jsonl",
    "repair_torn_tail",
    "read_jsonl",
    "to_jsonable",
    "markdown_table",
    "csv_table",
    "write_table",
]


def to_jsonable(value: Any) -> Any:
    """Convert numpy scalars/arrays (and nested containers) to JSON-serializable Python values.

    Non-finite floats become the strings ``"inf"``, ``"-inf"`` and ``"nan"`` so files stay valid JSON.
    """
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        if math.isfinite(v):
            return v
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
    return value


def from_json_float(value: Any) -> float:
    """Inverse of :func:`to_jsonable` for one float (accepts the strings inf/-inf/nan)."""
    if value is None:
        return math.nan
    return float(value)


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temporary file in the same folder, then rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        mask = os.umask(0)
        os.umask(mask)
        os.fchmod(fd, 0o666 & ~mask)  # the mode open() would give, not mkstemp's private 0600
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def jsonl_line(record: Mapping) -> str:
    """One record as the line :func:`append_jsonl` writes (compact JSON, newline included)."""
    return json.dumps(to_jsonable(dict(record)), separators=(",", ":")) + "\n"


def append_jsonl(path: str | os.PathLike, records: Mapping | Iterable[Mapping]) -> None:
    """Append one record (a mapping) or several to a JSONL file (in one write) and flush them to disk."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rows = [records] if isinstance(records, Mapping) else list(records)
    payload = "".join(jsonl_line(r) for r in rows)
    with open(path, "a+b") as fh:
        _drop_torn_tail(fh)
        fh.write(payload.encode("utf-8"))
        fh.flush()
        os.fsync(fh.fileno())


def repair_torn_tail(path: str | os.PathLike) -> bool:
    """Cut a torn last line (a write interrupted by a kill) off one of our JSONL files, as
    :func:`append_jsonl` does before appending; returns whether anything was cut.

    Call it before *reading* a file a run will append to: a last record cut just before its
    newline parses, so :func:`read_jsonl` would count it while the next append drops it.
    """
    path = Path(path)
    if not path.exists():
        return False
    with open(path, "rb+") as fh:
        size = fh.seek(0, os.SEEK_END)
        _drop_torn_tail(fh)
        return fh.tell() < size


def _drop_torn_tail(fh) -> None:
    """Truncate an open binary file after its last newline: a run killed mid-write leaves an
    incomplete last record, which is dropped so that new records start on a line of their own."""
    size = fh.seek(0, os.SEEK_END)
    pos = size
    while pos > 0:
        start = max(0, pos - 65536)
        fh.seek(start)
        chunk = fh.read(pos - start)
        k = chunk.rfind(b"\n")
        if k >= 0:
            cut = start + k + 1
            break
        pos = start
    else:
        cut = 0
    if cut < size:
        fh.seek(cut)
        tail = fh.read(min(size - cut, 65536)).lstrip()
        # our lines are ASCII JSON objects (json.dumps escapes the rest): anything else is not a
        # record a kill cut short, and a file that holds it is not one of ours to truncate
        if tail and (not tail.startswith(b"{") or not tail.isascii()):
            raise ValueError(f"{getattr(fh, 'name', 'the file')}: line {_count_lines(fh, cut) + 1} is not a "
                             "JSONL record (nor one cut short by a kill); not a firmopt record file? Move it away "
                             "or choose another file")
        fh.truncate(cut)
    fh.seek(0, os.SEEK_END)


def _count_lines(fh, end: int) -> int:
    fh.seek(0)
    return fh.read(end).count(b"\n")


def read_jsonl(path: str | os.PathLike, *, tolerate_torn_tail: bool = True,
               committed_only: bool = False) -> Iterator[dict]:
    """Yield the records of a JSONL file.

    A malformed *last* line without a newline (a write interrupted by a kill; :func:`append_jsonl`
    drops it before appending) is skipped when ``tolerate_torn_tail``; a malformed line elsewhere
    raises ``ValueError`` naming the file and line number. With ``committed_only`` (run logs) a
    last line without a newline is skipped even when it parses: the kill came before its newline,
    so the record was not committed (and the next append drops it).
    """
    path = Path(path)
    with open(path, "rb") as fh:
        lines = fh.readlines()
    for k, raw in enumerate(lines):
        last_torn = k == len(lines) - 1 and not raw.endswith(b"\n")
        if committed_only and last_torn:
            return
        try:
            line = raw.decode("utf-8")
            if not line.strip():
                continue
            record = json.loads(line)
        except UnicodeDecodeError as exc:
            if tolerate_torn_tail and last_torn:
                return
            raise ValueError(f"{path}: line {k + 1} is not UTF-8 text (byte {exc.start} of the line)") from None
        except json.JSONDecodeError as exc:
            if tolerate_torn_tail and last_torn:
                return
            raise ValueError(f"{path}: line {k + 1} is not valid JSON ({exc.msg})") from None
        yield record


def _fmt(value: Any, floatfmt: str) -> str:
    if isinstance(value, (float, np.floating)):
        v = float(value)
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return format(v, floatfmt)
    if isinstance(value, (bool, np.bool_)):
        return "yes" if value else "no"
    return "" if value is None else str(value)


def markdown_table(rows: Sequence[Mapping], columns: Sequence[str] | None = None, floatfmt: str = ".4g") -> str:
    """Render rows (mappings) as a GitHub-flavoured Markdown table."""
    cols = list(columns) if columns is not None else (list(rows[0].keys()) if rows else [])
    out = ["| " + " | ".join(cols) + " |", "|" + "|".join("---" for _ in cols) + "|"]
    for r in rows:
        out.append("| " + " | ".join(_fmt(r.get(c), floatfmt) for c in cols) + " |")
    return "\n".join(out) + "\n"


def csv_table(rows: Sequence[Mapping], columns: Sequence[str] | None = None) -> str:
    """Render rows (mappings) as CSV text (full float precision)."""
    cols = list(columns) if columns is not None else (list(rows[0].keys()) if rows else [])
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(cols)
    for r in rows:
        writer.writerow(["" if r.get(c) is None else to_jsonable(r.get(c)) for c in cols])
    return buf.getvalue()


def write_table(path_stem: str | os.PathLike, rows: Sequence[Mapping], columns: Sequence[str] | None = None,
                floatfmt: str = ".4g", title: str | None = None) -> tuple[Path, Path]:
    """Write ``<stem>.md`` and ``<stem>.csv`` atomically; return both paths."""
    stem = Path(path_stem)
    md = markdown_table(rows, columns, floatfmt)
    if title:
        md = f"**{title}**\n\n{md}"
    return (
        atomic_write_text(stem.with_suffix(".md"), md),
        atomic_write_text(stem.with_suffix(".csv"), csv_table(rows, columns)),
    )
