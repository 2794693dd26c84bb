"""Benchmark of the shooting core on the monoped stance phase (issue 4).

Integrates one time unit of stance (PEA hip / SEA leg, default parameters, the state just
after a touchdown impact, linear motor forces) with the adaptive DOPRI5 scheme of
``shooting`` and with ``scipy.integrate.solve_ivp`` (RK45 = the same Dormand-Prince pair,
same rtol/atol), and reports, all measured in this run:

* warm times of both and their ratio (``speedup_vs_scipy``);
* the cost of a run with all forward sensitivities (x0, u0, u1, p, h, t0) relative to a
  plain run, and relative to one-sided finite differences, i.e. n_dir + 1 plain runs on
  the same (frozen) steps (``sensitivity_cost_vs_fd``);
* the largest deviation of the sensitivities from central FD of the same integrator,
  relative to the block's scale (``max_sensitivity_fd_error``);
* compile time separately: a fresh process with an empty numba cache
  (``compile_s``: core + kernels from scratch) and with the warm cache (``load_s``);
* the fixed cost of one ``integrate_interval`` call (one RK4 step of a scalar linear ODE,
  ``call_overhead_us``: Python layer, dispatch and core setup), and the OCP's batch path,
  ``integrate_phase`` over 10 stance intervals of 0.1 with 4 RK4 steps each
  (``phase_plain_ms``, ``phase_sens_ms``).

Without the monoped kernels it falls back to a generic stiff-ish mechanical chain
(``shooting.examples.chain_rhs``, 7 masses, nx = 14).

Usage: python benchmarks/integrator.py [--json PATH] [--rtol 1e-8] [--atol 1e-10]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

FIRST_CALL = """
import time
t = time.perf_counter()
import sys
sys.path.insert(0, {root!r})
from benchmarks.integrator import problem
from shooting import integrate_interval
system, x0, u0, u1, p, h = problem({name!r})
integrate_interval(system, x0, u0, u1, p, h, sensitivities=True)
integrate_interval(system, x0, u0, u1, p, h, sensitivities=False)
print(time.perf_counter() - t)
"""


def chain_problem():
    """The generic stiff-ish spring chain (7 masses, nx = 14): a cheap kernel, so its
    timings show the core's own speed rather than the model's."""
    from shooting import OdeSystem
    from shooting.examples import chain_rhs

    n = 7
    x0 = np.concatenate([0.05 * np.sin(np.arange(1, n + 1)), np.zeros(n)])
    system = OdeSystem(chain_rhs, 2 * n, 2, name="spring chain")
    return system, x0, np.array([0.5, -0.2]), np.array([-0.3, 0.4]), \
        np.array([400.0, 50.0, 0.5]), 1.0


def problem(name="monoped"):
    """(system, x0, u0, u1, p, h): monoped stance if available, else the spring chain."""
    from shooting import OdeSystem

    if name == "chain":
        return chain_problem()
    try:
        from monoped import Monoped
        from monoped import kernels as kn
    except ImportError:
        return chain_problem()
    model = Monoped("PEA", "SEA")
    p = model.parameter_vector()
    q = np.zeros(model.nq)
    q[2], q[3], q[4] = 0.05, 0.25, 0.95
    q[5:] = 0.02
    q[1] = model.fixed.r_foot + q[4] * np.cos(q[2] + q[3])
    qd = np.array([0.8, -0.6, 0.1, -0.3, 0.05] + [0.1] * (model.nq - 5))
    x_minus = np.concatenate([q, qd])
    x0 = np.zeros(model.nx)
    kn.impact_jump(0.0, x_minus, np.zeros(2), p, model.data, x0, np.zeros((model.nx, 1)),
                   False)
    c = model.contact_constraints(q, 0.0)[0]
    system = OdeSystem(kn.stance_rhs, model.nx, 2, data=model.stance_data(c),
                       name="monoped stance PEA/SEA")
    return system, x0, np.array([0.3, -0.4]), np.array([-0.2, 0.6]), p, 1.0


def best_time(fun, min_total=0.3, repeat=5):
    """Best of `repeat` batches, each batch long enough to beat timer resolution."""
    n = 1
    while True:
        t = time.perf_counter()
        for _ in range(n):
            fun()
        dt = time.perf_counter() - t
        if dt > min_total / repeat:
            break
        n *= 2
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        for _ in range(n):
            fun()
        times.append((time.perf_counter() - t) / n)
    return min(times)


def compile_times(name):
    """Seconds to first result in fresh processes: empty numba cache, then warm cache."""
    code = FIRST_CALL.format(root=str(ROOT), name=name)
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        for key, env_cache in (("compile_s", cache), ("load_s", None)):
            env = dict(os.environ)
            if env_cache is not None:
                env["NUMBA_CACHE_DIR"] = env_cache
            res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                                 text=True, check=True)
            out[key] = float(res.stdout.strip().splitlines()[-1])
    return out


def kernel_time(system, x0, u0, p, n=20000):
    """Seconds per right-hand-side evaluation, called from compiled code (no core)."""
    from numba import njit

    rhs = system.rhs

    @njit
    def loop(n, x, u, p, d, out, jac):
        for _ in range(n):
            rhs(0.0, x, u, p, d, out, jac, False)

    out = np.empty(system.nx)
    jac = np.empty((system.nx, system.nx + system.nu + p.shape[0] + 1))
    loop(1, x0, u0, p, system.data, out, jac)
    return best_time(lambda: loop(n, x0, u0, p, system.data, out, jac), repeat=3) / n


def call_overhead():
    """Seconds per integrate_interval call that does (almost) nothing: x' = -x, nx = 1,
    one RK4 step, no sensitivities."""
    from shooting import OdeSystem, integrate_interval
    from shooting.examples import linear_data, linear_rhs

    z = np.zeros((1, 1))
    system = OdeSystem(linear_rhs, 1, 1, data=linear_data(-np.eye(1), z, z, np.zeros(1)))
    args = (system, np.ones(1), np.zeros(1), np.zeros(1), np.zeros(1), 0.1)
    integrate_interval(*args, method="rk4", n_steps=1, sensitivities=False)
    return best_time(lambda: integrate_interval(*args, method="rk4", n_steps=1,
                                                sensitivities=False))


def phase_times(system, x0, p, n_int=10):
    """(plain, sensitivities) seconds of integrate_phase: n_int intervals of 0.1, RK4 x 4."""
    from shooting import integrate_phase

    rng = np.random.default_rng(0)
    X0 = np.tile(x0, (n_int, 1))
    U = rng.uniform(-0.5, 0.5, (n_int + 1, system.nu))
    H = np.full(n_int, 0.1)
    T0 = 0.1 * np.arange(n_int)
    out = []
    for sens in (False, True):
        def run(sens=sens):
            return integrate_phase(system, X0, U, p, H, T0, method="rk4", n_steps=4,
                                   sensitivities=sens)
        assert run().success
        out.append(best_time(run))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=Path, default=None, help="write the summary here")
    ap.add_argument("--rtol", type=float, default=1e-8)
    ap.add_argument("--atol", type=float, default=1e-10)
    ap.add_argument("--no-compile", action="store_true", help="skip the compile-time runs")
    ap.add_argument("--problem", choices=("monoped", "chain"), default="monoped",
                    help="monoped stance (default; chain if monoped is absent) or the chain")
    args = ap.parse_args(argv)

    from scipy.integrate import solve_ivp

    from shooting import integrate_interval

    system, x0, u0, u1, p, h = problem(args.problem)
    tol = {"rtol": args.rtol, "atol": args.atol}
    ctimes = {"compile_s": float("nan"), "load_s": float("nan")} if args.no_compile \
        else compile_times(args.problem)

    plain = integrate_interval(system, x0, u0, u1, p, h, sensitivities=False, **tol)
    sens = integrate_interval(system, x0, u0, u1, p, h, sensitivities=True, **tol)
    assert plain.success and sens.success, plain.message
    grid = sens.s_steps

    def f(t, x):
        s = t / h
        out = np.empty(system.nx)
        system.rhs(t, x, (1 - s) * u0 + s * u1, p, system.data, out, np.zeros((1, 1)), False)
        return out

    ref = solve_ivp(f, (0.0, h), x0, method="RK45", **tol)
    assert ref.success
    t_scipy = best_time(lambda: solve_ivp(f, (0.0, h), x0, method="RK45", **tol), repeat=3)
    t_plain = best_time(lambda: integrate_interval(system, x0, u0, u1, p, h,
                                                   sensitivities=False, **tol))
    t_sens = best_time(lambda: integrate_interval(system, x0, u0, u1, p, h,
                                                  sensitivities=True, **tol))
    t_replay = best_time(lambda: integrate_interval(system, x0, u0, u1, p, h, grid=grid,
                                                    sensitivities=False))
    n_dir = sens.jac.shape[1]
    t_fd = (n_dir + 1) * t_replay

    # Central FD of the same integrator on the frozen grid.
    nx, nu, npar = system.nx, system.nu, p.shape[0]
    z0 = np.concatenate([x0, u0, u1, p, [h, 0.0]])

    def end(z):
        return integrate_interval(system, z[:nx], z[nx:nx + nu], z[nx + nu:nx + 2 * nu],
                                  z[nx + 2 * nu:nx + 2 * nu + npar], z[-2], z[-1], grid=grid,
                                  sensitivities=False).x

    fd = np.empty_like(sens.jac)
    for i in range(n_dir):
        d = 1e-6 * max(1.0, abs(z0[i]))
        e = np.zeros(n_dir)
        e[i] = d
        fd[:, i] = (end(z0 + e) - end(z0 - e)) / (2 * d)
    err = max(np.abs(sens.jac[:, c] - fd[:, c]).max() / max(1.0, np.abs(fd[:, c]).max())
              for c in sens.columns.values())

    t_call = call_overhead()
    t_phase, t_phase_sens = phase_times(system, x0, p)
    summary = {
        "speedup_vs_scipy": t_scipy / t_plain,
        "sensitivity_cost_vs_fd": t_sens / t_fd,
        "max_sensitivity_fd_error": float(err),
        "compile_s": ctimes["compile_s"],
        "call_overhead_us": t_call * 1e6,
        "phase_plain_ms": t_phase * 1e3,
        "phase_sens_ms": t_phase_sens * 1e3,
    }
    print(f"problem: {system.name}, nx = {nx}, {h} time unit(s), rtol {args.rtol:g}, "
          f"atol {args.atol:g}")
    print(f"  steps: shooting DOPRI5 {plain.n_steps} ({plain.nfev} f), "
          f"solve_ivp RK45 {ref.t.size - 1} ({ref.nfev} f); "
          f"end states differ by {np.abs(plain.x - ref.y[:, -1]).max():.1e}")
    print(f"  solve_ivp RK45 (warm)      {t_scipy * 1e3:9.3f} ms")
    print(f"  shooting DOPRI5 plain      {t_plain * 1e3:9.3f} ms   "
          f"speedup {summary['speedup_vs_scipy']:.0f}x")
    print(f"  shooting + sensitivities   {t_sens * 1e3:9.3f} ms   "
          f"= {t_sens / t_plain:.2f} x plain ({n_dir} directions)")
    print(f"  one-sided FD ({n_dir}+1 runs)   {t_fd * 1e3:9.3f} ms   "
          f"sensitivities cost {summary['sensitivity_cost_vs_fd']:.3f} x FD")
    print(f"  max |sens - central FD| / scale: {err:.1e}")
    t_kernel = kernel_time(system, x0, u0, p)
    print(f"  model kernel alone: {t_kernel * 1e6:.2f} us per evaluation, "
          f"{plain.nfev} evaluations = {plain.nfev * t_kernel * 1e3:.3f} ms of the plain run")
    print(f"  integrate_interval call overhead (1 RK4 step, nx = 1): {t_call * 1e6:.1f} us")
    print(f"  integrate_phase, 10 intervals x 4 RK4 steps: {t_phase * 1e3:.3f} ms plain, "
          f"{t_phase_sens * 1e3:.3f} ms with sensitivities")
    print(f"  compile (empty cache, fresh process): {ctimes['compile_s']:.1f} s; "
          f"load from cache: {ctimes['load_s']:.2f} s")
    if args.json is not None:
        args.json.write_text(json.dumps(summary, indent=2) + "\n")
    return summary


if __name__ == "__main__":
    main()
