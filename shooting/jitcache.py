"""numba's on-disk cache keyed on every source a compiled function can depend on.

numba stamps a cached function with its own file only. A function that calls a jitted
function of another file compiles that callee in; after an edit of the callee it goes on
loading the old machine code (seen: a cached test helper calling a monoped kernel, and the
shooting core after edits of ``_rk.py``). A package of this project opts in with two lines
at the top of its ``__init__.py``, before any of its modules defines a cached function::

    from shooting import jitcache
    jitcache.track(__name__)

(``import shooting`` runs nothing else: every name of the package is imported on first
access, so a model's package keys its cache through this module without pulling in the
core.)

From then on, in this process, every ``cache=True`` function defined in a project package,
or in a file of the source tree holding it (tests, benchmarks, scripts), is stamped with
``(digest, numba's own stamp)``. The digest is a SHA-256 over the ``.py`` files of the
function's package and of every project package it imports, transitively (import
statements found in the source text; for a file outside the packages, the packages that
file imports). An edit of any of these makes the stamp differ, and numba then recompiles
and overwrites the cache entry in place, exactly as after an edit of the function's own
file. So ``shooting``, which imports no other project package, keeps its cached core when
a model is edited; ``monoped`` (its ``stride`` imports ``shooting``) is recompiled after
an edit of either. The project packages are the packages in the directory that holds a
tracked package (in an installed copy: the packages of its distribution), so the digests
depend on the files on disk only, not on what a process has imported.

Design notes:

* The stamp lives in each function's own index file, which numba writes atomically
  (temporary file + rename) and checks on every load; nothing is deleted at import. Two
  processes importing at the same time, or a process still running the old sources, can
  therefore never leave a fresh stamp over stale code, nor make another one crash.
* numba's choice of the cache directory is kept: ``__pycache__`` next to the sources,
  ``NUMBA_CACHE_DIR`` if set, the user-wide cache for a read-only install (the locator
  here wraps the one numba would pick). Setting ``NUMBA_CACHE_LOCATOR_CLASSES`` replaces
  numba's locator list and bypasses this module.
* Cost: the sources are read, hashed and scanned once per process, on the first cached
  function of a package: 2.7-3.3 ms of a 0.4-0.8 s ``import shooting, monoped``
  (``benchmarks/jitcache.py``, 2-core machine, numba 0.68.1).
* It uses numba's cache-locator interface (``numba.core.caching``), tested with 0.68,
  through ``shooting/_numba_compat.py`` (which refuses another numba version).
* :func:`clear` deletes the cache files of a source tree wherever numba may have put them
  (never needed for freshness; to free space or to time a cold start).
"""

from __future__ import annotations

import hashlib
import os
import re
import sys
from collections.abc import Iterable, Iterator
from functools import cache
from pathlib import Path
from typing import Any

from shooting import _numba_compat as _compat  # noqa: E402

config, AppDirs, CacheLocator = _compat.config, _compat.AppDirs, _compat.CacheLocator

# Bumped when the meaning of the stamp changes.
_SCHEME = "jitcache-1"

# An import statement at the start of a line (searched after "\n", which is cheaper than ^
# in multiline mode); relative imports do not match.
_IMPORT = re.compile(rb"\n[ \t]*(?:from[ \t]+([A-Za-z_]\w*)|import[ \t]+([^\n#;]+))")

# root directory -> names of the packages tracked in it
_roots: dict[Path, set[str]] = {}


def track(package: str) -> None:
    """Key the cache of ``package`` (an imported package's name) and of the source tree that
    holds it on the digest of its sources and dependencies (module docstring).

    Call it from the package's ``__init__`` before any cached function is defined.
    Installing the locator happens once per process; later calls only add their package.
    """
    pkg_dir = Path(sys.modules[package].__file__).resolve().parent
    _install()
    _roots.setdefault(pkg_dir.parent, set()).add(pkg_dir.name)


def digest_for(py_file: str | os.PathLike) -> str | None:
    """The digest cached functions defined in ``py_file`` are stamped with (None: the file
    is in no tracked source tree, and numba's own stamp alone applies)."""
    return _claim(str(py_file))


def _install() -> None:
    classes = _compat.locator_classes()
    if classes and classes[0] is _DigestLocator:
        return
    classes.insert(0, _DigestLocator)


class _DigestLocator(CacheLocator):
    """numba's own locator for the function (directory, disambiguator), with the digest of
    its sources added to the stamp."""

    def __init__(self, base: CacheLocator, digest: str) -> None:
        self._base = base
        self._digest = digest
        self._py_file = getattr(base, "_py_file", None)   # numba's warnings read it

    def ensure_cache_path(self) -> None:
        self._base.ensure_cache_path()

    def get_cache_path(self) -> str:
        return self._base.get_cache_path()

    def get_source_stamp(self) -> Any:
        return (_SCHEME, self._digest, self._base.get_source_stamp())

    def get_disambiguator(self) -> str:
        return self._base.get_disambiguator()

    @classmethod
    def from_function(cls, py_func: Any, py_file: str) -> _DigestLocator | None:
        digest = _claim(py_file)
        if digest is None:
            return None
        for other in _compat.locator_classes():
            if other is not cls:
                base = other.from_function(py_func, py_file)
                if base is not None:
                    return cls(base, digest)
        return None


# --------------------------------------------------------------------------------------
# which sources a file depends on


