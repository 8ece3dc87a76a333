"""A colcon build of both packages (colcon from PyPI, against the venv) succeeds, and every
executable resolves the way `ros2 run` resolves it: get_package_prefix('roller_twin') +
lib/roller_twin/<exe> exists, is executable and runs --help."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import setup_executables

REPO = Path(__file__).resolve().parents[1]
VENV = Path(sys.prefix)


def executables() -> list[str]:
    return setup_executables()


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    colcon = VENV / "bin" / "colcon"
    assert colcon.exists(), "colcon is part of requirements/base.txt"
    ws = tmp_path_factory.mktemp("ws")
    env = dict(os.environ, AMENT_PREFIX_PATH=str(VENV), CMAKE_PREFIX_PATH=str(VENV),
               PATH=f"{VENV / 'bin'}{os.pathsep}{os.environ['PATH']}")
    # the README's colcon build (both packages named), pointed at a scratch build/install/log
    cmd = [str(colcon), "--log-base", str(ws / "log"), "build", "--base-paths", ".", "msg_defs",
           "--build-base", str(ws / "build"), "--install-base", str(ws / "install"),
           "--cmake-args", f"-DPython3_EXECUTABLE={sys.executable}", "-DBUILD_TESTING=OFF"]
    proc = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    out = proc.stdout + proc.stderr
    assert "Finished <<< roller_twin_msgs" in out and "Finished <<< roller_twin " in out, out[-2000:]
    yield ws / "install"
    shutil.rmtree(ws, ignore_errors=True)


def in_workspace(install: Path, command: str) -> subprocess.CompletedProcess:
    """Run a shell command after sourcing the workspace, as a user does."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH",)}
    env.update(AMENT_PREFIX_PATH=str(VENV), PATH=f"{VENV / 'bin'}{os.pathsep}{env['PATH']}")
    script = f". '{install}/setup.sh' && {command}"
    return subprocess.run(["sh", "-c", script], cwd="/", env=env, capture_output=True, text=True,
                          timeout=120)


def test_both_packages_in_the_ament_index(workspace):
    proc = in_workspace(workspace, "python -c \"from ament_index_python import get_package_prefix as g;"
                                   "print(g('roller_twin')); print(g('roller_twin_msgs'))\"")
    assert proc.returncode == 0, proc.stderr
    prefixes = proc.stdout.split()
    assert prefixes == [str(workspace / "roller_twin"), str(workspace / "roller_twin_msgs")]
    share = workspace / "roller_twin" / "share" / "roller_twin"
    assert (share / "package.xml").is_file()
    assert {p.name for p in (share / "config").glob("*.yaml")} == {p.name for p in (REPO / "config").glob("*.yaml")}


@pytest.mark.parametrize("exe", executables())
def test_executable_resolves_like_ros2_run(workspace, exe):
    # what `ros2 run roller_twin <exe> --help` does: prefix of the package + lib/<package>/<exe>
    lookup = ("python -c \"import os,sys; from ament_index_python import get_package_prefix as g;"
              f"p=os.path.join(g('roller_twin'),'lib','roller_twin','{exe}');"
              "assert os.access(p, os.X_OK), p; print(p)\"")
    proc = in_workspace(workspace, lookup)
    assert proc.returncode == 0, proc.stderr
    path = proc.stdout.strip()
    assert path == str(workspace / "roller_twin" / "lib" / "roller_twin" / exe)
    proc = in_workspace(workspace, f"'{path}' --help")
    assert proc.returncode == 0, f"{exe} --help failed:\n{proc.stdout}\n{proc.stderr}"
    assert "usage" in proc.stdout.lower(), proc.stdout
    # the workspace copy of the package is the one that ran, not the venv's editable one
    proc = in_workspace(workspace, "python -c \"import roller_twin, roller_twin_msgs; "
                                   "print(roller_twin.__file__); print(roller_twin_msgs.__file__)\"")
    assert str(workspace) in proc.stdout.splitlines()[0] and str(workspace) in proc.stdout.splitlines()[1], proc.stdout


