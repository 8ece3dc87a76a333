"""Compiled estimator kernels against independent references (numpy/LAPACK, analytic data)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from roller_twin.estimation import kernels as K
from roller_twin.estimation.analysis import analyse_interval
from roller_twin.estimation.config import EstimatorConfig
from roller_twin.estimation.contact_force import detect_impact
from roller_twin.estimation.modulus import (lundberg_modulus, lundberg_modulus_from_tangent,
                                            lundberg_stiffness, lundberg_tangent_stiffness)
from roller_twin.estimation.preprocess import fit_harmonics
from roller_twin.estimation.regression import loop_regression
from roller_twin.model.machine import DD138


def test_least_squares_matches_lapack_well_conditioned_and_rank_deficient():
    rng = np.random.default_rng(1)
    X = rng.normal(size=(134, 27))
    S = rng.normal(size=(134, 2))
    ref = np.linalg.lstsq(X, S, rcond=None)[0]
    assert np.allclose(K.lstsq(X, S), ref, rtol=0, atol=1e-12 * np.abs(ref).max())
    # a repeated column: not positive definite -> SVD minimum-norm solution, like LAPACK
    Xd = np.ascontiguousarray(np.column_stack([X, X[:, 3]]))
    ref = np.linalg.lstsq(Xd, S, rcond=None)[0]
    assert np.allclose(K.lstsq(Xd, S), ref, rtol=0, atol=1e-10 * np.abs(ref).max())


def test_recurrence_basis_matches_direct_trigonometry_up_to_order_40():
    rng = np.random.default_rng(2)
    th = np.cumsum(rng.uniform(0.05, 0.15, 400))          # ~ 6 turns, uneven steps
    for step in (1.0, 0.5):
        X = K.harmonic_basis(th, 40, step, 3)
        orders = step * np.arange(1, 41)
        assert np.abs(X[:, 3::2] - np.cos(np.outer(th, orders))).max() < 1e-12
        assert np.abs(X[:, 4::2] - np.sin(np.outer(th, orders))).max() < 1e-12
        tau = np.linspace(-1.0, 1.0, th.size)
        assert np.array_equal(X[:, :3], np.vander(tau, 3, increasing=True))


def test_unwrap_is_numpy_unwrap_bit_for_bit():
    rng = np.random.default_rng(3)
    p = np.mod(np.cumsum(rng.uniform(-0.5, 2.0, 1000)), 2 * np.pi)
    p[10] = p[9] + np.pi       # exact half-turn steps (numpy's tie rule)
    p[20] = p[19] - np.pi
    assert np.array_equal(K.unwrap(p), np.unwrap(p))


def test_harmonic_fit_recovers_known_trend_and_harmonics():
    fs, f = 2000.0, 30.0
    n = 134
    th = 2 * np.pi * f * np.arange(n) / fs + 0.01 * np.sin(np.arange(n))   # measured, uneven
    tau = np.linspace(-1, 1, n)
    y = 0.5 - 0.2 * tau + 0.1 * tau**2 + 3.0 * np.cos(th) - 2.0 * np.sin(th) + 0.4 * np.sin(5 * th)
    fit = fit_harmonics(th, y[:, None], 2 * np.pi * f, 12, False, 2)
    want = np.zeros(27)
    want[:3] = 0.5, -0.2, 0.1
    want[3], want[4], want[3 + 2 * 4 + 1] = 3.0, -2.0, 0.4
    assert np.abs(fit.coef[:, 0] - want).max() < 1e-10
    assert fit.complex_amplitude(1.0)[0] == pytest.approx(3.0 + 2.0j, abs=1e-10)
    assert fit.residual_rms[0] < 1e-12


def test_loop_regression_recovers_exact_contact_law():
    rng = np.random.default_rng(4)
    t = np.linspace(0, 1 / 30, 67)
    z = 1e-3 * np.sin(2 * np.pi * 30 * t) + 3e-4 * np.sin(2 * np.pi * 60 * t + 1)  # not harmonic
    v = np.gradient(z, t)
    a = np.gradient(v, t)
    ks, cs, ms, c0 = 60e6, 200e3, 500.0, 7e4
    fc = ms * a + ks * z + cs * v + c0
    mask = rng.uniform(size=t.size) > 0.2
    fit = loop_regression(fc, z, v, a, mask, ms_prior=100.0, identify_ms=True)
    assert fit.ms_identified
    assert (fit.ks, fit.cs, fit.ms) == pytest.approx((ks, cs, ms), rel=1e-8)
    assert fit.r2 == pytest.approx(1.0, abs=1e-12)
    # prior ms: the same as an independent least squares on Fc - ms_prior a
    fit = loop_regression(fc, z, v, a, mask, ms_prior=300.0, identify_ms=False)
    X = np.column_stack([z, v, np.ones_like(z)])[mask]
    ref = np.linalg.lstsq(X, (fc - 300.0 * a)[mask], rcond=None)[0]
    assert (fit.ks, fit.cs) == pytest.approx((ref[0], ref[1]), rel=1e-9)
    assert loop_regression(fc, z, v, a, np.zeros(t.size, bool), 100.0).reason.startswith("only 0")


def test_lundberg_inverse_round_trips_and_bad_input_is_nan():
    F, L, R = 70e3, 2.13, 0.76
    for E in (30e6, 100e6, 400e6):
        ks = lundberg_stiffness(E, F, L, R)
        assert lundberg_modulus(ks, F, L, R) == pytest.approx(E, rel=1e-9)
        kt = lundberg_tangent_stiffness(E, F, L, R)
        assert kt > ks
        assert lundberg_modulus_from_tangent(kt, F, L, R) == pytest.approx(E, rel=1e-7)
    for bad in ((-1.0, F), (0.0, F), (50e6, -5.0), (math.nan, F), (math.inf, F)):
        assert math.isnan(lundberg_modulus_from_tangent(bad[0], bad[1], L, R))


def test_impact_detection_on_a_flight_plateau():
    fc = np.concatenate([np.linspace(60e3, 1e3, 20), np.full(15, -4e3), np.linspace(80e3, 60e3, 30)])
    i, f_off, flight = detect_impact(fc, 100.0, 70e3)
    assert i == 35 and f_off == pytest.approx(-4e3)
    assert flight.nonzero()[0].tolist() == list(range(20, 35))
    assert detect_impact(60e3 + 30e3 * np.sin(np.linspace(0, 6, 65)), 100.0, 70e3) is None


@pytest.mark.parametrize("with_frame,frame_in_fc", [(True, True), (True, False), (False, False)])
def test_compiled_interval_core_equals_its_python_source(with_frame, frame_in_fc):
    """The pure-Python fallback (no numba) computes what the compiled kernel does."""
    fs, f = 2000.0, 30.0
    n = 134
    rng = np.random.default_rng(5)
    th = 2 * np.pi * f * np.arange(n) / fs
    drum = -0.001 * (2 * np.pi * f) ** 2 * np.sin(th - 1.2) + rng.normal(0, 0.5, n)
    frame = 0.1 * drum + rng.normal(0, 0.05, n)
    args = (drum, frame, with_frame, frame_in_fc, np.mod(th, 2 * np.pi), th, np.full(n, f), np.full(n, 0.98),
            n // 2, 2 * np.pi * f, 0.98, 12, True, 2, 0.15, 4, DD138.drum_mass, DD138.frame_mass,
            DD138.static_weight, DD138.mount_stiffness, DD138.mount_damping(2 * np.pi * f), 0.05,
            0.2 * DD138.drum_mass, False, 0.15 * DD138.drum_mass, 2 * DD138.drum_mass, 0.25)
    if not hasattr(K.interval_core, "py_func"):
        pytest.skip("numba not installed: the kernels already run as Python")
    fast, slow = K.interval_core(*args), K.interval_core.py_func(*args)
    for a, b in zip(fast, slow):
        assert np.allclose(a, b, rtol=1e-12, atol=0, equal_nan=True)
    res = analyse_interval(drum, frame if with_frame else None, np.mod(th, 2 * np.pi),
                           np.full(n, f), np.full(n, 0.98), fs, n // 2, EstimatorConfig(), DD138)
    assert res["ks"] > 0 and math.isfinite(res["cmv"])


def _bits(d: dict) -> dict:
    return {k: (repr(v) if isinstance(v, float) else v) for k, v in d.items()}


@pytest.mark.parametrize("threads", [1, 2])
def test_bulk_windows_equal_one_interval_at_a_time(threads):
    """analysis.analyse_windows (kernels.analyse_shared, shared between threads) hands
    analyse_interval the same compiled results as its own call: identical dicts, bit for bit;
    windows without frame samples, with a saturated sample, too short, and the fused kernel
    against its separate parts (window_summary, interval_core, loading_branch_modulus)."""
    from roller_twin.estimation.analysis import _core_params, analyse_windows
    fs, f, cyc = 2000.0, 30.0, 67
    rng = np.random.default_rng(11)
    n = 40 * cyc
    th = 2 * np.pi * f * np.arange(n) / fs
    drum = -0.0015 * (2 * np.pi * f) ** 2 * np.sin(th - 1.2) + rng.normal(0, 0.3, n)
    frame = 0.1 * drum + rng.normal(0, 0.05, n)
    theta, freq, m0e0 = np.mod(th, 2 * np.pi), np.full(n, f), np.full(n, 0.98)
    frame_ok = np.ones(n, dtype=bool)
    frame_ok[5 * cyc + 3] = False               # windows 4 and 5 analysed without the frame
    sat = np.zeros(n, dtype=bool)
    sat[9 * cyc + 10] = True                    # window 8: saturated
    rows = [(k * cyc, (k + 1) * cyc, (k + 2) * cyc) for k in range(30)] + [(0, 10, 12)]
    cfg = EstimatorConfig()
    cores = analyse_windows(drum, frame, frame_ok, theta, freq, m0e0, sat, np.array(rows), fs,
                            cfg, DD138, threads=threads)
    assert cores is not None and len(cores) == len(rows)
    assert cores[-1][0][K.R_CODE] == -1.0       # too short: left to analyse_interval
    for (a, c, b), core in zip(rows, cores):
        kw = dict(saturated=sat[c:b], residual_reference=0.01)
        fr = frame[a:b] if frame_ok[a:b].all() else None
        one = analyse_interval(drum[a:b], fr, theta[a:b], freq[a:b], m0e0[a:b], fs, c - a, cfg,
                               DD138, **kw)
        bulk = analyse_interval(drum[a:b], fr, theta[a:b], freq[a:b], m0e0[a:b], fs, c - a, cfg,
                                DD138, core=core, **kw)
        assert _bits(one) == _bits(bulk)
        # the front end's call with a matching core: no sample arrays, the window length
        bare = analyse_interval(None, None, None, None, None, fs, c - a, cfg, DD138, core=core,
                                window_length=b - a, residual_reference=0.01)
        assert _bits(one) == _bits(bare)
        if b - c >= 3:
            assert core[0][K.R_HAS_FRAME] == (1.0 if fr is not None else 0.0)
    assert sum(1 for (a, c, b) in rows if not frame_ok[a:b].all()) == 2
    # the fused kernel = its parts
    a, c, b = rows[3]
    P = _core_params(cfg, DD138)
    r = K.analyse_core(drum[a:b], frame[a:b], True, theta[a:b], freq[a:b], m0e0[a:b], sat[c:b],
                       c - a, fs, P, 0.2 * DD138.drum_mass, True)[0]
    thu, f_mean, m_mean, f_min, f_max, m_min, m_max = K.window_summary(theta[a:b], freq[a:b],
                                                                       m0e0[a:b], c - a)
    w = 2 * np.pi * f_mean
    parts = K.interval_core(drum[a:b], frame[a:b], True, False, theta[a:b], thu, freq[a:b], m0e0[a:b],
                            c - a, w, m_mean, 12, True, 2, 0.15, 4, DD138.drum_mass,
                            DD138.frame_mass, DD138.static_weight, DD138.mount_stiffness,
                            DD138.mount_damping(w), 0.05, 0.2 * DD138.drum_mass, False,
                            0.15 * DD138.drum_mass, 2 * DD138.drum_mass, 0.25)
    assert r[:K.R_SIZE].tobytes() == parts[0].tobytes()
    e = K.loading_branch_modulus(*parts[2:], 0.2 * DD138.drum_mass, parts[0][K.R_CS],
                                 DD138.gravity, DD138.drum_length, DD138.drum_radius, 0.25, 6)[0]
    assert r[K.R_E_MODULUS] == e and (r[K.R_F_MEAN], r[K.R_M_MAX]) == (f_mean, m_max)


def test_estimator_bulk_path_equals_small_blocks(monkeypatch):
    """A long block (the windows precomputed in bulk over two threads) gives the estimates of
    the same samples in 40-sample blocks (at most one window per block: no bulk call)."""
    import dataclasses

    import roller_twin.estimation.estimator as est_mod
    from roller_twin.estimation.estimator import SoilStiffnessEstimator
    from roller_twin.model.simulator import RollerSimulator
    from roller_twin.model.soil import SoilParams
    from roller_twin.streams import VibrationBlock
    sim = RollerSimulator(soil=SoilParams(ks=90e6, cs=210e3), frequency=29.0, eccentric_moment=2.3)
    vib, _ = sim.advance(6000)      # partial loss of contact
    calls = []
    bulk = est_mod.analyse_windows
    monkeypatch.setattr(est_mod, "analyse_windows", lambda *a, **k: calls.append(1) or bulk(*a, **k))
    big = SoilStiffnessEstimator()
    one = big.process(vib) + big.flush()
    assert calls and len(one) > 80 and sum(e.valid for e in one) > 80
    small = SoilStiffnessEstimator()
    many = []
    names = ("drum_acceleration", "frame_acceleration", "eccentric_angle", "excitation_frequency")
    for a in range(0, len(vib), 40):
        b = min(a + 40, len(vib))
        many += small.process(VibrationBlock(
            stamp_ns=vib.stamp_ns + round(a * 1e9 / vib.sample_rate), first_index=a,
            sample_rate=vib.sample_rate, eccentric_moment=vib.eccentric_moment,
            **{k: getattr(vib, k)[a:b] for k in names}))
    many += small.flush()
    # one bulk call per mount-calibration epoch (frame.use fused: the impedance in force is
    # renewed after 8, 16, 32, ... intervals), none for the small blocks
    starts = [0]
    while starts[-1] < big._analysed:
        starts.append(est_mod._epoch_end(starts[-1], big.config.frame_mount_update_every))
    assert len(calls) == len(starts) - 1 >= 3
    assert [_bits(dataclasses.asdict(e)) for e in one] == [_bits(dataclasses.asdict(e)) for e in many]


@pytest.mark.parametrize("threads", [1, 2])
def test_shared_batch_window_that_raises_is_left_to_analyse_interval(monkeypatch, threads):
    """A window whose compiled computation raises (on either thread) comes back as None (the
    front end then runs analyse_interval's own kernel call there); the others are unharmed
    and the batch still ends (no thread waits for the lost window)."""
    from roller_twin.estimation import analysis
    from roller_twin.estimation.analysis import analyse_windows
    fetch_add, _, _ = K._python_atomics()
    bad = {5, 17}

    def flaky(drum, frame, frame_ok, theta, freq, m0e0, sat, rows, fs, P, ms, out, claim, done,
              slot, upto):   # kernels.analyse_shared, in Python, raising on the bad windows
        last = -1
        while True:
            k = fetch_add(claim, 0, 1)
            if k >= rows.shape[0]:
                return last
            slot[0] = k
            if k in bad:
                raise FloatingPointError(f"window {k}")
            K._shared_window(drum, frame, frame_ok, theta, freq, m0e0, sat, rows, fs, P, ms, out, k)
            slot[0] = -1
            done[k] = 1
            last = k
            if k >= upto:
                return last

    fs, f, cyc = 2000.0, 30.0, 67
    n = 26 * cyc
    th = 2 * np.pi * f * np.arange(n) / fs
    drum = -0.0015 * (2 * np.pi * f) ** 2 * np.sin(th - 1.2)
    args = (drum, 0.1 * drum, np.ones(n, dtype=bool), np.mod(th, 2 * np.pi), np.full(n, f),
            np.full(n, 0.98), np.zeros(n, dtype=bool))
    rows = np.array([(k * cyc, (k + 1) * cyc, (k + 2) * cyc) for k in range(24)])
    good = analyse_windows(*args, rows, fs, EstimatorConfig(), DD138, threads=threads)
    monkeypatch.setattr(analysis.K, "analyse_shared", flaky)
    assert analyse_windows(*args, rows, fs, EstimatorConfig(), DD138, threads=threads) is None
    win = analyse_windows(*args, rows, fs, EstimatorConfig(), DD138, threads=threads,
                          keys=list(range(24)))
    got = [win.get(k) for k in range(24)]
    win.close()
    assert [k for k, c in enumerate(got) if c is None] == sorted(bad)
    assert all(c[0].tobytes() == g[0].tobytes() for c, g in zip(got, good) if c is not None)
