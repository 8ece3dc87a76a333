"""ks_uncertainty is a calibrated 1-sigma: on simulated passes (the project's simulator through
its accelerometer model) about 95 % of the estimates lie within 2 sigma of the true ks and
the median sigma is about the RMS error, in contact and with loss of contact; its parts
follow estimation.uncertainty (noise, model error with loss of contact, soil-mass prior)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from roller_twin.estimation.estimator import EstimatorConfig, SoilStiffnessEstimator
from roller_twin.estimation.uncertainty import pooled_uncertainty, transient_uncertainty
from roller_twin.model.profile import StepProfile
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
    # in contact: the goal band (90-98 % within 2 sigma, median sigma 0.7-1.5 x rms).
    # Steady loss of contact: the model error is mostly the bias of 0.6-1 % there, with less
    # cycle-to-cycle scatter than on the passes with steps it is calibrated on
    # (bench_accuracy_map): sigma is conservative
    assert 0.90 <= inside <= (1.0 if loss else 0.98), inside
    assert 0.7 <= ratio <= (2.0 if loss else 1.5), ratio


def test_sigma_parts():
    """Loss of contact adds the model error (ks * sqrt(e_bias^2 + e_scatter^2) * min(1, loss /
    0.2)); a configured soil-mass prior uncertainty adds Omega^2 * dms; pooling averages only
    the random part."""
    base = estimates(60e6, 30.0, 2.32, 7, cycles=20, **{"pooling.max_cycles": 1})
    none = estimates(60e6, 30.0, 2.32, 7, cycles=20, **{
        "pooling.max_cycles": 1, "uncertainty.loss_of_contact_bias": 0.0,
        "uncertainty.loss_of_contact_scatter": 0.0})
    prior = estimates(60e6, 30.0, 2.32, 7, cycles=20, **{"pooling.max_cycles": 1,
                                                         "soil_mass.prior_uncertainty": 0.25})
    assert len(base) == len(none) == len(prior) >= 8
    e = EstimatorConfig()
    for b, n, p in zip(base, none, prior):
        assert b.ks == n.ks == p.ks and b.contact_loss_fraction > 0.0
        ramp = min(b.contact_loss_fraction / 0.2, 1.0)
        assert b.ks_uncertainty**2 - n.ks_uncertainty**2 == pytest.approx(
            (e.uncertainty_loss_of_contact_bias**2 + e.uncertainty_loss_of_contact_scatter**2)
            * (ramp * b.ks) ** 2, rel=1e-6)
        dms = 0.25 * 0.2 * DD138.drum_mass
        w2 = (2 * math.pi * b.frequency) ** 2
        assert p.ks_uncertainty**2 - b.ks_uncertainty**2 == pytest.approx((w2 * dms) ** 2,
                                                                           rel=1e-6)
    assert pooled_uncertainty(5.0, 3.0, 1.0) == pytest.approx(math.sqrt(1.0 + 16.0))
    assert pooled_uncertainty(3.0, 3.0, 1.0) == 1.0


def test_transient_term_follows_the_excess_residual():
    """sigma_transient = c_t (md + ms) Omega^2 sqrt(rho^2 - (m rho_ref)^2), 0 at or below
    m rho_ref and without a reference."""
    cfg = EstimatorConfig()
    inertia = 3166.0 * (2 * math.pi * 40.0) ** 2
    assert transient_uncertainty(0.03, None, inertia, cfg) == 0.0
    assert transient_uncertainty(0.03, 0.02, inertia, cfg) == 0.0          # 1.5x: steady
    got = transient_uncertainty(0.04, 0.02, inertia, cfg)
    assert got == pytest.approx(0.5 * inertia * math.sqrt(0.04**2 - 0.03**2), rel=1e-12)


def test_first_cycle_after_a_step_carries_its_transient_in_sigma():
    """Soft soil far above resonance (40 -> 20 MN/m at 40 Hz): the first valid estimate after
    the step still holds the decaying free vibration (an error of ~10-15 %, several times the
    noise sigma, with a harmonic-fit residual ~1.8x the steady one); the transient term widens
    its sigma to cover it, while the steady estimates later keep the noise sigma."""
    prof = StepProfile([1.0], [40e6, 20e6], [210e3] * 2)
    sim = RollerSimulator(DD138, SoilParams(ks=40e6, cs=210e3), frequency=40.0,
                          eccentric_moment=0.98, sample_rate=FS, travel_speed=1.0, profile=prof)
    vib, _ = sim.advance(int(1.6 * FS))
    measure_like_a_roller(vib, seed=5)
    cfg = EstimatorConfig.from_params({"pooling.max_cycles": 1})
    res = [r for r in SoilStiffnessEstimator(cfg).process(vib) if r.sample_count]
    after = [r for r in res if r.first_sample_index >= FS and r.valid]
    first, steady = after[0], after[8:]
    assert first.first_sample_index < FS + 5 * FS / 40.0 and len(steady) >= 10
    err = abs(first.ks / 20e6 - 1)
    assert err > 0.05 and abs(first.ks - 20e6) <= 2 * first.ks_uncertainty, err
    assert first.ks_uncertainty > 2.5 * np.median([r.ks_uncertainty for r in steady])
    no_term = [r for r in SoilStiffnessEstimator(EstimatorConfig.from_params(
        {"pooling.max_cycles": 1, "uncertainty.transient_error": 0.0})).process(vib)
        if r.sample_count and r.first_sample_index == first.first_sample_index][0]
    assert no_term.ks == first.ks and abs(first.ks - 20e6) > 2 * no_term.ks_uncertainty
