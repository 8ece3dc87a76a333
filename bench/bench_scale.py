#!/usr/bin/env python3
"""Benchmark: the batch layer on Dask (issue 16), everything measured in this run.

1. The closed loop, sand-bed pass (config/demo.yaml: dd138_sand_bed, 50-sample blocks,
   resonance tracking): the ROS ``twin`` (three nodes on one rclpy executor, simulated time)
   against the in-process loop (roller_twin.loop) on the same scenario and duration; printed:
   real-time factor (simulated s / wall s) and, for the loop, per CPU second of this process
   (= per core: the loop is single-threaded). Goal: loop >= 100x real time per core.
2. ``roller-twin study`` of ``--runs`` runs (>= 8: the sand bed at 4 soil seeds x 2 strategies)
   on a LocalCluster of 1 and of 2 worker processes; then ``roller-twin replay-many`` of the
   bags of the same study run for ``--bag-duration`` s (one per run) on 1 and 2 workers. Each cluster is started and warmed up (every
   worker has imported and run the code once) before the timed call, so the times are those of
   the tasks as on a running cluster (start-up: printed apart). Goal: speed-up >= 1.7x
   (0.85 per worker) on this 2-core machine.

    python bench/bench_scale.py [--duration 100] [--run-duration 20] [--bag-duration 60] [--runs 8] [--no-ros]

The machine is shared: a busy neighbour lowers the speed-ups; each time printed is the best of
``--repeat`` rounds, the 1- and 2-worker rounds interleaved (both clusters stay up meanwhile).
"""
from __future__ import annotations

import argparse
import logging
import os
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


def bench_loop(duration: float) -> dict:
    from roller_twin.loop import LoopConfig, run_loop

    run_loop(LoopConfig.from_files(None, duration=1.0))   # kernels loaded
    cfg = LoopConfig.from_files(None, duration=duration)
    c0, t0 = time.process_time(), time.perf_counter()
    res = run_loop(cfg)
    cpu, wall = time.process_time() - c0, time.perf_counter() - t0
    return {"sim": res.sim_s, "wall": wall, "cpu": cpu, "estimates": res.estimates}


def bench_ros(duration: float) -> dict:
    import rclpy

    from roller_twin.loop import twin_sections
    from roller_twin.nodes.twin import Twin

    s = twin_sections(None, overrides={"simulator": {"duration": duration}})
    ctx = rclpy.Context()
    rclpy.init(context=ctx, args=[], domain_id=int(os.environ.get("ROS_DOMAIN_ID", "97")) % 233)
    try:
        twin = Twin(context=ctx, simulator={**s["simulator"], "clock": "sim_time"}, estimator=s["estimator"],
                    controller=s["controller"])
        count = []
        twin.estimator.on_estimate = count.append
        c0, t0 = time.process_time(), time.perf_counter()
        twin.run()
        cpu, wall = time.process_time() - c0, time.perf_counter() - t0
        sim = twin.simulator.sim.time
        twin.destroy()
    finally:
        rclpy.shutdown(context=ctx)
    return {"sim": sim, "wall": wall, "cpu": cpu, "estimates": len(count)}


def _warm_loop():
    """Run on every worker once: imports, the loop's compiled kernels loaded."""
    from roller_twin.loop import LoopConfig, run_loop
    run_loop(LoopConfig.from_files(None, duration=0.5))
    return os.getpid()


def _warm_replay(bag: str):
    """Replay one bag on every worker once (into a scratch directory): the replay's kernels."""
    from roller_twin.bag.replay import replay
    with tempfile.TemporaryDirectory() as tmp:
        replay(bag, Path(tmp) / "warm")
    return os.getpid()


