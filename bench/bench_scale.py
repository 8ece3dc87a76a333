#!/usr/bin/env python3
"""Benchmark: the batch layer on Dask (issue 16), everything measured in this run.

1. The closed loop, sand-bed pass (config/demo.yaml: dd138_sand_bed, 50-sample blocks,
   resonance tracking): the ROS ``twin`` (three nodes on one rclpy executor, simulated time)
   against the in-process loop (roller_twin.loop) on the same scenario and duration; printed:
   real-time factor (simulated s / wall s) and, for the loop, per CPU second of this process
   (= per core: the loop is single-threaded). Goal: loop >= 100x real time per core.
2. ``roller-twin study`` of ``--runs`` runs (>= 8: the sand bed at 4 soil seeds x 2 strategies)
   on a LocalCluster of 1 and of 2 worker processes; then ``roller-twin replay-many`` of the
   bags of the same study run for ``--bag-duration`` s (one per run) on 1 and 2 workers. The
   whole command is timed (spec checks, tasks, tables, summary, output directory: what a user
   waits for), on the commands' own embedded cluster, started and warmed up before (every
   worker ran the code once, then one untimed call per cluster: the times are those of a
   running cluster; start-up printed apart). Goal: speed-up >= 1.7x (0.85 per worker) on this
   2-core machine.

    python bench/bench_scale.py [--duration 100] [--run-duration 20] [--bag-duration 60] [--runs 8]
                                [--repeat 5] [--no-ros]

The machine is shared: a busy neighbour lowers the speed-ups (a 2-worker round needs both
cores). The 1- and 2-worker rounds are interleaved in alternating order (both clusters stay
up meanwhile); every round is printed with its CPU share (the workers' CPU seconds over
wall x workers: the host's other load shows there, this VM sees no steal time), then the best
(the least disturbed round: the verdict) and the median, and for the best round the mean task
time and the time outside the tasks (client, scheduler, imbalance).
"""
from __future__ import annotations

import argparse
import logging
import math
import os
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("DASK_LOGGING__DISTRIBUTED", "warning")   # no INFO lines of the clusters (dask config)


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


def _workers_cpu_s(cluster) -> float:
    """CPU seconds the cluster's worker processes have used so far (queried outside the timing)."""
    from distributed import Client
    with Client(cluster) as client:
        return sum(client.run(time.process_time).values())


def timed_on_clusters(call, repeat: int, warm=_warm_loop, *warm_args) -> tuple[dict, dict]:
    """Wall times of ``call(cluster, tag) -> rows`` on a 1-worker and on a 2-worker LocalCluster
    (the commands' own embedded cluster, :func:`roller_twin.batch.cluster.local_cluster`).

    Both clusters are started and warmed up first (every worker ran ``warm``, then one untimed
    ``call`` on each: client and workers have imported and run everything once), then
    ``repeat`` rounds, interleaved and in alternating order (1 2, 2 1, 1 2, ...: a busy
    stretch of the shared machine, or a systematic order effect, costs both). Returns
    ({workers: [(wall s, rows, CPU share, client CPU s), ...]}, {workers: start-up s}), CPU
    share = the workers' CPU s over the round / (wall s x workers): 1 when every worker had a
    core to itself all the time; lower when the shared host (or the client) took it; client
    CPU s: this process's (the command's own work, and the embedded schedulers)."""
    from distributed import Client

    from roller_twin.batch.cluster import local_cluster

    clusters, startup = {}, {}
    try:
        for w in (1, 2):
            t0 = time.perf_counter()
            clusters[w] = local_cluster(w, silence_logs=logging.WARNING)
            with Client(clusters[w]) as client:
                client.run(warm, *warm_args)
            call(clusters[w], f"{w}_warm")
            startup[w] = time.perf_counter() - t0
        rounds: dict[int, list] = {1: [], 2: []}
        for i in range(repeat):
            for w in ((1, 2) if i % 2 == 0 else (2, 1)):
                c0 = _workers_cpu_s(clusters[w])
                t1, p1 = time.perf_counter(), time.process_time()
                rows = call(clusters[w], f"{w}_{i}")
                wall, own = time.perf_counter() - t1, time.process_time() - p1
                rounds[w].append((wall, rows, (_workers_cpu_s(clusters[w]) - c0) / (wall * w), own))
    finally:
        for c in clusters.values():
            c.close()
    return rounds, startup


