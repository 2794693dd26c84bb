"""Many independent shooting intervals in one jitted call: each with its own start state,
control end values and parameters (the directional perturbations of the block-wise
Hessian, :mod:`shooting.hessian`).

Built on the stepping loop of :mod:`shooting._core` (``march``) and compiled eagerly
against the contract's function type like the core.
"""

# ruff: noqa: ANN001, ANN201
# (numba kernels: argument types come from the eager signature, not annotations)

from __future__ import annotations

from numba import njit, types

from shooting._core import march, workspace
from shooting._types import BOOL, F64, I64, IMAT, IVEC, MAT, TEN3, TEN4, VEC
from shooting.contract import as_kernel

_SIG = types.void(
    IVEC, MAT, VEC, VEC, VEC, MAT,
    BOOL, VEC, IVEC, F64, F64, F64, I64, F64,
    I64, BOOL,
    VEC, VEC, MAT, MAT, MAT, MAT, VEC,  # t0s (M,), hs, X0 (M, nx), U0, U1 (M, nu), P (M, np), data
    BOOL,
    MAT, MAT, TEN3, TEN3,
    MAT, TEN3, TEN4,
    TEN3, MAT, IMAT,
)


@njit(_SIG, cache=True)
def integrate_independent_core(kernels, A, B, C, E, P, adaptive, grid_flat, grid_ptr, rtol,
                               atol, first_step, max_steps, err_exp, direction, terminal, t0s,
                               hs, X0, U0, U1, Pm, data, want_sens, X_out, Q_out, S_out,
                               SQ_out, s_steps, x_steps, S_steps, ev, dte, stats):
    """Interval i runs from X0[i] with its control going U0[i] -> U1[i] and parameters
    Pm[i]; otherwise as :func:`shooting._core.integrate_batch_core`."""
    rhs = as_kernel(kernels[0])
    quad = as_kernel(kernels[1])
    guard = as_kernel(kernels[2])
    w = workspace(B.shape[0], X0.shape[1], U0.shape[1], Pm.shape[1], Q_out.shape[1],
                   want_sens)
    for i in range(X0.shape[0]):
        grid = grid_flat[grid_ptr[i]:grid_ptr[i + 1]]
        march(rhs, quad, guard, (A, B, C, E, P), adaptive, grid, rtol, atol, first_step,
              err_exp, direction, terminal, t0s[i], hs[i], X0[i], U0[i], U1[i], Pm[i], data,
              want_sens, (X_out[i], Q_out[i], S_out[i], SQ_out[i], s_steps[i], x_steps[i],
                          S_steps[i], ev[i], dte[i], stats[i]), w)
