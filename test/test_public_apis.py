"""No private parts of a dependency: no import from a private module of another package
(``from scipy.integrate._ivp import ...``) and no name-mangled attribute of another class
(``writer._Writer__chunk_builder``), anywhere in roller_twin/ (read with ast)."""
from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1] / "roller_twin"
_MANGLED = re.compile(r"^_[A-Za-z0-9]+__[A-Za-z0-9_]*[A-Za-z0-9]$")  # _Class__attr, not __dunder__


def private_uses(source: str, where: str) -> list[str]:
    found = []
    for node in ast.walk(ast.parse(source, where)):
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            mods = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if node.level == 0 else []
            for mod in mods:
                if not mod.startswith("roller_twin") and mod != "__future__" and \
                        any(p.startswith("_") for p in mod.split(".")):
                    found.append(f"{where}:{node.lineno} imports private module {mod}")
        names = []
        if isinstance(node, ast.Attribute):
            names.append(node.attr)
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            names.append(node.value)   # getattr(obj, "_Cls__attr")
        found += [f"{where}:{node.lineno} uses mangled private attribute {n}" for n in names
                  if _MANGLED.match(n)]
    return found


def test_detects_private_uses():
    src = ("from scipy.integrate._ivp import rk\nimport numpy._core\n"
           "x = w._Writer__chunk_builder\ny = getattr(w, '_Writer__statistics')\nz = a.__len__\n")
    assert len(private_uses(src, "m.py")) == 4


def test_no_private_parts_of_dependencies():
    found = [u for path in sorted(ROOT.rglob("*.py"))
             for u in private_uses(path.read_text(), str(path.relative_to(ROOT.parent)))]
    assert not found, "\n".join(found)
