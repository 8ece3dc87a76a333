"""Benchmark: steady-state frequency sweeps (paper Fig. 5) and how cost grows.

1. Fig. 5 sweep, 36 frequencies (10–45 Hz) × 2 eccentric moments, verified steady states by
   shooting: wall time on 1 process and on 2 processes (the 2-core target is < 5 s).
2. Baseline measured in the same run: the same steady state by a documented long run from
   static equilibrium (until successive cycles agree to 1e-6 of the static deflection).
3. Cost against the number of frequencies, and of simulate() against simulated time.
Usage: python bench/bench_sweep.py [--quick]
"""
from __future__ import annotations

import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from roller_twin.model.integrate import ModelSetup, run_segments, simulate  # noqa: E402
from roller_twin.model.soil import SoilParams  # noqa: E402
from roller_twin.model.steady_state import steady_response  # noqa: E402
from roller_twin.model.sweep import frequency_sweep  # noqa: E402

SOIL = SoilParams(ks=58e6, cs=210e3)
FREQS = np.arange(10.0, 45.5, 1.0)


def _sweep(me, freqs=FREQS):
    return frequency_sweep(soil=SOIL, frequencies=freqs, eccentric_moment=me)


def fig5_serial():
    return [_sweep(0.98), _sweep(2.32)]


def fig5_two_processes(pool):
    return list(pool.map(_sweep, (0.98, 2.32)))


def long_run_steady(f, me, agree=1e-6, t_max=300.0):
    """Baseline: integrate from static equilibrium until successive cycles agree."""
    setup = ModelSetup(soil=SOIL)
    om = 2 * math.pi * f
    T = 1 / f
    y = setup.static_state()
    mode = 1
    gap = np.zeros(1)
    sc = np.array([setup.z0, setup.z0 * om, setup.z0, setup.z0 * om])
    t = 0.0
    prev = None
    while t < t_max:
        r = run_segments(setup, y, mode, np.array([0.0, T]), om, (om * t) % (2 * math.pi), me,
                         SOIL.ks, SOIL.cs, np.zeros(0), gap_state=gap)
        y, mode = r.y_end, r.mode_end
        t += T
        if prev is not None and np.max(np.abs(y[:4] - prev) / sc) < agree:
            return t
        prev = y[:4].copy()
    return math.nan


def main(quick=False):
    frequency_sweep(soil=SOIL, frequencies=[20.0], eccentric_moment=0.98)  # warm the cache
    t0 = time.perf_counter()
    serial = fig5_serial()
    t_serial = time.perf_counter() - t0
    with ProcessPoolExecutor(2) as pool:
        pool.submit(_sweep, 0.98, [20.0]).result()   # start workers (numba cache load)
        pool.submit(_sweep, 0.98, [20.0]).result()
        t0 = time.perf_counter()
        par = fig5_two_processes(pool)
        t_par = time.perf_counter() - t0
    assert all(r.steady for rs in serial + par for r in rs)
    n_loss = sum(r.separated_fraction > 0 for r in serial[1])
    print(f"Fig. 5 sweep, 36 frequencies x 2 m0e0 (shooting, verified steady; {n_loss} high-m0e0 "
          f"points with loss of contact):")
    print(f"  1 process : {t_serial:.3f} s   ({t_serial / 72 * 1e3:.2f} ms per point)")
    print(f"  2 processes: {t_par:.3f} s   (target < 5 s on 2 cores)")

    # baseline in the same run: long run to steady state for a few points
    pts = [(24.0, 0.98), (24.0, 2.32), (40.0, 2.32)]
    t0 = time.perf_counter()
    sims = [long_run_steady(f, me) for f, me in pts]
    t_long = time.perf_counter() - t0
    t0 = time.perf_counter()
    shots = [steady_response(soil=SOIL, frequency=f, eccentric_moment=me) for f, me in pts]
    t_shoot = time.perf_counter() - t0
    print(f"steady state for {len(pts)} points: long run from rest {t_long:.3f} s (needs "
          f"{', '.join(f'{s:.0f}' for s in sims)} s simulated) vs shooting {t_shoot:.4f} s: "
          f"shooting {t_long / t_shoot:.0f}x faster")
    assert all(r.steady for r in shots)

    print("cost vs number of frequencies (m0e0 2.32, 10-45 Hz, 1 process):")
    base = None
    for n in (9, 18, 36, 72, 144) if not quick else (9, 36):
        fr = np.linspace(10, 45, n)
        t0 = time.perf_counter()
        _sweep(2.32, fr)
        dt = time.perf_counter() - t0
        base = base or dt / n
        print(f"  {n:4d} frequencies: {dt:.3f} s  ({dt / n * 1e3:.2f} ms/point, x{dt / n / base:.2f} per point vs 9)")
    print("cost vs simulated time (simulate(), 27 Hz, m0e0 2.32, loss of contact, outputs at 2 kHz):")
    base = None
    simulate(soil=SOIL, t_end=0.1, frequency=27.0, eccentric_moment=2.32)  # warm-up
    for T in (1.0, 2.0, 4.0, 8.0, 16.0) if not quick else (1.0, 4.0):
        t0 = time.perf_counter()
        tr = simulate(soil=SOIL, t_end=T, frequency=27.0, eccentric_moment=2.32)
        dt = time.perf_counter() - t0
        base = base or dt / T
        print(f"  {T:5.1f} s simulated: {dt:.3f} s wall ({T / dt:.0f}x real time, "
              f"x{dt / T / base:.2f} per simulated s vs 1 s; {len(tr.events_t)} switches)")


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)
