"""The layering of docs/design.md, read from the sources: ``shooting`` imports nothing of
``monoped``, no two modules import each other (directly or round a longer circle, an
import inside a function included: type-only imports under ``TYPE_CHECKING`` aside), and
no module imports another's private name."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("shooting", "monoped")


def _modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for file in (ROOT / pkg).rglob("*.py"):
            name = ".".join(file.relative_to(ROOT).with_suffix("").parts)
            out[name.removesuffix(".__init__")] = file
    return out


def _imports(file: Path) -> list[tuple[str, str | None]]:
    """(module, name or None) of every absolute import of ``file`` outside TYPE_CHECKING."""
    tree = ast.parse(file.read_text())
    type_only = {id(node) for branch in ast.walk(tree) if isinstance(branch, ast.If)
                 and "TYPE_CHECKING" in ast.unparse(branch.test)
                 for stmt in branch.body for node in ast.walk(stmt)}
    out: list[tuple[str, str | None]] = []
    for node in ast.walk(tree):
        if id(node) in type_only:
            continue
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out += [(node.module, alias.name) for alias in node.names]
        elif isinstance(node, ast.Import):
            out += [(alias.name, None) for alias in node.names]
    return out


def _graph() -> dict[str, set[str]]:
    mods = _modules()
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for mod, file in mods.items():
        for target, name in _imports(file):
            full = f"{target}.{name}" if name else target
            hit = full if full in mods else target if target in mods else None
            # a module's own package (its __init__ re-exports) is no edge back
            if hit and hit != mod and not mod.startswith(hit + "."):
                graph[mod].add(hit)
    return graph


def _circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in graph:
        if v not in index:
            visit(v)
    return out


def test_the_circle_finder_finds_a_circle():
    """The check itself: a three-module circle and a self-contained pair are found, a
    chain is not."""
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"e"}, "e": {"d"}, "f": {"a"}}
    assert sorted(_circles(graph)) == [["a", "b", "c"], ["d", "e"]]


def test_no_import_circle():
    assert _circles(_graph()) == []


def test_shooting_imports_nothing_of_monoped():
    hits = [(m, t) for m, ts in _graph().items() if m.startswith("shooting")
            for t in ts if t.startswith("monoped")]
    assert hits == []


def _private(part: str) -> bool:
    return part.startswith("_") and not part.startswith("__")


def test_no_private_name_is_imported_from_another_module():
    """No ``from x import _y`` between modules; a private module (a compiled core such as
    ``shooting._hessian_core``) is imported only by its own package's modules."""
    hits = []
    for mod, file in _modules().items():
        for target, name in _imports(file):
            top = target.split(".")[0]
            if top not in PACKAGES:
                continue
            private_module = any(_private(p) for p in target.split(".")) or \
                (name is not None and f"{target}.{name}" in _modules() and _private(name))
            if (name is not None and _private(name) and f"{target}.{name}" not in _modules()) \
                    or (private_module and mod.split(".")[0] != top):
                hits.append(f"{mod}: from {target} import {name}")
    assert hits == []
