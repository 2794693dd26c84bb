"""First-call (compile) time of the whole stack for all four monoped configurations.

A fresh process with an empty numba cache (a temporary NUMBA_CACHE_DIR, so your own cache
is untouched) imports monoped and shooting and, for each configuration, integrates a
flight and a stance interval with sensitivities and simulates one stride with events.
The same script then runs again on the now-filled cache (what every later run pays).

Then what `monoped-opt run` and `study` pay on a fresh machine: on another empty cache,
``monoped.warmup.compile_all`` (the shooting core and every kernel, this process and a
child compiling at once), and what is left of the first use after it.

    python benchmarks/compile_time.py [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

FIRST_USE = """
import time
t = time.perf_counter()
import numpy as np
from monoped import Monoped
from monoped import kernels as kn
from monoped.stride import simulate_stride
from shooting import OdeSystem, integrate_interval
for hip in ("PEA", "SEA"):
    for leg in ("PEA", "SEA"):
        m = Monoped(hip, leg)
        p = m.parameter_vector()
        x0 = np.zeros(m.nx)
        x0[1], x0[4], x0[m.nq] = 1.1, 1.0, 0.3
        for rhs, data in ((kn.flight_rhs, m.data), (kn.stance_rhs, m.stance_data(0.0))):
            system = OdeSystem(rhs, m.nx, 2, data=data)
            integrate_interval(system, x0, np.zeros(2), np.zeros(2), p, 0.1, method="rk4",
                               n_steps=4)
        simulate_stride(m, x0, p, max_phase_duration=2.0, sensitivities=False)
print(time.perf_counter() - t)
"""


COMPILE_ALL = """
from monoped.warmup import compile_all
print(compile_all())
"""


def first_use_seconds(cache_dir: str, script: str = FIRST_USE) -> float:
    env = {**os.environ, "NUMBA_CACHE_DIR": cache_dir}
    out = subprocess.run([sys.executable, "-c", script], env=env, cwd=ROOT, check=True,
                         capture_output=True, text=True).stdout
    return float(out.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, help="also write the numbers to this file")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as cache:
        cold = first_use_seconds(cache)
        warm = first_use_seconds(cache)
    with tempfile.TemporaryDirectory() as cache:
        both = first_use_seconds(cache, COMPILE_ALL)
        after = first_use_seconds(cache)
        again = first_use_seconds(cache, COMPILE_ALL)
    print("all four configurations, flight + stance + one stride, fresh process:")
    print(f"  empty numba cache (compile): {cold:6.1f} s")
    print(f"  filled cache (load):         {warm:6.1f} s")
    print("monoped.warmup.compile_all (every kernel, two processes), fresh process:")
    print(f"  empty numba cache:           {both:6.1f} s")
    print(f"  the first use after it:      {after:6.1f} s")
    print(f"  compile_all on a filled one: {again:6.1f} s")
    if args.json:
        args.json.write_text(json.dumps({
            "compile_s": cold, "cached_load_s": warm, "compile_all_s": both,
            "first_use_after_compile_all_s": after, "compile_all_cached_s": again},
            indent=2))


if __name__ == "__main__":
    main()
