"""One contract kernel evaluated at many points in one jitted call (path and point
constraints of the transcription, constraint checks of the certificate).

Calling a numba kernel from Python costs a few microseconds of dispatch per call; a phase
has tens of nodes and steps, so the transcription calls this once per kernel and phase.
Compiled eagerly against the contract's first-class function type, like the core.
"""

# ruff: noqa: ANN001, ANN201
# (numba kernels: argument types come from the eager signature, not annotations)

from __future__ import annotations

from numba import njit, types

from shooting._types import MAT, TEN3, VEC
from shooting.contract import as_kernel

_SIG = types.void(types.int64, VEC, MAT, MAT, MAT, VEC, MAT, TEN3, types.boolean)


@njit(_SIG, cache=True)
def evaluate_points(address, t, X, U, P, data, out, jac, want_jac):
    """``kernel(t[i], X[i], U[i], P[i], data, out[i], jac[i], want_jac)`` for every i."""
    kernel = as_kernel(address)
    for i in range(t.shape[0]):
        kernel(t[i], X[i], U[i], P[i], data, out[i], jac[i], want_jac)
