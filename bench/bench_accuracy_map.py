#!/usr/bin/env python3
"""Accuracy map of the published ks over the steady-contact range of issue 4 (table + PNG).

ks 20-100 MN/m x excitation 20-40 Hz, DD138, m0e0 0.98 kg*m (permanent contact), the project's
simulator through its accelerometer model (2 % noise of the drum acceleration RMS on both
channels, 0.5 m/s^2 offset, bias drift), ``--seeds`` noise seeds x ``--cycles`` cycles per cell.
Per cell: worst and RMS relative error of ks from the 10th estimate of a run on (the start of a
run settles like a step), worst cs error, mean cycles pooled. Three estimator settings on the
same data, the first design being the baseline:

- ``measured, per cycle``: frame term of Fc from the measured frame, one cycle per estimate;
- ``fused, per cycle``: frame term from the calibrated mount model (``frame.use: fused``);
- ``fused + pooling``: the defaults (``pooling.*`` on).

    python bench/bench_accuracy_map.py [--seeds 3] [--cycles 40] [--png out/accuracy_map.png]
                                       [--set pooling.target_uncertainty=0.006 ...]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from roller_twin.estimation.estimator import EstimatorConfig, SoilStiffnessEstimator  # noqa: E402
from roller_twin.model.machine import DD138  # noqa: E402
from roller_twin.model.sensors import measure_like_a_roller  # noqa: E402
from roller_twin.model.simulator import RollerSimulator  # noqa: E402
from roller_twin.model.soil import SoilParams  # noqa: E402

FS = 2000.0
CS = 210e3
KS = (20e6, 35e6, 50e6, 75e6, 100e6)
FREQ = (20.0, 25.0, 30.0, 35.0, 40.0)
SETTINGS = {
    "measured, per cycle": {"frame.use": "measured", "pooling.max_cycles": 1},
    "fused, per cycle": {"pooling.max_cycles": 1},
    "fused + pooling": {},
}
SETTLE = 9   # estimates skipped at the start of a run


def measured_run(ks: float, f: float, cycles: int, seed: int):
    sim = RollerSimulator(DD138, SoilParams(ks=ks, cs=CS), frequency=f, eccentric_moment=0.98,
                          sample_rate=FS)
    vib, _ = sim.advance(int(round(cycles / f * FS)))
    measure_like_a_roller(vib, seed=seed)
    return vib


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=3, help="noise seeds per cell")
    ap.add_argument("--cycles", type=int, default=40, help="excitation cycles per run")
    ap.add_argument("--png", type=Path, default=Path("out/accuracy_map.png"), help="plot file")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="estimator parameter for all three settings (e.g. pooling.max_cycles=16)")
    args = ap.parse_args(argv)
    from roller_twin.params import yaml_load
    extra = {}
    for item in args.set:
        name, sep, value = item.partition("=")
        if not sep:
            ap.error(f"--set {item!r}: expected NAME=VALUE")
        extra[name.strip()] = yaml_load(value)
    for p in SETTINGS.values():
        for k, v in extra.items():
            p.setdefault(k, v)
    if args.cycles <= SETTLE + 5:
        ap.error(f"--cycles must be > {SETTLE + 5}")
    configs = {name: EstimatorConfig.from_params(p) for name, p in SETTINGS.items()}
    shape = (len(KS), len(FREQ))
    worst = {n: np.zeros(shape) for n in SETTINGS}
    rms = {n: np.zeros(shape) for n in SETTINGS}
    cs_worst = {n: np.zeros(shape) for n in SETTINGS}
    pooled = {n: np.zeros(shape) for n in SETTINGS}
    t0 = time.perf_counter()
    cells = len(KS) * len(FREQ)
    for i, ks in enumerate(KS):
        for j, f in enumerate(FREQ):
            errs = {n: [] for n in SETTINGS}
            cerr = {n: [] for n in SETTINGS}
            npool = {n: [] for n in SETTINGS}
            for seed in range(args.seeds):
                vib = measured_run(ks, f, args.cycles, 1000 + seed)
                for name, cfg in configs.items():
                    res = [r for r in SoilStiffnessEstimator(cfg).process(vib)
                           if r.sample_count > 0][SETTLE:]
                    bad = [r.reason for r in res if not r.valid]
                    if bad:
                        print(f"  {name} ks {ks / 1e6:.0f} f {f:.0f}: {len(bad)} invalid: {bad[0]}")
                    errs[name] += [r.ks / ks - 1 for r in res if r.valid]
                    cerr[name] += [r.cs / CS - 1 for r in res if r.valid]
                    npool[name] += [r.pooled_cycles for r in res if r.valid]
            for name in SETTINGS:
                e = np.abs(errs[name])
                worst[name][i, j] = e.max()
                rms[name][i, j] = np.sqrt(np.mean(e**2))
                cs_worst[name][i, j] = np.abs(cerr[name]).max()
                pooled[name][i, j] = np.mean(npool[name])
            k = i * len(FREQ) + j + 1
            print(f"[{k:2d}/{cells}] ks {ks / 1e6:5.0f} MN/m, {f:4.0f} Hz: worst "
                  + ", ".join(f"{100 * worst[n][i, j]:.2f} %" for n in SETTINGS)
                  + f"  ({time.perf_counter() - t0:.0f} s)", flush=True)

    print(f"\n# Steady contact accuracy, {args.seeds} seeds x {args.cycles} cycles per cell, "
          f"estimates from the {SETTLE + 1}th on (2 % noise, offset, drift)\n")
    print("| ks MN/m | f Hz | " + " | ".join(f"{n}: worst / rms % (cs worst %)" for n in SETTINGS)
          + " | cycles pooled |")
    print("|---|---|" + "---|" * len(SETTINGS) + "---|")
    for i, ks in enumerate(KS):
        for j, f in enumerate(FREQ):
            cols = [f"{100 * worst[n][i, j]:.2f} / {100 * rms[n][i, j]:.2f} "
                    f"({100 * cs_worst[n][i, j]:.1f})" for n in SETTINGS]
            print(f"| {ks / 1e6:.0f} | {f:.0f} | " + " | ".join(cols)
                  + f" | {pooled['fused + pooling'][i, j]:.1f} |")
    for name in SETTINGS:
        print(f"{name}: cells within +-3 %: {int(np.sum(worst[name] < 0.03))} / {cells}, "
              f"worst {100 * worst[name].max():.2f} %, cs worst {100 * cs_worst[name].max():.1f} %")
    print(f"goal (issue 4): ks within +-3 %, cs within +-10 % in every cell -> "
          + ("met" if worst["fused + pooling"].max() < 0.03
             and cs_worst["fused + pooling"].max() < 0.10 else "NOT met")
          + " with the defaults")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, len(SETTINGS), figsize=(4.2 * len(SETTINGS), 3.8),
                             constrained_layout=True)
    vmax = max(6.0, 100 * max(w.max() for w in worst.values()))
    for ax, name in zip(axes, SETTINGS):
        im = ax.imshow(100 * worst[name], origin="lower", cmap="RdYlGn_r", vmin=0, vmax=vmax,
                       aspect="auto")
        for i in range(len(KS)):
            for j in range(len(FREQ)):
                ax.text(j, i, f"{100 * worst[name][i, j]:.1f}", ha="center", va="center",
                        fontsize=8, color="k")
        ax.set_xticks(range(len(FREQ)), [f"{f:.0f}" for f in FREQ])
        ax.set_yticks(range(len(KS)), [f"{k / 1e6:.0f}" for k in KS])
        ax.set_xlabel("excitation frequency (Hz)")
        ax.set_ylabel("ks (MN/m)")
        ax.set_title(f"{name}\nworst |ks error| % (goal < 3)", fontsize=10)
    fig.colorbar(im, ax=axes, shrink=0.8, label="worst |error| %")
    args.png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.png, dpi=120)
    print(f"plot: {args.png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