def timed_on_clusters(call, repeat: int, warm=_warm_loop, *warm_args) -> tuple[dict, dict]:
    """Best wall time of ``call(address, round)`` on a 1-worker and on a 2-worker LocalCluster,
    the rounds interleaved (1, 2, 1, 2, ...: a busy stretch of the shared machine costs both);
    returns ({workers: best s}, {workers: start-up + warm-up s})."""
    from distributed import Client, LocalCluster

    clusters, startup = {}, {}
    try:
        for w in (1, 2):
            t0 = time.perf_counter()
            clusters[w] = LocalCluster(n_workers=w, threads_per_worker=1, processes=True, host="127.0.0.1",
                                       dashboard_address="127.0.0.1:0", silence_logs=logging.WARNING)
            with Client(clusters[w]) as client:
                client.run(warm, *warm_args)
            startup[w] = time.perf_counter() - t0
        best = {1: float("inf"), 2: float("inf")}
        for i in range(repeat):
            for w in (1, 2):
                t1 = time.perf_counter()
                call(clusters[w].scheduler_address, f"{w}_{i}")
                best[w] = min(best[w], time.perf_counter() - t1)
    finally:
        for c in clusters.values():
            c.close()
    return best, startup


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=100.0, help="s, the sand-bed pass (loop and ROS twin)")
    ap.add_argument("--run-duration", type=float, default=20.0, help="s per study run")
    ap.add_argument("--runs", type=int, default=8, help="study runs = replay-many bags (>= 8)")
    ap.add_argument("--bag-duration", type=float, default=60.0, help="s per replay-many bag")
    ap.add_argument("--repeat", type=int, default=3, help="timed rounds per measurement, interleaved (best printed)")
    ap.add_argument("--no-ros", action="store_true", help="skip the ROS twin")
    args = ap.parse_args()

    print(f"== closed loop, sand-bed pass, {args.duration:g} s, 50-sample blocks (config/demo.yaml)")
    loop = bench_loop(args.duration)
    print(f"loop (in-process):  {loop['wall']:6.2f} s wall  {loop['sim'] / loop['wall']:6.1f}x real time   "
          f"{loop['sim'] / loop['cpu']:6.1f}x real time per core (CPU s)   {loop['estimates']} estimates")
    if not args.no_ros:
        ros = bench_ros(args.duration)
        print(f"ROS twin (rclpy):   {ros['wall']:6.2f} s wall  {ros['sim'] / ros['wall']:6.1f}x real time   "
              f"{ros['sim'] / ros['cpu']:6.1f}x real time per CPU s         {ros['estimates']} estimates")
        print(f"loop / ROS twin:    {ros['wall'] / loop['wall']:.1f}x faster (wall)")
    print(f"goal: loop >= 100x real time per core: {'met' if loop['sim'] / loop['cpu'] >= 100 else 'NOT met'}")

    from roller_twin.batch.replay_many import replay_many
    from roller_twin.batch.study import run_study

    n_seeds = max(1, (args.runs + 1) // 2)
    with tempfile.TemporaryDirectory(prefix="bench_scale_") as tmp:
        tmp = Path(tmp)
        spec = tmp / "study.yaml"
        spec.write_text(f"scenario: dd138_sand_bed\nduration: {args.run_duration}\ngrid:\n"
                        f"  controller.strategy: [fixed, resonance_tracking]\n"
                        f"  simulator.soil.profile.random.seed: {list(range(1, n_seeds + 1))}\n")
        runs = 2 * n_seeds
        print(f"\n== study: {runs} runs x {args.run_duration:g} s (sand bed, 2 strategies x {n_seeds} seeds)")
        def study(address, tag):
            run_study(spec, tmp / f"study{tag}", scheduler=address, show_progress=False)

        times, startup = timed_on_clusters(study, args.repeat)
        for w in (1, 2):
            print(f"{w} worker{'s' if w > 1 else ' '}: {times[w]:6.2f} s  ({runs * args.run_duration / times[w]:6.1f}x "
                  f"real time; cluster start-up + warm-up {startup[w]:.1f} s)")
        s_study = times[1] / times[2]
        print(f"speed-up 2 workers / 1: {s_study:.2f}x ({s_study / 2:.2f} per worker; goal >= 1.7x)")

        # the fleet: the same study with --bag-duration s per run, its bags kept (not timed)
        spec.write_text(spec.read_text().replace(f"duration: {args.run_duration}", f"duration: {args.bag_duration}"))
        run_study(spec, tmp / "fleet", keep_bags=True, workers=2, show_progress=False)
        bags = sorted(str(p) for p in (tmp / "fleet" / "runs").iterdir())
        print(f"\n== replay-many: {len(bags)} bags x {args.bag_duration:g} s (recorded by the same study)")
        def fleet(address, tag):
            replay_many(bags, tmp / f"replay{tag}", scheduler=address, show_progress=False)

        times, startup = timed_on_clusters(fleet, args.repeat, _warm_replay, bags[0])
        for w in (1, 2):
            print(f"{w} worker{'s' if w > 1 else ' '}: {times[w]:6.2f} s  ({len(bags) * args.bag_duration / times[w]:6.1f}x "
                  f"real time; cluster start-up + warm-up {startup[w]:.1f} s)")
        s_replay = times[1] / times[2]
        print(f"speed-up 2 workers / 1: {s_replay:.2f}x ({s_replay / 2:.2f} per worker; goal >= 1.7x)")
        print("(replay runs the compiled part of the analyses on two threads: one worker already uses "
              "part of the second core)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