def test_installed_package_finds_its_config_and_scenarios(workspace):
    """From the workspace install (not the source tree), the scenarios come from
    share/roller_twin/config via the ament index."""
    exe = workspace / "roller_twin" / "lib" / "roller_twin" / "roller-twin"
    proc = in_workspace(workspace, f"'{exe}' demo --list && python -c \"from roller_twin.closed_loop.scenario import "
                                   "scenario_dir, load_scenario; print(scenario_dir()); "
                                   "print(load_scenario('dd138_sand_bed')['duration'])\"")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.split()
    shipped = sorted(p.stem for p in (REPO / "config" / "scenarios").glob("*.yaml"))
    passes = [name for name in shipped if name != "site_lift"]   # --list names the site scenario apart
    assert lines[:len(passes)] == passes and "site_lift" in proc.stderr
    assert lines[-2] == str(workspace / "roller_twin" / "share" / "roller_twin" / "config" / "scenarios")
    assert float(lines[-1]) == 100.0


def test_installed_package_replays_a_bag(workspace, tmp_path):
    """A plain (non-symlink) colcon install replays a bag outside the source tree: the message
    definitions come from the installed roller_twin_msgs (ament index), not from msg_defs/.
    (NUMBA_DISABLE_JIT here and below: a new copy of the package would compile its kernels, ~40 s;
    the compiled path is what the rest of the suite runs.)"""
    exe = workspace / "roller_twin" / "lib" / "roller_twin" / "roller-twin"
    out = tmp_path / "est"
    proc = in_workspace(workspace, f"NUMBA_DISABLE_JIT=1 '{exe}' replay '{REPO / 'bags' / 'twin_per_sample'}' -o '{out}' "
                                   f"--csv '{tmp_path / 'est.csv'}' && python -c \"from roller_twin.bag import "
                                   "typestore as t; print(t.msg_dir())\"")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert proc.stdout.split()[-1] == str(workspace / "roller_twin_msgs" / "share" / "roller_twin_msgs" / "msg")
    assert (out / "metadata.yaml").is_file() and (tmp_path / "est.csv").stat().st_size > 5000


def test_pip_install_non_editable_into_a_prefix(tmp_path):
    """``pip install .`` (non-editable) into a fresh prefix: that copy replays a bag, resolves a
    scenario by name from its share/roller_twin/config, and each executable runs --help."""
    src = tmp_path / "src"
    files = subprocess.run(["git", "ls-files", "setup.py", "setup.cfg", "package.xml", "resource",
                            "roller_twin", "config", "launch", "LICENSE"], cwd=REPO, capture_output=True,
                           text=True, check=True).stdout.split()
    for name in files:
        (src / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(REPO / name, src / name)
    prefix = tmp_path / "prefix"
    pip = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation", "--ignore-installed",
                          "--disable-pip-version-check", "--prefix", str(prefix), str(src)],
                         capture_output=True, text=True, timeout=300)
    assert pip.returncode == 0, pip.stdout + pip.stderr
    site = next(prefix.glob("lib/python3*/site-packages"))
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env.update(PYTHONPATH=str(site), AMENT_PREFIX_PATH=f"{prefix}{os.pathsep}{VENV}", NUMBA_DISABLE_JIT="1")

    def run(*args):
        return subprocess.run(list(args), cwd=tmp_path, env=env, capture_output=True, text=True, timeout=180)

    check = run(sys.executable, "-c", "import roller_twin; from roller_twin.closed_loop.scenario import load_scenario, "
                "scenario_dir; print(roller_twin.__file__); print(scenario_dir()); "
                "print(load_scenario('dd138_sand_bed')['duration'])")
    assert check.returncode == 0, check.stderr
    where, scenarios, duration = check.stdout.split()
    assert where.startswith(str(site)) and scenarios == str(prefix / "share" / "roller_twin" / "config" / "scenarios")
    assert float(duration) == 100.0
    replay = run(str(prefix / "bin" / "roller-twin"), "replay",    # a wheel puts scripts in bin/
                 str(REPO / "bags" / "twin_per_sample"), "-o", str(tmp_path / "out"))
    assert replay.returncode == 0, replay.stdout + replay.stderr
    assert (tmp_path / "out" / "metadata.yaml").is_file()
    assert (prefix / "share" / "roller_twin" / "launch" / "twin.launch.py").is_file()
    # --ignore-installed: the venv's own (editable) roller_twin is left in place
    assert (VENV / "bin" / "roller-twin").exists()
    for exe in executables():
        proc = run(str(prefix / "bin" / exe), "--help")
        assert proc.returncode == 0 and "usage" in proc.stdout.lower(), (exe, proc.stderr)
