"""numba's on-disk cache filled by several processes at once.

numba compiles one function at a time in one thread: on an empty cache (a fresh machine,
or after an edit of the sources a cached function depends on, :mod:`shooting.jitcache`)
the shooting core and a model's kernels keep one core busy for tens of seconds while the
others idle. :func:`compile_in_parallel` compiles the first group of targets in this
process while child processes compile the other groups into the same cache, then waits
for them, so that what this process imports next loads from the cache. A group whose
kernels are all in the cache already (loaded here, not compiled: a few milliseconds
each) gets no child, so a filled cache costs no process.

A target is ``"package.module"`` (imported: its functions with eager signatures compile),
``"package.module:name"`` (a kernel of ``docs/kernel-contract.md``, compiled for the
signature the core calls it with) or ``"package.module:*"`` (every such kernel of the
module). A group without kernels always gets its child (modules cannot be probed
without importing them, which compiles). A child that fails costs nothing but its time:
whatever it did not compile, this process compiles on first use, as it would have without
it.
"""

from __future__ import annotations

import importlib
import importlib.util
import inspect
import os
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path


def contract_kernels(module: str) -> list[str]:
    """The names of the kernel-contract functions of ``module`` (numba dispatchers whose
    arguments are the contract's)."""
    from shooting.contract import CONTRACT_ARGUMENTS

    mod = importlib.import_module(module)
    return [name for name, f in vars(mod).items()
            if hasattr(f, "py_func") and
            tuple(inspect.signature(f.py_func).parameters) == CONTRACT_ARGUMENTS]


def _kernels(targets: Sequence[str]) -> list[tuple[str, str]]:
    """The (module, name) of every kernel a group names."""
    out = []
    for target in targets:
        module, _, name = target.partition(":")
        out += [(module, k) for k in (contract_kernels(module) if name == "*" else
                                      [name] if name else [])]
    return out


def cached(targets: Sequence[str]) -> bool:
    """Are the kernels of a group all in numba's cache (they are loaded here, none is
    compiled)? False for a group without kernels."""
    from shooting._numba_compat import load_cached
    from shooting.contract import KERNEL_SIGNATURE

    kernels = _kernels(targets)
    return bool(kernels) and all(
        load_cached(getattr(importlib.import_module(m), k), KERNEL_SIGNATURE.args)
        for m, k in kernels)


def compile_targets(targets: Sequence[str]) -> None:
    """Import or compile each target (module docstring) in this process."""
    from shooting.contract import kernel_ref

    for target in targets:
        importlib.import_module(target.partition(":")[0])
    for module, kernel in _kernels(targets):
        kernel_ref(getattr(importlib.import_module(module), kernel))


def _source_roots(groups: Sequence[Sequence[str]]) -> list[str]:
    """The directories a child needs on its path to import the same packages as this
    process (an uninstalled source tree is on this process's path only)."""
    roots = []
    for top in sorted({t.partition(":")[0].split(".")[0] for g in groups for t in g}):
        spec = importlib.util.find_spec(top)
        if spec is not None and spec.origin is not None:
            root = str(Path(spec.origin).resolve().parents[1])
            if root not in roots:
                roots.append(root)
    return roots


def compile_in_parallel(groups: Sequence[Sequence[str]], processes: int | None = None,
                        announce: Callable[[int], None] | None = None) -> float:
    """Compile ``groups[0]`` here and every other group that is not cached in a child
    process of its own, at most ``processes`` (default: the cores) at once, the rest after
    the first here; returns the seconds until all are done. ``announce(n)`` is called
    before ``n`` > 0 children start (a cold cache: the compile takes a while)."""
    t0 = time.perf_counter()
    slots = max(0, (processes or os.cpu_count() or 1) - 1)
    rest = [g for g in groups[1:] if not cached(g)]
    children, here = rest[:slots], [groups[0], *rest[slots:]]
    if children and announce is not None:
        announce(len(children))
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        [*_source_roots(children), *filter(None, [env.get("PYTHONPATH")])])
    procs = [subprocess.Popen([sys.executable, "-c",
                               "import sys; from shooting.warmup import compile_targets; "
                               "compile_targets(sys.argv[1:])", *group],
                              env=env, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL) for group in children]
    try:
        for group in here:
            compile_targets(group)
        for proc in procs:
            proc.wait()
    finally:
        for proc in procs:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    return time.perf_counter() - t0


__all__ = ["cached", "compile_in_parallel", "compile_targets", "contract_kernels"]
