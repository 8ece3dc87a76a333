"""Accelerometer model: noise RMS, offset, drift, quantisation, saturation, stream continuity."""
import math

import numpy as np
import pytest

from roller_twin.model.sensors import SensorModel, measure_like_a_roller
from roller_twin.params import ParamError


def _sine(n=20000, fs=2000.0, amp=30.0, f=30.0):
    t = np.arange(n) / fs
    return amp * np.sin(2 * math.pi * f * t)


def test_noise_rms_and_offset():
    s = SensorModel(noise_rms=0.2, offset=1.5, range=0.0, seed=3)
    true = _sine()
    d, f = s.measure(true, 0.5 * true)
    err_d, err_f = d - true, f - 0.5 * true
    assert err_d.mean() == pytest.approx(1.5, abs=0.01)      # 5 sigma of the mean
    assert err_d.std() == pytest.approx(0.2, rel=0.03)
    assert err_f.std() == pytest.approx(0.2, rel=0.03)
    assert abs(np.corrcoef(err_d, err_f)[0, 1]) < 0.05        # independent channels


def test_ideal_sensor_is_identity_and_returns_new_arrays():
    s = SensorModel(noise_rms=0.0, range=0.0)
    true = _sine(100)
    d, f = s.measure(true, true)
    assert np.array_equal(d, true) and d is not true
    assert f is not d


def test_quantisation_step():
    q = 0.0149
    s = SensorModel(noise_rms=0.0, quantisation=q, range=0.0)
    true = _sine(5000)
    d, _ = s.measure(true, true)
    codes = d / q
    np.testing.assert_allclose(codes, np.round(codes), atol=1e-9)
    assert np.max(np.abs(d - true)) <= q / 2 + 1e-12
    # uniform quantisation error: RMS = q / sqrt(12)
    assert np.std(d - true) == pytest.approx(q / math.sqrt(12), rel=0.05)


def test_saturation_clips_and_flags():
    s = SensorModel(noise_rms=0.0, range=20.0)
    true = _sine(4000, amp=30.0)
    m = s.measure_with_flags(true, 0.1 * true)
    assert np.max(np.abs(m.drum)) == 20.0
    np.testing.assert_array_equal(m.drum_saturated, np.abs(true) >= 20.0)
    assert m.drum_saturated.any() and not m.frame_saturated.any() and m.any_saturated
    assert np.array_equal(s.last_saturated[0], m.drum_saturated)
    inside = ~m.drum_saturated
    np.testing.assert_array_equal(m.drum[inside], true[inside])


def test_saturated_quantised_reading_stays_inside_range():
    s = SensorModel(noise_rms=0.0, range=10.0, quantisation=3.0)
    d, _ = s.measure(np.array([-50.0, 50.0, 4.0]), None)
    assert d.tolist() == [-9.0, 9.0, 3.0]


def test_drift_is_a_random_walk_with_given_intensity():
    fs, drift = 2000.0, 0.3
    n_runs, n = 200, 2000  # 1 s each
    ends = []
    for seed in range(n_runs):
        s = SensorModel(noise_rms=0.0, drift=drift, range=0.0, seed=seed, sample_rate=fs)
        d, _ = s.measure(np.zeros(n), None)
        ends.append(d[-1])
    # variance after T = 1 s is drift^2 * T
    assert np.std(ends) == pytest.approx(drift, rel=0.15)


def test_blocks_continue_the_stream():
    true = _sine(3000)
    one = SensorModel(noise_rms=0.1, drift=0.05, seed=9)
    d1, f1 = one.measure(true, -true)
    parts = SensorModel(noise_rms=0.1, drift=0.05, seed=9)
    chunks = [parts.measure(true[a:b], -true[a:b]) for a, b in ((0, 1000), (1000, 1001), (1001, 3000))]
    # identical up to the rounding of the drift's running sum
    np.testing.assert_allclose(np.concatenate([c[0] for c in chunks]), d1, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.concatenate([c[1] for c in chunks]), f1, rtol=0, atol=1e-12)
    # consecutive calls do not repeat the noise
    s = SensorModel(noise_rms=0.1, seed=9)
    a, _ = s.measure(np.zeros(100), None)
    b, _ = s.measure(np.zeros(100), None)
    assert not np.allclose(a, b)


def test_from_params_and_errors():
    s = SensorModel.from_params({"sensors.noise_rms": 0.01, "sensors.sample_rate": 1000.0,
                                 "soil.profile.ks": 1.0})
    assert s.noise_rms == 0.01 and s.sample_rate == 1000.0 and s.dt == 1e-3
    with pytest.raises(ParamError, match="sensors.noise_rms"):
        SensorModel.from_params({"sensors.noise_rms": -1.0})
    with pytest.raises(ParamError, match="unknown parameter 'sensors.nosie_rms'"):
        SensorModel.from_params({"sensors.nosie_rms": 0.1})
    with pytest.raises(ValueError, match="NaN or inf"):
        SensorModel().measure(np.array([0.0, np.nan]), None)
    with pytest.raises(ValueError, match="same shape"):
        SensorModel().measure(np.zeros(3), np.zeros(4))


def test_measure_like_a_roller_noise_relative_to_the_drum_rms():
    from roller_twin.streams import VibrationBlock
    n, fs = 200_000, 2000.0
    t = np.arange(n) / fs
    true = 300.0 * np.sin(2 * np.pi * 30 * t)
    vib = VibrationBlock(stamp_ns=0, first_index=0, sample_rate=fs, eccentric_moment=1.0,
                         drum_acceleration=true.copy(), frame_acceleration=0.01 * true,
                         eccentric_angle=np.mod(2 * np.pi * 30 * t, 2 * np.pi),
                         excitation_frequency=np.full(n, 30.0), contact_force=np.ones(n))
    assert measure_like_a_roller(vib, noise=0.02, offset=0.5, drift=0.0, seed=3) is vib
    assert vib.contact_force.size == 0
    drum_err = vib.drum_acceleration - true
    frame_err = vib.frame_acceleration - 0.01 * true
    rms = 300.0 / math.sqrt(2)
    for err in (drum_err, frame_err):   # same absolute noise on both channels
        # offset within 4 standard errors of the mean (4.2 / sqrt(n) = 0.0095 m/s^2)
        assert abs(err.mean() - 0.5) < 0.04 and abs(err.std() / (0.02 * rms) - 1) < 0.01
