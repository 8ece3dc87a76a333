"""Short functions: none longer than 80 lines (def line to last line, docstring included) in
the packages a newcomer changes most — model/, bag/, nodes/, cli/. Read with ast (nothing is
imported); nested functions count on their own and inside their parent."""
from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1] / "roller_twin"
PACKAGES = ("model", "bag", "nodes", "cli")
MAX_LINES = 80


def function_lengths(path: Path, root: Path = ROOT.parent) -> list[tuple[int, str]]:
    """(lines, "file:line name") of every function and method in a source file (named
    relative to root)."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            out.append((node.end_lineno - node.lineno + 1,
                        f"{path.relative_to(root)}:{node.lineno} {node.name}"))
    return out


def test_counts_def_to_last_line(tmp_path):
    f = tmp_path / "m.py"
    f.write_text("def f(x):\n    '''doc'''\n    y = x\n\n    return y\n\n\nclass C:\n"
                 "    def g(self):\n        return 1\n")
    assert sorted(function_lengths(f, tmp_path)) == [(2, "m.py:9 g"), (5, "m.py:1 f")]


def test_no_function_longer_than_80_lines():
    too_long = sorted((item for pkg in PACKAGES for path in sorted((ROOT / pkg).rglob("*.py"))
                       for item in function_lengths(path) if item[0] > MAX_LINES), reverse=True)
    text = "\n".join(f"{n:4d} lines  {where}" for n, where in too_long)
    assert not too_long, f"functions longer than {MAX_LINES} lines:\n{text}"
