#!/usr/bin/env python3
"""Benchmark: offline replay of a 2 kHz bag, blocks vs one message per sample (issue 6).

Everything is measured in this run, on bags written here (in a temporary directory):

- floor:     rosbags alone reading and deserializing every message of the bag
               (rosbags.rosbag2.Reader + Typestore.deserialize_cdr), the baseline;
- read:      roller_twin's streaming reader + vectorised decode (+ merging), no estimator;
- estimator: SoilStiffnessEstimator.process on the already decoded blocks (in memory);
- no output: replay() without outputs (read, decode, estimate);
- replay -o: the issue's command, `roller-twin replay IN -o OUT` (read, decode, estimate, write
               the output bag);
- replay -o --csv: the same plus the CSV of the estimates.

Printed: seconds, real-time factor (bag seconds / wall seconds) and the ratio to the floor;
each time is the best of ``--repeat`` rounds, a round running every measurement once (the
machine is shared and its speed varies over seconds: interleaved, a slow stretch costs each
measurement one round). Wall time, single-threaded: the estimator
runs no threads (throughput for many bags comes from running bags in parallel).
Goals (for `replay IN -o OUT`): >= 500x real time with blocks, >= 100x with one message per
sample; the --csv numbers are printed next to them.

Output side, on the estimates of the blocks bag (same run): the reference path (rosbags'
serialize_cdr of to_message, BagWriter.write per message, csv.writer of estimate_row) against
replay's (encode_stiffness, BagWriter.write_many, EstimateCsv); both files
are compared byte for byte.

``--memory`` also runs the replay of a 1x and a 4x longer bag in child processes and prints
their peak RSS (flat memory: the two agree).

    python bench/bench_replay.py [--seconds 120] [--repeat 5] [--memory]
"""
from __future__ import annotations

import argparse
import csv
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from roller_twin.bag.convert import encode_vibration, serialize, to_message  # noqa: E402
from roller_twin.bag.reader import BagReader  # noqa: E402
from roller_twin.bag.replay import (CSV_COLUMNS, EstimateCsv, estimate_bag, estimate_row,  # noqa: E402
                                    replay, vibration_blocks)
from roller_twin.bag.typestore import STIFFNESS, VIBRATION, typestore  # noqa: E402
from roller_twin.bag.writer import BagWriter  # noqa: E402
from roller_twin.estimation.estimator import SoilStiffnessEstimator  # noqa: E402
from roller_twin.model.simulator import RollerSimulator  # noqa: E402
from roller_twin.model.soil import SoilParams  # noqa: E402

FS = 2000.0
T0 = 1_767_225_600 * 10**9


def make_bag(path: Path, seconds: float, spm: int) -> None:
    """A steady 30 Hz run (10 s simulated, 300 whole cycles, tiled seamlessly) in messages of spm."""
    sim = RollerSimulator(soil=SoilParams(ks=58e6, cs=210e3), frequency=30.0, eccentric_moment=0.98)
    base, _ = sim.advance(int(10 * FS))
    n_total = int(seconds * FS)
    reps = int(np.ceil(n_total / len(base)))
    cols = {name: np.tile(getattr(base, name), reps)[:n_total] for name in
            ("drum_acceleration", "frame_acceleration", "eccentric_angle", "excitation_frequency")}
    from roller_twin.streams import VibrationBlock
    with BagWriter(path) as w:
        w.add_topic("/roller/vibration", VIBRATION)
        for a in range(0, n_total, spm):
            b = min(a + spm, n_total)
            stamp = T0 + round(a * 1e9 / FS)
            block = VibrationBlock(stamp_ns=stamp, first_index=a, sample_rate=FS, eccentric_moment=0.98,
                                   **{k: v[a:b] for k, v in cols.items()})
            w.write("/roller/vibration", stamp, encode_vibration(block))


def floor(path: Path) -> float:
    from rosbags.rosbag2 import Reader
    ts = typestore()
    t = time.perf_counter()
    with Reader(path) as reader:
        for conn, _, raw in reader.messages():
            ts.deserialize_cdr(raw, conn.msgtype)
    return time.perf_counter() - t


