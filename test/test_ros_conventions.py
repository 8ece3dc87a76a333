"""ROS 2 conventions: the launch file, namespaces, QoS.

- ``launch/twin.launch.py`` (``launch`` is not on PyPI, so the file is checked statically): it
  parses, declares the ``namespace``, ``use_sim_time`` and ``foxglove`` arguments, names only
  executables that setup.py installs and parameter files that exist (with the node's section),
  and setup.py installs it to share/roller_twin/launch.
- Namespaces: two simulator + estimator pairs in the namespaces /twin_a and /twin_b on one domain,
  each as its own processes (``--ros-args -r __ns:=...``): each estimator hears only its own
  simulator (soils of 40 and 90 MN/m), nothing is published under the default names.
- QoS: the second pair runs the sensor stream best-effort (``sensor_reliability``); a third
  estimator, reliable, facing a best-effort simulator, logs the incompatibility once and gets
  nothing; the same estimator with a ``qos_overrides`` parameter matches and estimates.
"""
from __future__ import annotations

import ast
import os
import signal
import time

import numpy as np
import pytest
import yaml

from conftest import REPO, setup_executables, spawn_node

LAUNCH = REPO / "launch" / "twin.launch.py"


def _calls(tree: ast.AST, name: str) -> list[ast.Call]:
    return [n for n in ast.walk(tree) if isinstance(n, ast.Call)
            and getattr(n.func, "id", getattr(n.func, "attr", None)) == name]


def _keyword(call: ast.Call, key: str):
    for kw in call.keywords:
        if kw.arg == key:
            return kw.value
    return None


def test_launch_file_names_what_exists():
    tree = ast.parse(LAUNCH.read_text(), filename=str(LAUNCH))
    funcs = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    assert "generate_launch_description" in funcs
    args = {ast.literal_eval(c.args[0]) for c in _calls(tree, "DeclareLaunchArgument")}
    assert {"namespace", "use_sim_time", "foxglove"} <= args
    nodes = _calls(tree, "Node")
    executables = {ast.literal_eval(_keyword(c, "executable")) for c in nodes}
    assert executables == {"simulator", "estimator", "controller"}
    assert executables <= set(setup_executables())
    assert all(getattr(_keyword(c, "package"), "id", "") == "PACKAGE" for c in nodes)
    assert 'PACKAGE = "roller_twin"' in LAUNCH.read_text()
    # every parameter file it reads exists and has the node's ros__parameters section
    configs = [ast.literal_eval(c.args[0]) for c in _calls(tree, "_config")]
    assert sorted(configs) == sorted(executables)
    for node in configs:
        data = yaml.safe_load((REPO / "config" / f"{node}.yaml").read_text())
        assert isinstance(data[node]["ros__parameters"], dict), node
    # the nodes are grouped under the namespace argument; foxglove_bridge only if installed
    assert _calls(tree, "PushRosNamespace") and _calls(tree, "GroupAction")
    assert "foxglove_bridge" in LAUNCH.read_text() and "PackageNotFoundError" in LAUNCH.read_text()
    setup = (REPO / "setup.py").read_text()
    assert '"/launch", glob("launch/*.launch.py")' in setup


# ---------------------------------------------------------------------------- live graph
rclpy = pytest.importorskip("rclpy")
pytest.importorskip("roller_twin_msgs.msg")

from roller_twin.nodes.common import make_executor  # noqa: E402
from roller_twin.nodes.probe import SpinThread, TopicProbe, isolated_domain  # noqa: E402


def _spawn(module: str, namespace: str, params: dict, env: dict):
    return spawn_node(module, params, env, ros_args=("-r", f"__ns:={namespace}"))


def _simulator(ks: float, reliability: str) -> dict:
    return {"clock": "real_time", "samples_per_message": 50, "duration": 30.0, "publish_truth": "false",
            "soil.profile.ks": ks, "sensor_reliability": reliability}


@pytest.mark.flaky(reruns=1)     # wall-clock processes on a shared 2-core machine
def test_two_twins_in_two_namespaces_and_qos(procs):
    domain = isolated_domain()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""), PYTHONUNBUFFERED="1")
    override = "qos_overrides./twin_d/roller/vibration.subscription.reliability"
    procs.update({
        "est_a": _spawn("estimator", "/twin_a", {}, env),
        "est_b": _spawn("estimator", "/twin_b", {"sensor_reliability": "best_effort"}, env),
        "est_c": _spawn("estimator", "/twin_c", {}, env),                 # reliable vs best effort
        "est_d": _spawn("estimator", "/twin_d", {override: "best_effort"}, env),
        "sim_a": _spawn("simulator", "/twin_a", _simulator(40e6, "reliable"), env),
        "sim_b": _spawn("simulator", "/twin_b", _simulator(90e6, "best_effort"), env),
        "sim_c": _spawn("simulator", "/twin_c", _simulator(60e6, "best_effort"), env),
        "sim_d": _spawn("simulator", "/twin_d", _simulator(60e6, "best_effort"), env),
    })
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    probes = {ns: TopicProbe(context=ctx, topics=("estimate",), name=f"probe_{ns}", namespace=f"/twin_{ns}")
              for ns in "abcd"}
    ex = make_executor("single", ctx)
    for p in probes.values():
        ex.add_node(p)
    spinner = SpinThread(ex)
    try:
        ok = probes["a"].wait_for(lambda: all(len(probes[k].records["estimate"]) > 30 for k in "abd"), 60.0)
        assert ok, ({k: len(p.records["estimate"]) for k, p in probes.items()}, {k: p.poll() for k, p in procs.items()})
        topics = dict(probes["a"].get_topic_names_and_types())
        assert "/twin_a/roller/vibration" in topics and "/twin_b/roller/soil_stiffness" in topics
        assert not {"/roller/vibration", "/roller/soil_stiffness", "/roller/excitation_command"} & set(topics)
        assert "/diagnostics" in topics            # global by convention
        for ns, ks in (("a", 40e6), ("b", 90e6), ("d", 60e6)):
            est = [e for e in probes[ns].get("estimate") if e.valid]
            assert len(est) > 20 and abs(np.median([e.ks for e in est]) / ks - 1) < 0.03, (ns, len(est))
            assert all(abs(e.ks / ks - 1) < 0.15 for e in est), ns   # never the other twin's soil
        time.sleep(1.0)
        assert probes["c"].get("estimate") == []
    finally:
        spinner.stop()
        for p in probes.values():
            p.destroy_node()
        rclpy.shutdown(context=ctx)
    for p in procs.values():
        p.send_signal(signal.SIGINT)
    err = {k: p.communicate(timeout=15.0)[1] for k, p in procs.items()}
    assert err["est_c"].count("incompatible QoS") == 1, err["est_c"][-2000:]
    assert "incompatible QoS" not in err["est_a"] + err["est_b"] + err["est_d"]
    assert all("Traceback" not in e for e in err.values()), err
