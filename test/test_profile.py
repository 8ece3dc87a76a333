"""Soil profiles along the travel path: exact steps/ramps/patches, random-field statistics."""
import math

import numpy as np
import pytest

from roller_twin.model.profile import (ConcatenatedProfile, ModulatedProfile, PatchProfile,
                                       RampProfile, RandomFieldProfile, StepProfile,
                                       UniformProfile, profile_from_params, sample_profile,
                                       travel_distance)
from roller_twin.params import ParamError


def test_uniform_shapes_scalar_and_array():
    p = UniformProfile(58e6, 210e3)
    assert p.ks_cs(3.0) == (58e6, 210e3)
    ks, cs = p.ks_cs(np.zeros((2, 3)))
    assert ks.shape == cs.shape == (2, 3)
    assert np.all(ks == 58e6) and np.all(cs == 210e3)


def test_steps_change_exactly_at_positions():
    p = StepProfile([10.0, 20.0], [30e6, 45e6, 15e6], [210e3, 250e3, 150e3])
    x = np.array([np.nextafter(10.0, 0), 10.0, np.nextafter(20.0, 0), 20.0, 1e3, -1e3])
    ks, cs = p.ks_cs(x)
    assert ks.tolist() == [30e6, 45e6, 45e6, 15e6, 15e6, 30e6]
    assert cs.tolist() == [210e3, 250e3, 250e3, 150e3, 150e3, 210e3]


def test_steps_damping_rule_sqrt():
    p = StepProfile([5.0], [30e6, 120e6], cs_ref=200e3, damping_exponent=0.5)
    assert p.cs(6.0) == pytest.approx(400e3)  # 4x stiffer -> 2x damping
    assert p.cs(4.0) == pytest.approx(200e3)


def test_ramp_linear_between_breakpoints_and_held_outside():
    p = RampProfile([0.0, 10.0], [20e6, 40e6], [100e3, 300e3])
    ks, cs = p.ks_cs(np.array([-5.0, 0.0, 2.5, 10.0, 50.0]))
    np.testing.assert_allclose(ks, [20e6, 20e6, 25e6, 40e6, 40e6])
    np.testing.assert_allclose(cs, [100e3, 100e3, 150e3, 300e3, 300e3])


def test_patches_set_sharp_and_tapered():
    base = UniformProfile(30e6, 200e3)
    sharp = PatchProfile(base, [10.0], [12.0], [90e6], [400e3])
    assert sharp.ks_cs(9.999) == (30e6, 200e3)
    assert sharp.ks_cs(10.0) == (90e6, 400e3)
    assert sharp.ks_cs(12.0) == (30e6, 200e3)
    lens = PatchProfile(base, [10.0], [14.0], [90e6], edge=1.0)
    np.testing.assert_allclose(lens.ks(np.array([10.0, 10.5, 11.0, 13.0, 13.5, 14.0])),
                               [30e6, 60e6, 90e6, 90e6, 60e6, 30e6])
    assert lens.cs(12.0) == 200e3  # damping exponent 0: cs unchanged


def test_patches_scale_mode():
    p = PatchProfile(RampProfile([0.0, 10.0], [20e6, 40e6], cs_ref=100e3), [4.0], [6.0], [1.5],
                     mode="scale")
    assert p.ks(5.0) == pytest.approx(1.5 * 30e6)
    assert p.ks(7.0) == pytest.approx(34e6)


@pytest.mark.parametrize("kernel", ["exponential", "gaussian"])
def test_random_field_statistics(kernel):
    L, cov, mean = 2.0, 0.3, 30e6
    f = RandomFieldProfile(mean, 210e3, cov, L, kernel=kernel, seed=11, length=4000.0,
                           spacing=0.05)
    x = np.arange(0.0, 4000.0, 0.05)
    ks = f.ks(x)
    assert np.all(ks > 0)
    # mean and COV: 2000 correlation lengths -> relative standard error ~ cov / sqrt(1000)
    assert ks.mean() == pytest.approx(mean, rel=0.03)
    assert ks.std() / ks.mean() == pytest.approx(cov, rel=0.06)
    g = np.log(ks)
    g = (g - g.mean()) / g.std()
    for lag in (0.5 * L, L, 2.0 * L):
        n = int(round(lag / 0.05))
        r = np.mean(g[:-n] * g[n:])
        expected = math.exp(-lag / L) if kernel == "exponential" else math.exp(-(lag / L) ** 2)
        assert r == pytest.approx(expected, abs=0.05)


