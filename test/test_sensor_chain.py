"""The sensor chain in the simulator (roller_twin.model.sensor_chain, roller_twin.model.daq):
the analog prototypes against scipy, the exact propagation against scipy.signal.lsim, the
simulated samples against the analytic steady state (|H|, arg H of each harmonic of the true
response) and, through the re-contact impacts, against lsim of the drum velocity; delays,
block splits and the default chain bit for bit."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from roller_twin.model.integrate import simulate
from roller_twin.model.sensor_chain import ChannelChain, DelayLine, SensorChain, delay_split, filter_modes
from roller_twin.model.sensor_kernel import piece_table, propagate
from roller_twin.model.simulator import RollerSimulator
from roller_twin.model.soil import SoilParams
from roller_twin.params import ParamError

FS = 2000.0
CONTACT = dict(soil=SoilParams(ks=58e6, cs=210e3), frequency=26.0, eccentric_moment=0.98)
LOSS = dict(soil=SoilParams(), frequency=25.0, eccentric_moment=2.32)


def _scipy(kind, order, cutoff):
    wc = 2.0 * math.pi * cutoff
    if kind == "butterworth":
        return signal.butter(order, wc, analog=True)
    return signal.bessel(order, wc, analog=True, norm="mag")


def _chain(kind, order, cutoff, delay=0.0, angle=0.0):
    return SensorChain(drum_filter=kind, drum_order=order, drum_cutoff=cutoff, drum_delay=delay,
                       frame_filter=kind, frame_order=order, frame_cutoff=cutoff, frame_delay=delay,
                       angle_delay=angle)


@pytest.mark.parametrize("kind", ["butterworth", "bessel"])
@pytest.mark.parametrize("order", [1, 2, 4, 8])
def test_prototypes_are_scipys_with_minus_3_db_at_the_cutoff(kind, order):
    ch = ChannelChain(kind, order, 250.0, 0.0)
    w = 2.0 * math.pi * np.array([0.0, 25.0, 250.0, 600.0, 3000.0])
    _, H = signal.freqs(*_scipy(kind, order, 250.0), w)
    np.testing.assert_allclose(ch.response(w), H, rtol=1e-10, atol=1e-14)
    p, r, wt = filter_modes(kind, order, 250.0)   # the modal form: sum_i w_i Re(r_i / (s - p_i))
    s = 1j * w[:, None]
    modal = (wt * (r / (s - p) + np.conj(r) / (s - np.conj(p))) / 2.0).sum(axis=1)
    np.testing.assert_allclose(modal, H, rtol=1e-9, atol=1e-12)
    assert abs(abs(ch.response(np.array([2.0 * math.pi * 250.0]))[0]) - 2 ** -0.5) < 1e-9


def test_propagation_is_lsim_exactly_and_an_impulse_is_the_impulse_response():
    """A sum of sinusoids on a 16 kHz grid: the modal first-order hold gives scipy.signal.lsim
    (which holds its input linear too) to rounding; an impulse dv gives dv h(t)."""
    kind, order, fc = "butterworth", 4, 200.0
    p, r, w = filter_modes(kind, order, fc)
    t = np.linspace(0.0, 0.2, 3201)
    u = 30.0 * np.sin(2 * math.pi * 26.0 * t + 0.3) + 4.0 * np.sin(2 * math.pi * 130.0 * t)
    taus = np.array([1.0 / 16000.0])
    table = piece_table(p, r, taus)
    none = np.zeros(0)
    out = np.empty(t.size - 1)
    propagate(np.zeros(p.size, complex), p, r, w, t, u, np.zeros(t.size - 1, np.int64), table,
              none, none, none, none, out)
    _, ref, _ = signal.lsim(signal.lti(*_scipy(kind, order, fc)), u, t)
    np.testing.assert_allclose(out, ref[:-1], atol=1e-9 * 30.0)
    # an impulse of 0.1 m/s at t = 1.23 ms (inside a piece) with u = 0 around it
    t_e = 1.23e-3
    out = np.empty(t.size - 1)
    propagate(np.zeros(p.size, complex), p, r, w, t, np.zeros(t.size), np.zeros(t.size - 1, np.int64),
              table, np.array([t_e]), np.array([0.1]), np.zeros(1), np.zeros(1), out)
    after = t[:-1] > t_e
    _, h = signal.impulse(signal.lti(*_scipy(kind, order, fc)), T=t[:-1][after] - t_e)
    assert np.all(out[~after] == 0.0)
    np.testing.assert_allclose(out[after], 0.1 * h, atol=1e-9 * 0.1 * h.max())


def _steady_harmonics(kw, n_points=8192):
    """Complex harmonics A_k (up, m/s^2: a(t) = Re sum A_k e^{i k Omega t}) of the true drum
    acceleration over one period of the settled orbit (the whole-run integrator, not the
    simulator)."""
    f = kw["frequency"]
    tr = simulate(soil=kw["soil"], t_end=1.0 / f, frequency=f, eccentric_moment=kw["eccentric_moment"],
                  initial="steady", theta0=0.0, t_eval=np.arange(n_points) / (n_points * f))
    A = np.fft.rfft(-tr.ad) / n_points
    A[1:] *= 2.0
    return A[:n_points // 4]


@pytest.mark.parametrize("kind,order,fc,delay", [("butterworth", 2, 250.0, 0.0),
                                                 ("bessel", 4, 150.0, 0.0013),
                                                 ("butterworth", 8, 400.0, 0.0005)])
def test_contact_samples_are_the_analytic_filtered_steady_state(kind, order, fc, delay):
    """Steady contact (periodic, smooth): sample k = sum_k Re(A_k H(i k Omega) e^{i k Omega
    (t_k - d)}); the first-order hold on 62.5 us costs ~(Omega h)^2 / 12 ~ 1e-5."""
    vib, truth = RollerSimulator(**CONTACT, chain=_chain(kind, order, fc, delay)).advance(1200)
    assert truth.in_contact.all()
    A = _steady_harmonics(CONTACT)
    w = 2 * math.pi * CONTACT["frequency"] * np.arange(A.size)
    _, H = signal.freqs(*_scipy(kind, order, fc), w)
    t = np.arange(1200) / FS - delay
    expected = np.real(np.exp(1j * np.outer(t, w)) @ (A * H))
    scale = np.abs(expected).max()
    assert np.abs(vib.drum_acceleration - expected).max() < 3e-5 * scale
    ideal, _ = RollerSimulator(**CONTACT).advance(1200)
    assert np.abs(vib.drum_acceleration - ideal.drum_acceleration).max() > 0.02 * scale   # it filters


def test_impacts_match_lsim_of_the_velocity_through_s_H():
    """Loss of contact: the merge's velocity jump is an acceleration impulse. Reference: the drum
    velocity of the whole-run integrator on a 0.5 us grid through s H(s) (scipy lsim), after
    the reference's own start transient (the reference holds the jump over 0.5 us: ~4e-3)."""
    kind, order, fc = "butterworth", 2, 250.0
    vib, truth = RollerSimulator(**LOSS, chain=_chain(kind, order, fc)).advance(300)
    assert 0.2 < 1.0 - truth.in_contact.mean() < 0.5
    h = 0.5e-6
    t = np.arange(int(round(0.15 / h)) + 1) * h
    tr = simulate(soil=LOSS["soil"], t_end=0.15, frequency=25.0, eccentric_moment=2.32,
                  initial="steady", theta0=0.0, t_eval=t)
    b, a = _scipy(kind, order, fc)
    _, y, _ = signal.lsim((np.polymul(b, [1.0, 0.0]), a), -tr.vd, t)
    k = np.arange(160, 300)                        # after 80 ms (filter and lsim settled)
    ref = y[np.round(k / FS / h).astype(int)]
    assert np.abs(vib.drum_acceleration[k] - ref).max() < 1.5e-4 * np.abs(ref).max()
    ideal, _ = RollerSimulator(**LOSS).advance(300)
    assert np.abs(ideal.drum_acceleration[k] - ref).max() > 0.1 * np.abs(ref).max()


