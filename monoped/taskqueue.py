"""The tasks a study has handed to its executor, until they are done.

A task is one point's solve (:func:`monoped.continuation.solve_task`: plain data in, plain
data out) on any ``concurrent.futures``-style executor: a local process pool, Dask
distributed (its futures, waited on with Dask's own ``wait``; a solve there stops when
the client is gone, :mod:`monoped.remote`) or :class:`InlineExecutor`. The queue knows
what each task is (kind, point, the task whose optimum it starts from) and what to do when
it is done; the study decides what to submit and writes what comes back.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, Executor, Future, wait
from typing import Any

from monoped.remote import stoppable

Point = tuple[str, str, float]


class InlineExecutor(Executor):
    """Runs each task at ``submit`` in this process (tests, debugging, one core)."""

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future:
        f: Future = Future()
        try:
            f.set_result(fn(*args, **kwargs))
        except BaseException as err:  # noqa: BLE001 - handed to the caller as a result
            f.set_exception(err)
        return f


@dataclasses.dataclass
class Task:
    """A submitted point task: what it is, which task's optimum it starts from (for the
    timing projection), and what to do once its result is written."""

    id: int
    kind: str                       # seed | step | basin | refine
    point: Point
    after: int | None
    then: Callable[[], None] | None
    started: float


class TaskQueue:
    """The pending tasks of one launch on ``pool``, handed back as they finish."""

    def __init__(self, pool: Executor) -> None:
        self.pool = pool
        self.dask = hasattr(pool, "scheduler_info")
        self.pending: dict[Any, Task] = {}
        self.submitted = 0

    def __bool__(self) -> bool:
        return bool(self.pending)

    def submit(self, fn: Callable[[dict[str, Any]], Any], payload: dict[str, Any], kind: str,
               point: Point, after: int | None, then: Callable[[], None] | None) -> None:
        fut = self.pool.submit(stoppable, fn, payload, pure=False) if self.dask else \
            self.pool.submit(fn, payload)
        self.pending[fut] = Task(self.submitted, kind, point, after, then,
                                 time.perf_counter())
        self.submitted += 1

    def finished(self, timeout: float) -> Iterator[tuple[Any, Task]]:
        """The tasks done within ``timeout`` s, in submission order, each taken off the
        queue as it is handed out (a wait for the first, not a poll; the timeout only
        bounds how late the caller sees a signal)."""
        futures = list(self.pending)
        if self.dask:
            from distributed import wait as dask_wait

            try:
                dask_wait(futures, timeout=timeout, return_when="FIRST_COMPLETED")
            except TimeoutError:
                return
        else:
            wait(futures, timeout=timeout, return_when=FIRST_COMPLETED)
        for fut in futures:
            if fut.done():
                yield fut, self.pending.pop(fut)

    def count(self, kind: str) -> int:
        """The pending tasks of one kind."""
        return sum(1 for t in self.pending.values() if t.kind == kind)

    def dask_workers(self) -> int:
        """The workers of a Dask scheduler (0 for another executor)."""
        return len(self.pool.scheduler_info().get("workers", ())) if self.dask else 0


__all__ = ["InlineExecutor", "Task", "TaskQueue"]