def test_random_field_reproducible_and_seed_dependent():
    a = RandomFieldProfile(30e6, 210e3, 0.5, 3.0, seed=4, length=40.0)
    b = RandomFieldProfile(30e6, 210e3, 0.5, 3.0, seed=4, length=40.0)
    c = RandomFieldProfile(30e6, 210e3, 0.5, 3.0, seed=5, length=40.0)
    x = np.linspace(0.0, 40.0, 401)
    assert np.array_equal(a.ks(x), b.ks(x))
    assert not np.allclose(a.ks(x), c.ks(x))
    # cs follows ks with exponent 0.5 by default
    np.testing.assert_allclose(a.cs(x), 210e3 * np.sqrt(a.ks(x) / 30e6))


def test_fig10_like_bed_has_local_variation_near_50_percent():
    # +-50 % local variation over a 40 m bed (paper Fig. 10) with cov 0.25
    f = RandomFieldProfile(30e6, 210e3, 0.25, 2.0, seed=1, length=40.0)
    ks = f.ks(np.linspace(0.0, 40.0, 801))
    assert 0.3 < (ks.max() - ks.min()) / (2 * ks.mean()) < 0.8


def test_modulated_and_concatenated():
    trend = RampProfile([0.0, 40.0], [30e6, 60e6], cs_ref=200e3)
    patch = PatchProfile(UniformProfile(1.0, 1.0), [20.0], [22.0], [2.0], [1.0])
    m = ModulatedProfile(trend, patch)
    assert m.ks(21.0) == pytest.approx(2 * 45.75e6)
    assert m.ks(10.0) == pytest.approx(37.5e6)
    c = ConcatenatedProfile([10.0], [UniformProfile(1e6, 1.0), UniformProfile(2e6, 2.0)])
    np.testing.assert_array_equal(c.ks(np.array([9.0, 10.0, 11.0])), [1e6, 2e6, 2e6])


def test_from_params_steps_and_random_overlay():
    p = profile_from_params({"soil.profile.type": "steps", "soil.profile.positions": [10.0],
                             "soil.profile.ks_values": [30e6, 45e6], "soil.profile.cs": 210e3,
                             "simulator.rate": 5.0})  # other concerns' keys are ignored
    assert p.ks_cs(9.0) == (30e6, 210e3) and p.ks_cs(10.0) == (45e6, 210e3)
    r1 = profile_from_params({"soil.profile.type": "random", "soil.profile.ks": 30e6,
                              "soil.profile.random.cov": 0.25, "soil.profile.random.seed": 3})
    r2 = profile_from_params({"soil.profile.type": "random", "soil.profile.ks": 30e6,
                              "soil.profile.random.cov": 0.25, "soil.profile.random.seed": 3})
    x = np.linspace(0, 40, 81)
    assert np.array_equal(r1.ks(x), r2.ks(x))
    assert 0.1 < np.std(r1.ks(x)) / 30e6 < 0.5


@pytest.mark.parametrize("values, words", [
    ({"soil.profile.typo": 1.0}, "unknown parameter 'soil.profile.typo'"),
    ({"soil.profile.type": "wavy"}, "soil.profile.type"),
    ({"soil.profile.ks": -1.0}, "soil.profile.ks"),
    ({"soil.profile.type": "steps", "soil.profile.ks_values": [1e6]}, "ks_values needs 2"),
    ({"soil.profile.type": "ramp", "soil.profile.positions": [5.0, 1.0],
      "soil.profile.ks_values": [1e6, 2e6]}, "strictly increasing"),
    ({"soil.profile.type": "random"}, "random.cov > 0"),
    ({"soil.profile.type": "steps", "soil.profile.cs_values": ["a", "b"]}, "list of numbers"),
])
def test_from_params_errors_are_clear(values, words):
    with pytest.raises(ParamError, match=None) as info:
        profile_from_params(values)
    assert words in str(info.value)


def test_bad_positions_rejected():
    with pytest.raises(ValueError, match="finite"):
        UniformProfile(1e6, 1.0).ks_cs(np.array([0.0, np.nan]))


def test_sample_profile_and_travel_distance():
    x, ks, cs = sample_profile(StepProfile([1.0], [1e6, 2e6], cs_ref=5.0), 0.0, 2.0, 0.5)
    assert x.tolist() == [0.0, 0.5, 1.0, 1.5, 2.0]
    assert ks.tolist() == [1e6, 1e6, 2e6, 2e6, 2e6]
    v = np.full(11, 1.5)
    np.testing.assert_allclose(travel_distance(v, 0.1, x0=2.0), 2.0 + 0.15 * np.arange(11))
    t = np.linspace(0, 1, 1001)
    np.testing.assert_allclose(travel_distance(t, 0.001)[-1], 0.5, rtol=1e-9)  # x = t^2/2
