"""The first-run notice (issue 22): a process that compiles numba kernels says so once, one
that loads them from the cache says nothing; the executables and `demo` install the notice."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("numba")

from roller_twin.kernels import NOTICE  # noqa: E402

REPO = Path(__file__).resolve().parents[1]

KERNELS = '''
from roller_twin.model._jit import njit

@njit
def twice(x):
    return 2.0 * x

@njit
def plus_twice(x):
    return twice(x) + 1.0
'''

USE = '''
import sys
sys.path.insert(0, sys.argv[1])
from roller_twin.kernels import announce_compilation, compiled_in_process
announce_compilation("probe")
import tiny_kernels
assert tiny_kernels.plus_twice(1.0) == 3.0 and tiny_kernels.twice(2.0) == 4.0
print(compiled_in_process())
'''


def _run(code: str, *args, env=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code, *args], cwd=REPO, capture_output=True, text=True,
                          timeout=120, env=env)


def test_notice_once_when_compiling_and_silent_when_cached(tmp_path):
    (tmp_path / "tiny_kernels.py").write_text(KERNELS)
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "NUMBA_DISABLE_JIT")}
    cold = _run(USE, str(tmp_path), env=env)
    assert cold.returncode == 0, cold.stderr[-2000:]
    assert cold.stderr.splitlines() == [f"probe: {NOTICE}"]         # two functions, one line
    assert int(cold.stdout) >= 2
    assert list((tmp_path / "__pycache__").glob("tiny_kernels.*.nbi"))   # cached beside the source
    warm = _run(USE, str(tmp_path), env=env)
    assert warm.returncode == 0, warm.stderr[-2000:]
    assert warm.stderr == "" and int(warm.stdout) == 0              # loaded from the cache: silent


def test_executables_and_demo_install_the_notice():
    code = '''
import argparse, numba
from roller_twin.nodes.common import run_main

def body(args, context):
    numba.njit(lambda x: x + 1)(1)   # not cached: always compiles
    return 0

raise SystemExit(run_main("estimator", ["estimator"], argparse.ArgumentParser(), body))
'''
    node = _run(code)
    assert node.returncode == 0, node.stderr[-2000:]
    assert node.stderr.splitlines() == [f"estimator: {NOTICE}"]
    demo = (REPO / "roller_twin" / "cli" / "demo.py").read_text()
    assert 'announce_compilation("demo")' in demo


def test_a_finished_command_leaves_no_notice_behind():
    """The notice belongs to the command that asked for it: a later compilation in the same
    process (another command run in-process, as the suite runs them) prints nothing."""
    code = '''
import argparse, numba
from roller_twin.nodes.common import run_main

def body(args, context):
    return 0

assert run_main("estimator", ["estimator"], argparse.ArgumentParser(), body) == 0
numba.njit(lambda x: x + 2)(1)   # compiles, after the command ended
'''
    r = _run(code)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stderr == ""
