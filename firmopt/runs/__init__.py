"""One engine for every resumable run (pools, sweeps, ``firmopt certify --records``, pool scores, studies).

- :func:`fingerprint`: the one settings fingerprint every record is stamped with;
- :class:`RunLog`: the append-only JSONL record file (one writer at a time, torn-tail repair,
  skip what is finished, refuse other settings) and its derived :class:`LogView`;
- :class:`Executor` (:class:`LocalExecutor`, :class:`RayExecutor`, :func:`make_executor`): where
  the work units run;
- :func:`execute`: the loop that runs the missing units and appends their records, with one
  progress bar (:class:`Progress`).

A client names its units and their keys, opens a :class:`RunLog` with its fingerprint (``with
RunLog(...) as log``), drops the units already in it and hands the rest to :func:`execute`.
"""

from .engine import Progress, execute
from .executors import (EXECUTORS, Executor, LocalExecutor, RayExecutor, WorkerSetup, die_with_parent, import_ray,
                        make_executor)
from .fingerprint import FINGERPRINT_SCHEME, canonical_json, fingerprint, is_current_fingerprint
from .lock import RunLocked, lock_path
from .log import LogView, RunLog, RunMismatch, stored_fingerprint

__all__ = [
    "FINGERPRINT_SCHEME", "fingerprint", "canonical_json", "is_current_fingerprint",
    "RunLog", "RunMismatch", "LogView", "stored_fingerprint", "RunLocked", "lock_path",
    "EXECUTORS", "Executor", "LocalExecutor", "RayExecutor", "WorkerSetup", "make_executor", "import_ray",
    "die_with_parent",
    "Progress", "execute",
]
