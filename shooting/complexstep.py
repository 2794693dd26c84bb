"""Kernels without hand-written Jacobians: exact first derivatives by the complex step.

A user writes the value only, ``value(t, x, u, p, data, out)``, in plain arithmetic that
works on complex numbers as on real ones; :func:`complex_step` returns a kernel of
``docs/kernel-contract.md`` whose Jacobian column j is ``Im f(z + i h e_j) / h`` with
h = 1e-30 (Squire and Trapp 1998; Martins, Sturdza and Alonso 2003). There is no
subtraction, so no cancellation: the columns are exact to round-off (unlike finite
differences), for any h small enough that h^2 vanishes next to the value.

Rules for ``value`` (the complex step's usual ones): arithmetic, powers, ``np.sin``,
``np.exp``, ``np.sqrt`` etc. are fine; ``abs``, ``min``/``max`` and comparisons of a
perturbed quantity are not analytic (branch on ``.real`` instead, and write ``|z|`` as
``z if z.real >= 0 else -z``). ``data`` stays real; ``out`` is complex.

Cost: ``nx + nu + np + 1`` complex evaluations and four small allocations per Jacobian,
where a hand-written one reuses the value's subexpressions, so a call costs several
times a hand-written one's (``benchmarks/complex_step.py``). Worth it for a first
model, for checking a hand-written Jacobian, or where the integration is not the
bottleneck. The kernel is compiled per process (numba does not cache a closure over
``value``); the value function itself may be ``cache=True``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

STEP = 1e-30


def complex_step(value: Any, step: float = STEP) -> Any:
    """The contract kernel of the value-only ``value(t, x, u, p, data, out)`` (a numba
    ``@njit`` function; module docstring), its Jacobian by the complex step ``step``."""
    if not hasattr(value, "py_func"):
        raise TypeError(f"complex_step needs a numba @njit value function, got "
                        f"{type(value)!r}")
    h = float(step)

    @njit
    def kernel(t, x, u, p, data, out, jac, want_jac):  # noqa: ANN001, ANN202
        nx, nu, npar, m = x.shape[0], u.shape[0], p.shape[0], out.shape[0]
        tc = t + 0j
        xc = x.astype(np.complex128)
        uc = u.astype(np.complex128)
        pc = p.astype(np.complex128)
        oc = np.zeros(m, dtype=np.complex128)
        value(tc, xc, uc, pc, data, oc)
        for i in range(m):
            out[i] = oc[i].real
        if not want_jac:
            return
        for j in range(nx):
            xc[j] = x[j] + 1j * h
            value(tc, xc, uc, pc, data, oc)
            xc[j] = x[j]
            for i in range(m):
                jac[i, j] = oc[i].imag / h
        for j in range(nu):
            uc[j] = u[j] + 1j * h
            value(tc, xc, uc, pc, data, oc)
            uc[j] = u[j]
            for i in range(m):
                jac[i, nx + j] = oc[i].imag / h
        for j in range(npar):
            pc[j] = p[j] + 1j * h
            value(tc, xc, uc, pc, data, oc)
            pc[j] = p[j]
            for i in range(m):
                jac[i, nx + nu + j] = oc[i].imag / h
        value(tc + 1j * h, xc, uc, pc, data, oc)
        for i in range(m):
            jac[i, nx + nu + npar] = oc[i].imag / h

    kernel.__name__ = f"complex_step_{value.__name__}"
    return kernel


__all__ = ["STEP", "complex_step"]
