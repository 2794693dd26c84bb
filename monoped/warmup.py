"""The monoped's compiled code, compiled on two cores at the start of a command.

On an empty numba cache the shooting core and the monoped's kernels take about a minute
to compile in one process; :func:`shooting.warmup.compile_in_parallel` splits that
between this process and a child. The groups are balanced by their compile times on the
2-core machine (the core's integrator alone is a third of the whole). This module
imports nothing heavy: a command calls :func:`compile_all` before it imports the solver.
"""

from __future__ import annotations

from collections.abc import Callable

_HERE = ("shooting._core", "shooting._independent", "shooting._points",
         "monoped.kernels:flight_rhs", "monoped.kernels:stance_rhs")
_CHILD = ("shooting._hessian_core", "shooting._adjoint",
          *(f"monoped.kernels:{k}" for k in (
              "stance_path", "flight_path", "impact_jump", "liftoff_guard", "touchdown_guard",
              "touchdown_rate", "impact_impulse", "impact_loss", "contact_force",
              "motor_quad", "cost_quad", "cost_exact_quad", "objective_quad", "loss_quad",
              "effort_quad", "accounting_quad", "energy_quad")))
GROUPS = (_HERE, _CHILD)


def compile_all(log: Callable[[str], None] | None = None, processes: int | None = None
                ) -> float:
    """Compile (or load) every kernel of the monoped and the shooting core, the groups
    in parallel; returns the seconds it took. ``log`` hears one line when the cache is
    cold (the compile takes a while)."""
    from shooting.warmup import compile_in_parallel

    def announce(children: int) -> None:
        if log is not None:
            log(f"compiling the shooting core and the monoped's kernels into numba's cache "
                f"on {children + 1} cores (once per machine and version of the code)")

    return compile_in_parallel(GROUPS, processes, announce)


__all__ = ["GROUPS", "compile_all"]
