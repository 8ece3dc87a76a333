#!/usr/bin/env python3
"""Benchmark: offline replay of a 2 kHz bag, blocks vs one message per sample (issue 6).

Everything is measured in this run, on bags written here (in a temporary directory):

- floor:     rosbags alone reading and deserializing every message of the bag
               (rosbags.rosbag2.Reader + Typestore.deserialize_cdr), the baseline;
- read:      roller_twin's streaming reader + vectorised decode (+ merging), no estimator;
- estimator: SoilStiffnessEstimator.process on the already decoded blocks (in memory);
- replay:    the whole `roller-twin replay IN -o OUT --csv FILE` path (read, decode, estimate,
               write the output bag and CSV).

Printed: seconds, real-time factor (bag seconds / wall seconds) and the ratio to the floor.
Goals: replay >= 500x real time with blocks, >= 100x with one message per sample.
``--memory`` also runs the replay of a 1x and a 4x longer bag in child processes and prints
their peak RSS (flat memory: the two agree).

    python bench/bench_replay.py [--seconds 120] [--memory]
"""
from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from roller_twin.bag.convert import encode_vibration  # noqa: E402
from roller_twin.bag.reader import BagReader  # noqa: E402
from roller_twin.bag.replay import replay, vibration_blocks  # noqa: E402
from roller_twin.bag.typestore import VIBRATION, typestore  # noqa: E402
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
    ap.add_argument("--memory", action="store_true", help="also measure peak RSS of 1x and 4x bags")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        print(f"bag: {args.seconds:g} s of 2 kHz RollerVibration (30 Hz steady contact), "
              f"one estimate per excitation cycle")
        rows = []
        for label, spm in (("blocks of 200 samples", 200), ("one message per sample", 1)):
            bag = tmp / f"bag_{spm}"
            t = time.perf_counter()
            make_bag(bag, args.seconds, spm)
            size = sum(f.stat().st_size for f in bag.iterdir()) / 1e6
            t_make = time.perf_counter() - t
            t_floor = floor(bag)
            t_read, blocks = read_only(bag)
            t_est = estimator_only(blocks)
            t_replay = full_replay(bag, tmp / f"out_{spm}")
            rows.append((label, size, t_make, t_floor, t_read, t_est, t_replay, len(blocks)))
        print(f"{'':24s} {'MB':>6s} {'floor':>16s} {'read+decode':>22s} {'estimator':>16s} "
              f"{'replay (all)':>26s}")
        for label, size, t_make, t_floor, t_read, t_est, t_replay, nb in rows:
            rt = args.seconds
            print(f"{label:24s} {size:6.1f} {t_floor:6.2f}s {rt / t_floor:7.0f}x  "
                  f"{t_read:6.2f}s {rt / t_read:7.0f}x {t_read / t_floor:5.2f}fl  "
                  f"{t_est:6.2f}s {rt / t_est:6.0f}x  "
                  f"{t_replay:6.2f}s {rt / t_replay:7.0f}x {t_replay / t_floor:6.2f}fl")
        print("columns: seconds, real-time factor; 'fl' = time / floor (rosbags read + deserialize, same run)")
        print("goal: replay >= 500x real time (blocks), >= 100x (one message per sample)")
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
