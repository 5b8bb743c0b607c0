"""Where the studies' work units run: a local process pool or a Ray cluster.

An executor maps a module-level function over work units (seed chunks, grasps) and yields the
results *as they finish*, so the caller can append each one to its record file at once (nothing
is lost when a run is killed). ``"local"`` uses ``concurrent.futures.ProcessPoolExecutor`` (or
the calling process for one worker); ``"ray"`` submits one Ray task per unit to the cluster at
``address`` (default ``$RAY_ADDRESS``, else a local Ray instance), or to the Ray instance the
caller already started with ``ray.init``. Ray is an optional extra: ``pip install 'firmopt[ray]'``.
"""

from __future__ import annotations

import os
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Any, Callable, Iterable, Iterator

__all__ = ["EXECUTORS", "Executor", "LocalExecutor", "RayExecutor", "make_executor", "import_ray"]

EXECUTORS = ("local", "ray")


def import_ray():
    """The ``ray`` module, or a clear ImportError naming the extra to install."""
    try:
        import ray
    except ImportError:
        raise ImportError("--executor ray needs Ray, which is not installed: pip install 'firmopt[ray]'") from None
    return ray


class Executor:
    """Interface: ``map_unordered(fn, units)`` yields ``fn(unit)`` for every unit as it finishes."""

    name = "executor"
    workers = 1

    def map_unordered(self, fn: Callable[[Any], Any], units: Iterable[Any]) -> Iterator[Any]:  # pragma: no cover
        raise NotImplementedError


class LocalExecutor(Executor):
    """Process pool of ``workers`` processes (1: run in the calling process)."""

    name = "local"

    def __init__(self, workers: int = 1):
        if int(workers) != workers or workers < 1:
            raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
        self.workers = int(workers)

    def map_unordered(self, fn, units):
        units = list(units)
        if self.workers == 1 or len(units) <= 1:
            for u in units:
                yield fn(u)
            return
        with ProcessPoolExecutor(max_workers=self.workers, initializer=_single_thread) as pool:
            pending = {pool.submit(fn, u) for u in units}
            try:
                while pending:
                    done, pending = wait(pending, return_when=FIRST_COMPLETED)
                    for fut in done:
                        yield fut.result()
            finally:
                for fut in pending:
                    fut.cancel()


def _single_thread() -> None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")


class RayExecutor(Executor):
    """One Ray task per work unit (``num_cpus=1`` each).

    Parameters
    ----------
    address : str, optional
        Cluster address for ``ray.init`` (default ``$RAY_ADDRESS``; none: a local instance). Ignored
        when Ray is already initialized in this process.
    workers : int
        Largest number of tasks in flight (0: all at once; the cluster schedules them).
    """

    name = "ray"

    def __init__(self, address: str | None = None, workers: int = 0):
        if int(workers) != workers or workers < 0:
            raise ValueError(f"workers must be an integer >= 0 for the ray executor, got {workers!r}")
        self.ray = import_ray()
        self.workers = int(workers)
        if not self.ray.is_initialized():
            self.ray.init(address=address or os.environ.get("RAY_ADDRESS") or None, ignore_reinit_error=True,
                          log_to_driver=False, include_dashboard=False)

    def map_unordered(self, fn, units):
        ray = self.ray
        task = ray.remote(num_cpus=1)(fn)
        queue = list(units)
        limit = self.workers or len(queue)
        pending = []
        while queue or pending:
            while queue and len(pending) < limit:
                pending.append(task.remote(queue.pop(0)))
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                yield ray.get(ref)


def make_executor(kind: str, workers: int = 1, address: str | None = None) -> Executor:
    """The executor named ``kind`` (:data:`EXECUTORS`)."""
    if kind == "local":
        return LocalExecutor(workers)
    if kind == "ray":
        return RayExecutor(address, workers)
    raise ValueError(f"executor must be one of {EXECUTORS}, got {kind!r}")
