#!/usr/bin/env python3
"""Accuracy of ks through a DAQ's sensor chain, undeclared and declared (issue 23, part 1).

The twin's own physics (RollerSimulator, DD138, ks 58 MN/m, cs 210 kN*s/m) through a sensor
chain (``sensor_chain.*``: an analog Butterworth / Bessel low-pass on both accelerometers and
a delay after it, the angle channel on time), then the project's accelerometer model (2 % noise
of the drum acceleration RMS, 0.5 m/s^2 offset, bias drift), in two cases of issue 23:

- contact: 26 Hz, 0.98 kg*m (the drum never leaves the soil);
- loss of contact: 25 Hz, 2.32 kg*m (about 30 % of each cycle in flight);

and, beyond them, a stiff soil with half of each cycle in flight (100 MN/m, 30 Hz, 2.32 kg*m;
the issue's DAQs and the 4th-order filters at 250 Hz only).

Each DAQ's data go through the estimator twice: with the defaults (the chain undeclared: what
the project did before) and with the chain declared in the estimator's ``sensor_chain.*``.
Printed per case and DAQ: MAPE (%) and bias (%) of the published ks against the truth over the
valid estimates, and valid / all estimates, mean over ``--seeds`` noise seeds of
``--duration`` s each. ``--quick``: the issue's three DAQs only (no grid of filters).

    python bench/bench_sensor_chain.py [--seeds 2] [--duration 2.0] [--quick]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from roller_twin.estimation.estimator import EstimatorConfig, SoilStiffnessEstimator  # noqa: E402
from roller_twin.model.sensor_chain import SensorChain  # noqa: E402
from roller_twin.model.sensors import measure_like_a_roller  # noqa: E402
from roller_twin.model.simulator import RollerSimulator  # noqa: E402
from roller_twin.model.soil import SoilParams  # noqa: E402

FS = 2000.0
KS, CS = 58e6, 210e3
CASES = {"contact (26 Hz, 0.98 kg*m)": (26.0, 0.98, KS),
         "loss of contact (25 Hz, 2.32 kg*m)": (25.0, 2.32, KS),
         "stiff, half of each cycle in flight (100 MN/m, 30 Hz, 2.32 kg*m)": (30.0, 2.32, 100e6)}
NAMES = {"butterworth": "Butterworth", "bessel": "Bessel"}
FIRST = tuple(CASES)[:2]   # issue 23's two cases: the whole grid of filters


def chain(kind="none", order=2, cutoff=250.0, delay=0.0) -> SensorChain:
    return SensorChain(drum_filter=kind, drum_order=order, drum_cutoff=cutoff, drum_delay=delay,
                       frame_filter=kind, frame_order=order, frame_cutoff=cutoff, frame_delay=delay)


def daqs(quick: bool) -> dict[str, SensorChain]:
    out = {"ideal sensors": chain(),
           "Butterworth 2 @ 250 Hz": chain("butterworth", 2, 250.0),
           "accelerations 0.5 ms late": chain(delay=5e-4),
           "Butterworth 2 @ 250 Hz, 0.5 ms late": chain("butterworth", 2, 250.0, 5e-4)}
    if not quick:
        for kind in ("butterworth", "bessel"):
            for order in (2, 4):
                for cutoff in (150.0, 250.0, 400.0):
                    for delay in (0.0, 2e-3):
                        name = f"{NAMES[kind]} {order} @ {cutoff:g} Hz, {1e3 * delay:g} ms late"
                        out[name] = chain(kind, order, cutoff, delay)
    return out


def record(case: str, daq: SensorChain, duration: float, seed: int):
    f, me, ks = CASES[case]
    sim = RollerSimulator(soil=SoilParams(ks=ks, cs=CS), frequency=f, eccentric_moment=me, chain=daq)
    vib, _ = sim.advance(int(round(duration * FS)))
    return measure_like_a_roller(vib, seed=seed)


def score(vib, declared: SensorChain, ks: float) -> tuple[float, float, int, int]:
    """(MAPE %, bias %, valid, all) of the published ks against the true ``ks``."""
    est = SoilStiffnessEstimator(EstimatorConfig.from_params(declared.to_params()))
    res = [r for r in est.process(vib) + est.flush() if r.sample_count > 0]
    err = np.array([r.ks / ks - 1.0 for r in res if r.valid])
    if not err.size:
        return float("nan"), float("nan"), 0, len(res)
    return 100 * float(np.abs(err).mean()), 100 * float(err.mean()), int(err.size), len(res)


def cell(scores) -> str:
    s = np.array(scores, float)
    valid, n = int(s[:, 2].sum()), int(s[:, 3].sum())
    if not valid:
        return f"- | - | 0/{n}"
    ok = s[:, 2] > 0
    return f"{s[ok, 0].mean():.2f} | {s[ok, 1].mean():+.2f} | {valid}/{n}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--duration", type=float, default=2.0, help="s of data per seed")
    ap.add_argument("--quick", action="store_true", help="the issue's DAQs only")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    print(f"ks MAPE / bias (%) of the published ks and valid / all estimates, {a.seeds} seeds x "
          f"{a.duration:g} s, DD138, 2 % noise")
    for case in CASES:
        print(f"\n{case}\n\n| DAQ (drum and frame) | undeclared MAPE | bias | valid | declared MAPE | bias | valid |")
        print("|---|---:|---:|---:|---:|---:|---:|")
        ks = CASES[case][2]
        grid = daqs(a.quick or case not in FIRST)
        if case not in FIRST:   # beyond the cases: its DAQs and the 4th orders at 250 Hz
            grid.update({k: v for k, v in daqs(False).items() if k.startswith("Butterworth 4 @ 250")
                         or k.startswith("Bessel 4 @ 250")})
        for name, daq in grid.items():
            vibs = [record(case, daq, a.duration, seed) for seed in range(a.seeds)]
            before = [score(v, SensorChain(), ks) for v in vibs]
            after = [score(v, daq, ks) for v in vibs]
            print(f"| {name} | {cell(before)} | {cell(after)} |", flush=True)
    print(f"\n{time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