def read_only(path: Path):
    t = time.perf_counter()
    blocks = []
    with BagReader(path) as reader:
        for _, bl in vibration_blocks(reader):
            blocks.extend(bl)
    return time.perf_counter() - t, blocks


def estimator_only(blocks) -> float:
    est = SoilStiffnessEstimator()
    t = time.perf_counter()
    for b in blocks:
        est.process(b)
    est.flush()
    return time.perf_counter() - t


def full_replay(path: Path, out: Path) -> float:
    t = time.perf_counter()
    replay(path, out / "bag", csv_path=out / "est.csv", overwrite=True)
    return time.perf_counter() - t


def replay_bag_only(path: Path, out: Path) -> float:
    t = time.perf_counter()
    replay(path, out / "bag_only", overwrite=True)
    return time.perf_counter() - t


def replay_no_output(path: Path) -> float:
    t = time.perf_counter()
    replay(path)
    return time.perf_counter() - t


def best(fn, repeat: int):
    """Best time of ``repeat`` calls of fn() -> time (or (time, value): value of the last call)."""
    times, value = [], None
    for _ in range(repeat):
        r = fn()
        if isinstance(r, tuple):
            r, value = r
        times.append(r)
    return (min(times), value) if value is not None else min(times)


def output_reference(estimates, out: Path) -> float:
    """Bag + CSV the straightforward way: rosbags serializer, one write per message, csv.writer."""
    ts = typestore()
    t = time.perf_counter()
    (out / "ref").mkdir(exist_ok=True)
    with BagWriter(out / "ref" / "bag", overwrite=True, flush_period=1e9) as w, \
            open(out / "ref" / "est.csv", "w", newline="") as f:
        w.add_topic("/roller/soil_stiffness", STIFFNESS)
        cw = csv.writer(f)
        cw.writerow(CSV_COLUMNS)
        for e in estimates:
            w.write("/roller/soil_stiffness", e.stamp_ns, bytes(ts.serialize_cdr(to_message(e), STIFFNESS)))
            cw.writerow(estimate_row(e))
    return time.perf_counter() - t


def output_fast(estimates, out: Path, batch: int = 30) -> float:
    """The same files the way replay() writes them (batches of ~1 s of estimates)."""
    t = time.perf_counter()
    (out / "fast").mkdir(exist_ok=True)
    with BagWriter(out / "fast" / "bag", overwrite=True, flush_period=1e9) as w, \
            open(out / "fast" / "est.csv", "w", newline="") as f:
        w.add_topic("/roller/soil_stiffness", STIFFNESS)
        cw = EstimateCsv(f)
        for a in range(0, len(estimates), batch):
            part = estimates[a:a + batch]
            w.write_many("/roller/soil_stiffness", [e.stamp_ns for e in part], [serialize(e)[1] for e in part])
            cw.write(part)
    return time.perf_counter() - t


def same_files(out: Path) -> bool:
    return all((out / "ref" / name).read_bytes() == (out / "fast" / name).read_bytes()
               for name in ("bag/bag_0.mcap", "bag/metadata.yaml", "est.csv"))