def test_the_default_chain_changes_nothing_and_a_filter_leaves_the_truth_alone():
    ref_vib, ref_truth = RollerSimulator(**LOSS).advance(500)
    vib, truth = RollerSimulator(**LOSS, chain=SensorChain()).advance(500)
    for name in ("drum_acceleration", "frame_acceleration", "eccentric_angle", "contact_force"):
        assert np.array_equal(getattr(vib, name), getattr(ref_vib, name)), name
    vib, truth = RollerSimulator(**LOSS, chain=_chain("bessel", 4, 300.0, 0.001)).advance(500)
    for name in ("drum_displacement", "drum_velocity", "soil_displacement", "contact_force", "in_contact"):
        assert np.array_equal(getattr(truth, name), getattr(ref_truth, name)), name  # same trajectory
    assert np.array_equal(vib.eccentric_angle, ref_vib.eccentric_angle)


def test_whole_sample_delays_shift_the_stream_and_start_on_the_periodic_past():
    """Delay 3 samples: sample k is the undelayed chain's sample k - 3 (to the filter's start
    state: its pre-roll has 3 samples more); the first 3 come from before t = 0, the settled
    orbit: 80 samples (one period) later's."""
    filt = _chain("butterworth", 2, 250.0)
    late = _chain("butterworth", 2, 250.0, delay=3 / FS, angle=3 / FS)
    a, _ = RollerSimulator(**LOSS, chain=filt).advance(400)
    b, _ = RollerSimulator(**LOSS, chain=late).advance(400)
    np.testing.assert_allclose(b.drum_acceleration[3:], a.drum_acceleration[:-3], atol=1e-9 * 80)
    np.testing.assert_allclose(b.frame_acceleration[3:], a.frame_acceleration[:-3], atol=1e-9 * 10)
    assert np.array_equal(b.eccentric_angle[3:], a.eccentric_angle[:-3])
    np.testing.assert_allclose(b.drum_acceleration[:3], a.drum_acceleration[77:80], atol=1e-5 * 80)
    np.testing.assert_allclose(b.eccentric_angle[:3], a.eccentric_angle[77:80], atol=1e-9)


