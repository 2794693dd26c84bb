"""Every numba internal that ``shooting`` relies on, in one place, checked at import.

``shooting`` uses numba beyond its public ``njit``/``types`` API, written and tested
against numba 0.68 (:data:`SUPPORTED`):

* ``contract.py``: the first-class function type's data model, filled by field name
  (``c_addr``, ``py_addr``, ``jit_addr``: :data:`FUNCTION_FIELDS`, checked by
  :func:`check_function_struct`) in an ``intrinsic``, ``cgutils`` struct proxies,
  ``CompileResultWAP`` (a compiled overload as a first-class function) and the
  ``typeof_impl`` registry;
* ``jitcache.py``: the cache locator interface (``caching._CacheLocator``,
  ``caching.CacheImpl._locator_classes``), ``config`` and ``AppDirs``;
* ``_core.py``: ``NumbaExperimentalFeatureWarning`` (first-class functions are an
  experimental feature);
* ``warmup.py``: a dispatcher's on-disk cache read without compiling on a miss
  (:func:`load_cached`: ``Dispatcher._cache.load_overload``, as ``Dispatcher.compile``
  does it first);
* the jitted helpers of the core and a model's dynamics kernels are compiled without the
  reference-counted runtime (``_nrt=False`` to ``njit``, an undocumented option: they
  allocate nothing), all through one decorator, :func:`allocation_free`.

Another numba version may change any of these, and fail deep inside a compilation with
a message about LLVM types or missing attributes. So importing ``shooting`` with a numba
other than 0.68.x raises :class:`ImportError` saying so (:func:`check_version`); setting
the environment variable ``SHOOTING_NUMBA_UNCHECKED=1`` turns the error into a warning,
to try a new numba release (then run the test suite).

This file imports numba only: ``jitcache.py``, loaded by path where the shooting package
must not be imported (``monoped/__init__.py``), loads it by path too.
"""

from __future__ import annotations

import os
import warnings
from typing import Any

import numba

SUPPORTED = (0, 68)
"""The numba (major, minor) this package was written and tested for."""

ENV_VARIABLE = "SHOOTING_NUMBA_UNCHECKED"

FUNCTION_FIELDS = ("c_addr", "py_addr", "jit_addr")
"""The members of numba's first-class function struct, in order, that ``contract.py``
writes by name."""


def allocation_free(*signature: Any, **options: Any) -> Any:
    """``numba.njit(*signature, cache=True, **options)`` for a kernel that allocates
    nothing, compiled without numba's reference-counting runtime (``_nrt=False``;
    everything it calls is compiled under it too). The atomic incref/decref pairs numba
    otherwise puts around every array argument, view (``J[i]``) and kernel call took
    ~30 % of a plain RK step (measured with perf). ``options``: njit's others
    (``inline``, ``error_model``, ``nogil``)."""
    return numba.njit(*signature, cache=True, _nrt=False, **options)


def check_version(version: str | None = None) -> None:
    """Raise :class:`ImportError` when ``version`` (default: the installed numba's) is not
    :data:`SUPPORTED`; only warn when :data:`ENV_VARIABLE` is set."""
    version = numba.__version__ if version is None else version
    try:
        got = tuple(int(v) for v in version.split(".")[:2])
    except ValueError:
        got = ()
    if got == SUPPORTED:
        return
    want = ".".join(map(str, SUPPORTED))
    msg = (f"shooting was written for numba {want}.x and uses its internals (first-class "
           f"function structs, cache locators, _nrt=False; shooting/_numba_compat.py), "
           f"numba {version} is installed: install numba>={want},<0.{SUPPORTED[1] + 1} "
           f"(as pyproject.toml pins it), or set {ENV_VARIABLE}=1 to try this version "
           f"anyway")
    if os.environ.get(ENV_VARIABLE, "") not in ("", "0"):
        warnings.warn(msg, RuntimeWarning, stacklevel=2)
        return
    raise ImportError(msg)


check_version()

# ruff: noqa: E402  (the version is checked before any internal is imported)
import numba.experimental.function_type  # noqa: F401  (registers the function struct's model)
from numba.core import caching, cgutils, config
from numba.core.datamodel import default_manager
from numba.core.errors import NumbaExperimentalFeatureWarning
from numba.core.types.function_type import CompileResultWAP
from numba.core.typing.typeof import typeof_impl
from numba.extending import intrinsic
from numba.misc.appdirs import AppDirs

CacheLocator = caching._CacheLocator
"""numba's cache locator base class (``jitcache`` wraps the one numba would pick)."""


def locator_classes() -> list[Any]:
    """numba's list of cache locator classes, tried in order (mutable: ``jitcache``
    inserts its own first)."""
    return caching.CacheImpl._locator_classes


def load_cached(dispatcher: Any, signature: Any) -> bool:
    """Load ``dispatcher``'s machine code for ``signature`` from numba's on-disk cache if
    it is there (the first step of ``Dispatcher.compile``), never compiling: is it loaded?
    A miss leaves the dispatcher as it was."""
    from numba.core import sigutils
    from numba.core.compiler_lock import global_compiler_lock

    args, _ = sigutils.normalize_signature(signature)
    if dispatcher.overloads.get(tuple(args)) is not None:
        return True
    with global_compiler_lock:
        cres = dispatcher._cache.load_overload(signature, dispatcher.targetctx)
        if cres is None:
            return False
        dispatcher._cache_hits[signature] += 1
        if not cres.objectmode:
            dispatcher.targetctx.insert_user_function(cres.entry_point, cres.fndesc,
                                                      [cres.library])
        dispatcher.add_overload(cres)
    return True


def check_function_struct(function_type: Any, fields: tuple[str, ...] = FUNCTION_FIELDS
                          ) -> None:
    """Raise :class:`ImportError` when numba's data model of ``function_type`` (a
    first-class function type) does not have the members ``fields``, in that order."""
    got = tuple(getattr(default_manager.lookup(function_type), "_fields", ()))
    if got != tuple(fields):
        raise ImportError(f"numba {numba.__version__}'s first-class function struct has "
                          f"the members {got}, shooting/contract.py writes {tuple(fields)}: "
                          f"see shooting/_numba_compat.py")


__all__ = ["ENV_VARIABLE", "FUNCTION_FIELDS", "SUPPORTED", "AppDirs", "CacheLocator",
           "CompileResultWAP", "NumbaExperimentalFeatureWarning", "allocation_free",
           "caching", "cgutils",
           "check_function_struct", "check_version", "config", "intrinsic",
           "load_cached", "locator_classes", "typeof_impl"]
