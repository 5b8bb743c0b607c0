"""One engine for every resumable run (pools, sweeps, ``firmopt certify --records``, pool scores, studies).

- :func:`fingerprint`: the one settings fingerprint every record is stamped with;
- :class:`RunLog`: the append-only JSONL record file (torn-tail repair, skip what is finished,
  refuse other settings);
- :class:`Executor` (:class:`LocalExecutor`, :class:`RayExecutor`, :func:`make_executor`): where
  the work units run;
- :func:`execute`: the loop that runs the missing units and appends their records, with one
  progress bar (:class:`Progress`).

A client names its units and their keys, builds a :class:`RunLog` with its fingerprint, drops the
units already in it and hands the rest to :func:`execute`.
"""

from .engine import Progress, execute
from .executors import EXECUTORS, Executor, LocalExecutor, RayExecutor, WorkerSetup, import_ray, make_executor
from .fingerprint import FINGERPRINT_SCHEME, canonical_json, fingerprint, is_current_fingerprint
from .log import RunLog, RunMismatch, stored_fingerprint

__all__ = [
    "FINGERPRINT_SCHEME", "fingerprint", "canonical_json", "is_current_fingerprint",
    "RunLog", "RunMismatch", "stored_fingerprint",
    "EXECUTORS", "Executor", "LocalExecutor", "RayExecutor", "WorkerSetup", "make_executor", "import_ray",
    "Progress", "execute",
]
