"""Ctrl-C (SIGINT) and SIGTERM as one exception, :class:`Interrupted`, raised where the
main thread runs when the signal comes.

`Interrupted` is an ``Exception`` (not a ``BaseException`` as ``KeyboardInterrupt``): raised
inside one of Ipopt's callbacks, cyipopt stops Ipopt at once and raises it again when
its ``solve`` returns, so an interrupt during a solve ends the solve promptly, without a
traceback through the callback. The command line catches it, cleans up, prints one line
and exits with the shell's status for the signal (:func:`exit_status`: 130, 143).

The first signal decides: it is raised once, and later ones only record themselves
(:func:`received` stays the first; :func:`later` lists the others). Three phases:

* :func:`install` (the command line's first instruction, before any heavy import: this
  module imports nothing but the standard library): signals raise;
* :func:`deferred` blocks (a result set being committed): a signal is recorded and
  raised when the outermost block ends, so a set is never cut in the middle;
* :func:`quiet` (the command is reporting its outcome): signals are recorded only, and
  once :func:`decided` the exit status, a late one ends the process at once with its
  own status and a line saying so.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from types import FrameType, ModuleType
from typing import Any

HANDLED = (signal.SIGINT, signal.SIGTERM)

_received: int | None = None
_later: list[int] = []
_depth = 0                    # open deferred() blocks
_pending = False              # a signal came inside one, to raise at its end
_quiet = False
_decided: Callable[[int], str] | None = None    # the late signal's message, once decided


class Interrupted(Exception):  # noqa: N818 - what happened, not an error of the code
    """A SIGINT or SIGTERM arrived; ``signum`` says which."""

    def __init__(self, signum: int) -> None:
        self.signum = signum
        super().__init__(f"interrupted by {signal.Signals(signum).name}")


_swallowed = False   # the Interrupted raised was lost where it could not propagate


def _handler(signum: int, frame: FrameType | None) -> None:
    global _received, _swallowed, _pending
    first = _received is None
    if first:
        _received = signum
    else:
        _later.append(signum)
    if _quiet:
        if _decided is not None:
            _late_exit(signum)
        return
    if _depth > 0:
        _pending = _pending or first
        return
    if first or _swallowed:
        _swallowed = False
        raise Interrupted(_received)


def _late_exit(signum: int) -> None:
    """A signal after the exit status was decided: the work is done and every file closed;
    end now with the signal's status, saying so."""
    message = _decided(signum) if _decided is not None else ""
    try:
        sys.stdout.flush()
        sys.stderr.write(message + "\n")
        sys.stderr.flush()
    finally:
        os._exit(exit_status(_received if _received is not None else signum))


def _unraisable(info: sys.UnraisableHookArgs) -> None:
    """An Interrupted raised inside a C callback (numba's compiler, via llvmlite's
    ctypes object-cache hook) cannot leave it: Python would print it as "Exception
    ignored" with a traceback and go on. Deliver the signal again instead, a moment
    later from another thread (delivered here, it would be raised inside this hook and
    lost again), so that it is raised once the callback has returned."""
    global _swallowed
    if isinstance(info.exc_value, Interrupted):
        _swallowed = True
        threading.Timer(0.01, os.kill, (os.getpid(), info.exc_value.signum)).start()
        return
    _previous_unraisable(info)


_previous_unraisable = sys.unraisablehook


def install() -> dict[int, Any]:
    """Turn SIGINT and SIGTERM into :class:`Interrupted` in this (the main) thread; later
    signals while the first one is being handled only record themselves. A signal this
    process was started ignoring (a background job's SIGINT, nohup) stays ignored.
    Returns the handlers it replaced (for :func:`restore`)."""
    global _quiet, _decided, _depth, _pending
    previous = {s: signal.getsignal(s) for s in HANDLED}
    _quiet, _decided, _depth, _pending = False, None, 0, False
    for signum in HANDLED:
        if previous[signum] is not signal.SIG_IGN:
            signal.signal(signum, _handler)
    sys.unraisablehook = _unraisable
    return previous


def restore(previous: dict[int, Any]) -> None:
    """The handlers :func:`install` replaced back, every signal and mode forgotten."""
    for signum, handler in previous.items():
        signal.signal(signum, handler)
    sys.unraisablehook = _previous_unraisable
    reset()


def note(signum: int) -> None:
    """Record a signal that came before the handlers were installed (Python's own
    KeyboardInterrupt)."""
    global _received
    if _received is None:
        _received = signum
    else:
        _later.append(signum)


def attach_solver(solve_module: ModuleType | None = None) -> None:
    """Let a signal stop a running Ipopt at its next iteration also where the raised
    :class:`Interrupted` was lost (``shooting.solve.stop_requested``); imports the
    shooting core, so call it where solving begins, not at start-up."""
    if solve_module is None:
        import shooting.solve as solve_module
    solve_module.stop_requested = lambda: _received is not None


@contextlib.contextmanager
def deferred() -> Iterator[None]:
    """A block no signal cuts: one arriving inside is raised as :class:`Interrupted` when
    the outermost block ends (nested blocks count as one)."""
    global _depth, _pending
    _depth += 1
    try:
        yield
    finally:
        _depth -= 1
        if _depth == 0 and _pending:
            _pending = False
            if not _quiet:
                raise Interrupted(_received)


def raise_if_received() -> None:
    """Raise :class:`Interrupted` if a signal came (one an ``except Exception`` caught and
    took for another error, say)."""
    if _received is not None and not _quiet and _depth == 0:
        raise Interrupted(_received)


def quiet() -> None:
    """From now on signals are recorded, never raised (the outcome is being reported)."""
    global _quiet
    _quiet = True


def decided(message: Callable[[int], str]) -> None:
    """The exit status is decided (call after :func:`quiet`): a signal from now on ends the
    process at once with its status, after the line ``message(signum)``."""
    global _decided
    _decided = message


def received() -> int | None:
    """The signal that interrupted this process (the first), None if none came."""
    return _received


def later() -> list[int]:
    """The signals that came after the first one."""
    return list(_later)


def name(signum: int) -> str:
    return signal.Signals(signum).name


def describe() -> str:
    """``SIGTERM``, or ``SIGTERM (then SIGINT)`` when more came: the first decides."""
    if _received is None:
        return ""
    then = [name(s) for s in dict.fromkeys(_later) if s != _received]
    return name(_received) + (f" (then {', '.join(then)})" if then else "")


def exit_status(signum: int) -> int:
    """The exit status a shell reports for a process ended by ``signum`` (128 + n)."""
    return 128 + int(signum)


def reset() -> None:
    """Forget every signal and mode (tests that install the handlers in their process)."""
    global _received, _swallowed, _depth, _pending, _quiet, _decided
    _received, _swallowed, _depth, _pending, _quiet, _decided = None, False, 0, False, False, \
        None
    _later.clear()


__all__ = ["HANDLED", "Interrupted", "attach_solver", "decided", "deferred", "describe",
           "exit_status", "install", "later", "name", "note", "quiet", "raise_if_received",
           "received", "reset", "restore"]
