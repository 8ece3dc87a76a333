"""Compiled estimator kernels against independent references (numpy/LAPACK, analytic data)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from roller_twin.estimation import numerics as K
from roller_twin.estimation.buffer import Window
from roller_twin.estimation.config import EstimatorConfig
from roller_twin.estimation.contact_force import detect_impact
from roller_twin.estimation.harmonic_fit import complex_amplitude, fit_channels
from roller_twin.estimation.interval import IntervalPrior, analyse_interval
from roller_twin.estimation.interval_fit import FitSettings, fit_interval
from roller_twin.estimation.modulus import (lundberg_modulus, lundberg_modulus_from_tangent,
                                            lundberg_stiffness, lundberg_tangent_stiffness)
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
        X = K.basis_from(*K.base_angles(th, step), 40, 3)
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
    spec, _, fit = fit_channels(y, 0.1 * y, True, th, 12, False, 2, 0.15)
    want = np.zeros(27)
    want[:3] = 0.5, -0.2, 0.1
    want[3], want[4], want[3 + 2 * 4 + 1] = 3.0, -2.0, 0.4
    assert np.abs(fit.coef[:, 0] - want).max() < 1e-10
    assert np.abs(fit.coef[:, 1] - 0.1 * want).max() < 1e-11
    assert complex_amplitude(fit, 1.0, 0) == pytest.approx(3.0 + 2.0j, abs=1e-10)
    assert fit.rms[0] < 1e-12 and not fit.subharmonic
    # the spectrum fit (offset only): amplitudes of orders 1 and 2, none at Omega/2
    assert (spec.a1, spec.a2) == pytest.approx((math.hypot(3.0, 2.0), 0.0), abs=0.05)
    assert math.isnan(spec.a05)


def test_loop_regression_recovers_exact_contact_law():
    rng = np.random.default_rng(4)
    t = np.linspace(0, 1 / 30, 67)
    z = 1e-3 * np.sin(2 * np.pi * 30 * t) + 3e-4 * np.sin(2 * np.pi * 60 * t + 1)  # not harmonic
    v = np.gradient(z, t)
    a = np.gradient(v, t)
    ks, cs, ms, c0 = 60e6, 200e3, 500.0, 7e4
    fc = ms * a + ks * z + cs * v + c0
    mask = rng.uniform(size=t.size) > 0.2
    fit = loop_regression(fc, z, v, a, mask, 100.0, True, math.inf, 0.0, math.inf, 8)
    assert fit.ms_identified
    assert (fit.ks, fit.cs, fit.ms) == pytest.approx((ks, cs, ms), rel=1e-8)
    assert fit.r2 == pytest.approx(1.0, abs=1e-12)
    # prior ms: the same as an independent least squares on Fc - ms_prior a
    fit = loop_regression(fc, z, v, a, mask, 300.0, False, math.inf, 0.0, math.inf, 8)
    X = np.column_stack([z, v, np.ones_like(z)])[mask]
    ref = np.linalg.lstsq(X, (fc - 300.0 * a)[mask], rcond=None)[0]
    assert (fit.ks, fit.cs) == pytest.approx((ref[0], ref[1]), rel=1e-9)
    none = loop_regression(fc, z, v, a, np.zeros(t.size, bool), 100.0, True, math.inf, 0.0,
                           math.inf, 8)
    assert (none.code, none.n) == (1, 0) and math.isnan(none.ks)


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
    i, f_off, j = detect_impact(fc, 100.0, 70e3, 3, 3)
    assert (i, j) == (35, 20) and f_off == pytest.approx(-4e3)     # the flight: 20 .. 34
    assert detect_impact(60e3 + 30e3 * np.sin(np.linspace(0, 6, 65)), 100.0, 70e3, 3, 3)[0] == -1


@pytest.mark.parametrize("with_frame", [True, False])
def test_interval_fit_against_closed_form_motion_and_force(with_frame):
    """A drum acceleration of two harmonics plus an offset, the frame a tenth of it: the
    interval fit integrates z_d = sum a_k / w_k^2 (down), removes the offset from z''_d,
    and Fc = Fe + W + md a_d,up + mf a_f,up (measured frame: its first 4 harmonics), or
    the frame through the mount transfer Kc / (Kc - mf w^2) without a frame channel."""
    fs, f = 2000.0, 30.0
    n, ctx = 134, 67
    w = 2 * np.pi * f
    th = w * np.arange(n) / fs
    up = -2e-4 * w**2 * np.sin(th - 1.2) - 2e-5 * (2 * w) ** 2 * np.cos(2 * th) + 0.3
    frame = 0.1 * (up - 0.3)
    md, mf, W = DD138.drum_mass, DD138.frame_mass, DD138.static_weight
    kdf, cdf = DD138.mount_stiffness, DD138.mount_damping(w)
    s = FitSettings(2, 0.15, 4.0, True, md, mf, W, kdf, cdf, 0.05)
    win = Window(up, frame if with_frame else np.zeros(n), np.mod(th, 2 * np.pi), np.full(n, f),
                 np.full(n, 0.98), np.full(n, with_frame), np.zeros(n, dtype=bool))
    r = fit_interval(win, th, with_frame, ctx, w, 0.98, 12, True, s)
    z_true = -(2e-4 * np.sin(th - 1.2) + 2e-5 * np.cos(2 * th))[ctx:]   # down = -up
    assert np.abs(r.motion.z - z_true).max() < 1e-12
    assert np.abs(r.motion.a + (up - 0.3)[ctx:]).max() < 1e-9
    if with_frame:
        af_up = frame
    else:   # per harmonic a_f = a_d H(w_k)
        h1, h2 = [(kdf + 1j * wk * cdf) / (kdf + 1j * wk * cdf - mf * wk**2) for wk in (w, 2 * w)]
        af_up = (-2e-4 * w**2 * (h1 * np.exp(1j * (th - 1.2 - np.pi / 2))).real
                 - 2e-5 * (2 * w) ** 2 * (h2 * np.exp(2j * th)).real)
    fc = 0.98 * w**2 * np.sin(th) + W + md * (up - 0.3) + mf * af_up
    assert np.abs(r.contact.fc - fc[ctx:]).max() < 1e-6 * W
    assert r.contact.contact.all() and r.contact.loss_fraction == 0.0 and not r.contact.impact
    res = analyse_interval(win, ctx, fs, EstimatorConfig(), DD138, IntervalPrior())
    assert res.fields["ks"] > 0 and math.isfinite(res.fields["cmv"])


def _bits(d: dict) -> dict:
    return {k: (repr(v) if isinstance(v, float) else v) for k, v in d.items()}


def test_one_long_block_equals_small_blocks():
    """One 6000-sample block gives the estimates of the same samples in 40-sample blocks
    (one front end for any block size: the same windows, the same mount calibration)."""
    import dataclasses

    from roller_twin.estimation.estimator import SoilStiffnessEstimator
    from roller_twin.model.simulator import RollerSimulator
    from roller_twin.model.soil import SoilParams
    from roller_twin.streams import VibrationBlock
    sim = RollerSimulator(soil=SoilParams(ks=90e6, cs=210e3), frequency=29.0, eccentric_moment=2.3)
    vib, _ = sim.advance(6000)      # partial loss of contact
    big = SoilStiffnessEstimator()
    one = big.process(vib) + big.flush()
    assert len(one) > 80 and sum(e.valid for e in one) > 80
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
    assert [_bits(dataclasses.asdict(e)) for e in one] == [_bits(dataclasses.asdict(e)) for e in many]
