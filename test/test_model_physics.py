"""Physics of the 3DOF/2DOF model against independent expectations: statics, the analytic
linear frequency response, the energy balance through loss of contact, and the paper's Figs. 3–5."""
import math

import numpy as np
import pytest

from roller_twin.model.integrate import simulate
from roller_twin.model.machine import DD138
from roller_twin.model.soil import SoilParams
from roller_twin.model.steady_state import periodic_orbit, steady_response
from roller_twin.model.sweep import frequency_sweep

MD, MF, KDF, ETA, G = DD138.drum_mass, DD138.frame_mass, DD138.mount_stiffness, DD138.mount_loss_factor, DD138.gravity


@pytest.mark.parametrize("model", ["3dof", "2dof"])
def test_static_equilibrium_of_each_body(model):
    ks, ms = 58e6, 0.2 * MD
    soil = SoilParams(ks=ks, cs=210e3)
    # start away from equilibrium (drum/soil 1 mm low, frame 2 mm high), no excitation:
    # the ~4 Hz frame mode decays with ~1 % damping, 80 s is > 20 time constants
    zd0 = (MD + MF + ms) * G / ks
    y0 = [zd0 + 1e-3, 0.0, zd0 + MF * G / KDF - 2e-3, 0.0, zd0 + 1e-3, 0.0]
    tr = simulate(soil=soil, model=model, t_end=80.0, frequency=30.0, eccentric_moment=0.0,
                  initial=y0, t_eval=[80.0])
    zd, zf, zs = tr.zd[-1], tr.zf[-1], tr.zs[-1]
    assert zd == pytest.approx((MD + MF + ms) * G / ks, rel=1e-6)   # soil carries everything
    assert zf - zd == pytest.approx(MF * G / KDF, rel=1e-6)          # mounts carry the frame
    assert zs == pytest.approx(zd, rel=1e-12)
    assert tr.fc[-1] == pytest.approx((MD + MF) * G, rel=1e-6)       # drum + frame weight
    assert abs(tr.ad[-1]) < 1e-6 and abs(tr.af[-1]) < 1e-6


def _linear_2dof(f, m0e0, ks, cs, ms):
    """Complex amplitudes of the contact model, written out independently."""
    w = 2 * math.pi * f
    cdf = KDF * ETA / w
    a11 = ks + KDF - w * w * (MD + ms) + 1j * w * (cs + cdf)
    a12 = -(KDF + 1j * w * cdf)
    a22 = KDF - w * w * MF + 1j * w * cdf
    det = a11 * a22 - a12 * a12
    Zd = m0e0 * w * w * a22 / det
    Zf = -a12 * m0e0 * w * w / det
    return Zd, Zf


@pytest.mark.parametrize("model", ["2dof", "3dof"])
@pytest.mark.parametrize("f", [12.0, 23.5, 31.0, 44.0])
def test_steady_state_matches_analytic_linear_response(model, f):
    ks, cs, m0e0 = 58e6, 210e3, 0.98        # low eccentric: contact kept at all frequencies
    r = steady_response(soil=SoilParams(ks=ks, cs=cs), model=model, frequency=f, eccentric_moment=m0e0)
    Zd, _ = _linear_2dof(f, m0e0, ks, cs, 0.2 * MD)
    assert r.steady and r.separated_fraction == 0.0
    # harmonic response: |z̈d|/Ω² = |Zd| both at the top and at the bottom
    assert r.top_mm == pytest.approx(1e3 * abs(Zd), rel=1e-6)
    assert r.bottom_mm == pytest.approx(1e3 * abs(Zd), rel=1e-6)
    assert r.amplitude_mm == pytest.approx(1e3 * abs(Zd), rel=1e-6)
    # drum lowest at θ = π/2 − arg Zd: lag behind the eccentric's lowest point is −arg Zd
    assert r.phase_bot_deg == pytest.approx(math.degrees(-np.angle(Zd)) % 360, abs=1e-4)


