"""No import cycles inside the roller_twin package.

The import graph is read from the sources with :mod:`ast` (nothing is imported): every
``import a.b`` and ``from x import y`` anywhere in a module — at top level or inside a function,
since a deferred import only hides a cycle — gives an edge to the module it names; ``from x
import y`` also gives an edge to ``x.y`` when that is a submodule. Relative imports are
resolved against the importing module's package. A package's ``__init__`` is a module of its
own (importing ``a.b`` runs ``a/__init__.py`` too, so that is an edge as well).
"""
from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = "roller_twin"


def _modules() -> dict[str, Path]:
    """Dotted module name -> source file, for every module of the package."""
    out = {}
    for path in sorted((ROOT / PACKAGE).rglob("*.py")):
        parts = list(path.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _resolve(module: str, is_package: bool, level: int, name: str | None) -> str:
    """Absolute dotted name of a (possibly relative) ``from`` import target."""
    if level == 0:
        return name or ""
    base = module.split(".")
    if not is_package:
        base = base[:-1]
    if level > 1:
        base = base[:len(base) - (level - 1)]
    return ".".join(base + ([name] if name else []))


def _with_parents(name: str, modules: dict[str, Path]) -> list[str]:
    """``a.b.c`` -> the package modules ``a``, ``a.b``, ``a.b.c`` that exist in the package."""
    parts = name.split(".")
    return [m for m in (".".join(parts[:i]) for i in range(1, len(parts) + 1)) if m in modules]


def import_graph() -> dict[str, set[str]]:
    """Module -> the package modules it imports (ancestors' ``__init__`` included)."""
    modules = _modules()
    graph: dict[str, set[str]] = {}
    for mod, path in modules.items():
        is_package = path.name == "__init__.py"
        targets: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                for alias in node.names:
                    targets.update(_with_parents(alias.name, modules))
            elif isinstance(node, ast.ImportFrom):
                base = _resolve(mod, is_package, node.level, node.module)
                targets.update(_with_parents(base, modules))
                for alias in node.names:
                    sub = f"{base}.{alias.name}"
                    if sub in modules:
                        targets.add(sub)
        # a package's own __init__ and its ancestors are not edges of interest to themselves
        targets.discard(mod)
        graph[mod] = {t for t in targets if not mod.startswith(t + ".")}
    return graph


def find_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Every strongly connected component with more than one module (Tarjan), each printed as
    one cycle through it (a shortest path back to its first module)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    comps: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                comps.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return [_cycle_through(comp, graph) for comp in sorted(comps)]


def _cycle_through(comp: list[str], graph: dict[str, set[str]]) -> list[str]:
    """A shortest cycle from comp[0] back to itself inside the component (breadth first)."""
    members = set(comp)
    start = comp[0]
    prev = {start: None}
    queue = [start]
    while queue:
        v = queue.pop(0)
        for w in sorted(graph[v] & members):
            if w == start:
                path = [v]
                while prev[path[-1]] is not None:
                    path.append(prev[path[-1]])
                return list(reversed(path)) + [start]
            if w not in prev:
                prev[w] = v
                queue.append(w)
    raise AssertionError(f"component {comp} has no cycle")


def test_graph_sees_relative_and_submodule_imports():
    graph = import_graph()
    # `from . import kernel as K` (submodule through `from package import name`)
    assert "roller_twin.model.kernel" in graph["roller_twin.model.segments"]
    # `from ..params import ParamError` (two dots)
    assert "roller_twin.params" in graph["roller_twin.model.segments"]


def test_find_cycles_reports_a_cycle():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert find_cycles(graph) == [["a", "b", "c", "a"]]
    assert find_cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_cycles():
    cycles = find_cycles(import_graph())
    text = "\n".join(" -> ".join(c) for c in cycles)
    assert not cycles, f"import cycles in {PACKAGE}/:\n{text}"