def test_fractional_delays_sample_the_continuous_channel_late():
    """Unfiltered, delay 0.3 ms on the drum, 0.2 ms on the angle: the true acceleration and the
    angle at t_k - d (the whole-run integrator at those instants)."""
    vib, _ = RollerSimulator(**CONTACT, chain=SensorChain(drum_delay=3e-4, angle_delay=2e-4)).advance(200)
    t = np.arange(200) / FS
    period = 1 / 26.0   # the orbit one period on: t - d >= 0
    tr = simulate(soil=CONTACT["soil"], t_end=0.1 + period, frequency=26.0, eccentric_moment=0.98,
                  initial="steady", theta0=0.0, t_eval=t - 3e-4 + period)
    np.testing.assert_allclose(vib.drum_acceleration, -tr.ad, atol=1e-6 * np.abs(tr.ad).max())
    angle = np.mod(2 * math.pi * 26.0 * (t - 2e-4), 2 * math.pi)
    np.testing.assert_allclose(vib.eccentric_angle, angle, atol=1e-9)


def test_block_splits_and_the_delay_line():
    chain = _chain("bessel", 2, 200.0, delay=0.00137, angle=0.0004)
    one, _ = RollerSimulator(**LOSS, chain=chain).advance(1000)
    sim = RollerSimulator(**LOSS, chain=chain)
    parts = [sim.advance(n)[0] for n in (1, 99, 300, 17, 583)]
    for name in ("drum_acceleration", "frame_acceleration", "eccentric_angle"):
        got = np.concatenate([getattr(p, name) for p in parts])
        np.testing.assert_allclose(got, getattr(one, name), atol=1e-7 * 60, err_msg=name)
    values = np.random.default_rng(1).standard_normal(500)
    for split in ((500,), (1, 2, 497), (7,) * 71 + (3,)):
        line, out, at = DelayLine(5, np.arange(5.0)), [], 0
        for n in split:
            out.append(line.push(values[at:at + n]))
            at += n
        assert np.array_equal(np.concatenate(out), np.concatenate((np.arange(5.0), values[:-5])))
    assert delay_split(3 / FS, 1 / FS) == (3, 0.0)
    m, frac = delay_split(0.00137, 1 / FS)
    assert m == 3 and abs(frac - (3 / FS - 0.00137)) < 1e-15


def test_parameters_are_validated_and_rk4_refuses_a_filter():
    chain = SensorChain.from_params({"sensor_chain.drum.filter": "bessel", "sensor_chain.drum.order": 4,
                                     "sensor_chain.angle.delay": 0.001})
    assert chain.drum == ChannelChain("bessel", 4, 250.0, 0.0) and chain.angle_delay == 0.001
    with pytest.raises(ParamError) as err:
        SensorChain.from_params({"sensor_chain.drum.filter": "chebyshev", "sensor_chain.frame.order": 9,
                                 "sensor_chain.frame.delay": -1.0, "sensor_chain.drum.cutof": 1.0})
    text = str(err.value)
    for what in ("sensor_chain.drum.filter", "sensor_chain.frame.order", "sensor_chain.frame.delay",
                 "unknown parameter 'sensor_chain.drum.cutof'"):
        assert what in text
    with pytest.raises(ParamError, match="scheme"):
        RollerSimulator(**CONTACT, scheme="rk4", chain=_chain("butterworth", 2, 250.0))
    RollerSimulator(**CONTACT, scheme="rk4", chain=SensorChain(angle_delay=0.001))   # angle only: fine
