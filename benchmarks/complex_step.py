"""Complex-step Jacobians (``shooting.complex_step``) against hand-written ones (issue 21).

For each kernel: the hand-written contract kernel, and the same value written once in
complex-safe arithmetic and given its Jacobian by :func:`shooting.complex_step`; both are
evaluated at the same random points through ``evaluate_points`` (the NLP's own path).
Reported, all measured in this run:

* ``max_jacobian_difference``: the largest |J_complex - J_hand| over all points and
  entries, relative to max(1, |J_hand|) (round-off: the complex step has no cancellation);
* ``hand_us`` / ``complex_us``: microseconds per value-and-Jacobian call, and their ratio.

Kernels: the monoped's touchdown guard (foot height, the value of
``monoped.kernels.touchdown_guard``) and the example pendulum
(``shooting.examples.pendulum_rhs``). The monoped's dynamics kernels are not compared:
they are written against float buffers without numba's runtime (``_nrt=False``) and with
``math`` functions, none of which take complex numbers; a complex-step version of them is
a rewrite of the model, which is exactly what the complex step saves a new user.

Usage: python benchmarks/complex_step.py [--json PATH] [--points 20000]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
from numba import njit

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from monoped import kernels as kn  # noqa: E402
from monoped.model import Monoped  # noqa: E402
from shooting import complex_step  # noqa: E402
from shooting._points import evaluate_points  # noqa: E402
from shooting.contract import kernel_address  # noqa: E402
from shooting.examples import pendulum_rhs  # noqa: E402


@njit(cache=True)
def touchdown_value(t, x, u, p, data, out):  # noqa: ANN001, ANN201
    """monoped.kernels.touchdown_guard's value in complex-safe arithmetic."""
    out[0] = x[kn.Q_Y] - x[kn.Q_L] * np.cos(x[kn.Q_PHI] + x[kn.Q_ALPHA]) - data[kn.D_RFOOT]


@njit(cache=True)
def pendulum_value(t, x, u, p, data, out):  # noqa: ANN001, ANN201
    """shooting.examples.pendulum_rhs's value in complex-safe arithmetic."""
    out[0] = x[1]
    out[1] = -p[0] * np.sin(x[0]) - p[1] * x[1] + p[2] * u[0] + data[0] * np.sin(t)


def compare(hand, value, nx: int, nu: int, npar: int, n_out: int, data: np.ndarray,
            n: int, seed: int = 0) -> dict[str, float]:
    rng = np.random.default_rng(seed)
    t = rng.uniform(0.0, 1.0, n)
    X, U, P = rng.uniform(-1, 1, (n, nx)), rng.uniform(-1, 1, (n, nu)), \
        rng.uniform(0.1, 1, (n, npar))
    ncol = nx + nu + npar + 1
    runs = {}
    for name, kernel in (("hand", hand), ("complex", complex_step(value))):
        address = kernel_address(kernel)
        out, jac = np.empty((n, n_out)), np.empty((n, n_out, ncol))
        evaluate_points(address, t, X, U, P, data, out, jac, True)      # compile, warm up
        best = np.inf
        for _ in range(5):
            t0 = time.perf_counter()
            evaluate_points(address, t, X, U, P, data, out, jac, True)
            best = min(best, time.perf_counter() - t0)
        runs[name] = (best / n * 1e6, out.copy(), jac.copy())
    (hu, ho, hj), (cu, co, cj) = runs["hand"], runs["complex"]
    return {"max_value_difference": float(np.abs(co - ho).max()),
            "max_jacobian_difference": float((np.abs(cj - hj) /
                                              np.maximum(1.0, np.abs(hj))).max()),
            "hand_us": hu, "complex_us": cu, "complex_vs_hand": cu / hu}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=Path)
    ap.add_argument("--points", type=int, default=20000)
    a = ap.parse_args(argv)
    model = Monoped("PEA", "SEA")
    out = {
        "touchdown_guard": compare(kn.touchdown_guard, touchdown_value, model.nx, model.nu,
                                   model.np, 1, np.asarray(model.data, float), a.points),
        "pendulum_rhs": compare(pendulum_rhs, pendulum_value, 2, 1, 3, 2, np.array([0.5]),
                                a.points),
    }
    print(json.dumps(out, indent=1))
    if a.json is not None:
        a.json.write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
