"""Worker processes that die with their parent and leave the signals to it: a study's
local pool (one chain per worker) and a run's starts solved side by side.

A worker's results travel back to the parent, which alone writes files: a worker killed
in the middle (the parent's interrupt, or the parent gone) loses only its unfinished
task.
"""

from __future__ import annotations

import os
import time
from concurrent.futures import ProcessPoolExecutor


def worker_init(parent: int) -> None:
    """A worker dies with its parent, whatever kills the parent: Linux sends it SIGKILL
    when the parent goes (prctl PR_SET_PDEATHSIG), and a watchdog thread ends it when its
    parent pid changes (other systems, or a parent gone before the prctl). Ctrl-C is the
    parent's to handle (it ends the pool), not each worker's."""
    import ctypes
    import signal
    import threading

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # a SIGTERM of its own ends a worker (its parent, not it, writes the points: a solve
    # cut short is not recorded as a failure of its point)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:
        ctypes.CDLL(None).prctl(1, signal.SIGKILL)        # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):
        pass

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)

    if os.getppid() != parent:
        os._exit(1)
    threading.Thread(target=watch, name="parent-watchdog", daemon=True).start()


class OwnedPool(ProcessPoolExecutor):
    """A process pool that, on a shutdown after an interrupt (monoped.signals), kills its
    workers at once rather than waiting for them, and drops the queued tasks; what they
    finished is the parent's already (a study's points are on disk, each written as one
    set)."""

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        from monoped import signals

        if signals.received() is not None:
            self.terminate()
            return
        super().shutdown(wait=wait, cancel_futures=cancel_futures)

    def terminate(self) -> None:
        """Kill the workers now and drop every task (their results are not wanted)."""
        for proc in list((self._processes or {}).values()):
            proc.kill()
        super().shutdown(wait=True, cancel_futures=True)


def owned_pool(workers: int) -> OwnedPool:
    """A pool of ``workers`` processes started with :func:`worker_init`."""
    return OwnedPool(workers, initializer=worker_init, initargs=(os.getpid(),))


__all__ = ["OwnedPool", "owned_pool", "worker_init"]
