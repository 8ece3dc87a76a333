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

Then, with the defaults: passes at 1 m/s over +-50 % steps of ks (every 1 m), in contact
(m0e0 0.98 kg*m) and with loss of contact (2.32 kg*m): the cycles after each step until the
estimates stay within 5 % of the new ks (goal <= 4), and the calibration of ks_uncertainty
(goal: 90-98 % of the estimates within 2 sigma of the truth, median sigma 0.7-1.5x the RMS
error) per regime - contact (one cycle per estimate), pooled (pooled_cycles > 1, in contact),
loss of contact - on the map cells and the step passes (truth: the mean true ks over each
interval; on the step passes without the estimates that straddle a step or start within the 4
settling cycles after it). The uncertainty parameters (``uncertainty.*``) were calibrated on
seeds 0-5; ``--first-seed 6`` checks them on held-out noise.

    python bench/bench_accuracy_map.py [--seeds 3] [--first-seed 0] [--cycles 40]
                                       [--png out/accuracy_map.png]
                                       [--set pooling.target_uncertainty=0.005 ...]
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
from roller_twin.model.profile import StepProfile  # noqa: E402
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
# step passes: (ks before, ks after, m0e0 kg*m, frequency Hz); steps every 1 m at 1 m/s
STEPS = ((40e6, 60e6, 0.98, 25.0), (40e6, 20e6, 0.98, 25.0), (40e6, 20e6, 0.98, 40.0),
         (60e6, 30e6, 2.32, 30.0), (60e6, 90e6, 2.32, 30.0), (40e6, 60e6, 2.32, 27.0),
         (80e6, 40e6, 2.32, 33.0), (50e6, 75e6, 2.32, 25.0))
STEP_AT = (1.0, 2.0, 3.0)   # s


def step_run(ks0: float, ks1: float, m0e0: float, f: float, seed: int):
    """(measured block, true ks per sample) of a 4 s pass over ks0, ks1, ks0, ks1."""
    prof = StepProfile(list(STEP_AT), [ks0, ks1, ks0, ks1], [CS] * 4)
    sim = RollerSimulator(DD138, SoilParams(ks=ks0, cs=CS), frequency=f, eccentric_moment=m0e0,
                          sample_rate=FS, travel_speed=1.0, profile=prof)
    vib, truth = sim.advance(int(4.0 * FS))
    measure_like_a_roller(vib, seed=seed)
    return vib, truth.ks


def interval_truth(truth_ks: np.ndarray, r) -> float:
    a, n = r.first_sample_index, r.sample_count
    return float(np.mean(truth_ks[a:a + n]))


def settling_cycles(res, truth_ks: np.ndarray) -> list[int]:
    """Per step: estimates after it (entirely on the new soil) until all later ones before the
    next step are valid and within 5 % of the new ks."""
    out = []
    for k, t in enumerate(STEP_AT):
        i0, i1 = int(t * FS), int(STEP_AT[k + 1] * FS) if k + 1 < len(STEP_AT) else 8000
        after = [r for r in res if r.first_sample_index >= i0
                 and r.first_sample_index + r.sample_count <= i1]
        new = truth_ks[i0]
        ok = [r.valid and abs(r.ks / new - 1) < 0.05 for r in after]
        n = len(ok)
        while n > 0 and ok[n - 1]:
            n -= 1
        out.append(n)
    return out


def settling(r, f: float) -> bool:
    """Whether an estimate straddles a step or starts within the 4 settling cycles after it
    (their truth is the soil they average or lag behind: the settling metric covers them)."""
    a, b = r.first_sample_index, r.first_sample_index + r.sample_count
    return any(a < t * FS + 4 * FS / f and b > t * FS for t in STEP_AT)


def calibration(samples: list) -> dict:
    """Per regime: (estimates, fraction within 2 sigma, median sigma / rms error, rms error
    %, median sigma %) of (ks, truth, sigma, loss fraction, pooled cycles) tuples."""
    if not samples:
        return {}
    a = np.array(samples, dtype=float)
    ks, truth, sigma, loss, pooled = a.T
    regimes = {"contact": (loss == 0) & (pooled == 1), "pooled": (loss == 0) & (pooled > 1),
               "loss of contact": loss > 0, "all (mixed)": np.ones(len(a), dtype=bool)}
    out = {}
    for name, m in regimes.items():
        if m.sum() == 0:
            continue
        rel = (ks[m] - truth[m]) / truth[m]
        rms = float(np.sqrt(np.mean(rel**2)))
        med = float(np.median(sigma[m] / truth[m]))
        out[name] = (int(m.sum()), float(np.mean(np.abs(ks[m] - truth[m]) <= 2 * sigma[m])),
                     med / rms, 100 * rms, 100 * med)
    return out


