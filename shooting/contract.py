"""The numba type of a model kernel (see ``docs/kernel-contract.md``) and the null kernels.

Every kernel the core calls -- dynamics, quadrature, guard -- has the one signature
``k(t, x, u, p, data, out, jac, want_jac) -> None`` over C-contiguous float64 arrays.
The core is compiled eagerly against :data:`KERNEL_TYPE`, a numba first-class function type;
a model's ``@njit`` dispatcher passed in its place is converted to it at the call (numba
compiles the kernel for exactly these argument types, from the model's own cache).
"""

from __future__ import annotations

import inspect
from typing import Any

from numba import njit, types

from shooting._numba_compat import (
    CompileResultWAP,
    cgutils,
    check_function_struct,
    intrinsic,
    typeof_impl,
)
from shooting._numba_compat import allocation_free as allocation_free  # a model's kernels'

_vec = types.float64[::1]
_mat = types.float64[:, ::1]

KERNEL_SIGNATURE = types.void(types.float64, _vec, _vec, _vec, _vec, _vec, _mat, types.boolean)
KERNEL_TYPE = types.FunctionType(KERNEL_SIGNATURE)
check_function_struct(KERNEL_TYPE)      # as_kernel fills that struct by field name


@njit(cache=True)
def null_kernel(t, x, u, p, data, out, jac, want_jac):  # noqa: ANN001, ANN201
    """Stands in for an absent quadrature or guard; the core never reads what it writes."""
    return None


class KernelRef(CompileResultWAP):
    """A compiled contract kernel as a first-class function: its address, resolved once."""


@typeof_impl.register(KernelRef)
def _typeof_kernel_ref(val: KernelRef, c: Any) -> types.FunctionType:
    # numba's generic rule builds a new FunctionType per call (~40 us, measured); every
    # KernelRef has the one contract type.
    return KERNEL_TYPE


_REFS: dict[int, tuple[Any, KernelRef]] = {}


def kernel_ref(kernel: Any) -> KernelRef:
    """The kernel compiled for :data:`KERNEL_SIGNATURE`, as a first-class function object.

    Passing a dispatcher to the core makes numba look its compiled address up again on
    every call (about 0.1 ms per kernel, measured: more than a whole short interval); this
    resolves it once per kernel (memoized) and hands the core a plain address.
    """
    if isinstance(kernel, KernelRef):
        return kernel
    hit = _REFS.get(id(kernel))
    if hit is not None and hit[0] is kernel:
        return hit[1]
    check_arity(kernel)
    args = KERNEL_SIGNATURE.args
    kernel.compile(args)
    ref = KernelRef(kernel.overloads[args])
    _REFS[id(kernel)] = (kernel, ref)
    return ref


CONTRACT_ARGUMENTS = ("t", "x", "u", "p", "data", "out", "jac", "want_jac")


def check_arity(kernel: Any, what: str = "kernel") -> None:
    """Refuse, with ``what`` and the kernel's name, an object that is no ``@njit``
    function or a kernel whose Python source does not take the contract's eight
    arguments (numba would fail deep inside the core's typing instead)."""
    if isinstance(kernel, KernelRef):
        return
    if not hasattr(kernel, "compile") or not hasattr(kernel, "overloads"):
        raise TypeError(f"{what}: a kernel must be a numba @njit function, got "
                        f"{type(kernel)!r}")
    py = getattr(kernel, "py_func", None)
    if py is None:
        return
    params = list(inspect.signature(py).parameters.values())
    if any(q.kind is q.VAR_POSITIONAL for q in params):
        return
    if len(params) != len(CONTRACT_ARGUMENTS):
        names = ", ".join(q.name for q in params)
        raise TypeError(f"{what}: kernel {py.__name__}({names}) takes {len(params)} "
                        f"arguments, the kernel contract {len(CONTRACT_ARGUMENTS)}: "
                        f"({', '.join(CONTRACT_ARGUMENTS)}) (docs/kernel-contract.md)")


def kernel_address(kernel: Any) -> int:
    """Address of the kernel's C wrapper for :data:`KERNEL_SIGNATURE` (memoized).

    The core takes kernels as these plain integers and turns them into first-class
    functions inside (:func:`as_kernel`): a ``KERNEL_TYPE`` *argument* is unboxed on every
    call by two Python-level address look-ups that unpickle the signature (~5 us per
    kernel, measured), an integer costs nothing.
    """
    return kernel_ref(kernel).address


@intrinsic
def as_kernel(typingctx, addr):  # noqa: ANN001, ANN201, ARG001
    """``KERNEL_TYPE`` value calling the C wrapper at ``addr`` (from :func:`kernel_address`).

    The same struct numba unboxes from a :class:`KernelRef` (its ``jit_addr`` is null there
    too), so the call sites compile exactly as before.
    """
    if not isinstance(addr, types.Integer):
        return None

    def codegen(context, builder, signature, args):  # noqa: ANN001, ANN202, ARG001
        sfunc = cgutils.create_struct_proxy(KERNEL_TYPE)(context, builder)
        vp = context.get_value_type(types.voidptr)
        sfunc.c_addr = builder.inttoptr(args[0], vp)
        sfunc.py_addr = vp(None)
        sfunc.jit_addr = vp(None)
        return sfunc._getvalue()

    return KERNEL_TYPE(addr), codegen
