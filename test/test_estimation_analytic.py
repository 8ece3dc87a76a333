"""Closed-form steady state of the linear 2DOF roller (drum + apparent soil mass, frame) in
contact, used as an independent expectation for the estimator, and checks of the estimator on it.

z positive down inside; the generated VibrationBlock is REP 103 (accelerations positive up).
(md + ms) z''_d + cs z'_d + ks z_d + cdf (z'_d - z'_f) + kdf (z_d - z_f) = Fe
mf z''_f + cdf (z'_f - z'_d) + kdf (z_f - z_d) = 0,  Fe = m0e0 W^2 sin(W t), cdf = kdf eta / W
Complex amplitudes (x = Re(X e^{i W t})): Fe -> -i m0e0 W^2.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from roller_twin.estimation.estimator import EstimatorConfig, SoilStiffnessEstimator
from roller_twin.model.machine import DD138
from roller_twin.streams import STATUS, VibrationBlock


def steady_2dof_amplitudes(ks, cs, ms, f, m0e0, machine=DD138):
    """Complex amplitudes (Zd, Zf) in m (down) of the steady contact response."""
    w = 2 * math.pi * f
    kc = machine.mount_stiffness + 1j * w * machine.mount_damping(w)
    a11 = -(machine.drum_mass + ms) * w**2 + 1j * w * cs + ks + kc
    a22 = -machine.frame_mass * w**2 + kc
    A = np.array([[a11, -kc], [-kc, a22]])
    F = np.array([-1j * m0e0 * w**2, 0.0])
    return np.linalg.solve(A, F)


def steady_2dof_record(ks, cs, ms, f, m0e0, duration, fs=2000.0, noise=0.0, offset=0.0,
                       machine=DD138, seed=1, theta0=0.3, frame=True):
    """One VibrationBlock of the analytic steady state, plus (zd, zf) truth (down, dynamic)."""
    n = int(round(duration * fs))
    t = np.arange(n) / fs
    w = 2 * math.pi * f
    zd, zf = steady_2dof_amplitudes(ks, cs, ms, f, m0e0, machine)
    ph = w * t + theta0
    e = np.exp(1j * ph)
    acc_d = np.real(-w**2 * zd * e)   # down
    acc_f = np.real(-w**2 * zf * e)
    rng = np.random.default_rng(seed)
    sigma = noise * float(np.sqrt(np.mean(acc_d**2)))
    up_d = -acc_d + offset + sigma * rng.standard_normal(n)
    up_f = -acc_f + offset + sigma * rng.standard_normal(n)
    block = VibrationBlock(stamp_ns=1_000_000_000, first_index=0, sample_rate=fs,
                           eccentric_moment=m0e0, drum_acceleration=up_d,
                           frame_acceleration=up_f if frame else np.zeros(0),
                           eccentric_angle=np.mod(ph, 2 * math.pi),
                           excitation_frequency=np.full(n, float(f)))
    return block, (np.real(zd * e), np.real(zf * e))


MS_TRUE = 0.2 * DD138.drum_mass


def test_analytic_solution_satisfies_the_equations_of_motion():
    ks, cs, f = 50e6, 200e3, 30.0
    w = 2 * math.pi * f
    zd, zf = steady_2dof_amplitudes(ks, cs, MS_TRUE, f, 0.98)
    kc = DD138.mount_stiffness + 1j * w * DD138.mount_damping(w)
    drum = (-(DD138.drum_mass + MS_TRUE) * w**2 + 1j * w * cs + ks) * zd + kc * (zd - zf)
    frame = -DD138.frame_mass * w**2 * zf + kc * (zf - zd)
    assert abs(drum - (-1j * 0.98 * w**2)) < 1e-9 * 0.98 * w**2
    assert abs(frame) < 1e-9 * 0.98 * w**2


def _run(block, **params):
    est = SoilStiffnessEstimator(EstimatorConfig.from_params(params))
    res = est.process(block) + est.flush()
    return [r for r in res if r.sample_count and r.reason != "end of stream: interval incomplete"]


@pytest.mark.parametrize("ks,f", [(20e6, 20.0), (20e6, 30.0), (50e6, 30.0), (50e6, 40.0),
                                  (100e6, 20.0), (100e6, 40.0)])
def test_steady_contact_ks_within_3_percent_cs_within_10(ks, f):
    cs = 200e3
    block, _ = steady_2dof_record(ks, cs, MS_TRUE, f, 0.98, 0.6, noise=0.02, offset=0.5, seed=3)
    res = _run(block, **{"window.cycles": 2})
    assert len(res) >= 4 and all(r.valid for r in res), [r.reason for r in res]
    ks_est = np.array([r.ks for r in res])
    cs_est = np.array([r.cs for r in res])
    assert np.all(np.abs(ks_est / ks - 1) < 0.03), ks_est / ks
    assert np.all(np.abs(cs_est / cs - 1) < 0.10), cs_est / cs
    assert all(r.method == "regression" and not r.soil_mass_identified for r in res)
    assert all(r.contact_loss_fraction == 0.0 and r.status == 0 for r in res)
    # the harmonic method with soil-mass and frame corrections agrees in steady contact
    kh = np.array([r.ks_harmonic for r in res])
    assert np.all(np.abs(kh / ks - 1) < 0.03)
    # drum amplitude and phase lag against the closed form
    zd, _ = steady_2dof_amplitudes(ks, cs, MS_TRUE, f, 0.98)
    lag = (np.angle(-1j) - np.angle(zd)) % (2 * math.pi)
    for r in res:
        assert abs(r.drum_amplitude / abs(zd) - 1) < 0.03
        assert abs(r.phase_lag - lag) < 0.03
        assert r.ks_uncertainty > 0


def test_noise_free_steady_contact_is_exact_and_cmv_zero():
    block, _ = steady_2dof_record(60e6, 180e3, MS_TRUE, 27.0, 0.98, 0.3, noise=0.0, offset=0.8)
    res = _run(block)
    assert res and all(r.valid for r in res)
    for r in res:
        assert r.ks == pytest.approx(60e6, rel=1e-9)
        assert r.cs == pytest.approx(180e3, rel=1e-9)
        assert r.cmv < 1e-6 and r.rmv < 1e-9 and r.ccv < 1e-6
        assert r.quality == pytest.approx(1.0, abs=1e-9)


def test_prior_on_soil_mass_shifts_ks_by_omega_squared_dms():
    """Steady contact only shows ks - ms Omega^2: a wrong prior moves ks by Omega^2 * dms."""
    f = 30.0
    block, _ = steady_2dof_record(50e6, 200e3, MS_TRUE, f, 0.98, 0.3, noise=0.0)
    res = _run(block, **{"soil_mass.ratio": 0.3})
    shift = (2 * math.pi * f) ** 2 * 0.1 * DD138.drum_mass
    for r in res:
        assert r.ks == pytest.approx(50e6 + shift, rel=1e-9)


def test_missing_frame_channel_uses_mount_model_and_flags_no_frame():
    block, _ = steady_2dof_record(50e6, 200e3, MS_TRUE, 30.0, 0.98, 0.4, noise=0.02, offset=0.3,
                                  frame=False)
    res = _run(block, **{"window.cycles": 2})
    assert res and all(r.valid and r.status & STATUS["NO_FRAME"] for r in res)
    assert all(abs(r.ks / 50e6 - 1) < 0.03 for r in res)
    res = _run(block, **{"frame.missing": "invalid"})
    assert res and not any(r.valid for r in res)
    assert all("frame" in r.reason for r in res)


def test_uncorrected_one_mass_harmonic_formula_is_biased():
    """The Anderegg & Kaufmann one-mass formula ignores ms and the frame: the corrected method
    must beat it clearly (it is the baseline of bench/bench_estimator.py)."""
    from roller_twin.estimation.harmonic import anderegg_kaufmann
    ks, f = 50e6, 30.0
    block, _ = steady_2dof_record(ks, 200e3, MS_TRUE, f, 0.98, 0.3, noise=0.0)
    r = _run(block)[0]
    k_ak, _ = anderegg_kaufmann(2 * math.pi * f, DD138.drum_mass, 0.98, r.drum_amplitude, r.phase_lag)
    assert abs(k_ak / ks - 1) > 0.2
    assert abs(r.ks_harmonic / ks - 1) < 1e-6
