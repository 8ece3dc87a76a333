"""The estimator's code reads as its algorithm: no function in roller_twin/estimation longer
than 60 lines (counted from ``def`` to its last line, docstring included), no threads and no
compiler internals in it, and every stiffness method registered in one place publishes its
ks/cs in SoilStiffness."""
from __future__ import annotations

import ast
from pathlib import Path

from roller_twin.estimation.methods import METHODS
from roller_twin.streams import StiffnessEstimate

PACKAGE = Path(__file__).resolve().parents[1] / "roller_twin" / "estimation"
MAX_LINES = 60


def _functions():
    for path in sorted(PACKAGE.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                yield path.name, node.name, node.end_lineno - node.lineno + 1


def test_no_function_longer_than_60_lines():
    found = list(_functions())
    assert len(found) > 80   # the walk sees the package's functions
    assert [f for f in found if f[2] > MAX_LINES] == []


def test_the_check_sees_a_long_function(tmp_path):
    body = "\n".join(f"    x{i} = {i}" for i in range(MAX_LINES))
    node = ast.parse(f"def long():\n{body}\n").body[0]
    assert node.end_lineno - node.lineno + 1 == MAX_LINES + 1


def test_no_threads_or_compiler_internals():
    banned = ("threading", "concurrent", "queue", "numba.core", "numba.extending", "llvmlite")
    for path in PACKAGE.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            assert not [n for n in names if n.split(".")[0] in banned or n in banned
                        or any(n.startswith(b + ".") or n == b for b in banned)], path.name


def test_every_registered_method_has_its_fields():
    fields = set(StiffnessEstimate.field_names())
    assert [m.name for m in METHODS] == ["regression", "model_fit", "harmonic"]
    for m in METHODS:
        assert {f"ks_{m.name}", f"cs_{m.name}"} <= fields
