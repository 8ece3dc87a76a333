"""The three nodes as separate processes (real time): the ROS graph is as specified, the loop
runs, and killing the estimator (SIGKILL) makes the controller hold its command and then ramp
to the safe default at the envelope rate. The survivors exit 0 on SIGINT."""
import os
import signal
import time
from pathlib import Path

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
pytest.importorskip("roller_twin_msgs.msg")

from roller_twin.nodes.common import make_executor  # noqa: E402
from roller_twin.nodes.probe import SpinThread, TopicProbe, isolated_domain  # noqa: E402

from conftest import spawn_node  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
STALE, HOLD, RATE = 0.5, 1.0, 0.5  # s, s, kg*m/s (controller parameters below)


# wall-clock real-time test on a shared 2-core machine: one rerun if the machine was busy
# (a real regression fails both runs)
@pytest.mark.flaky(reruns=1)
def test_separate_processes_graph_and_estimator_kill_hold_then_ramp_to_safe_default(procs):
    domain = isolated_domain()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""), PYTHONUNBUFFERED="1")
    procs.update({
        "simulator": spawn_node("simulator", {"clock": "real_time", "samples_per_message": 20,
                                          "actuator.eccentric_moment": 2.32, "publish_truth": "false"}, env),
        "estimator": spawn_node("estimator", {}, env),
        "controller": spawn_node("controller", {"strategy": "fixed", "nominal.eccentric_moment": 2.32,
                                            "safety.stale_timeout": STALE, "safety.hold_time": HOLD,
                                            "safety.eccentric_moment": 0.98, "safety.frequency": 30.0,
                                            "envelope.eccentric_moment_rate": RATE}, env),
    })
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    probe = TopicProbe(context=ctx, topics=("estimate", "command", "diagnostics"))
    ex = make_executor("single", ctx)
    ex.add_node(probe)
    spinner = SpinThread(ex)
    try:
        # --- the graph
        want = {"simulator", "estimator", "controller"}
        assert probe.wait_for(lambda: want <= {n for n, _ in probe.get_node_names_and_namespaces()}, 30.0), \
            {k: p.poll() for k, p in procs.items()}

        def endpoints(topic, kind):
            infos = (probe.get_publishers_info_by_topic(topic) if kind == "pub"
                     else probe.get_subscriptions_info_by_topic(topic))
            return {i.node_name for i in infos}, {i.topic_type for i in infos}

        expected = {
            "/roller/vibration": ({"simulator"}, {"estimator"}, "roller_twin_msgs/msg/RollerVibration"),
            "/roller/soil_stiffness": ({"estimator"}, {"controller"}, "roller_twin_msgs/msg/SoilStiffness"),
            "/roller/excitation_command": ({"controller"}, {"simulator"}, "roller_twin_msgs/msg/ExcitationCommand"),
            "/diagnostics": ({"simulator", "estimator", "controller"}, set(), "diagnostic_msgs/msg/DiagnosticArray"),
        }

        def graph_ok():
            for topic, (pubs, subs, typ) in expected.items():
                p_nodes, p_types = endpoints(topic, "pub")
                s_nodes, s_types = endpoints(topic, "sub")
                if not (pubs <= p_nodes and subs <= s_nodes and (p_types | s_types) == {typ}):
                    return False
            return True

        assert probe.wait_for(graph_ok, 15.0), {t: (endpoints(t, "pub"), endpoints(t, "sub")) for t in expected}
        # --- the loop runs: estimates every cycle, commands at the nominal excitation
        assert probe.wait_for(lambda: len(probe.records["estimate"]) > 60 and len(probe.records["command"]) > 20,
                              20.0)
        cmds = probe.get("command")
        assert all(c.frequency == 30.0 and c.eccentric_moment == 2.32 for c in cmds), [(i, c.frequency, c.eccentric_moment) for i, c in enumerate(cmds) if not (c.frequency == 30.0 and c.eccentric_moment == 2.32)][:5]
        # --- kill the estimator
        procs["estimator"].send_signal(signal.SIGKILL)
        procs["estimator"].wait(5.0)
        n_est = len(probe.records["estimate"])
        time.sleep(0.3)  # anything in flight
        last_est = max(r[2].stamp_ns for r in probe.records["estimate"]) * 1e-9
        assert probe.wait_for(lambda: probe.get("command")[-1].eccentric_moment <= 0.98 + 1e-12, 15.0)
        time.sleep(0.3)
    finally:
        spinner.stop()
    after = [c for c in probe.get("command") if c.stamp_ns * 1e-9 > last_est]
    t = np.array([c.stamp_ns for c in after]) * 1e-9 - last_est
    m = np.array([c.eccentric_moment for c in after])
    # hold: unchanged for stale_timeout + hold_time after the last estimate (0.15 s for delivery)
    assert np.all(m[t < STALE + HOLD - 0.15] == 2.32)
    # then the ramp at the envelope rate down to the safe default, never below it
    ramp = (m < 2.32) & (m > 0.98)
    assert ramp.sum() > 20 and np.all(np.diff(m) <= 1e-12) and m.min() == pytest.approx(0.98)
    slope = np.polyfit(t[ramp], m[ramp], 1)[0]
    assert slope == pytest.approx(-RATE, rel=0.05)
    t_reach = t[np.argmax(m <= 0.98 + 1e-12)]
    assert t_reach == pytest.approx(STALE + HOLD + (2.32 - 0.98) / RATE, abs=0.35)
    assert len(probe.records["estimate"]) <= n_est + 2  # the estimator is gone
    # the controller reports it
    diag = [s for _, _, a in probe.records["diagnostics"] for s in a.status if s.name.startswith("controller")]
    assert diag and "fallback" in diag[-1].message and "no usable estimate" in diag[-1].message
    # --- the survivors stop cleanly on SIGINT
    for name in ("simulator", "controller"):
        procs[name].send_signal(signal.SIGINT)
    for name in ("simulator", "controller"):
        out, err = procs[name].communicate(timeout=10.0)
        assert procs[name].returncode == 0, (name, err[-2000:])
        assert "Traceback" not in err
    probe.destroy_node()
    rclpy.shutdown(context=ctx)


def test_executables_exit_0_on_sigterm(procs):
    """README 'Exit status': an executable stopped by SIGTERM exits 0 (issue 22: estimator,
    controller and simulator without --record died by the signal, status 143). SIGTERM is sent
    once each node is in the graph (rclpy initialised, the node spinning)."""
    domain = isolated_domain()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""), PYTHONUNBUFFERED="1")
    procs.update({
        "simulator": spawn_node("simulator", {"clock": "real_time", "samples_per_message": 20}, env),
        "estimator": spawn_node("estimator", {}, env),
        "controller": spawn_node("controller", {}, env),
    })
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    probe = TopicProbe(context=ctx, topics=("estimate",))
    ex = make_executor("single", ctx)
    ex.add_node(probe)
    spinner = SpinThread(ex)
    try:
        want = set(procs)
        assert probe.wait_for(lambda: want <= {n for n, _ in probe.get_node_names_and_namespaces()}, 30.0), \
            {k: p.poll() for k, p in procs.items()}
        assert probe.wait_for(lambda: len(probe.records["estimate"]) > 5, 20.0)   # all three working
        for p in procs.values():
            p.send_signal(signal.SIGTERM)
        for name, p in procs.items():
            out, err = p.communicate(timeout=10.0)
            assert p.returncode == 0, (name, p.returncode, err[-2000:])
            assert "Traceback" not in err, (name, err[-2000:])
    finally:
        spinner.stop()
        probe.destroy_node()
        rclpy.shutdown(context=ctx)
