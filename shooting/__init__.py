"""Generic shooting core: Runge-Kutta integration with exact sensitivities, events, hybrid runs.

Knows nothing of any model; models hand in numba kernels of ``docs/kernel-contract.md``.
"""

from shooting.contract import KERNEL_SIGNATURE, KERNEL_TYPE, null_kernel
from shooting.events import Guard, Jump, jump_chain, saltation_matrix
from shooting.integrate import OdeSystem, column_slices, integrate_interval, integrate_phase
from shooting.result import Result
from shooting.tableaus import DOPRI5, RK4, RKF45, Tableau, get_tableau

__all__ = [
    "DOPRI5", "KERNEL_SIGNATURE", "KERNEL_TYPE", "RK4", "RKF45", "Guard", "Jump", "OdeSystem",
    "Result", "Tableau", "column_slices", "get_tableau", "integrate_interval",
    "integrate_phase", "jump_chain", "null_kernel", "saltation_matrix",
]
