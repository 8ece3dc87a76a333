"""The estimator while a controller ramps the excitation: the eccentric moment at its rate limit
(0.5 kg*m/s, as the decoupling guard commands it) and the frequency at 2 Hz/s (resonance
tracking). Data: RollerSimulator through the rate-limited ExcitationActuator, 50-sample blocks
(each block carries its mean m0e0, as the simulator node publishes it), 2 % sensor noise.
Truth: the simulator's ks. Ramps within the steady tolerances stay valid and accurate; a faster
change is flagged NOT_STEADY."""
from __future__ import annotations

import numpy as np
import pytest

from roller_twin.estimation.estimator import EstimatorConfig, SoilStiffnessEstimator
from roller_twin.model.actuator import ExcitationActuator
from roller_twin.model.machine import DD138
from roller_twin.model.sensors import SensorModel
from roller_twin.model.simulator import RollerSimulator
from roller_twin.model.soil import SoilParams
from roller_twin.streams import STATUS

FS = 2000.0
KS = 58e6


def ramp_run(f0, m0, f1, m1, seconds, f_slew=2.0, m_rate=0.5, block=50):
    act = ExcitationActuator(frequency_bounds=(10.0, 45.0), eccentric_moment_bounds=(0.0, 2.32),
                             frequency_slew=f_slew, eccentric_moment_rate=m_rate, frequency=f0,
                             eccentric_moment=m0)
    sim = RollerSimulator(DD138, SoilParams(ks=KS, cs=210e3), frequency=f0, eccentric_moment=m0,
                          sample_rate=FS, actuator=act)
    sim.set_excitation(f1, m1)
    sensors = None
    est = SoilStiffnessEstimator(EstimatorConfig())
    out, moments = [], []
    for _ in range(int(seconds * FS) // block):
        vib, truth = sim.advance(block)
        if sensors is None:
            rms = float(np.sqrt(np.mean(vib.drum_acceleration ** 2)))
            sensors = SensorModel(sample_rate=FS, noise_rms=0.02 * rms, offset=0.5, seed=4)
        vib.drum_acceleration, vib.frame_acceleration = sensors.measure(vib.drum_acceleration,
                                                                        vib.frame_acceleration)
        vib.contact_force = np.zeros(0)
        moments.append(vib.eccentric_moment)
        out.extend(e for e in est.process(vib) if e.sample_count > 0)
    return out, np.array(moments)


def test_eccentric_moment_ramp_at_the_guard_rate_stays_valid_and_accurate():
    res, moments = ramp_run(30.0, 1.6, 30.0, 0.9, 1.6)        # 1.4 s of ramp at 0.5 kg*m/s
    assert moments[0] > 1.55 and moments[-1] < 0.95           # the excitation really ramped
    during = [e for e in res if 1.0 < e.eccentric_moment < 1.5]
    assert len(during) >= 25
    valid = [e for e in during if e.valid]
    assert len(valid) >= 0.9 * len(during), [e.reason for e in during if not e.valid][:3]
    err = np.array([e.ks / KS - 1.0 for e in valid])
    assert np.abs(err).max() < 0.03 and abs(err.mean()) < 0.01


def test_frequency_ramp_at_the_tracking_rate_stays_valid_and_accurate():
    res, _ = ramp_run(30.0, 0.98, 24.0, 0.98, 2.5)             # 2 Hz/s for 2.5 s
    during = [e for e in res if 25.0 < e.frequency < 29.5]
    assert len(during) >= 30
    valid = [e for e in during if e.valid]
    assert len(valid) >= 0.9 * len(during)
    err = np.array([e.ks / KS - 1.0 for e in valid])
    assert np.abs(err).max() < 0.03 and abs(err.mean()) < 0.01


def test_a_fast_eccentric_moment_change_is_flagged_not_steady():
    res, _ = ramp_run(30.0, 1.6, 30.0, 0.9, 0.6, m_rate=5.0)  # 10x the guard's rate: 0.14 s
    flagged = [e for e in res if e.status & STATUS["NOT_STEADY"]]
    assert flagged and not any(e.valid for e in flagged)
    assert all("eccentric moment spread" in e.reason for e in flagged)
