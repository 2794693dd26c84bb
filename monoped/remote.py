"""A study task on a Dask worker stops when nobody waits for its result any more.

A Dask worker runs a task to its end even when the client that submitted it is gone (a
study's client killed, or stopped by a signal): the scheduler forgets the task and tells
the worker, which marks it cancelled but cannot interrupt the thread running it. A solve
asks :data:`shooting.solve.stop_requested` at every Ipopt iteration; :func:`stoppable`
runs a task with that hook answering, for the thread of the task, whether its worker
still wants it, so each of the task's solves stops at its next iteration and the worker
is free again within a second or so. Outside a Dask worker it only calls the task.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

# the task's key once the scheduler no longer wants it: the worker's states for that
WANTED_NO_MORE = ("cancelled", "released", "forgotten")

_local = threading.local()
_previous: list[Callable[[], bool] | None] = []


def _stop() -> bool:
    """``shooting.solve.stop_requested`` while a task runs here: this thread's task is no
    longer wanted, or (any thread) what the hook said before."""
    check = getattr(_local, "check", None)
    if check is not None and check():
        return True
    previous = _previous[0] if _previous else None
    return bool(previous is not None and previous())


def _install() -> None:
    import shooting.solve

    if shooting.solve.stop_requested is not _stop:
        _previous[:] = [shooting.solve.stop_requested]
        shooting.solve.stop_requested = _stop


def _wanted_check() -> Callable[[], bool] | None:
    """In a Dask worker's task thread: the test "is this task no longer wanted"."""
    try:
        from distributed import get_worker
        from distributed.worker import thread_state
    except ImportError:
        return None
    try:
        worker = get_worker()
        key = thread_state.key
    except (ValueError, AttributeError):
        return None

    def gone() -> bool:
        task = worker.state.tasks.get(key)
        return task is None or task.state in WANTED_NO_MORE

    return gone


def stoppable(fn: Callable[[Any], Any], task: Any) -> Any:
    """``fn(task)``, its solves stopped once the worker no longer wants the task (module
    docstring)."""
    check = _wanted_check()
    if check is None:
        return fn(task)
    _install()
    _local.check = check
    try:
        return fn(task)
    finally:
        _local.check = None


__all__ = ["WANTED_NO_MORE", "stoppable"]
