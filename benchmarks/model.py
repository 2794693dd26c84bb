"""Cost of the monoped kernels (issue 3): per configuration, one RHS evaluation and one
RHS + full Jacobian evaluation, in microseconds, jitted and warm.

    python benchmarks/model.py [--cold] [--n N]

`--cold` first deletes monoped's numba cache (monoped/__pycache__/*.nbi, *.nbc), so the
reported first-call time is the compilation time; otherwise it is mostly a cache load.
"jitted loop" times N calls from inside a numba loop (no Python call overhead); "from
Python" is one call from the interpreter (dispatcher type checks included).
Goal: stance RHS + Jacobian < 5 us.
"""

import argparse
import pathlib
import sys
import time

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--cold", action="store_true", help="delete the numba cache first")
parser.add_argument("--n", type=int, default=20000, help="calls per jitted timing loop")
args = parser.parse_args()

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # the checkout's monoped, also when run as a script

if args.cold:
    cache = ROOT / "monoped" / "__pycache__"
    for f in list(cache.glob("*.nbi")) + list(cache.glob("*.nbc")):
        f.unlink()

import numpy as np  # noqa: E402
from numba import njit  # noqa: E402

t_import = time.perf_counter()
from monoped import Monoped  # noqa: E402
from monoped import kernels as kn  # noqa: E402
from monoped.model import random_state  # noqa: E402

t_import = time.perf_counter() - t_import

CONTRACT = ["flight_rhs", "stance_rhs", "touchdown_guard", "liftoff_guard", "impact_jump"]
OTHERS = ["impact_loss", "contact_force", "motor_quad", "cost_quad", "cost_exact_quad",
          "objective_quad", "loss_quad", "energy_quad", "flight_path", "stance_path"]


@njit
def timing_loop(kernel, n, x, u, p, data, out, jac, want_jac):
    # the state drifts by a rounding-level amount so no call can be hoisted out of the loop
    for _ in range(n):
        x[0] += 1e-15
        kernel(0.0, x, u, p, data, out, jac, want_jac)


def sizes(model, name):
    n = {"flight_rhs": model.nx, "stance_rhs": model.nx, "impact_jump": model.nx,
         "contact_force": 2, "motor_quad": 4, "cost_quad": 3, "cost_exact_quad": 3,
         "loss_quad": 4, "energy_quad": 3,
         "flight_path": len(model.path_constraint_names("flight")),
         "stance_path": len(model.path_constraint_names("stance"))}.get(name, 1)
    return np.empty(n), np.empty((n, model.ncol))


def arguments(model):
    rng = np.random.default_rng(1)
    x = random_state(model, rng)
    return x, np.array([0.3, -0.4]), model.parameter_vector(), model.stance_data(0.1)


def first_calls():
    """Compile (or load) every kernel for all four configurations; seconds."""
    t0 = time.perf_counter()
    for hip in ("PEA", "SEA"):
        for leg in ("PEA", "SEA"):
            model = Monoped(hip, leg)
            x, u, p, data = arguments(model)
            for name in CONTRACT + OTHERS:
                out, jac = sizes(model, name)
                getattr(kn, name)(0.0, x, u, p, data, out, jac, True)
            model.mass_matrix(x[:model.nq], p)
            model.bias(x[:model.nq], x[model.nq:], p)
            model.generalized_forces(x[:model.nq], x[model.nq:], u, p)
            model.contact_jacobian(x[:model.nq])
    return time.perf_counter() - t0


def per_call_us(kernel, model, name, want_jac, n):
    x, u, p, data = arguments(model)
    out, jac = sizes(model, name)
    timing_loop(kernel, 10, x, u, p, data, out, jac, want_jac)
    best = np.inf
    for _ in range(5):
        t0 = time.perf_counter()
        timing_loop(kernel, n, x, u, p, data, out, jac, want_jac)
        best = min(best, (time.perf_counter() - t0) / n)
    calls = max(1, n // 10)
    t0 = time.perf_counter()
    for _ in range(calls):
        kernel(0.0, x, u, p, data, out, jac, want_jac)
    python = (time.perf_counter() - t0) / calls
    return 1e6 * best, 1e6 * python


def main():
    print(f"import monoped: {t_import:.2f} s")
    t_first = first_calls()
    what = "compilation from an empty cache" if args.cold else "first calls (cache load)"
    print(f"{what}, all {len(CONTRACT + OTHERS)} kernels x 4 configurations: {t_first:.1f} s")
    t0 = time.perf_counter()
    timing_loop(kn.stance_rhs, 1, *arguments(Monoped()), *sizes(Monoped(), "stance_rhs"), True)
    print(f"timing loop compilation: {time.perf_counter() - t0:.1f} s (not part of the model)")
    print()
    header = (f"{'config':8s} {'kernel':16s} {'value us':>9s} {'+jac us':>9s}"
              "   from Python: value, +jac")
    print(header)
    print("-" * len(header))
    for hip in ("PEA", "SEA"):
        for leg in ("PEA", "SEA"):
            model = Monoped(hip, leg)
            for name in CONTRACT + ["cost_quad", "stance_path"]:
                kernel = getattr(kn, name)
                v, vp = per_call_us(kernel, model, name, False, args.n)
                j, jp = per_call_us(kernel, model, name, True, args.n)
                print(f"{hip}/{leg:4s} {name:16s} {v:9.3f} {j:9.3f}   {vp:8.3f} {jp:8.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
