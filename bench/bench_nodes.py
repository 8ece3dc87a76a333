"""Benchmark of the ROS 2 nodes (not a test): real-time streaming across processes and the
simulated-time closed loop. Ratios are against baselines measured in the same run.

Part A, real time (``--duration`` s, default 600 as in the issue): simulator (2 kHz, one message
per sample), estimator and controller as three processes. Reported: samples published vs
received by the estimator (lost samples, gaps), publishing lateness of the simulator (jitter)
p50/p99/max, estimate latency (end of the analysed cycle -> SoilStiffness received, measured by
the controller and by this process) p50/p99/max against one excitation period, CPU per node
(% of one core). Baseline (``--baseline`` s): a bare rclpy publisher of RollerVibration at the
same rate and pacing, and a bare subscriber — the cost of the ROS transport alone; the nodes'
CPU is printed as a ratio to it.

Part B, simulated time: the closed loop on the DD138 sand-bed scenario (``--sim-duration`` s of
it) as one process (`twin`, both executors, 20- and 100-sample messages) and as three
processes; speed-up = simulated / wall time. Baseline: the pure physics and pure estimator on
the same scenario without ROS (their speed-up), so the ROS overhead factor is printed too.

Usage: ``python bench/bench_nodes.py [--duration 600] [--sim-duration 100] [--skip-realtime]``
(needs the roller_twin_msgs build: `make setup`, run with .venv/bin/python).
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
CLK_TCK = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid: int) -> float:
    """user + system CPU seconds of a process (Linux /proc)."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def _env(domain: int) -> dict:
    return dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""), PYTHONUNBUFFERED="1")


