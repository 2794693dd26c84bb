"""numba types of the compiled core's eager signatures (one definition for every compiled
module: the integration core, its batched and independent-interval forms, the discrete
adjoint, the Hessian blocks, the point evaluations)."""

from numba import types

from shooting.contract import KERNEL_TYPE

F64 = types.float64
I64 = types.int64
BOOL = types.boolean
VEC = types.float64[::1]
MAT = types.float64[:, ::1]
TEN3 = types.float64[:, :, ::1]
TEN4 = types.float64[:, :, :, ::1]
IVEC = types.int64[::1]
IMAT = types.int64[:, ::1]
KERNEL = KERNEL_TYPE

__all__ = ["BOOL", "F64", "I64", "IMAT", "IVEC", "KERNEL", "MAT", "TEN3", "TEN4", "VEC"]