@cache
def _environment_dirs() -> tuple[Path, ...]:
    return tuple({Path(d).resolve() for d in (sys.prefix, sys.base_prefix, sys.exec_prefix)})


def _in_environment(path: Path) -> bool:
    """Inside an installed environment (site-packages, a venv within the source tree)."""
    if any(part in ("site-packages", "dist-packages") for part in path.parts):
        return True
    return any(path.is_relative_to(d) for d in _environment_dirs())


@cache
def _tree_packages(root: Path) -> frozenset[str]:
    """A source tree's packages: its directories with an ``__init__.py``."""
    return frozenset(p.name for p in root.iterdir() if (p / "__init__.py").is_file())


@cache
def _distributions(root: Path) -> dict[str, frozenset[str]]:
    """In an installed environment: package name -> the packages of its distribution."""
    out: dict[str, frozenset[str]] = {}
    for info in root.glob("*.dist-info"):
        top = info / "top_level.txt"
        names = frozenset(top.read_text().split()) if top.is_file() else frozenset()
        out.update(dict.fromkeys(names, names))
    return out


def _claim(py_file: str) -> str | None:
    return _claim_in(py_file, tuple(sorted((r, frozenset(n)) for r, n in _roots.items())))


@cache
def _claim_in(py_file: str, roots: tuple) -> str | None:
    try:
        path = Path(py_file).resolve()
    except OSError:
        return None
    if not path.is_file():
        return None
    for root, tracked in roots:
        if not path.is_relative_to(root):
            continue
        top = path.relative_to(root).parts[0]
        if not _in_environment(root):
            packages = _tree_packages(root)
            if top in packages:
                return _digest(root, packages, frozenset([top]))
            if not _in_environment(path):
                return _digest(root, packages, frozenset(_imports(path.read_bytes())))
        else:
            packages = _distributions(root).get(top, frozenset([top]) & tracked)
            if top in packages and packages & tracked:
                return _digest(root, packages, frozenset([top]))
    return None


def _imports(text: bytes) -> set[str]:
    """Top-level names of the absolute imports in a source text."""
    names = set()
    for m in _IMPORT.finditer(b"\n" + text):
        if m.group(1):
            names.add(m.group(1).decode())
        else:
            for item in m.group(2).split(b","):
                word = item.strip().split(b" ")[0].split(b".")[0]
                if word:
                    names.add(word.decode())
    return names


@cache
def _package(pkg_dir: Path) -> tuple[str, frozenset[str]]:
    """(SHA-256 of a package's ``.py`` files, the names it imports)."""
    h = hashlib.sha256()
    names: set[str] = set()
    files: list[str] = []
    for here, subdirs, entries in os.walk(pkg_dir):
        subdirs[:] = [d for d in subdirs if d != "__pycache__"]
        files += [os.path.join(here, e) for e in entries if e.endswith(".py")]
    files.sort()
    for f in files:
        with open(f, "rb") as fh:
            text = fh.read()
        h.update(os.path.relpath(f, pkg_dir).replace(os.sep, "/").encode() + b"\0")
        h.update(hashlib.sha256(text).digest())
        names |= _imports(text)
    return h.hexdigest(), frozenset(names)


@cache
def _digest(root: Path, packages: frozenset[str], names: frozenset[str]) -> str:
    """Digest of those of ``names`` that are project ``packages`` and of all project
    packages they import, transitively."""
    seen: set[str] = set()
    todo = list(names & packages)
    while todo:
        n = todo.pop()
        if n not in seen:
            seen.add(n)
            todo.extend(_package(root / n)[1] & packages)
    h = hashlib.sha256()
    for n in sorted(seen):
        h.update(n.encode() + b"\0" + _package(root / n)[0].encode())
    return h.hexdigest()


# --------------------------------------------------------------------------------------
# clearing


def cache_dirs(source_dir: str | os.PathLike) -> list[Path]:
    """Every directory numba may use for the cache of functions defined in ``source_dir``:
    its ``__pycache__``, its place in the user-wide cache and under ``NUMBA_CACHE_DIR``."""
    d = Path(source_dir).resolve()
    sub = CacheLocator.get_suitable_cache_subpath(str(d / "x.py"))
    dirs = [d / "__pycache__",
            Path(AppDirs(appname="numba", appauthor=False).user_cache_dir) / sub]
    if config.CACHE_DIR:
        dirs.append(Path(config.CACHE_DIR) / sub)
    return dirs


def _source_dirs(root: Path) -> Iterator[Path]:
    """Directories with ``.py`` files under a source tree, environments and hidden
    directories left out."""
    for here, subdirs, files in os.walk(root):
        subdirs[:] = [d for d in subdirs if not d.startswith(".") and d != "__pycache__"
                      and not _in_environment(Path(here) / d)]
        if any(f.endswith(".py") for f in files):
            yield Path(here)


def clear(roots: Iterable[str | os.PathLike] | None = None) -> int:
    """Delete the numba cache files (``*.nbi``, ``*.nbc``) of the sources under the given
    source trees (default: the tracked ones), wherever numba put them; returns how many.
    Safe while other processes run: numba takes a missing file for a cache miss."""
    n = 0
    for root in (Path(r).resolve() for r in (_roots if roots is None else roots)):
        for d in _source_dirs(root):
            for c in cache_dirs(d):
                for f in [*c.glob("*.nbi"), *c.glob("*.nbc")]:
                    try:
                        f.unlink()
                        n += 1
                    except FileNotFoundError:
                        pass
    return n
