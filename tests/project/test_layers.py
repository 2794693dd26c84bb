"""The layers of docs/design.md against the sources: every module placed in a layer and
importing only from its own and those above (an import inside a function included,
type-only imports under ``TYPE_CHECKING`` aside), ``shooting`` importing nothing of
``monoped``, no two modules importing each other (directly or round a longer circle), and
no module importing another's private name."""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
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


def _layers() -> dict[str, int]:
    """Each module's layer (0: the first row of shooting's table) from the tables of the
    "Layers" section of docs/design.md; monoped's rows follow shooting's."""
    text = (ROOT / "docs" / "design.md").read_text()
    section = text.split("\n## Layers\n", 1)[1].split("\n## ", 1)[0]
    rank: dict[str, int] = {"shooting": 0, "monoped": 100}
    parts = re.split(r"\n`(shooting|monoped)` \(", section)[1:]     # name, table, ...
    assert tuple(parts[::2]) == PACKAGES
    for pkg, table in zip(parts[::2], parts[1::2], strict=True):
        rows = [line for line in table.splitlines() if line.startswith("| ")][1:]
        for i, row in enumerate(rows):
            cells = row.split("|")[2]
            for name in re.findall(r"`(\w+)`", cells):
                rank[f"{pkg}.{name}"] = (0 if pkg == "shooting" else 100) + i
    return rank


def test_every_module_is_placed_and_imports_only_from_its_layer_or_above():
    rank, graph = _layers(), _graph()
    assert sorted(set(graph) - set(rank)) == []           # a module docs/design.md lacks
    assert sorted(set(rank) - set(graph)) == []           # a module that is gone
    upward = [f"{m} -> {t}" for m, targets in graph.items() for t in targets
              if rank[t] > rank[m]]
    assert upward == []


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
