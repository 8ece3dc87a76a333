"""Benchmark of the soil stiffness estimator on a heterogeneous 100 m pass.

The project's simulator (3DOF, loss of contact) drives a DD138 over a lognormal random field of
ks (mean 50 MN/m, CoV 30 %, Gaussian kernel, correlation length 5 m: smooth at the scale of
the drum contact width; the rough exponential kernel varies ~4 % within one cycle) with a
stiff lens (x1.6 over 30-36 m) and a
soft spot (x0.6 over 62-70 m); the accelerometers (project SensorModel) add 2 % noise of the drum
acceleration RMS, a 0.5 m/s^2 offset and a bias drift. For every valid estimate the error is
taken against the mean true ks over the analysed samples. Methods compared:

- ``regression``  : the published ks (Fc loop regression over the contact part);
- ``harmonic``    : harmonic method with soil-mass and frame corrections (ks_harmonic);
- ``A&K 1-mass``  : the baseline, Anderegg & Kaufmann's one-mass formula
                    ks = Omega^2 (md + m0e0 cos(phi) / A) from the published phase_lag and
                    drum_amplitude (what a roller computes without the corrections);
- ``model fit``   : the 3DOF inverse fit (method 3) on every N-th interval (``--model-fit-every``),
                    and the regression redone with the soil mass it identifies (loss of contact).
One pass has the true ms = 0.1 md against the estimator's 0.2 md prior, to show the prior's
bias and its removal by the identified ms. Lundberg pass: ks truth is the simulator's secant
W/z0, the estimator's ks a tangent (dynamic) stiffness; its e_modulus is checked against E(x),
its ks_secant against the soil law's P / z at the interval's deepest true soil deflection
(local E).

Speed: per-estimate analysis time of the estimator against a baseline measured in the same run
(the A&K formula computed from an FFT of the same cycle), the real-time ratio, and the streaming
cost per sample with one-sample messages. Times are CPU times of this process
(time.process_time: the machine is shared; the estimator is single-threaded), and their split
between the compiled interval fit (roller_twin.estimation.interval_fit), the rest of the
interval analysis and the streaming front end. The first estimator of a process loads the
compiled kernels (numba cache, ~0.4 s; a compile of ~30 s after a step module changed); it
happens at construction, outside the timings.
Run:  python bench/bench_estimator.py [--quick]
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from roller_twin.estimation.estimator import EstimatorConfig, SoilStiffnessEstimator  # noqa: E402
from roller_twin.estimation.harmonic import anderegg_kaufmann  # noqa: E402
from roller_twin.model.machine import DD138  # noqa: E402
from roller_twin.model.profile import PatchProfile, RandomFieldProfile  # noqa: E402
from roller_twin.model.sensors import measure_like_a_roller  # noqa: E402
from roller_twin.model.simulator import RollerSimulator  # noqa: E402
from roller_twin.model.soil import SoilParams  # noqa: E402
from roller_twin.streams import VibrationBlock  # noqa: E402

FS = 2000.0


def heterogeneous_profile(length: float):
    field = RandomFieldProfile(50e6, 210e3, cov=0.3, correlation_length=5.0, kernel="gaussian", seed=4,
                               length=length + 1.0, damping_exponent=0.5)
    return PatchProfile(field, [30.0, 62.0], [36.0, 70.0], [1.6, 0.6], mode="scale", edge=0.5)


def simulate_pass(soil, f, m0e0, length, speed, seed=0):
    """Whole pass; returns (measured VibrationBlock, true ks per sample)."""
    prof = heterogeneous_profile(length)
    sim = RollerSimulator(DD138, soil, frequency=f, eccentric_moment=m0e0, travel_speed=speed,
                          profile=prof, sample_rate=FS)
    vib, truth = sim.advance(int(round(length / speed * FS)))
    measure_like_a_roller(vib, seed=seed)
    return vib, truth


def blocks_of(vib: VibrationBlock, size: int):
    for a in range(0, len(vib), size):
        b = min(a + size, len(vib))
        yield VibrationBlock(stamp_ns=vib.stamp_ns + round(a * 1e9 / FS), first_index=a,
                             sample_rate=FS, eccentric_moment=vib.eccentric_moment,
                             drum_acceleration=vib.drum_acceleration[a:b],
                             frame_acceleration=vib.frame_acceleration[a:b],
                             eccentric_angle=vib.eccentric_angle[a:b],
                             excitation_frequency=vib.excitation_frequency[a:b])


def interval_mean(values, r):
    csum = np.concatenate([[0.0], np.cumsum(values)])
    a, n = r.first_sample_index, r.sample_count
    return (csum[a + n] - csum[a]) / n


def true_secant(soil, e_true, truth, r):
    """The simulated soil law's secant P / z (N/m) at the interval's deepest true soil deflection
    in contact (TwinTruth soil displacement, positive up), with the local modulus there."""
    a, n = r.first_sample_index, r.sample_count
    d = np.where(truth.in_contact[a:a + n], -truth.soil_displacement[a:a + n], -np.inf)
    k = int(np.argmax(d))
    local = dataclasses.replace(soil, E=float(e_true[a + k]))
    return float(local.force(d[k:k + 1], DD138)[0] / d[k])


def errors(res, truth_ks):
    """Per method: relative errors of the valid estimates vs mean true ks over each interval."""
    out = {"regression": [], "harmonic": [], "A&K 1-mass": []}
    for r in res:
        if not r.valid:
            continue
        true = interval_mean(truth_ks, r)
        out["regression"].append(r.ks / true - 1)
        out["harmonic"].append(r.ks_harmonic / true - 1)
        k_ak, _ = anderegg_kaufmann(2 * math.pi * r.frequency, DD138.drum_mass,
                                    r.eccentric_moment, r.drum_amplitude, r.phase_lag)
        out["A&K 1-mass"].append(k_ak / true - 1)
    return {k: np.array(v) for k, v in out.items()}


def row(name, method, e, n_valid, n_all):
    e = e[np.isfinite(e)]
    if e.size == 0:
        return f"| {name} | {method} | 0 / {n_all} | - | - | - | - |"
    return (f"| {name} | {method} | {n_valid} / {n_all} | {100 * np.mean(np.abs(e)):.2f} | "
            f"{100 * np.max(np.abs(e)):.1f} | {100 * np.mean(e):+.2f} | "
            f"{100 * np.mean(np.abs(e) < 0.05):.0f} % |")


def baseline_per_cycle(vib: VibrationBlock, n_cycles: int) -> float:
    """Time of the minimal A&K computation per cycle (FFT of the cycle, phase, formula)."""
    n = int(round(FS / float(vib.excitation_frequency[0])))
    t0 = time.process_time()
    for k in range(n_cycles):
        seg = vib.drum_acceleration[k * n:(k + 1) * n]
        spec = np.fft.rfft(seg - seg.mean())
        ang = np.fft.rfft(np.sin(vib.eccentric_angle[k * n:(k + 1) * n]))
        a1 = abs(spec[1]) * 2 / n / (2 * math.pi * vib.excitation_frequency[0]) ** 2
        phi = float(np.angle(ang[1]) - np.angle(-spec[1]))
        anderegg_kaufmann(2 * math.pi * 30.0, DD138.drum_mass, vib.eccentric_moment, a1, phi)
    return (time.process_time() - t0) / n_cycles


def cost_split(vib: VibrationBlock) -> tuple[float, float, float, float, int]:
    """CPU time per estimate (s) of the compiled interval fit (interval_fit.fit_interval:
    harmonic fit, drum motion, contact force), of the other compiled steps the analysis calls
    (window summary, loop regression, modulus branch fit), of the rest of the interval
    analysis in Python (the methods' wrappers, ICMVs, publish rule, typed results), and of the
    streaming front end (buffering, segmentation, pooling, records), on the same pass in
    1000-sample blocks. Each step is timed at its Python call (numba dispatch included; timer
    calls, ~1 us each, too)."""
    import roller_twin.estimation.estimator as est_mod
    import roller_twin.estimation.interval as interval_mod
    import roller_twin.estimation.regression as regression_mod
    acc = {"kernel": 0.0, "steps": 0.0, "analysis": 0.0}
    patched = [(interval_mod, "fit_interval", "kernel"), (est_mod, "analyse_interval", "analysis"),
               (interval_mod, "summarise_window", "steps"),
               (regression_mod, "loop_regression", "steps"), (interval_mod, "branch_modulus", "steps")]
    originals = [getattr(mod, name) for mod, name, _ in patched]

    def timed(fn, key):
        def f(*a, **k):
            t = time.process_time()
            r = fn(*a, **k)
            acc[key] += time.process_time() - t
            return r
        return f

    for (mod, name, key), fn in zip(patched, originals):
        setattr(mod, name, timed(fn, key))
    try:
        est = SoilStiffnessEstimator()
        t0 = time.process_time()
        n = 0
        for b in blocks_of(vib, 1000):
            n += len(est.process(b))
        total = time.process_time() - t0
    finally:
        for (mod, name, _), fn in zip(patched, originals):
            setattr(mod, name, fn)
    n = max(n, 1)
    k, c = acc["kernel"] / n, acc["steps"] / n
    return k, c, acc["analysis"] / n - k - c, (total - acc["analysis"]) / n, n


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--length", type=float, default=100.0, help="pass length, m")
    ap.add_argument("--speed", type=float, default=1.2, help="travel speed, m/s")
    ap.add_argument("--quick", action="store_true", help="20 m instead of 100 m")
    ap.add_argument("--model-fit-every", type=int, default=100,
                    help="also run the 3DOF model fit on every N-th interval (0: skip)")
    args = ap.parse_args(argv)
    length = 20.0 if args.quick else args.length

    cases = [
        ("linear, 30 Hz, m0e0 0.98 (contact)", SoilParams(ks=50e6, cs=210e3), 30.0, 0.98),
        ("linear, 30 Hz, m0e0 2.32 (loss of contact)", SoilParams(ks=50e6, cs=210e3), 30.0, 2.32),
        ("linear, 25 Hz, m0e0 2.32", SoilParams(ks=50e6, cs=210e3), 25.0, 2.32),
        ("linear, true ms 0.1 md (prior 0.2), 35 Hz, 2.32", SoilParams(ks=50e6, cs=210e3,
                                                                     ms_ratio=0.1), 35.0, 2.32),
        ("Lundberg E~100 MPa, 30 Hz, 0.98 (truth = secant)",
         SoilParams(ks=50e6, cs=210e3, law="lundberg", E=100e6), 30.0, 0.98),
    ]
    print(f"# Soil stiffness estimator, heterogeneous {length:g} m pass at {args.speed:g} m/s "
          f"(DD138, 2 % noise, 0.5 m/s^2 offset, drift)\n")
    print("| pass | method | valid / estimates | MAPE % | worst % | bias % | within 5 % |")
    print("|---|---|---|---|---|---|---|")
    timing = None
    model_cost: list[float] = []
    for name, soil, f, m0e0 in cases:
        vib, truth = simulate_pass(soil, f, m0e0, length, args.speed)
        est = SoilStiffnessEstimator()
        t0 = time.process_time()
        res = []
        for b in blocks_of(vib, 1000):
            res += est.process(b)
        res += est.flush()
        elapsed = time.process_time() - t0
        errs = errors(res, truth.ks)
        n_valid = sum(r.valid for r in res)
        loss = np.mean([r.contact_loss_fraction for r in res if r.valid])
        label = f"{name} (mean loss {loss:.2f})"
        for method, e in errs.items():
            print(row(label, method, e, n_valid, len(res)))
        if soil.law == "lundberg":
            # Evib-like modulus vs the local modulus E * ks(x) / ks_ref of the profile
            e_true = soil.E * heterogeneous_profile(length).ks(truth.travel_distance) / soil.ks
            e = np.array([r.e_modulus / interval_mean(e_true, r) - 1 for r in res if r.valid])
            print(row(label, "e_modulus vs local E", e, n_valid, len(res)))
            e = np.array([r.ks_secant / true_secant(soil, e_true, truth, r) - 1
                          for r in res if r.valid])
            print(row(label, "ks_secant vs true P/z at the lowest point", e, n_valid, len(res)))
        if args.model_fit_every:
            est_m = SoilStiffnessEstimator(EstimatorConfig.from_params(
                {"model_fit.every": args.model_fit_every}))
            t1 = time.process_time()
            res_m = []
            for b in blocks_of(vib, 1000):
                res_m += est_m.process(b)
            t_fit = time.process_time() - t1 - elapsed
            fitted = [r for r in res_m if r.valid and np.isfinite(r.ks_model_fit)]
            e = np.array([r.ks_model_fit / interval_mean(truth.ks, r) - 1 for r in fitted])
            print(row(label, f"model fit (every {args.model_fit_every}th)", e, len(fitted),
                      len(fitted)))
            ident = [r for r in res_m if r.valid and r.soil_mass_identified]
            e = np.array([r.ks / interval_mean(truth.ks, r) - 1 for r in ident])
            if ident:
                ms = np.array([r.soil_mass for r in ident]) / DD138.drum_mass
                print(row(label + f", ms/md identified {ms.min():.2f}..{ms.max():.2f} (true "
                          f"{soil.ms_ratio:g})", "regression with identified ms", e,
                          len(ident), len(res_m)))
            model_cost.append(t_fit / max(len(fitted), 1))
        if timing is None:
            timing = (vib, elapsed, len(res))

    vib, elapsed, n_est = timing
    per_est = elapsed / n_est
    base = baseline_per_cycle(vib, min(n_est, 2000))
    cycle = 1.0 / float(vib.excitation_frequency[0])
    # streaming with one-sample messages over 5 s
    n1 = int(5 * FS)
    sub = VibrationBlock(stamp_ns=vib.stamp_ns, first_index=0, sample_rate=FS,
                         eccentric_moment=vib.eccentric_moment,
                         drum_acceleration=vib.drum_acceleration[:n1],
                         frame_acceleration=vib.frame_acceleration[:n1],
                         eccentric_angle=vib.eccentric_angle[:n1],
                         excitation_frequency=vib.excitation_frequency[:n1])
    est = SoilStiffnessEstimator()
    t0 = time.process_time()
    for b in blocks_of(sub, 1):
        est.process(b)
    per_sample = (time.process_time() - t0) / n1
    print("\n| speed | value | ratio |")
    print("|---|---|---|")
    print(f"| estimator per estimate (1000-sample blocks) | {1e3 * per_est:.3f} ms | "
          f"{per_est / base:.1f} x the A&K FFT baseline ({1e3 * base:.3f} ms) |")
    print(f"| real-time margin at 30 Hz | cycle {1e3 * cycle:.1f} ms | "
          f"{cycle / per_est:.0f} x faster than real time |")
    print(f"| streaming, one-sample messages | {1e6 * per_sample:.1f} us/sample | "
          f"{per_sample * FS * 100:.1f} % of one core at {FS:g} Hz |")
    k, c, a, f, _ = cost_split(vib)
    print(f"| where the time goes, per estimate | kernel {1e6 * k:.0f} us, other compiled steps "
          f"{1e6 * c:.0f} us, analysis (Python) {1e6 * a:.0f} us, streaming front end "
          f"{1e6 * f:.0f} us | {(k + c) / (k + c + a + f):.0%} in compiled code |")
    if model_cost:
        c = float(np.mean(model_cost))
        print(f"| 3DOF model fit (method 3, optional) | {1e3 * c:.0f} ms per fit | "
              f"{c / per_est:.0f} x one regression estimate |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