def spawn(module: str, params: dict, env: dict, extra=()) -> subprocess.Popen:
    args = [sys.executable, "-m", module, *extra, "--ros-args"]
    for k, v in params.items():
        args += ["-p", f"{k}:={v}"]
    return subprocess.Popen(args, env=env, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def stop(procs) -> None:
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    for p in procs:
        try:
            p.wait(10.0)
        except subprocess.TimeoutExpired:
            p.kill()


def pct(values, qs=(50, 99)) -> list[float]:
    return [float(x) for x in np.percentile(np.asarray(values, float), qs)] if len(values) else [float("nan")] * len(qs)


# ---------------------------------------------------------------------------------------------
# baseline publisher/subscriber (bare rclpy, same message type, rate and pacing)
BASELINE_PUB = r'''
import sys, time, array, rclpy
from rclpy.executors import SingleThreadedExecutor
from roller_twin_msgs.msg import RollerVibration
from roller_twin.nodes.common import sensor_qos
rclpy.init()
node = rclpy.create_node("baseline_pub")
pub = node.create_publisher(RollerVibration, "/roller/vibration", sensor_qos(2000))
ex = SingleThreadedExecutor(); ex.add_node(node)
fs, dur = float(sys.argv[1]), float(sys.argv[2])
while pub.get_subscription_count() == 0:
    ex.spin_once(timeout_sec=0.05)
t0 = time.monotonic(); i = 0; zeros = array.array("d", [0.0])
try:
    while i < fs * dur:
        due = t0 + i / fs
        w = due - time.monotonic()
        if w > 0.002: ex.spin_once(timeout_sec=w - 0.001); continue
        if w > 0: time.sleep(w)
        m = RollerVibration(); m.first_index = i; m.sample_rate = fs
        m.drum_acceleration = zeros; m.frame_acceleration = zeros; m.eccentric_angle = zeros
        m.excitation_frequency = zeros; m.contact_force = zeros
        pub.publish(m); i += 1
        if i % 20 == 0: ex.spin_once(timeout_sec=0.0)
except KeyboardInterrupt:
    pass
'''

BASELINE_SUB = r'''
import sys, rclpy
from rclpy.experimental import EventsExecutor
from roller_twin_msgs.msg import RollerVibration
from roller_twin.nodes.common import sensor_qos
rclpy.init()
node = rclpy.create_node("baseline_sub")
n = [0, -1, 0]
def cb(m):
    if n[1] >= 0 and m.first_index != n[1] + 1: n[2] += 1
    n[1] = m.first_index; n[0] += 1
node.create_subscription(RollerVibration, "/roller/vibration", cb, sensor_qos(2000))
ex = EventsExecutor(); ex.add_node(node)
try:
    while rclpy.ok(): ex.spin_once(timeout_sec=0.1)
except KeyboardInterrupt:
    pass
print(n[0], n[2], file=sys.stderr)
'''


def baseline(duration: float, fs: float, domain: int) -> dict:
    """CPU of a bare publisher / subscriber pair over ``duration`` s (after a 4 s start-up)."""
    env = _env(domain)
    sub = subprocess.Popen([sys.executable, "-c", BASELINE_SUB], env=env, cwd=ROOT, stderr=subprocess.PIPE, text=True)
    pub = subprocess.Popen([sys.executable, "-c", BASELINE_PUB, str(fs), str(duration + 4.0)], env=env, cwd=ROOT,
                           stderr=subprocess.DEVNULL)
    time.sleep(4.0)  # imports + discovery before measuring
    c0 = {p.pid: cpu_seconds(p.pid) for p in (pub, sub)}
    t0 = time.monotonic()
    time.sleep(duration)
    c1 = {p.pid: cpu_seconds(p.pid) for p in (pub, sub)}
    wall = time.monotonic() - t0
    pub.wait(60)
    time.sleep(0.5)
    stop([sub])
    err = sub.stderr.read().split()
    received, gaps = (int(err[-2]), int(err[-1])) if len(err) >= 2 else (-1, -1)
    return {"publisher_cpu_pct": 100 * (c1[pub.pid] - c0[pub.pid]) / wall,
            "subscriber_cpu_pct": 100 * (c1[sub.pid] - c0[sub.pid]) / wall,
            "received": received, "gaps": gaps}


# ---------------------------------------------------------------------------------------------
def realtime(duration: float, domain: int, estimator_executor: str) -> dict:
    import rclpy
    from roller_twin.nodes.common import make_executor
    from roller_twin.nodes.probe import SpinThread, TopicProbe

    env = _env(domain)
    procs = {
        "simulator": spawn("roller_twin.nodes.simulator", {"clock": "real_time", "samples_per_message": 1,
                                                           "publish_truth": "false", "scenario": "dd138_sand_bed",
                                                           "duration": 0.0}, env),
        "estimator": spawn("roller_twin.nodes.estimator", {}, env, ("--executor", estimator_executor)),
        "controller": spawn("roller_twin.nodes.controller", {"strategy": "decoupling_guard",
                                                             "nominal.eccentric_moment": 2.32}, env),
    }
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    probe = TopicProbe(context=ctx, topics=("estimate", "diagnostics"), name="bench_probe")
    ex = make_executor("events", ctx)
    ex.add_node(probe)
    spin = SpinThread(ex)
    try:
        probe.wait_for(lambda: len(probe.records["estimate"]) > 30, 60.0)
        with probe.lock:
            n0 = len(probe.records["estimate"])
        c0 = {k: cpu_seconds(p.pid) for k, p in procs.items()}
        t0 = time.monotonic()
        time.sleep(duration)
        c1 = {k: cpu_seconds(p.pid) for k, p in procs.items()}
        wall = time.monotonic() - t0
        time.sleep(2.5)  # the last diagnostics
    finally:
        spin.stop()
        stop(procs.values())
    est = probe.records["estimate"][n0:]
    lat = [r[1] * 1e-9 - r[2].stamp_ns * 1e-9 for r in est]
    periods = [1.0 / r[2].frequency for r in est if r[2].frequency > 0]
    # diagnostics (cumulative counters): the last report before the window and the last one
    def last(name, before=None):
        found = {}
        for t, _, arr in probe.records["diagnostics"]:
            if before is not None and t > before:
                break
            for st in arr.status:
                if st.name.split(":")[0] == name:
                    found = {kv.key: kv.value for kv in st.values}
        return found

    def delta(name, key):
        a, b = last(name, t0), last(name)
        return int(float(b.get(key, "nan"))) - int(float(a.get(key, 0) or 0)) if b else -1

    rclpy.shutdown(context=ctx)
    sim, ctl = last("simulator"), last("controller")
    out = {
        "duration_s": wall,
        "cpu_pct": {k: 100 * (c1[k] - c0[k]) / wall for k in procs},
        # counters over the measurement window (start-up, e.g. a JIT compile, excluded)
        "samples_published": delta("simulator", "samples"),
        "samples_received_by_estimator": delta("estimator", "samples_in"),
        "gaps": delta("estimator", "gaps"), "lost_samples": delta("estimator", "lost_samples"),
        "startup_lost_samples": int(float(last("estimator", t0).get("lost_samples", 0) or 0)),
        # whole run (histogram) when the simulator reports it, else its last-20000-message window
        "sim_lateness_ms": [float(sim.get(f"lateness_all_{q}_ms", sim.get(f"lateness_{q}_ms", "nan")))
                            for q in ("p50", "p99", "max")],
        "sim_overruns": int(sim.get("overruns", -1)),
        "estimate_latency_ms_probe": [1e3 * x for x in pct(lat, (50, 99, 100))],
        "estimate_latency_ms_controller_window": [float(ctl.get(f"estimate_latency_all_{q}_ms",
                                                                ctl.get(f"estimate_latency_{q}_ms", "nan")))
                                                   for q in ("p50", "p99", "max")],
        "excitation_period_ms_min": 1e3 * min(periods) if periods else float("nan"),
        "estimates": len(est),
        "controller_mode": ctl.get("mode"),
    }
    return out


# ---------------------------------------------------------------------------------------------
def pure_baseline(sim_duration: float) -> dict:
    from roller_twin.estimation.estimator import SoilStiffnessEstimator
    from roller_twin.closed_loop.scenario import SIMULATOR_PARAMS, build_simulator, load_scenario
    from roller_twin.params import validate

    v = validate(SIMULATOR_PARAMS, load_scenario("dd138_sand_bed"))
    sim = build_simulator(v)
    est = SoilStiffnessEstimator()
    t0 = time.perf_counter()
    blocks = []
    while sim.time < sim_duration - 1e-9:
        blocks.append(sim.advance(20)[0])
    t_phys = time.perf_counter() - t0
    t0 = time.perf_counter()
    n = sum(len(est.process(b)) for b in blocks)
    t_est = time.perf_counter() - t0
    return {"physics_speedup": sim_duration / t_phys, "estimator_speedup": sim_duration / t_est,
            "physics_plus_estimator_speedup": sim_duration / (t_phys + t_est), "estimates": n}


def twin_in_process(sim_duration: float, domain: int, spm: int, executor: str) -> dict:
    import rclpy
    from roller_twin.nodes.twin import Twin

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    twin = Twin(ctx, simulator={"scenario": "dd138_sand_bed", "clock": "sim_time", "duration": sim_duration,
                                "samples_per_message": spm},
                controller={"strategy": "decoupling_guard", "nominal.eccentric_moment": 2.32}, executor=executor)
    t0 = time.perf_counter()
    twin.run()
    wall = time.perf_counter() - t0
    res = {"spm": spm, "executor": executor, "speedup": twin.simulator.sim.time / wall,
           "estimates": twin.estimator.published, "commands": twin.simulator.commands,
           "pacing_timeouts": twin.simulator.pacing_timeouts}
    twin.destroy()
    rclpy.shutdown(context=ctx)
    return res


def sim_time_processes(sim_duration: float, domain: int, spm: int) -> dict:
    env = _env(domain)
    est = spawn("roller_twin.nodes.estimator", {"use_sim_time": "true"}, env)
    ctl = spawn("roller_twin.nodes.controller", {"use_sim_time": "true", "strategy": "decoupling_guard",
                                                 "nominal.eccentric_moment": 2.32}, env)
    time.sleep(4.0)  # let them start and be discovered before the clock runs
    code = ("import sys, time; from roller_twin.nodes.simulator import main; t=time.perf_counter(); "
            "rc=main(); print('WALL', time.perf_counter()-t, file=sys.stderr); sys.exit(rc)")
    args = [sys.executable, "-c", code, "--ros-args", "-p", "scenario:=dd138_sand_bed", "-p", "clock:=sim_time",
            "-p", f"duration:={sim_duration}", "-p", f"samples_per_message:={spm}"]
    sim = subprocess.run(args, env=env, cwd=ROOT, capture_output=True, text=True, timeout=sim_duration * 5 + 120)
    stop([est, ctl])
    wall = [float(line.split()[1]) for line in sim.stderr.splitlines() if line.startswith("WALL")]
    # includes the simulator's start-up (node, steady-state settling): reported as is
    return {"spm": spm, "speedup_incl_startup": sim_duration / wall[0] if wall else float("nan"),
            "returncode": sim.returncode}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=600.0, help="real-time run length, s (default 600)")
    ap.add_argument("--baseline", type=float, default=20.0, help="baseline publisher/subscriber run, s")
    ap.add_argument("--sim-duration", type=float, default=100.0, help="simulated time of the closed loop, s")
    ap.add_argument("--skip-realtime", action="store_true")
    ap.add_argument("--skip-simtime", action="store_true")
    ap.add_argument("--json", metavar="FILE", help="also write the results as JSON")
    args = ap.parse_args(argv)
    base_domain = 150 + os.getpid() % 60
    results = {}
    if not args.skip_realtime:
        print(f"== real time, 2 kHz, one message per sample, three processes, {args.duration:g} s")
        b = baseline(args.baseline, 2000.0, base_domain)
        print(f"baseline (bare rclpy pub/sub, same rate): publisher {b['publisher_cpu_pct']:.0f} % CPU, "
              f"subscriber (EventsExecutor) {b['subscriber_cpu_pct']:.0f} % CPU, received {b['received']}, "
              f"gaps {b['gaps']}")
        r = realtime(args.duration, base_domain + 2, "events")
        lost = r["samples_published"] - r["samples_received_by_estimator"]
        print(f"over the window: samples published {r['samples_published']}, received by the estimator "
              f"{r['samples_received_by_estimator']} (difference {lost}: in flight at the two reports), "
              f"gaps {r['gaps']}, lost samples {r['lost_samples']} (before the window, during start-up: "
              f"{r['startup_lost_samples']}); simulator overruns {r['sim_overruns']} (whole run)")
        print("simulator publishing lateness (behind each message's due time) p50/p99/max: " + "/".join(f"{x:.2f}" for x in r["sim_lateness_ms"]) + " ms")
        print("estimate latency (cycle end -> received) p50/p99/max: "
              + "/".join(f"{x:.1f}" for x in r["estimate_latency_ms_probe"])
              + f" ms (controller's, whole run incl. start-up: " + "/".join(f"{x:.1f}" for x in r["estimate_latency_ms_controller_window"])
              + f" ms); shortest excitation period {r['excitation_period_ms_min']:.1f} ms; "
              f"p99 below one period: {r['estimate_latency_ms_probe'][1] < r['excitation_period_ms_min']}")
        cpu = r["cpu_pct"]
        print(f"CPU: simulator {cpu['simulator']:.0f} % ({cpu['simulator'] / b['publisher_cpu_pct']:.2f}x the bare "
              f"publisher), estimator {cpu['estimator']:.0f} % ({cpu['estimator'] / b['subscriber_cpu_pct']:.2f}x the "
              f"bare subscriber), controller {cpu['controller']:.0f} %")
        results["realtime"] = r
        results["realtime_baseline"] = b
    if not args.skip_simtime:
        print(f"== simulated time, closed loop (decoupling guard) on dd138_sand_bed, {args.sim_duration:g} s")
        pb = pure_baseline(args.sim_duration)
        print(f"baseline without ROS: physics {pb['physics_speedup']:.1f}x real time, estimator "
              f"{pb['estimator_speedup']:.1f}x, both {pb['physics_plus_estimator_speedup']:.1f}x")
        rows = []
        for i, (spm, ex) in enumerate([(20, "single"), (20, "events"), (100, "single")]):
            r = twin_in_process(args.sim_duration, base_domain + 10 + i, spm, ex)
            rows.append(r)
            print(f"twin (one process, {ex} executor, {spm} samples/message): {r['speedup']:.1f}x real time "
                  f"({r['speedup'] / pb['physics_plus_estimator_speedup']:.2f} of the no-ROS baseline), "
                  f"{r['estimates']} estimates, {r['commands']} commands, pacing timeouts {r['pacing_timeouts']}")
        p = sim_time_processes(args.sim_duration, base_domain + 20, 20)
        rows.append(p)
        print(f"three processes (20 samples/message): {p['speedup_incl_startup']:.1f}x real time including the "
              f"simulator's start-up (rc {p['returncode']})")
        results["simtime"] = rows
        results["simtime_baseline"] = pb
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