def _task_mean(rows) -> float:
    """Mean wall time of the tasks of one call (from the rows' wall_s)."""
    import statistics
    return statistics.mean([r["wall_s"] for r in rows if r.get("wall_s") == r.get("wall_s")] or [math.nan])


def report(rounds: dict, startup: dict, work_s: float, unit: str) -> float:
    """Print every round, the best and the median, where the time went; returns the speed-up
    of the best rounds (the least disturbed by other users of the machine)."""
    import statistics

    best = {w: min(r[0] for r in rounds[w]) for w in (1, 2)}
    median = {w: statistics.median(r[0] for r in rounds[w]) for w in (1, 2)}
    for w in (1, 2):
        wall, rows, share, own = min(rounds[w], key=lambda r: r[0])
        print(f"{w} worker{'s' if w > 1 else ' '}: best {best[w]:6.2f} s ({work_s / best[w]:6.1f}x real time), "
              f"median {median[w]:6.2f} s; rounds: " + "  ".join(f"{r[0]:.2f} ({r[2]:.2f})" for r in rounds[w]))
        print(f"           best round: {len(rows)} {unit} of {_task_mean(rows):.3f} s each (mean task wall), "
              f"{wall - len(rows) * _task_mean(rows) / w:+.2f} s outside the tasks (client, scheduler, imbalance), "
              f"client process {own:.2f} CPU s; "
              f"cluster start-up + warm-up {startup[w]:.1f} s")
    print("           (in parentheses: the round's CPU share, workers' CPU s / (wall s x workers): < 1 where "
          "the shared host, or the client's own work, kept a worker from its core)")
    s_best, s_med = best[1] / best[2], median[1] / median[2]
    print(f"speed-up 2 workers / 1: {s_best:.2f}x best ({s_best / 2:.2f} per worker; goal >= 1.7x: "
          f"{'met' if s_best >= 1.7 else 'NOT met'}), {s_med:.2f}x median")
    return s_best


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=100.0, help="s, the sand-bed pass (loop and ROS twin)")
    ap.add_argument("--run-duration", type=float, default=20.0, help="s per study run")
    ap.add_argument("--runs", type=int, default=8, help="study runs = replay-many bags (>= 8)")
    ap.add_argument("--bag-duration", type=float, default=60.0, help="s per replay-many bag")
    ap.add_argument("--repeat", type=int, default=5,
                    help="timed rounds per measurement, interleaved (every round printed, the best and the median)")
    ap.add_argument("--no-ros", action="store_true", help="skip the ROS twin")
    args = ap.parse_args()
    logging.getLogger("distributed").setLevel(logging.WARNING)   # no INFO lines of the clusters' closing
    print(f"load average at the start (1, 5, 15 min): {', '.join(f'{x:.2f}' for x in os.getloadavg())} "
          f"on {os.cpu_count()} cores")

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
        def study(cluster, tag):   # the embedded cluster's TLS credentials: cluster.security
            return run_study(spec, tmp / f"study{tag}", scheduler=cluster.scheduler_address, security=cluster.security,
                             show_progress=False).rows

        rounds, startup = timed_on_clusters(study, args.repeat)
        report(rounds, startup, runs * args.run_duration, "runs")

        # the fleet: the same study with --bag-duration s per run, its bags kept (not timed)
        spec.write_text(spec.read_text().replace(f"duration: {args.run_duration}", f"duration: {args.bag_duration}"))
        run_study(spec, tmp / "fleet", keep_bags=True, workers=2, show_progress=False)
        bags = sorted(str(p) for p in (tmp / "fleet" / "runs").iterdir())
        print(f"\n== replay-many: {len(bags)} bags x {args.bag_duration:g} s (recorded by the same study)")

        def fleet(cluster, tag):
            return replay_many(bags, tmp / f"replay{tag}", scheduler=cluster.scheduler_address,
                               security=cluster.security, show_progress=False).rows

        rounds, startup = timed_on_clusters(fleet, args.repeat, _warm_replay, bags[0])
        report(rounds, startup, len(bags) * args.bag_duration, "bags")
        print(f"\nload average at the end (1, 5, 15 min): {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