def child_rss(path: Path, out: Path) -> float:
    code = ("import sys, resource; sys.path.insert(0, %r)\n"
            "from roller_twin.bag.replay import replay\n"
            "replay(%r, %r, csv_path=%r, overwrite=True)\n"
            "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)") % (
        str(REPO), str(path), str(out / "mem_bag"), str(out / "mem.csv"))
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return int(res.stdout.strip().splitlines()[-1]) / 1024.0  # MiB (Linux: KiB)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=120.0, help="bag length (s of 2 kHz data)")
    ap.add_argument("--repeat", type=int, default=5, help="rounds of all measurements, best kept (default 5)")
    ap.add_argument("--memory", action="store_true", help="also measure peak RSS of 1x and 4x bags")
    args = ap.parse_args()
    rep = max(1, args.repeat)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        print(f"bag: {args.seconds:g} s of 2 kHz RollerVibration (30 Hz steady contact), "
              f"one estimate per excitation cycle; best of {rep}")
        rows = []
        estimates = None
        for label, spm in (("blocks of 200 samples", 200), ("one message per sample", 1)):
            bag = tmp / f"bag_{spm}"
            make_bag(bag, args.seconds, spm)
            size = sum(f.stat().st_size for f in bag.iterdir()) / 1e6
            if estimates is None:  # kernels loaded before anything is timed
                estimates = estimate_bag(bag)
            out_dir = tmp / f"out_{spm}"
            out_dir.mkdir(exist_ok=True)
            _, blocks = read_only(bag)
            # rounds of every measurement once (interleaved), best of the rounds each: a slow
            # stretch of the shared machine then costs each column one round, not all of them
            runs = (lambda: floor(bag), lambda: read_only(bag)[0],
                    lambda: estimator_only(blocks), lambda: replay_no_output(bag),
                    lambda: replay_bag_only(bag, out_dir), lambda: full_replay(bag, out_dir))
            times = [min(ts) for ts in zip(*[[fn() for fn in runs] for _ in range(rep)])]
            rows.append((label, size, *times))
        rt = args.seconds
        print(f"{'':24s} {'MB':>5s} {'floor':>14s} {'read+decode':>20s} {'estimator':>14s} "
              f"{'no output':>14s} {'replay -o':>22s} {'replay -o --csv':>22s}")
        for label, size, t_floor, t_read, t_est, t_none, t_bag, t_replay in rows:
            print(f"{label:24s} {size:5.1f} {t_floor:5.2f}s {rt / t_floor:6.0f}x  "
                  f"{t_read:5.2f}s {rt / t_read:6.0f}x {t_read / t_floor:5.2f}fl  "
                  f"{t_est:5.2f}s {rt / t_est:6.0f}x  {t_none:5.2f}s {rt / t_none:6.0f}x  "
                  f"{t_bag:5.2f}s {rt / t_bag:6.0f}x {t_bag / t_floor:5.2f}fl  "
                  f"{t_replay:5.2f}s {rt / t_replay:6.0f}x {t_replay / t_floor:5.2f}fl")
        print("columns: seconds, real-time factor; 'fl' = time / floor (rosbags read + deserialize, same run)")
        out = tmp / "output"
        out.mkdir()
        t_ref = best(lambda: output_reference(estimates, out), rep)
        t_fast = best(lambda: output_fast(estimates, out), rep)
        n = len(estimates)
        print(f"output of {n} estimates (bag + CSV): reference path {t_ref:.3f} s ({1e6 * t_ref / n:.0f} us each), "
              f"replay's {t_fast:.3f} s ({1e6 * t_fast / n:.0f} us each): {t_ref / t_fast:.1f}x faster, "
              f"files {'identical' if same_files(out) else 'DIFFERENT'}")
        # the goals are for the command, `roller-twin replay IN -o OUT`; the optional
        # --csv adds the float-to-text of ~25 numbers per estimate (reported alongside)
        goals = ((rows[0], 500.0), (rows[1], 100.0))
        for row, goal in goals:
            factor, with_csv = rt / row[6], rt / row[7]
            print(f"goal {row[0]}: replay -o >= {goal:.0f}x real time: {factor:.0f}x -> "
                  f"{'met' if factor >= goal else 'NOT met'} (with --csv {with_csv:.0f}x, "
                  f"estimator alone {rt / row[4]:.0f}x)")
        if args.memory:
            bag1, bag4 = tmp / "mem1", tmp / "mem4"
            make_bag(bag1, args.seconds, 1)
            make_bag(bag4, 4 * args.seconds, 1)
            r1, r4 = child_rss(bag1, tmp), child_rss(bag4, tmp)
            print(f"peak RSS of a replay (one message per sample): {args.seconds:g} s bag {r1:.0f} MiB, "
                  f"{4 * args.seconds:g} s bag {r4:.0f} MiB (ratio {r4 / r1:.2f})")
    _ = resource
    return 0


if __name__ == "__main__":
    sys.exit(main())
