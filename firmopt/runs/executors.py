"""Where the work units of a run execute: the calling process, a local process pool, or a Ray cluster.

An executor maps a module-level function over work units (seeds, grasps, certificates) and
yields the results *as they finish* (or in input order, on request), so the caller can append
each one to its record file at once. ``"local"`` runs in the calling process for one worker and
in a ``concurrent.futures.ProcessPoolExecutor`` otherwise; ``"ray"`` submits one Ray task per
chunk of units to the cluster at ``address`` (default ``$RAY_ADDRESS``, else a local Ray
instance), or to the instance the caller already started with ``ray.init``. Ray is an optional
extra: ``pip install 'firmopt[ray]'``.

Worker processes die with the run that started them: a killed ``firmopt synthesize`` leaves no
worker behind to finish its seeds unseen (on Linux the kernel kills them, ``PR_SET_PDEATHSIG``; a
watchdog thread on the parent's pid covers the other systems and start methods).

Units stream: an executor reads its units lazily (an iterator is never turned into a list) and
keeps a bounded window of chunks in flight (:data:`WINDOW_PER_WORKER` per worker), so a run of
``10^5`` units holds a few dozen of them, and their results, at any time.

Work that needs an expensive per-process context (a compiled synthesis problem, the meshes of a
sweep) passes a :class:`WorkerSetup`: each worker process builds the context once and the
function is called as ``fn(context, unit)``.
"""

from __future__ import annotations

import collections
import ctypes
import itertools
import os
import signal
import sys
import threading
import time
import uuid
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Iterator, Sequence

from ..validation import check_choice, check_int
from .lock import release_inherited

__all__ = ["EXECUTORS", "Executor", "LocalExecutor", "RayExecutor", "WorkerSetup", "make_executor", "import_ray",
           "die_with_parent"]

EXECUTORS = ("local", "ray")


def import_ray():
    """The ``ray`` module, or a clear ImportError naming the extra to install."""
    try:
        import ray
    except ImportError:
        raise ImportError("--executor ray needs Ray, which is not installed: pip install 'firmopt[ray]'") from None
    return ray


@dataclass(frozen=True)
class WorkerSetup:
    """How a worker process builds the context its calls share: ``build(*args)``, once per process.

    ``build`` must be a module-level function and ``args`` picklable (they travel to every worker).
    """

    build: Callable[..., Any]
    args: tuple = ()
    token: str = field(default_factory=lambda: uuid.uuid4().hex)


# the context of the setup this worker process last built (one at a time: a new run replaces it)
_CONTEXT: dict[str, Any] = {}


def _context(setup: WorkerSetup | None) -> Any:
    if setup is None:
        return None
    if _CONTEXT.get("token") != setup.token:
        _CONTEXT.clear()
        _CONTEXT.update(token=setup.token, value=setup.build(*setup.args))
    return _CONTEXT["value"]


_PR_SET_PDEATHSIG = 1  # linux/prctl.h
#: Seconds between two looks of the watchdog at the parent process.
WATCHDOG_PERIOD = 0.5


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # pragma: no cover - exists, owned by someone else
        return True
    return True


def _watch(parent: int) -> None:
    while _alive(parent):
        time.sleep(WATCHDOG_PERIOD)
    os._exit(1)


def die_with_parent(parent: int) -> None:
    """Make this (worker) process exit when process ``parent`` dies, however it dies."""
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    threading.Thread(target=_watch, args=(parent,), name="firmopt-parent-watchdog", daemon=True).start()
    if not _alive(parent):
        os._exit(1)  # the parent died before the kernel was told


def _init_worker(setup: WorkerSetup | None, parent: int) -> None:
    release_inherited()
    die_with_parent(parent)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    _context(setup)


def _call(fn: Callable, setup: WorkerSetup | None, chunk: Sequence) -> list:
    """A task: ``fn`` over one chunk of units, in a worker process."""
    if setup is None:
        return [fn(u) for u in chunk]
    ctx = _context(setup)
    return [fn(ctx, u) for u in chunk]


#: Chunks in flight per worker (submitted, or finished and waiting for the caller in input order).
WINDOW_PER_WORKER = 4


def _chunks(units: Iterable, size: int) -> Iterator[tuple[int, list]]:
    """``(index of its first unit, chunk)`` of ``size`` consecutive units, read lazily."""
    it = iter(units)
    start = 0
    while chunk := list(itertools.islice(it, size)):
        yield start, chunk
        start += len(chunk)


def _windowed(chunks: Iterator[tuple[int, list]], window: int, submit: Callable[[list], Any],
              wait_any: Callable[[list], Iterable], result: Callable[[Any], list],
              ordered: bool) -> Iterator[tuple[int, Any]]:
    """Run chunks with at most ``window`` of them in flight; yield ``(index, result)`` per unit.

    A chunk counts as in flight from its submission until its results are yielded, so in input
    order (``ordered``) the chunks that finish before an earlier one count too: the units read
    ahead of the caller stay bounded however unequal the chunks' run times.
    """
    pending: dict[Any, int] = {}   # handle -> index of the chunk's first unit
    held: dict[int, list] = {}     # finished chunks waiting for an earlier one (ordered)
    starts: collections.deque[int] = collections.deque()  # submitted chunks in input order (ordered)
    exhausted = False
    while True:
        while not exhausted and len(pending) + len(held) < window:
            nxt = next(chunks, None)
            if nxt is None:
                exhausted = True
                break
            pending[submit(nxt[1])] = nxt[0]
            starts.append(nxt[0])
        if not pending:
            return
        for handle in wait_any(list(pending)):
            start = pending.pop(handle)
            out = result(handle)
            if not ordered:
                yield from enumerate(out, start=start)
                continue
            held[start] = out
            while starts and starts[0] in held:
                first = starts.popleft()
                yield from enumerate(held.pop(first), start=first)


