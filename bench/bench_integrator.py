"""Benchmark: one 3DOF trajectory with loss of contact, event-located, against solve_ivp.

Case: paper Fig. 4 loss-of-contact run (27 Hz, m0e0 2.32 kg·m, ks 72 MN/m, cs 230 kN·s/m),
started on its periodic orbit so every cycle is the steady state. Accuracy = largest relative
error of the steady-state peaks (max downward / upward drum acceleration, max Fc) on the last
cycle, against a tight solution (this kernel at rtol 1e-13, checked against solve_ivp at 1e-12).
Baseline measured in the same run: scipy solve_ivp (DOP853 with terminal events, rtol 1e-10).
Prints ratios, then the time per step split into stepping, event location and 2 kHz dense
output (the real-time factor the stepping alone allows is the limit of the method at that
tolerance); single core. Usage: python bench/bench_integrator.py [--quick]
"""
from __future__ import annotations

import math
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from roller_twin.model.integrate import simulate  # noqa: E402
from roller_twin.model.machine import DD138  # noqa: E402
from roller_twin.model.reference import reference_trajectory  # noqa: E402
from roller_twin.model.soil import SoilParams  # noqa: E402
from roller_twin.model.steady_state import periodic_orbit  # noqa: E402

F, ME = 27.0, 2.32
SOIL = SoilParams(ks=72e6, cs=230e3)
MD, MF, G = DD138.drum_mass, DD138.frame_mass, DD138.gravity


def peaks_from_states(t, y, contact):
    """Peaks of the last cycle computed from states with the equations of motion."""
    om = 2 * math.pi * F
    ms = 0.2 * MD
    kdf, cdf = DD138.mount_stiffness, DD138.mount_stiffness * DD138.mount_loss_factor / om
    zd, vd, zf, vf, zs, vs = y.T
    fe = ME * om * om * np.sin(THETA0 + om * t)
    fm = kdf * (zd - zf) + cdf * (vd - vf)
    ad_c = (fe + (MD + ms) * G - SOIL.ks * zd - SOIL.cs * vd - fm) / (MD + ms)
    ad_s = (fe - fm) / MD + G
    ad = np.where(contact, ad_c, ad_s)
    fc = np.where(contact, ms * ad_c - ms * G + SOIL.ks * zd + SOIL.cs * vd, 0.0)
    return np.array([ad.max(), -ad.min(), fc.max()])


def rel_err(p, ref):
    return float(np.max(np.abs(p / ref - 1)))


def best_time(fn, repeat):
    best = math.inf
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def first_call_latency():
    code = ("import time; t0=time.perf_counter();"
            "from roller_twin.model.simulator import RollerSimulator;"
            "s=RollerSimulator(); s.advance(100); print(time.perf_counter()-t0)")
    env = dict(os.environ, PYTHONPATH=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    warm = float(subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                                text=True, check=True).stdout.split()[-1])
    with tempfile.TemporaryDirectory() as d:
        env_cold = dict(env, NUMBA_CACHE_DIR=d)
        cold = float(subprocess.run([sys.executable, "-c", code], env=env_cold, capture_output=True,
                                    text=True, check=True).stdout.split()[-1])
    return warm, cold


def time_split(repeat):
    """Where a step's time goes: DOP853 stepping alone (2DOF: no events), + event location
    (3DOF with loss of contact), + dense output at 2 kHz; and the real-time factor the stepping
    alone would allow (the limit of this method at that tolerance)."""
    print("time per step (10 s simulated, 27 Hz, m0e0 2.32):")
    for rtol in (1e-10, 1e-11):
        cells = {}
        for model, outputs in (("2dof", None), ("3dof", None), ("3dof", 2000.0)):
            t_eval = np.array([9.99]) if outputs is None else None
            run = lambda: simulate(soil=SOIL, model=model, frequency=F, eccentric_moment=ME,
                                   t_end=10.0, t_eval=t_eval, rtol=rtol)
            t, tr = best_time(run, repeat)
            cells[model, outputs] = (t / tr.n_steps, tr.n_steps / 10.0, t / 10.0)
        step, _, _ = cells["2dof", None]
        ev, steps3, per_s3 = cells["3dof", None]
        out, _, per_s_out = cells["3dof", 2000.0]
        print(f"  rtol {rtol:.0e}: stepping {step * 1e9:.0f} ns/step; with events {ev * 1e9:.0f} "
              f"ns/step ({steps3:.0f} steps/s, {1 / per_s3:.0f}x real time); with 2 kHz output "
              f"{out * 1e9:.0f} ns/step ({1 / per_s_out:.0f}x); stepping alone at "
              f"{steps3:.0f} steps/s would allow {1 / (step * steps3):.0f}x")


