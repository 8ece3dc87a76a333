"""Shared pytest set-up: isolated ROS 2 graphs, headless plots, the venv as ament prefix.

Each test that needs ROS takes the ``ros_context`` fixture: a fresh rclpy Context on a
ROS domain of its own (loopback discovery only), shut down after the test. Subprocesses
started by a test should get ``ros_env(domain_id)``.
"""
from __future__ import annotations

import ast
import itertools
import os
import random
import signal
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
VENV_PREFIX = Path(sys.prefix)

os.environ.setdefault("MPLBACKEND", "Agg")
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
# the venv is the ROS prefix (ament index of roller_twin_msgs and roller_twin, see Makefile)
os.environ.setdefault("AMENT_PREFIX_PATH", str(VENV_PREFIX))
os.environ.pop("ROS_LOCALHOST_ONLY", None)

# domains 1..200, starting at a random point so concurrent test runs rarely collide
_domains = itertools.cycle(range(1, 201))
for _ in range(random.Random(os.getpid()).randrange(200)):
    next(_domains)


def next_domain_id() -> int:
    return next(_domains)


def ros_env(domain_id: int) -> dict:
    """Environment for a subprocess joining the test's ROS domain."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONUNBUFFERED"] = "1"
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    return env


@pytest.fixture
def ros_domain_id() -> int:
    return next_domain_id()


@pytest.fixture
def ros_context(ros_domain_id):
    """A fresh rclpy Context on its own ROS domain; shut down afterwards."""
    import rclpy
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=ros_domain_id)
    try:
        yield ctx
    finally:
        if ctx.ok():
            rclpy.shutdown(context=ctx)


@pytest.fixture
def ros(ros_domain_id):
    """make() -> a fresh initialised rclpy Context on this test's domain (``make.domain``);
    all of them shut down at the end. For tests that need several contexts."""
    import rclpy
    contexts = []

    def make():
        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=ros_domain_id)
        contexts.append(ctx)
        return ctx

    make.domain = ros_domain_id
    yield make
    for ctx in contexts:
        if ctx.ok():
            rclpy.shutdown(context=ctx)


def setup_executables() -> list[str]:
    """The executables setup.py installs (its EXECUTABLES dict), read without running it."""
    tree = ast.parse((REPO / "setup.py").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and getattr(node.targets[0], "id", "") == "EXECUTABLES":
            return list(ast.literal_eval(node.value))
    raise AssertionError("EXECUTABLES not found in setup.py")


def spawn_node(module: str, params: dict, env: dict, ros_args: tuple = ()) -> subprocess.Popen:
    """``python -m roller_twin.nodes.<module> --ros-args [ros_args] -p k:=v ...`` from the repo."""
    args = [sys.executable, "-m", f"roller_twin.nodes.{module}", "--ros-args", *ros_args]
    for k, v in params.items():
        args += ["-p", f"{k}:={v}"]
    return subprocess.Popen(args, env=env, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.fixture
def procs():
    """Started subprocesses by name; whatever the test's outcome, none survives it (SIGINT,
    then SIGKILL after 10 s)."""
    started: dict[str, subprocess.Popen] = {}
    yield started
    for p in started.values():
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    for p in started.values():
        try:
            p.communicate(timeout=10.0)
        except (subprocess.TimeoutExpired, ValueError):
            p.kill()
            p.wait(5.0)