def test_energy_balance_through_loss_of_contact():
    ks, cs, ms, f, m0e0 = 72e6, 230e3, 0.2 * MD, 27.0, 2.32
    soil = SoilParams(ks=ks, cs=cs)
    t_end = 0.4
    first = simulate(soil=soil, t_end=t_end, frequency=f, eccentric_moment=m0e0, output_rate=100.0)
    impacts = first.events_t[first.events_kind == 2]
    assert len(impacts) >= 8
    eps = 1e-11
    grid = np.union1d(np.linspace(0, t_end, 80001), np.concatenate([impacts - eps, impacts + eps]))
    tr = simulate(soil=soil, t_end=t_end, frequency=f, eccentric_moment=m0e0, t_eval=grid)
    w = 2 * math.pi * f
    cdf = KDF * ETA / w
    fe = m0e0 * w * w * np.sin(w * tr.t)

    def integral(y):
        return np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(tr.t))

    work = integral(fe * tr.vd)
    dissipated = integral(cs * tr.vs ** 2) + integral(cdf * (tr.vd - tr.vf) ** 2)
    # plastic impacts (Eq. 7): kinetic energy lost at each re-contact
    i_pre = np.searchsorted(tr.t, impacts - eps)
    i_post = np.searchsorted(tr.t, impacts + eps)
    ke = 0.5 * MD * tr.vd ** 2 + 0.5 * ms * tr.vs ** 2
    impact_loss = np.sum(ke[i_pre] - ke[i_post])
    assert np.all(ke[i_pre] - ke[i_post] > 0)

    def energy(i):
        return (0.5 * MD * tr.vd[i] ** 2 + 0.5 * MF * tr.vf[i] ** 2 + 0.5 * ms * tr.vs[i] ** 2
                + 0.5 * KDF * (tr.zd[i] - tr.zf[i]) ** 2 + 0.5 * ks * tr.zs[i] ** 2
                - G * (MD * tr.zd[i] + MF * tr.zf[i] + ms * tr.zs[i]))

    d_energy = energy(-1) - energy(0)
    balance = work - dissipated - impact_loss - d_energy
    assert abs(balance) < 1e-6 * abs(work)
    assert impact_loss > 0.02 * work  # impacts are a real part of the budget here


def test_fig4_contact_kept_at_21hz_low_eccentric():
    soil = SoilParams(ks=72e6, cs=230e3)
    r = steady_response(soil=soil, frequency=21.0, eccentric_moment=0.98)
    assert 0.98 * (2 * math.pi * 21.0) ** 2 == pytest.approx(17e3, rel=0.01)   # Fe ±17 kN
    assert r.separated_fraction == 0.0 and r.fc_min_kn > 10.0
    # static weight ≈ 70.7 kN is the mean of Fc
    assert 0.5 * (r.fc_min_kn + r.fc_max_kn) == pytest.approx((MD + MF) * G / 1e3, rel=0.02)


def test_fig4_loss_of_contact_every_cycle_at_27hz_high_eccentric():
    soil = SoilParams(ks=72e6, cs=230e3)
    f = 27.0
    assert 2.32 * (2 * math.pi * f) ** 2 == pytest.approx(65e3, rel=0.03)       # Fe ±65 kN
    o = periodic_orbit(soil=soil, frequency=f, eccentric_moment=2.32)
    tr = simulate(soil=soil, t_end=20 / f, frequency=f, eccentric_moment=2.32, initial=o.y_start,
                  theta0=o.theta_start, output_rate=20000.0)
    lift = tr.events_t[tr.events_kind == 1]
    impact = tr.events_t[tr.events_kind == 2]
    cycles = np.floor(lift * f + 1e-9).astype(int)
    assert np.array_equal(np.unique(cycles), np.arange(20))   # exactly one lift-off per cycle
    assert len(lift) == 20 and len(impact) == 20
    assert np.all(tr.fc >= 0) and np.all(tr.fc[~tr.contact] == 0)
    sep = np.mean(~tr.contact)
    assert 0.2 < sep < 0.6


