"""Import-time cost of the cache keying of ``shooting.jitcache``.

In fresh processes on a warm cache, ``import shooting, monoped`` with the time spent in the
keying (reading and hashing the sources, scanning their imports, claiming each file that
defines cached functions) accounted separately. The median of several processes is printed.

    python benchmarks/jitcache.py [--runs N]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

PROBE = """
import importlib.util, sys, time
spec = importlib.util.spec_from_file_location("shooting.jitcache", sys.argv[1])
jc = importlib.util.module_from_spec(spec)
sys.modules["shooting.jitcache"] = jc
spec.loader.exec_module(jc)
spent, claims, inner = [0.0], [0], jc._claim
def timed(py_file):
    t = time.perf_counter()
    try:
        return inner(py_file)
    finally:
        spent[0] += time.perf_counter() - t
        claims[0] += 1
jc._claim = timed
t = time.perf_counter()
import shooting, monoped, monoped.stride
total = time.perf_counter() - t
print(spent[0], total, claims[0])
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=7)
    args = ap.parse_args()
    rows = []
    for _ in range(args.runs + 1):
        out = subprocess.run([sys.executable, "-c", PROBE, str(ROOT / "shooting/jitcache.py")],
                             cwd=ROOT, check=True, capture_output=True, text=True).stdout
        rows.append([float(v) for v in out.split()])
    rows = rows[1:]   # the first run may still fill the cache
    keying = statistics.median(r[0] for r in rows)
    total = statistics.median(r[1] for r in rows)
    print(f"import shooting, monoped: {1e3 * total:.0f} ms, of which cache keying "
          f"{1e3 * keying:.2f} ms ({int(rows[0][2])} cached functions claimed; "
          f"median of {len(rows)} processes)")


if __name__ == "__main__":
    main()
