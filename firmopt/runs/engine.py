"""Run the missing units of a resumable run: execute them, append each result to the log, show progress.

:func:`execute` is the loop every resumable command shares: the units it is given (the caller
has dropped those its :class:`~firmopt.runs.RunLog` already holds) run on an executor, and each
result is turned into records and appended to the log the moment it arrives, under one progress
bar (:class:`Progress`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Iterable, Mapping, Sequence

from .executors import Executor, LocalExecutor, WorkerSetup
from .log import RunLog

__all__ = ["Progress", "execute"]


@dataclass(frozen=True)
class Progress:
    """A tqdm progress bar over records.

    Attributes
    ----------
    desc, unit : str
        Label and unit of the bar.
    total : int
        Records expected in all (those already in the log included).
    initial : int
        Records already in the log when the run starts.
    enabled : bool
        Show the bar at all.
    postfix : callable, optional
        ``postfix(log)``: a mapping shown after the counts, refreshed after every result.
    """

    desc: str
    unit: str
    total: int
    initial: int = 0
    enabled: bool = True
    postfix: Callable[[RunLog], Mapping[str, Any]] | None = None

    def bar(self):
        from tqdm.auto import tqdm

        return tqdm(total=self.total, initial=self.initial, desc=self.desc, unit=self.unit, disable=not self.enabled)


def _as_records(result: Any) -> Sequence[Mapping]:
    return [result] if isinstance(result, Mapping) else list(result)


def execute(fn: Callable, units: Iterable, log: RunLog, *, executor: Executor | None = None,
            record: Callable[[Any], Mapping | Sequence[Mapping]] = _as_records, setup: WorkerSetup | None = None,
            local: Any = None, chunksize: int = 1, ordered: bool = False, progress: Progress | None = None) -> None:
    """Run ``fn`` over ``units`` on ``executor`` and append ``record(result)`` to ``log`` as each finishes.

    Parameters
    ----------
    fn : callable
        A module-level function: ``fn(unit)``, or ``fn(context, unit)`` with ``setup``.
    units : iterable
        The units still to do, read lazily: an iterator (a generator over a pool file) is consumed
        a bounded window ahead of the records appended, so a run of any length holds a few dozen
        units and results at a time (:data:`firmopt.runs.executors.WINDOW_PER_WORKER`).
    log : RunLog
        The opened log the records go to.
    executor : Executor, optional
        Default: this process (:class:`LocalExecutor` with one worker).
    record : callable
        ``record(result)``: the record (a mapping) or records to append for one result (default:
        the result itself).
    setup, local, chunksize
        See :meth:`Executor.run`.
    ordered : bool
        Append in the order of ``units`` (results that finish early wait for those before them).
    progress : Progress, optional
        The bar, advanced by the number of records appended.
    """
    executor = executor or LocalExecutor(1)
    mapper = executor.map_ordered if ordered else executor.map_unordered
    bar = progress.bar() if progress is not None else None
    try:
        for result in mapper(fn, units, setup=setup, local=local, chunksize=chunksize):
            rows = log.append(record(result))
            if bar is not None:
                bar.update(len(rows))
                if progress.postfix is not None:
                    bar.set_postfix(progress.postfix(log))
    finally:
        if bar is not None:
            bar.close()
