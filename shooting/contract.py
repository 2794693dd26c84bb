"""The numba type of a model kernel (see ``docs/kernel-contract.md``) and the null kernels.

Every kernel the core calls -- dynamics, quadrature, guard -- has the one signature
``k(t, x, u, p, data, out, jac, want_jac) -> None`` over C-contiguous float64 arrays.
The core is compiled eagerly against :data:`KERNEL_TYPE`, a numba first-class function type;
a model's ``@njit`` dispatcher passed in its place is converted to it at the call (numba
compiles the kernel for exactly these argument types, from the model's own cache).
"""

from __future__ import annotations

from numba import njit, types

_vec = types.float64[::1]
_mat = types.float64[:, ::1]

KERNEL_SIGNATURE = types.void(types.float64, _vec, _vec, _vec, _vec, _vec, _mat, types.boolean)
KERNEL_TYPE = types.FunctionType(KERNEL_SIGNATURE)


@njit(cache=True)
def null_kernel(t, x, u, p, data, out, jac, want_jac):  # noqa: ANN001, ANN201
    """Stands in for an absent quadrature or guard; the core never reads what it writes."""
    return None