def main(quick: bool = False):
    global THETA0
    orbit = periodic_orbit(soil=SOIL, frequency=F, eccentric_moment=ME)
    THETA0 = orbit.theta_start
    n_cyc = 27
    t_end = n_cyc / F                      # 1 s simulated
    grid = (n_cyc - 1) / F + np.arange(4096) / (4096 * F)

    def mine(rtol, t_eval=grid, t=t_end):
        return simulate(soil=SOIL, frequency=F, eccentric_moment=ME, initial=orbit.y_start,
                        theta0=THETA0, t_end=t, t_eval=t_eval, rtol=rtol)

    truth_tr = mine(1e-13)
    truth = peaks_from_states(truth_tr.t, np.column_stack([truth_tr.zd, truth_tr.vd, truth_tr.zf,
                                                           truth_tr.vf, truth_tr.zs, truth_tr.vs]),
                              truth_tr.contact)
    _, yr, cr, _, _ = reference_trajectory(soil=SOIL, frequency=F, eccentric_moment=ME,
                                           y0=orbit.y_start, theta0=THETA0, t_end=t_end,
                                           t_eval=grid, rtol=1e-12)
    print(f"case: {F:g} Hz, m0e0 {ME:g} kg*m, ks {SOIL.ks:.3g} N/m, 1 s simulated ({n_cyc} cycles), "
          f"{len(truth_tr.events_t)} contact switches")
    print(f"tight solution (rtol 1e-13) vs solve_ivp rtol 1e-12: peak difference "
          f"{rel_err(peaks_from_states(grid, yr, cr), truth):.1e}")

    t_ivp, ref = best_time(lambda: reference_trajectory(
        soil=SOIL, frequency=F, eccentric_moment=ME, y0=orbit.y_start, theta0=THETA0,
        t_end=t_end, t_eval=grid, rtol=1e-10), 1 if quick else 3)
    err_ivp = rel_err(peaks_from_states(grid, ref[1], ref[2]), truth)
    print(f"baseline solve_ivp DOP853+events rtol 1e-10: {t_ivp * 1e3:8.1f} ms per simulated s, "
          f"peak error {err_ivp:.1e}, {ref[4]} RHS evaluations")
    print(f"{'rtol':>8} {'steps':>6} {'ms/sim-s':>9} {'x real time':>12} {'x solve_ivp':>12} {'peak err':>9}")
    rows = []
    for rtol in (1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12):
        # timing over 10 s simulated (outputs only on a final-cycle grid)
        long_grid = (10 * n_cyc - 1) / F + np.arange(64) / (64 * F)
        t_run, _ = best_time(lambda: mine(rtol, long_grid, 10 * t_end), 2 if quick else 5)
        per_s = t_run / (10 * t_end)
        tr = mine(rtol)
        err = rel_err(peaks_from_states(tr.t, np.column_stack([tr.zd, tr.vd, tr.zf, tr.vf, tr.zs,
                                                                 tr.vs]), tr.contact), truth)
        rows.append((rtol, per_s, err))
        print(f"{rtol:8.0e} {tr.n_steps:6d} {per_s * 1e3:9.3f} {1 / per_s:12.0f} {t_ivp / per_s:12.1f} {err:9.1e}")
    print()
    for target, label in ((1e-6, "1e-6"), (err_ivp, f"solve_ivp's {err_ivp:.1e}")):
        ok = [r for r in rows if r[2] <= target]
        if not ok:
            print(f"peak error <= {label}: not reached")
            continue
        rtol, per_s, err = ok[0]
        print(f"peak error <= {label}: rtol {rtol:.0e} (error {err:.1e}): {1 / per_s:.0f}x faster than "
              f"real time, {t_ivp / per_s:.0f}x faster than solve_ivp at rtol 1e-10")
    time_split(2 if quick else 5)
    warm, cold = first_call_latency()
    print(f"first-call latency (import + RollerSimulator(settle=True) + advance(100)): "
          f"{warm:.2f} s with the numba cache, {cold:.1f} s cold (compiling)")


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)
