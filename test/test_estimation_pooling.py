"""StiffnessPooler (published ks/cs pooled over consistent intervals) and MountCalibrator on
synthetic sequences with known statistics."""
from __future__ import annotations

import math

import numpy as np

from roller_twin.estimation.mount import MountCalibrator, interval_impedance
from roller_twin.estimation.pooling import StiffnessPooler
from roller_twin.model.machine import DD138


def test_pools_until_the_target_and_averages_the_noise():
    """sd 2 %, target 0.8 %: 7 intervals are needed (0.02 / sqrt(7) = 0.76 %); the pooled
    scatter over many draws is the inverse-variance mean's, 0.02 / sqrt(7)."""
    rng = np.random.default_rng(1)
    pool = StiffnessPooler(target=0.008, max_cycles=12, sigma=4.0)
    out = [pool.add(1.0 + 0.02 * rng.standard_normal(), 0.5, 0.02) for _ in range(4000)]
    n = np.array([o[3] for o in out])
    assert list(n[:7]) == [1, 2, 3, 4, 5, 6, 7]
    assert np.mean(n[7:] == 7) > 0.99            # a 4-sigma cut of a consistent pool is rare
    ks = np.array([o[0] for o in out[7:]])
    assert abs(ks.std() / (0.02 / math.sqrt(7)) - 1) < 0.15   # neighbours overlap: correlated
    assert abs(out[-1][2] - 0.02 / math.sqrt(7)) < 1e-12
    assert all(o[1] == 0.5 for o in out)


def test_a_step_restarts_the_pool_at_once():
    pool = StiffnessPooler(target=0.001, max_cycles=10, sigma=4.0)
    for _ in range(10):
        pool.add(1.0, 1.0, 0.02)
    ks, cs, sd, n = pool.add(1.5, 2.0, 0.02)      # +50 %: 17 sigma away
    assert (ks, cs, sd, n) == (1.5, 2.0, 0.02, 1)
    ks, _, _, n = pool.add(1.52, 2.0, 0.02)
    assert n == 2 and abs(ks - 1.51) < 1e-12     # the old soil is forgotten


def test_one_noisy_cycle_does_not_end_a_consistent_pool():
    """A new cycle is compared with the pool before it, not with the single cycle before: a
    -3 sigma cycle followed by a +3 sigma one (4.2 combined sigmas apart, which would end the
    pool if compared pairwise) stays in the 12-cycle pool (each ~3 sigma from it)."""
    pool = StiffnessPooler(target=0.001, max_cycles=12, sigma=4.0)
    for _ in range(10):
        pool.add(1.0, 1.0, 0.02)
    assert pool.add(0.94, 1.0, 0.02)[3] == 11
    assert (1.06 - 0.94) > 4.0 * math.sqrt(2) * 0.02
    ks, _, sd, n = pool.add(1.06, 1.0, 0.02)
    assert n == 12 and abs(ks - 1.0) < 1e-12 and abs(sd - 0.02 / math.sqrt(12)) < 1e-15
    ks, _, _, n = pool.add(1.2, 1.0, 0.02)   # +20 % = 9.6 combined sigmas: a step
    assert (ks, n) == (1.2, 1)


def test_no_pooling_cases():
    pool = StiffnessPooler(target=0.0)
    assert [pool.add(1.0 + i, 0.0, 0.5)[3] for i in range(3)] == [1, 1, 1]
    pool = StiffnessPooler(max_cycles=1)
    assert pool.add(2.0, 1.0, 0.5) == (2.0, 1.0, 0.5, 1)
    pool = StiffnessPooler(target=0.001, max_cycles=5)
    for _ in range(5):
        pool.add(1.0, 0.0, 0.01)
    assert pool.add(1.0, 0.0, 0.01)[3] == 5
    assert pool.add(1.0, 0.0, 0.01, soil_mass=400.0)[3] == 1   # another ms: not comparable
    assert pool.add(1.0, 0.0, math.nan, soil_mass=400.0)[3] == 1
    assert pool.add(1.0, 0.0, 0.01, soil_mass=400.0)[3] == 1   # NaN emptied it
    pool.clear()
    assert pool.add(1.0, 0.0, 0.01, soil_mass=400.0)[3] == 1


def test_mount_calibrator_weights_prior_and_data():
    """Inverse-variance mean of the prior kdf (1 + i eta) and unbiased measurements."""
    cal = MountCalibrator(DD138, prior_uncertainty=0.1, memory=1e9)
    prior = complex(DD138.mount_stiffness, DD138.mount_stiffness * DD138.mount_loss_factor)
    assert cal.impedance == prior
    true = 0.8 * prior
    rng = np.random.default_rng(3)
    s = 0.3 * abs(prior)      # one interval: 30 % noise per component
    for _ in range(2000):
        noise = complex(*rng.standard_normal(2)) * s
        assert cal.update(true + noise, s)
    assert not cal.update(complex(math.nan, 0.0), s) and cal.updates == 2000
    w_p, w_d = 1 / (0.1 * abs(prior)) ** 2, 2000 / s**2
    expected = (w_p * prior + w_d * true) / (w_p + w_d)
    assert abs(cal.impedance - expected) < 4 * cal.std
    assert abs(cal.std - 1 / math.sqrt(w_p + w_d)) < 1e-5 * cal.std   # memory 1e9: decay 2e-6


def test_interval_impedance_inverts_the_mount_transfer():
    """a_f = a_d Kc / (Kc - mf w^2) (the kernel's frame prediction) gives back Kc exactly."""
    k = complex(3.4e6, 0.16 * 3.4e6)
    w = 2 * math.pi * 30.0
    ad = complex(-300.0, 120.0)
    af = ad * k / (k - DD138.frame_mass * w * w)
    got, sd = interval_impedance(af, 0.01, ad, w, DD138.frame_mass)
    assert abs(got / k - 1) < 1e-12
    # first-order error propagation: d Kc = mf w^2 |a_d| / |a_f - a_d|^2 d a_f
    got2, _ = interval_impedance(af + 0.01, 0.01, ad, w, DD138.frame_mass)
    assert abs(abs(got2 - got) / sd - 1) < 0.01