def test_fig5_phase_lag_and_contact_loss():
    soil = SoilParams(ks=58e6, cs=210e3)
    freqs = np.arange(10.0, 45.5, 1.0)
    low = frequency_sweep(soil=soil, frequencies=freqs, eccentric_moment=0.98, n_points=512)
    high = frequency_sweep(soil=soil, frequencies=freqs, eccentric_moment=2.32, n_points=512)
    assert all(r.steady for r in low + high)
    ph = np.array([r.phase_bot_deg for r in low])
    assert np.all(np.diff(ph) > 0)                         # rises monotonically ...
    assert ph[0] < 35 and ph[-1] > 155                     # ... from ~30° towards ~180°
    amp = np.array([r.top_mm for r in low])
    i_res = int(np.argmax(amp))
    assert 20 <= freqs[i_res] <= 28
    assert ph[i_res] == pytest.approx(100, abs=15)         # ≈100° at resonance
    assert all(r.separated_fraction == 0 for r in low)     # low m0e0 keeps contact
    sep = np.array([r.separated_fraction for r in high])
    assert sep[i_res] > 0.1                                # high m0e0 loses contact at resonance
    assert np.all(sep[freqs <= 15] == 0)                   # ... not well below it
    lost = freqs[sep > 0]
    assert lost.min() > 15 and lost.max() >= freqs[i_res] + 3   # ... near and above resonance


def test_fig3_soil_mass_lowers_resonance_and_peak():
    freqs = np.arange(15.0, 35.0, 0.25)
    peaks = []
    for ratio in (0.0, 0.2, 0.4, 0.6):
        rs = frequency_sweep(soil=SoilParams(ms_ratio=ratio), model="2dof", frequencies=freqs,
                             eccentric_moment=0.98, n_points=256)
        amp = np.array([r.top_mm for r in rs])
        j = int(np.argmax(amp))
        assert all(abs(r.top_mm - r.bottom_mm) < 1e-9 for r in rs)  # linear: top == bottom
        peaks.append((freqs[j], amp[j]))
    f_res, a_res = np.array(peaks).T
    assert np.all(np.diff(f_res) < 0) and np.all(np.diff(a_res) < 0)


def test_period_doubling_jump_mode_is_found_and_verified():
    # very high eccentric moment: the drum bounces on alternate cycles (subharmonic Ω/2)
    f, me = 30.0, 6.0
    o = periodic_orbit(frequency=f, eccentric_moment=me)
    assert o.periods == 2 and o.steady and o.floquet_max < 1
    T = 1 / f
    tr = simulate(frequency=f, eccentric_moment=me, initial=o.y_start, theta0=o.theta_start,
                  t_end=20 * T, t_eval=np.arange(21) * T)
    y = np.column_stack([tr.zd, tr.vd, tr.zf, tr.vf])
    scale = np.array([1e-3, 0.2, 1e-3, 0.2])
    every_two = np.max(np.abs(y[2:] - y[:-2]) / scale)
    every_one = np.max(np.abs(y[1:] - y[:-1]) / scale)
    assert every_two < 1e-6 and every_one > 1e-2
    lifts = tr.events_t[tr.events_kind == 1]
    assert len(lifts) == 20 and np.std(np.diff(lifts)) > 0.01 * T   # alternate flights differ


def test_unstable_period_one_orbit_is_not_reported_as_steady():
    # stiff soil, high eccentric, 25 Hz: the period-1 loss-of-contact orbit exists but the frame
    # mode grows on it (Floquet multiplier > 1); the attractor is a bounce locked to the ~4 Hz
    # frame mode, six excitation periods long
    soil = SoilParams(ks=100e6, cs=210e3)
    f, me = 25.0, 2.32
    o = periodic_orbit(soil=soil, frequency=f, eccentric_moment=me)
    assert o.steady and o.periods == 6 and o.floquet_max < 1
    T = 1 / f
    tr = simulate(soil=soil, frequency=f, eccentric_moment=me, initial=o.y_start,
                  theta0=o.theta_start, t_end=60 * T, t_eval=np.arange(61) * T)
    zf = tr.zf
    assert np.max(np.abs(zf[6:] - zf[:-6])) < 1e-9          # repeats after 6 periods ...
    assert np.max(np.abs(zf[1:] - zf[:-1])) > 1e-3          # ... not after 1 (mm-scale frame motion)
