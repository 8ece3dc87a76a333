"""No dead code: every public function, class and method of roller_twin/ is used somewhere — in
the package, the tests, the benchmarks, the sample-bag script or as an entry point (read with
ast; nothing is imported).

A definition counts as used when its name appears anywhere but in its own definition: as a
name, an attribute, an imported name, or a string (``getattr(obj, "configure")``, an entry point
``"roller_twin.nodes.simulator:main"``) — except the strings of an ``__all__``, which only say
that a name is public, and docstrings, which only mention it. Names are matched without their module, so a name that is used
somewhere hides a dead namesake elsewhere: the check finds what nobody calls by any name, the
kind of code that stays behind when its last caller goes. :data:`WHITELIST` names what is used
from outside by convention (framework callbacks), each with the reason.
"""
from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "roller_twin"
#: where uses are looked for besides the package
USERS = [ROOT / "test", ROOT / "bench", ROOT / "bags", ROOT / "launch", ROOT / "setup.py"]

#: used by convention, not by name in this repository
WHITELIST = {
    "dask_setup": "Dask's preload hook: its workers call it in roller_twin.batch.cluster (preload=[__name__])",
    # dead, but in a module being changed for the sensor chain: to be removed there
    "set_travel_speed": "model/simulator.py RollerSimulator.set_travel_speed: dead, left to the sensor-chain change",
}


def _sources(paths) -> list[Path]:
    out = []
    for p in paths:
        out += [p] if p.is_file() else sorted(p.rglob("*.py"))
    return out


def definitions(tree: ast.AST) -> list[tuple[str, int]]:
    """(name, line) of the public top-level functions and classes and of the public methods
    of top-level classes (not ``_private``, not ``__dunder__``)."""
    out = []
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            out.append((node.name, node.lineno))
        if isinstance(node, ast.ClassDef):
            out += [(n.name, n.lineno) for n in node.body if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))]
    return [(name, line) for name, line in out if not name.startswith("_")]


def _not_uses(tree: ast.AST) -> set[int]:
    """ids of the string constants that name without using: the entries of ``__all__`` and the
    docstrings (they mention names)."""
    ids = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant):
                ids.add(id(first.value))
        if isinstance(node, (ast.Assign, ast.AugAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            if any(isinstance(t, ast.Name) and t.id == "__all__" for t in targets):
                ids |= {id(c) for c in ast.walk(node.value) if isinstance(c, ast.Constant)}
    return ids


def uses(tree: ast.AST) -> dict[str, set[int]]:
    """name -> lines where it is used (names, attributes, imported names, words of strings)."""
    skip = _not_uses(tree)
    out: dict[str, set[int]] = {}

    def add(name, line):
        out.setdefault(name, set()).add(line)

    for node in ast.walk(tree):
        if isinstance(node, ast.Name):
            add(node.id, node.lineno)
        elif isinstance(node, ast.Attribute):
            add(node.attr, node.lineno)
        elif isinstance(node, ast.alias):
            add(node.name.split(".")[-1], getattr(node, "lineno", 0))
        elif isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in skip:
            for word in re.findall(r"[A-Za-z_][A-Za-z0-9_]*", node.value):
                add(word, node.lineno)
    return out


def unused(package: Path = PACKAGE, users=USERS, root: Path = ROOT) -> list[str]:
    """``module:line name`` of every public definition nobody uses (see the module docstring)."""
    trees = {p: ast.parse(p.read_text(), str(p)) for p in _sources([package, *users]) if p.suffix == ".py"}
    used: dict[str, set[tuple[Path, int]]] = {}
    for path, tree in trees.items():
        for name, lines in uses(tree).items():
            used.setdefault(name, set()).update((path, line) for line in lines)
    found = []
    for path in sorted(p for p in trees if p.is_relative_to(package)):
        for name, line in definitions(trees[path]):
            if name not in WHITELIST and not (used.get(name, set()) - {(path, line)}):
                found.append(f"{path.relative_to(root)}:{line} {name}")
    return found


def test_finds_what_nobody_uses(tmp_path):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "a.py").write_text('''"""Module: mentions dead_too in its docstring."""
__all__ = ["used", "dead", "dead_too"]


def used():
    return 1


def dead():
    """Calls used()."""
    return used()


def dead_too():
    return getattr(Thing, "configure")


class Thing:
    def method(self):
        return 2

    def configure(self):
        return 3

    def unused_method(self):
        return 4

    def _private(self):
        return 5
''')
    (tmp_path / "user.py").write_text("from pkg.a import Thing\nThing().method()\n")
    assert unused(pkg, [tmp_path / "user.py"], root=tmp_path) == [
        "pkg/a.py:9 dead", "pkg/a.py:14 dead_too", "pkg/a.py:25 unused_method"]


def test_no_public_definition_is_unused():
    found = unused()
    assert not found, ("public definitions nobody uses (remove them, or add them to WHITELIST with the "
                       "reason):\n" + "\n".join(found))
