"""Durable record files: atomic writes, append-only JSONL logs and plain tables.

Long runs (pools, sweeps, studies) append one JSON object per line and flush it to disk, so an
interrupted run loses at most the line being written. A record is *committed* by its newline: a
last line without one was cut by a kill, even when it happens to parse. :func:`append_jsonl` and
:func:`repair_torn_tail` drop such a line, and ``read_jsonl(..., committed_only=True)`` (how run
logs are read) skips it, so a record never counts as done and is then deleted.
Whole files (tables, summaries, figures) are written to a temporary file and renamed into place.
"""

from __future__ import annotations

import contextlib
import csv
import io
import itertools
import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any, BinaryIO, Iterable, Iterator, Mapping, Sequence

import numpy as np

__all__ = [
    "atomic_write_text",
    "atomic_write_bytes",
    "jsonl_line",
    "append_jsonl",
    "repair_torn_tail",
    "read_jsonl",
    "jsonl_entries",
    "read_jsonl_at",
    "atomic_file",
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
    with atomic_file(path) as fh:
        fh.write(data)
    return Path(path)


@contextlib.contextmanager
def atomic_file(path: str | os.PathLike) -> Iterator[BinaryIO]:
    """A binary file to write that replaces ``path`` atomically when the block ends without error.

    It is a temporary file in the same folder, flushed to disk and renamed into place at the end
    (an error or a kill leaves ``path`` as it was), so a large file (a table of ``10^5`` rows) is
    written as it comes, never held whole in memory.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        mask = os.umask(0)
        os.umask(mask)
        os.fchmod(fd, 0o666 & ~mask)  # the mode open() would give, not mkstemp's private 0600
        with os.fdopen(fd, "wb") as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def jsonl_line(record: Mapping) -> str:
    """One record as the line :func:`append_jsonl` writes (compact JSON, newline included)."""
    return json.dumps(to_jsonable(dict(record)), separators=(",", ":")) + "\n"


def append_jsonl(path: str | os.PathLike, records: Mapping | Iterable[Mapping]) -> int:
    """Append one record (a mapping) or several to a JSONL file (in one write) and flush them to disk.

    Returns the byte offset of the first appended line (the file's size before the write, a torn
    tail cut); the lines follow it as :func:`jsonl_line` writes them.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rows = [records] if isinstance(records, Mapping) else list(records)
    payload = "".join(jsonl_line(r) for r in rows)
    with open(path, "a+b") as fh:
        _drop_torn_tail(fh)
        start = fh.tell()
        fh.write(payload.encode("utf-8"))
        fh.flush()
        os.fsync(fh.fileno())
    return start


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
    """Yield the records of a JSONL file, reading it line by line (never whole).

    A malformed *last* line without a newline (a write interrupted by a kill; :func:`append_jsonl`
    drops it before appending) is skipped when ``tolerate_torn_tail``; a malformed line elsewhere
    raises ``ValueError`` naming the file and line number. With ``committed_only`` (run logs) a
    last line without a newline is skipped even when it parses: the kill came before its newline,
    so the record was not committed (and the next append drops it).
    """
    for _, _, record in jsonl_entries(path, tolerate_torn_tail=tolerate_torn_tail, committed_only=committed_only):
        yield record


def jsonl_entries(path: str | os.PathLike, *, tolerate_torn_tail: bool = True,
                  committed_only: bool = False) -> Iterator[tuple[int, int, Any]]:
    """``(line, offset, record)`` of every record of a JSONL file (:func:`read_jsonl`'s rules).

    ``line`` counts from 1 (blank lines included), ``offset`` is the line's first byte in the file
    (:func:`read_jsonl_at` reads the record there again).
    """
    path = Path(path)
    offset = 0
    with open(path, "rb") as fh:
        for k, raw in enumerate(fh):
            start, offset = offset, offset + len(raw)
            last_torn = not raw.endswith(b"\n")  # only the last line can lack its newline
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
            yield k + 1, start, record


def read_jsonl_at(fh: Any, offset: int) -> Any:
    """The record of the JSONL line that starts at byte ``offset`` of the open binary file ``fh``."""
    fh.seek(offset)
    return json.loads(fh.readline())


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


def markdown_table(rows: Iterable[Mapping], columns: Sequence[str] | None = None, floatfmt: str = ".4g") -> str:
    """Render rows (mappings) as a GitHub-flavoured Markdown table."""
    cols, it = _columns(rows, columns)
    return "".join([_markdown_head(cols), *(_markdown_row(r, cols, floatfmt) for r in it)])


def csv_table(rows: Iterable[Mapping], columns: Sequence[str] | None = None) -> str:
    """Render rows (mappings) as CSV text (full float precision)."""
    cols, it = _columns(rows, columns)
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(cols)
    for r in it:
        writer.writerow(_csv_row(r, cols))
    return buf.getvalue()


def write_table(path_stem: str | os.PathLike, rows: Iterable[Mapping], columns: Sequence[str] | None = None,
                floatfmt: str = ".4g", title: str | None = None) -> tuple[Path, Path]:
    """Write ``<stem>.md`` and ``<stem>.csv`` atomically; return both paths.

    ``rows`` may be an iterator: the rows go to both files as they come (a table of a large pool
    is never held in memory).
    """
    stem = Path(path_stem)
    md, csv_path = stem.with_suffix(".md"), stem.with_suffix(".csv")
    cols, it = _columns(rows, columns)
    with atomic_file(md) as fmd, atomic_file(csv_path) as fcsv:
        out_md = io.TextIOWrapper(fmd, encoding="utf-8", newline="")
        out_csv = io.TextIOWrapper(fcsv, encoding="utf-8", newline="")
        writer = csv.writer(out_csv, lineterminator="\n")
        if title:
            out_md.write(f"**{title}**\n\n")
        out_md.write(_markdown_head(cols))
        writer.writerow(cols)
        for r in it:
            out_md.write(_markdown_row(r, cols, floatfmt))
            writer.writerow(_csv_row(r, cols))
        for out in (out_md, out_csv):
            out.flush()
            out.detach()  # atomic_file flushes, syncs and closes the binary file
    return md, csv_path


def _columns(rows: Iterable[Mapping], columns: Sequence[str] | None) -> tuple[list[str], Iterator[Mapping]]:
    """The columns (default: the first row's keys) and the rows, as an iterator."""
    it = iter(rows)
    if columns is not None:
        return list(columns), it
    first = next(it, None)
    if first is None:
        return [], it
    return list(first.keys()), itertools.chain([first], it)


def _markdown_head(cols: Sequence[str]) -> str:
    return "| " + " | ".join(cols) + " |\n" + "|" + "|".join("---" for _ in cols) + "|\n"


def _markdown_row(r: Mapping, cols: Sequence[str], floatfmt: str) -> str:
    return "| " + " | ".join(_fmt(r.get(c), floatfmt) for c in cols) + " |\n"


def _csv_row(r: Mapping, cols: Sequence[str]) -> list:
    return ["" if r.get(c) is None else to_jsonable(r.get(c)) for c in cols]
