"""Imported grasp pools: the grasps an importer produced plus an account of what it left out.

The neutral pool format itself is :mod:`firmopt.grasp` (schema ``firmopt.grasp/2``, JSONL, JSON,
NPZ or Parquet through :func:`firmopt.grasp.save_grasps` / :func:`firmopt.grasp.load_grasps`; see
the README section "Grasp pools"). This module adds what an *importer* must return besides the records: an
:class:`ImportReport` that counts every source record, every skipped record with its reason, and
every kept record that carries a warning flag, per object and overall, so an imported pool is
never a silent partial pool.
"""

from __future__ import annotations

import json
import os
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable

from ..grasp import Grasp
from ..records import atomic_write_text, markdown_table, to_jsonable

__all__ = ["Skip", "ImportReport", "ImportedPool", "write_report"]


@dataclass(frozen=True)
class Skip:
    """One source record an importer did not turn into a grasp.

    Attributes
    ----------
    file : str
        Source file of the record.
    index : int
        Index of the record in that file (0-based).
    object : str
        Object id the record belongs to.
    reason : str
        Short fixed reason (one of the importer's documented reasons; used for counting).
    detail : str
        Record-specific detail (values, names).
    """

    file: str
    index: int
    object: str
    reason: str
    detail: str = ""

    def __str__(self) -> str:
        extra = f" ({self.detail})" if self.detail else ""
        return f"{self.file}: grasp {self.index}: {self.reason}{extra}"


@dataclass
class ImportReport:
    """Counts of an import: records read, grasps kept, skips by reason, flags by kind, per object.

    Built incrementally by an importer (:meth:`kept`, :meth:`skipped`); read by users and the CLI
    (:meth:`summary`, :meth:`to_dict`). Invariant: ``records == imported + len(skips)`` overall
    and per object.

    Attributes
    ----------
    source : str
        Importer name (``"dexgraspnet"``).
    root : str
        Dataset root that was read.
    settings : dict
        The importer's conversion settings (tolerances, policies), recorded verbatim.
    skips : list of Skip
        Every skipped record.
    flags : Counter
        Kept grasps per flag (a kept grasp can carry several flags, see its ``meta["flags"]``).
    per_object : dict
        ``object -> {"records": n, "imported": k, "skipped": {reason: count}, "flags": {flag: count}}``.
    """

    source: str
    root: str
    settings: dict = field(default_factory=dict)
    skips: list[Skip] = field(default_factory=list)
    flags: Counter = field(default_factory=Counter)
    per_object: dict = field(default_factory=dict)

    def _entry(self, obj: str) -> dict:
        return self.per_object.setdefault(obj, {"records": 0, "imported": 0, "skipped": Counter(), "flags": Counter()})

    def kept(self, obj: str, flags: Iterable[str] = ()) -> None:
        """Count one record of ``obj`` turned into a grasp, with its warning ``flags``."""
        e = self._entry(obj)
        e["records"] += 1
        e["imported"] += 1
        for f in flags:
            e["flags"][f] += 1
            self.flags[f] += 1

    def skipped(self, skip: Skip) -> None:
        """Count one record left out, with its reason."""
        e = self._entry(skip.object)
        e["records"] += 1
        e["skipped"][skip.reason] += 1
        self.skips.append(skip)

    @property
    def records(self) -> int:
        """Source records read."""
        return sum(e["records"] for e in self.per_object.values())

    @property
    def imported(self) -> int:
        """Grasps produced."""
        return sum(e["imported"] for e in self.per_object.values())

    def skipped_by_reason(self) -> dict[str, int]:
        """Skipped records per reason, overall."""
        return dict(Counter(s.reason for s in self.skips))

    def to_dict(self) -> dict:
        """JSON-ready summary (every skip listed with file, index and reason)."""
        return to_jsonable(
            {
                "source": self.source,
                "root": self.root,
                "settings": self.settings,
                "records": self.records,
                "imported": self.imported,
                "skipped": self.skipped_by_reason(),
                "flags": dict(self.flags),
                "per_object": {
                    k: {"records": e["records"], "imported": e["imported"], "skipped": dict(e["skipped"]),
                        "flags": dict(e["flags"])}
                    for k, e in self.per_object.items()
                },
                "skips": [{"file": s.file, "index": s.index, "object": s.object, "reason": s.reason,
                           "detail": s.detail} for s in self.skips],
            }
        )

    def summary(self) -> str:
        """Markdown table per object (records, imported, skipped and flagged counts) and totals."""
        reasons = sorted({r for e in self.per_object.values() for r in e["skipped"]})
        flags = sorted(self.flags)
        rows = []
        for obj, e in self.per_object.items():
            row = {"object": obj, "records": e["records"], "imported": e["imported"]}
            row.update({f"skipped: {r}": e["skipped"].get(r, 0) for r in reasons})
            row.update({f"flagged: {f}": e["flags"].get(f, 0) for f in flags})
            rows.append(row)
        total = {"object": "all", "records": self.records, "imported": self.imported}
        total.update({f"skipped: {r}": self.skipped_by_reason().get(r, 0) for r in reasons})
        total.update({f"flagged: {f}": self.flags.get(f, 0) for f in flags})
        rows.append(total)
        return f"{self.source} import of {self.root}\n\n" + markdown_table(rows)


class ImportedPool(list):
    """A ``list`` of :class:`~firmopt.grasp.Grasp` records that also carries its :class:`ImportReport`.

    It is a plain list everywhere a ``list[Grasp]`` is expected (``save_grasps``, ``certify``,
    scoring); ``pool.report`` says what the importer read, kept, flagged and skipped.
    """

    def __init__(self, grasps: Iterable[Grasp], report: ImportReport):
        super().__init__(grasps)
        self.report = report


def write_report(path: str | os.PathLike, report: ImportReport) -> Path:
    """Write ``report.to_dict()`` as indented JSON, atomically."""
    return atomic_write_text(Path(path), json.dumps(report.to_dict(), indent=1))