class Executor:
    """Interface: :meth:`map_unordered` and :meth:`map_ordered` over the indexed results of :meth:`run`."""

    name = "executor"
    workers = 1

    def run(self, fn: Callable, units: Iterable, *, setup: WorkerSetup | None = None, local: Any = None,
            chunksize: int = 1, ordered: bool = False) -> Iterator[tuple[int, Any]]:  # pragma: no cover
        """Yield ``(index, result)`` for every unit as it finishes (in input order with ``ordered``).

        ``fn(unit)``, or ``fn(context, unit)`` with a ``setup``; ``local`` is the context to use
        when the units run in the calling process (default: ``setup`` builds one there).
        ``chunksize`` units travel to a worker together. ``units`` are read lazily, a bounded
        window of chunks ahead of the results yielded.
        """
        raise NotImplementedError

    def map_unordered(self, fn: Callable, units: Iterable, **kw) -> Iterator[Any]:
        """``fn`` of every unit, as each finishes."""
        for _, result in self.run(fn, units, **kw):
            yield result

    def map_ordered(self, fn: Callable, units: Iterable, **kw) -> Iterator[Any]:
        """``fn`` of every unit, in input order (each as soon as those before it are done)."""
        for _, result in self.run(fn, units, ordered=True, **kw):
            yield result


class LocalExecutor(Executor):
    """Process pool of ``workers`` processes (1: run in the calling process)."""

    name = "local"

    def __init__(self, workers: int = 1):
        self.workers = check_int(workers, "workers", low=1)

    def run(self, fn, units, *, setup=None, local=None, chunksize=1, ordered=False):
        size = check_int(chunksize, "chunksize", low=1)
        head: list = []
        if self.workers > 1:
            it = iter(units)
            head = list(itertools.islice(it, 2))  # a single unit runs here: no pool to start
            units = itertools.chain(head, it)
        if self.workers == 1 or len(head) <= 1:
            ctx = local if local is not None or setup is None else setup.build(*setup.args)
            for k, u in enumerate(units):
                yield k, (fn(u) if setup is None else fn(ctx, u))
            return
        pool = ProcessPoolExecutor(max_workers=self.workers, initializer=_init_worker, initargs=(setup, os.getpid()))
        try:
            yield from _windowed(_chunks(units, size), WINDOW_PER_WORKER * self.workers,
                                 submit=lambda chunk: pool.submit(_call, fn, setup, chunk),
                                 wait_any=lambda handles: wait(handles, return_when=FIRST_COMPLETED)[0],
                                 result=lambda fut: fut.result(), ordered=ordered)
        finally:
            pool.shutdown(wait=True, cancel_futures=True)


class RayExecutor(Executor):
    """One Ray task per chunk of units (``num_cpus=1`` each).

    Parameters
    ----------
    address : str, optional
        Cluster address for ``ray.init`` (default ``$RAY_ADDRESS``; none: a local instance). Ignored
        when Ray is already initialized in this process.
    workers : int
        Largest number of tasks in flight (0: no limit, every chunk submitted at once and the
        cluster schedules them; the units are then all read up front).
    """

    name = "ray"

    def __init__(self, address: str | None = None, workers: int = 0):
        self.workers = check_int(workers, "workers (tasks in flight for the ray executor)", low=0)
        self.ray = import_ray()
        if not self.ray.is_initialized():
            self.ray.init(address=address or os.environ.get("RAY_ADDRESS") or None, ignore_reinit_error=True,
                          log_to_driver=False, include_dashboard=False)

    def run(self, fn, units, *, setup=None, local=None, chunksize=1, ordered=False):
        ray = self.ray
        task = ray.remote(num_cpus=1)(_call)
        setup_ref = ray.put(setup)
        pending: list = []  # the refs in flight, so that an interrupted run cancels them
        chunks = _chunks(units, check_int(chunksize, "chunksize", low=1))

        def submit(chunk: list) -> Any:
            ref = task.remote(fn, setup_ref, chunk)
            pending.append(ref)
            return ref

        def result(ref: Any) -> list:
            pending.remove(ref)
            return ray.get(ref)

        try:
            yield from _windowed(chunks, self.workers or sys.maxsize, submit,
                                 wait_any=lambda refs: ray.wait(refs, num_returns=1)[0], result=result,
                                 ordered=ordered)
        finally:
            for ref in pending:
                ray.cancel(ref)


def make_executor(kind: str | Executor = "local", workers: int = 1, address: str | None = None) -> Executor:
    """The executor named ``kind`` (:data:`EXECUTORS`) with ``workers``; an :class:`Executor` is returned as is."""
    if isinstance(kind, Executor):
        return kind
    check_choice(kind, "executor", EXECUTORS)
    if kind == "local":
        return LocalExecutor(workers)
    return RayExecutor(address, workers)
