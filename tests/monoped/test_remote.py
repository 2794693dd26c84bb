"""A study task on a Dask worker stops once its client is gone (monoped/remote.py).

A client in a process of its own submits, through :func:`monoped.remote.stoppable`, a task
that asks ``shooting.solve.stop_requested`` every 50 ms, as each Ipopt iteration of a solve
does, for up to 60 s; the client is killed with SIGKILL. The task must stop within a few
seconds, where without the hook the worker would run it to its end.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest

CLIENT = """
import sys, time
from distributed import Client
from monoped.remote import stoppable

def solve(task):
    import shooting.solve
    t0 = time.time()
    for i in range(1200):
        hook = shooting.solve.stop_requested
        if hook is not None and hook():
            open(task, "w").write(f"stopped {time.time() - t0:.2f}")
            return None
        time.sleep(0.05)
    open(task, "w").write("finished")

client = Client(sys.argv[1])
future = client.submit(stoppable, solve, sys.argv[2], pure=False)
while not client.processing() or not any(client.processing().values()):
    time.sleep(0.05)
print("running", flush=True)
time.sleep(120)
"""


def test_a_dask_task_stops_when_its_client_is_killed(tmp_path):
    """kill -9 of the client: the worker's task stops at its next check (seconds), and the
    worker is free for other work."""
    distributed = pytest.importorskip("distributed")
    mark = tmp_path / "mark"
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        client = subprocess.Popen([sys.executable, "-c", CLIENT, cluster.scheduler_address,
                                   str(mark)], stdout=subprocess.PIPE, text=True)
        try:
            assert client.stdout.readline().strip() == "running"
            time.sleep(1.0)
        finally:
            client.kill()
            client.wait()
        killed = time.monotonic()
        while not mark.exists() and time.monotonic() - killed < 30:
            time.sleep(0.05)
        took = time.monotonic() - killed
        assert mark.exists() and mark.read_text().startswith("stopped"), took
        assert took < 15.0
        with distributed.Client(cluster) as other:      # the worker takes new work
            assert other.submit(os.getpid, pure=False).result(timeout=30) > 0
