"""Benchmark of the live view (not a test): what a Foxglove client receives, what serving costs
the in-process loop, and the CPU of `roller-twin bridge` at 2 kHz. Ratios against baselines
measured in the same run.

A. The in-process loop (DD138 sand bed, ``--sim-duration`` s simulated, recorded to a bag as
   ``demo --engine loop`` does): speed (simulated / wall s) without --live (the baseline), with
   --live --pace 0 and no client, and with --live --pace 0 and a client subscribed to every
   topic (in a process of its own, as Foxglove is); the client's received messages per second
   and MB/s per topic.
B. The same at --pace 1 for ``--realtime`` s: wall time against simulated time, and the rates a
   client gets in real time.
C. `roller-twin bridge` (a process) forwarding a real-time `simulator` (a process; 2 kHz,
   one message per sample, then 50 samples per message) to a client subscribed to every
   topic: the bridge's CPU (% of one core, /proc) over ``--bridge-duration`` s, messages per
   second forwarded to the client, and the simulator's own CPU as the baseline.

Usage: ``.venv/bin/python bench/bench_live.py [--sim-duration 30] [--realtime 10]
[--bridge-duration 10]`` (the client is test/foxglove_client.py; needs websockets).
"""
from __future__ import annotations

import argparse
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "test"))
CLK_TCK = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid: int) -> float:
    """user + system CPU seconds of a process (Linux /proc)."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def _env(domain: int) -> dict:
    return dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""), PYTHONUNBUFFERED="1")


# --------------------------------------------------------------------------- the client process
def client_main(url: str, seconds: float) -> None:
    """Subscribe to everything, read for ``seconds`` (or until the server goes), print counts."""
    from foxglove_client import FoxgloveClient
    c = FoxgloveClient(url, auto_subscribe=True, max_queue=None)
    print("subscribed", flush=True)
    t0 = time.monotonic()
    end = t0 + seconds
    while time.monotonic() < end and not c.closed:
        c.pump(timeout=0.2)
    wall = time.monotonic() - t0
    out = {k: {"n": len(v), "bytes": sum(len(p) for _, p in v)} for k, v in c.messages.items()}
    from roller_twin.bag.convert import decode_vibration
    blocks = [decode_vibration(p) for _, p in c.messages.get("/roller/vibration", [])]
    missing = sum(b.first_index - (a.first_index + len(a)) for a, b in zip(blocks, blocks[1:]))
    print(json.dumps({"wall": wall, "topics": out, "first_sample": blocks[0].first_index if blocks else None,
                      "samples_missing_between": int(missing)}), flush=True)


def start_client(url: str, seconds: float) -> subprocess.Popen:
    p = subprocess.Popen([sys.executable, __file__, "--client", url, "--seconds", str(seconds)],
                         stdout=subprocess.PIPE, text=True, cwd=ROOT)
    assert p.stdout.readline().strip() == "subscribed"
    return p


def client_result(p: subprocess.Popen) -> dict:
    out, _ = p.communicate(timeout=120)
    return json.loads(out.strip().splitlines()[-1])


# --------------------------------------------------------------------------- A, B: the loop
def run_loop_once(duration: float, live_pace: float | None, with_client: bool, client_s: float = 600):
    """(simulated s, wall s of the loop, client result or None)."""
    from roller_twin.live import LiveOptions, LiveView, attach_loop, twin_types
    from roller_twin.loop import BagSink, ClosedLoop, LoopConfig

    cfg = LoopConfig.from_files(duration=duration)
    view = client = None
    if live_pace is not None:
        view = LiveView(LiveOptions(port=0, pace=live_pace), "bench", advertise=twin_types())
        if with_client:
            client = start_client(view.server.url, client_s)
            time.sleep(1.0)        # subscriptions in place
    with tempfile.TemporaryDirectory() as tmp:
        with BagSink(Path(tmp) / "bag") as sink:
            loop = ClosedLoop(cfg, sink)
            with attach_loop(view, loop):
                res = loop.run()
    result = None
    if view is not None:
        time.sleep(0.5)
        view.close()
        if client is not None:
            result = client_result(client)
    return res.sim_s, res.wall_s, result


def rates(result: dict, seconds: float) -> str:
    parts = []
    for topic, v in sorted(result["topics"].items()):
        parts.append(f"{topic} {v['n'] / seconds:.0f}/s ({v['bytes'] / seconds / 1e6:.2f} MB/s)")
    return "; ".join(parts)


def part_a(duration: float) -> None:
    print(f"A. in-process loop, DD138 sand bed, {duration:g} s simulated, recorded to a bag")
    run_loop_once(2.0, None, False)     # warm-up (numba kernels loaded)
    sim, wall0, _ = run_loop_once(duration, None, False)
    print(f"   without --live:                    {sim / wall0:6.1f}x real time (baseline)")
    sim, wall1, _ = run_loop_once(duration, 0.0, False)
    print(f"   --live --pace 0, no client:        {sim / wall1:6.1f}x real time ({wall0 / wall1:.2f} of the baseline)")
    sim, wall2, got = run_loop_once(duration, 0.0, True)
    print(f"   --live --pace 0, client on all:    {sim / wall2:6.1f}x real time ({wall0 / wall2:.2f} of the baseline)")
    total = sum(v["n"] for v in got["topics"].values())
    print(f"   client received {total} messages in {wall2:.1f} s of loop: {rates(got, wall2)}")


def part_b(duration: float) -> None:
    print(f"B. --live --pace 1, {duration:g} s simulated, a client on every topic")
    sim, wall, got = run_loop_once(duration, 1.0, True)
    print(f"   {sim:.1f} s simulated in {wall:.2f} s wall (pace achieved {sim / wall:.3f})")
    print(f"   client: {rates(got, sim)}")


# --------------------------------------------------------------------------- C: the bridge
def part_c(duration: float, domain: int) -> None:
    print(f"C. roller-twin bridge forwarding a real-time simulator at 2 kHz, {duration:g} s, a client on every topic")
    env = _env(domain)
    for spm in (1, 50):
        bridge = subprocess.Popen([sys.executable, "-m", "roller_twin.cli.main", "bridge", "--port", "0"], env=env,
                                  cwd=ROOT, stderr=subprocess.PIPE, text=True)
        url = re.search(r"ws://\S+", bridge.stderr.readline()).group(0)
        client = start_client(url, duration + 30)
        sim = subprocess.Popen([sys.executable, "-m", "roller_twin.nodes.simulator", "--ros-args", "-p",
                                "scenario:=dd138_sand_bed", "-p", f"duration:={duration + 5}", "-p",
                                f"samples_per_message:={spm}", "-p", "clock:=real_time"], env=env, cwd=ROOT,
                               stderr=subprocess.PIPE, text=True)
        while "real_time, for" not in sim.stderr.readline():   # the simulator's start line: publishing
            pass
        time.sleep(2.0)                                       # the bridge has subscribed
        b0, s0, t0 = cpu_seconds(bridge.pid), cpu_seconds(sim.pid), time.monotonic()
        time.sleep(duration)
        b1, s1, t1 = cpu_seconds(bridge.pid), cpu_seconds(sim.pid), time.monotonic()
        sim.wait(timeout=60)
        time.sleep(1.0)
        bridge.send_signal(signal.SIGINT)
        bridge.communicate(timeout=30)
        got = client_result(client)
        n = got["topics"].get("/roller/vibration", {}).get("n", 0)
        print(f"   {spm:2d} sample(s)/message ({2000 // spm} msg/s per stream): bridge CPU "
              f"{100 * (b1 - b0) / (t1 - t0):5.1f} % of a core, simulator {100 * (s1 - s0) / (t1 - t0):5.1f} % "
              f"(ratio {(b1 - b0) / max(s1 - s0, 1e-9):.2f}); client got {n} /roller/vibration messages "
              f"({n * spm} samples) of {int((duration + 5) * 2000 / spm)} published: from sample "
              f"{got['first_sample']} on (before: not yet subscribed), {got['samples_missing_between']} missing after")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sim-duration", type=float, default=30.0)
    ap.add_argument("--realtime", type=float, default=10.0)
    ap.add_argument("--bridge-duration", type=float, default=10.0)
    ap.add_argument("--domain", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "77")))
    ap.add_argument("--skip", default="", help="parts to skip, e.g. BC")
    ap.add_argument("--client", help=argparse.SUPPRESS)
    ap.add_argument("--seconds", type=float, default=60.0, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.client:
        client_main(args.client, args.seconds)
        return
    if "A" not in args.skip:
        part_a(args.sim_duration)
    if "B" not in args.skip:
        part_b(args.realtime)
    if "C" not in args.skip:
        part_c(args.bridge_duration, args.domain)


if __name__ == "__main__":
    main()