def print_calibration(title: str, cal: dict) -> None:
    print(f"\n# ks_uncertainty calibration: {title}\n")
    print("| regime | estimates | within 2 sigma (goal 90-98 %) | median sigma / rms error "
          "(goal 0.7-1.5) | rms error % | median sigma % |")
    print("|---|---|---|---|---|---|")
    for name, (n, inside, ratio, rms, med) in cal.items():
        print(f"| {name} | {n} | {100 * inside:.1f} % | {ratio:.2f} | {rms:.2f} | {med:.2f} |")


def measured_run(ks: float, f: float, cycles: int, seed: int):
    sim = RollerSimulator(DD138, SoilParams(ks=ks, cs=CS), frequency=f, eccentric_moment=0.98,
                          sample_rate=FS)
    vib, _ = sim.advance(int(round(cycles / f * FS)))
    measure_like_a_roller(vib, seed=seed)
    return vib


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=3, help="noise seeds per cell")
    ap.add_argument("--first-seed", type=int, default=0,
                    help="first noise seed (the calibration in estimation.uncertainty used seeds "
                         "0-5; e.g. 6 for a held-out check)")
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
    cal_map: list = []
    cells = len(KS) * len(FREQ)
    for i, ks in enumerate(KS):
        for j, f in enumerate(FREQ):
            errs = {n: [] for n in SETTINGS}
            cerr = {n: [] for n in SETTINGS}
            npool = {n: [] for n in SETTINGS}
            for seed in range(args.first_seed, args.first_seed + args.seeds):
                vib = measured_run(ks, f, args.cycles, 1000 + seed)
                for name, cfg in configs.items():
                    res = [r for r in SoilStiffnessEstimator(cfg).process(vib)
                           if r.sample_count > 0][SETTLE:]
                    bad = [r.reason for r in res if not r.valid]
                    if bad:
                        print(f"  {name} ks {ks / 1e6:.0f} f {f:.0f}: {len(bad)} invalid: {bad[0]}")
                    errs[name] += [r.ks / ks - 1 for r in res if r.valid]
                    if name == "fused + pooling":
                        cal_map += [(r.ks, ks, r.ks_uncertainty, r.contact_loss_fraction,
                                     r.pooled_cycles) for r in res if r.valid]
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

    print_calibration(f"accuracy map cells (fused + pooling, {len(cal_map)} estimates)",
                      calibration(cal_map))
    cal_steps: list = []
    print("\n# +-50 % steps at 1 m/s (every 1 m), defaults: cycles to settle within 5 %\n")
    print("| ks MN/m | m0e0 kg*m | f Hz | cycles after each step (per seed) | contact-loss |")
    print("|---|---|---|---|---|")
    worst_settle = 0
    for ks0, ks1, m0e0, f in STEPS:
        per_seed, losses = [], []
        for seed in range(args.first_seed, args.first_seed + args.seeds):
            vib, truth_ks = step_run(ks0, ks1, m0e0, f, 2000 + seed)
            res = [r for r in SoilStiffnessEstimator(configs["fused + pooling"]).process(vib)
                   if r.sample_count > 0]
            per_seed.append(settling_cycles(res, truth_ks))
            valid = [r for r in res[SETTLE:] if r.valid and not settling(r, f)]
            losses += [r.contact_loss_fraction for r in valid]
            cal_steps += [(r.ks, interval_truth(truth_ks, r), r.ks_uncertainty,
                           r.contact_loss_fraction, r.pooled_cycles) for r in valid]
        worst_settle = max(worst_settle, max(max(c) for c in per_seed))
        print(f"| {ks0 / 1e6:.0f} -> {ks1 / 1e6:.0f} | {m0e0:.2f} | {f:.0f} | "
              + " ; ".join(",".join(str(c) for c in cs) for cs in per_seed)
              + f" | {np.mean(losses):.2f} |")
    print(f"step settling: worst {worst_settle} cycles (goal <= 4) -> "
          + ("met" if worst_settle <= 4 else "NOT met"))
    print_calibration(f"step passes ({len(cal_steps)} estimates, settling cycles excluded)",
                      calibration(cal_steps))
    print_calibration("map cells and step passes together", calibration(cal_map + cal_steps))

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
