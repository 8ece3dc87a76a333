"""ks_uncertainty is a calibrated 1-sigma: on simulated passes (the project's simulator through
its accelerometer model) about 95 % of the estimates lie within 2 sigma of the true ks and
the median sigma is about the RMS error, in contact and with loss of contact; its parts
follow estimation.uncertainty (noise, model error with loss of contact, soil-mass prior)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from roller_twin.estimation.estimator import EstimatorConfig, SoilStiffnessEstimator
from roller_twin.estimation.uncertainty import pooled_uncertainty
from roller_twin.model.machine import DD138
from roller_twin.model.sensors import measure_like_a_roller
from roller_twin.model.simulator import RollerSimulator
from roller_twin.model.soil import SoilParams

FS = 2000.0


def estimates(ks, f, m0e0, seed, cycles=40, **params):
    sim = RollerSimulator(DD138, SoilParams(ks=ks, cs=210e3), frequency=f, eccentric_moment=m0e0,
                          sample_rate=FS)
    vib, _ = sim.advance(int(round(cycles / f * FS)))
    measure_like_a_roller(vib, seed=seed)
    est = SoilStiffnessEstimator(EstimatorConfig.from_params(params))
    return [r for r in est.process(vib) if r.sample_count > 0 and r.valid][9:]


@pytest.mark.parametrize("cases,loss", [
    ([(50e6, 30.0), (35e6, 25.0), (75e6, 35.0)], False),     # steady contact (0.98 kg*m)
    ([(60e6, 30.0), (70e6, 28.0), (80e6, 33.0)], True)])     # loss of contact (2.32 kg*m)
def test_two_sigma_holds_about_95_percent_and_sigma_is_the_rms_error(cases, loss):
    res, truth = [], []
    for k, (ks, f) in enumerate(cases):
        for seed in range(2):
            got = estimates(ks, f, 2.32 if loss else 0.98, 100 + 10 * k + seed)
            res += got
            truth += [ks] * len(got)
    assert len(res) > 150
    assert all((r.contact_loss_fraction > 0.0) == loss for r in res)
    err = np.array([r.ks - t for r, t in zip(res, truth)])
    sigma = np.array([r.ks_uncertainty for r in res])
    inside = np.mean(np.abs(err) <= 2 * sigma)
    ratio = np.median(sigma / truth) / math.sqrt(np.mean((err / truth) ** 2))
    # steady loss of contact: the model error is mostly a bias of 0.4-1 % there, less than
    # the ~1.5 % calibrated on passes with steps (bench_accuracy_map): sigma is conservative
    assert 0.88 <= inside <= (1.0 if loss else 0.995), inside
    assert 0.6 <= ratio <= (2.0 if loss else 1.6), ratio


def test_sigma_parts():
    """Loss of contact adds the model error (ks * e * min(1, loss / 0.2)); a configured
    soil-mass prior uncertainty adds Omega^2 * dms; pooling averages only the noise."""
    base = estimates(60e6, 30.0, 2.32, 7, cycles=20, **{"pooling.max_cycles": 1})
    none = estimates(60e6, 30.0, 2.32, 7, cycles=20, **{"pooling.max_cycles": 1,
                                                        "uncertainty.loss_of_contact_error": 0.0})
    prior = estimates(60e6, 30.0, 2.32, 7, cycles=20, **{"pooling.max_cycles": 1,
                                                         "soil_mass.prior_uncertainty": 0.25})
    assert len(base) == len(none) == len(prior) >= 8
    for b, n, p in zip(base, none, prior):
        assert b.ks == n.ks == p.ks and b.contact_loss_fraction > 0.0
        ramp = min(b.contact_loss_fraction / 0.2, 1.0)
        assert b.ks_uncertainty**2 - n.ks_uncertainty**2 == pytest.approx(
            (0.015 * ramp * b.ks) ** 2, rel=1e-6)
        dms = 0.25 * 0.2 * DD138.drum_mass
        w2 = (2 * math.pi * b.frequency) ** 2
        assert p.ks_uncertainty**2 - b.ks_uncertainty**2 == pytest.approx((w2 * dms) ** 2,
                                                                           rel=1e-6)
    assert pooled_uncertainty(5.0, 3.0, 1.0) == pytest.approx(math.sqrt(1.0 + 16.0))
    assert pooled_uncertainty(3.0, 3.0, 1.0) == 1.0
