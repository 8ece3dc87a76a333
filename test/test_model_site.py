"""Site model: compaction physics (monotone, plateau, load dependence, loosening), its coupling
with the simulator (pass n meets the state after pass n-1), the pass plans, the GNSS receiver,
and the 2-D soil field (1-D profiles unchanged)."""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from roller_twin.model.compaction import CompactionParams, CompactionState, pass_dose, stiffness_at
from roller_twin.model.machine import DD138
from roller_twin.model.profile import (PatchProfile, RandomFieldProfile, UniformProfile,
                                       profile_from_params)
from roller_twin.model.simulator import RollerSimulator
from roller_twin.model.site import Site, SiteConfig, build_plan
from roller_twin.geo import LocalFrame

P = CompactionParams()
W_STATIC = DD138.static_weight


# --------------------------------------------------------------------------- the state model
def test_stiffness_is_monotone_bounded_and_levels_off():
    e = np.linspace(0, 20, 201)
    ks = stiffness_at(50e6, e, P)
    assert ks[0] == 50e6 and np.all(np.diff(ks) > 0) and ks[-1] < P.plateau_ratio * 50e6
    gain = lambda n: (stiffness_at(1.0, n, P) - 1.0) / (P.plateau_ratio - 1.0)  # noqa: E731
    # reference passes: most of the gain within 3-6, then a plateau (NCHRP 676 field trend)
    assert 0.80 < gain(3) < 0.90 and gain(6) > 0.97 and gain(10) - gain(6) < 0.03


def test_dose_follows_load_cycles_and_force():
    ref = pass_dose(1.0, 30.0, 40e3, 0.0, P)
    assert ref == pytest.approx(1.0)
    assert pass_dose(1.0, 30.0, 80e3, 0.0, P) == pytest.approx(2.0)          # alpha = 1
    assert pass_dose(0.5, 30.0, 40e3, 0.0, P) == pytest.approx(2.0)          # twice the cycles
    assert pass_dose(1.0, 15.0, 40e3, 0.0, P) == pytest.approx(0.5)
    assert pass_dose(1.0, 30.0, 40e3, 0.5, P) == pytest.approx(1.0)          # loosening off
    loose = replace(P, loosening=3.0)
    assert pass_dose(1.0, 30.0, 40e3, 0.5, loose) == pytest.approx(-0.5)     # jump mode loosens


def _one_pass(state, cells, amplitude, seconds=0.25, fs=2000.0, contact=True):
    n = int(seconds * fs)
    t = np.arange(n) / fs
    fc = W_STATIC + amplitude * np.sin(2 * math.pi * 30.0 * t)
    if not contact:
        fc = np.maximum(fc, 0.0)
    state.accumulate(np.tile(cells, (n, 1)), 1 / fs, np.full(n, 30.0), fc, fc > 0)
    state.commit(np.asarray(cells))


def test_state_applies_a_pass_when_committed_with_the_measured_amplitude():
    s = CompactionState(np.full(4, 50e6), np.full(4, 2e5), 0.25, W_STATIC, P)
    s.accumulate(np.array([[0, 1]] * 500), 1 / 2000, np.full(500, 30.0),
                 W_STATIC + 40e3 * np.sin(2 * math.pi * 30 * np.arange(500) / 2000), np.ones(500, bool))
    assert np.all(s.ks == 50e6)                        # nothing before the drum has left
    s.commit(np.array([0, 1, 2]))
    # 0.25 s over a 0.25 m cell = 1 m/s, 30 Hz, amplitude 40 kN: one reference pass
    assert s.effort[:2] == pytest.approx([1.0, 1.0], rel=0.01)
    assert s.ks[0] == pytest.approx(stiffness_at(50e6, 1.0, P), rel=1e-3)
    assert list(s.passes) == [1, 1, 0, 0] and s.ks[2] == 50e6
    assert s.cs[0] == pytest.approx(2e5 * (s.ks[0] / 50e6) ** 0.5)


def test_higher_force_compacts_faster_and_jump_mode_can_loosen():
    low = CompactionState(np.full(1, 50e6), np.full(1, 2e5), 0.25, W_STATIC, P)
    high = CompactionState(np.full(1, 50e6), np.full(1, 2e5), 0.25, W_STATIC, P)
    for _ in range(3):
        _one_pass(low, [0], 35e3)
        _one_pass(high, [0], 80e3)
    assert high.ks[0] > low.ks[0] > 50e6
    loose = CompactionState(np.full(1, 50e6), np.full(1, 2e5), 0.25, W_STATIC, replace(P, loosening=4.0))
    _one_pass(loose, [0], 150e3, contact=False)        # lift-off for part of each cycle
    assert loose.effort[0] == 0.0 and loose.ks[0] == 50e6
    keep = CompactionState(np.full(1, 50e6), np.full(1, 2e5), 0.25, W_STATIC, P)
    _one_pass(keep, [0], 150e3, contact=False)
    assert keep.ks[0] > 50e6


# --------------------------------------------------------------------------- coupling
def _site(**kw):
    cfg = SiteConfig(**{"length": 6.0, "width": 2.0, "passes_per_lane": 3, "run_out": 1.0, **kw})
    return Site(cfg, UniformProfile(50e6, 2e5), DD138.drum_length, 1.0, W_STATIC)


@pytest.fixture(scope="module")
def single_lane_run():
    site = _site()
    sim = RollerSimulator(DD138, site=site, frequency=30.0, eccentric_moment=0.98)
    n = int(site.duration * 2000)
    blocks = []
    while sim.sample_index < n:
        blocks.append(sim.advance(min(400, n - sim.sample_index))[1])
    site.finish()
    tx = np.concatenate([b.site_x for b in blocks])
    tks = np.concatenate([b.ks for b in blocks])
    tt = np.arange(tx.size) / 2000.0
    return site, tt, tx, tks, np.concatenate([b.travel_speed for b in blocks])


def test_pass_n_meets_the_state_after_pass_n_minus_1(single_lane_run):
    site, t, x, ks, speed = single_lane_run
    assert set(np.round(speed, 6)) == {1.0, -1.0}          # forward, reverse, forward
    lane_t = site.plan.s[-1]                                # 3 passes of 8 m: crossings known
    for xc in (1.125, 3.125, 4.875):
        cells = np.flatnonzero(np.isclose(site.cell_x, xc) & site.on_lift())
        assert cells.size and all(site.state.passes[c] == 3 for c in cells)
        hist = np.array([site.state.history[c] for c in cells])        # ks after passes 1, 2, 3
        crossings = [xc + 1.0, 16.0 - (xc + 1.0), 16.0 + xc + 1.0]   # s along the plan = t at 1 m/s
        assert crossings[-1] < lane_t
        met = [ks[np.argmin(np.abs(t - c))] for c in crossings]
        before = [50e6, hist[:, 0].mean(), hist[:, 1].mean()]
        # the drum line also covers run-out cells beyond the lift edge: same history there
        assert met == pytest.approx(before, rel=2e-3)
        assert met[1] > met[0] and met[2] > met[1] and hist[:, 2].mean() > met[2]


def test_a_real_pass_is_about_one_reference_pass(single_lane_run):
    site, *_ = single_lane_run
    on = site.on_lift()
    e1 = site.state.effort[on] / site.state.passes[on]
    assert 0.7 < np.median(e1) < 1.4   # DD138 at 0.98 kg*m, 30 Hz, 1 m/s on 50-90 MN/m


def test_higher_eccentric_moment_compacts_more_in_the_simulation():
    out = []
    for me in (0.98, 2.32):
        site = _site(passes_per_lane=1)
        sim = RollerSimulator(DD138, site=site, frequency=30.0, eccentric_moment=me)
        n = int(site.duration * 2000)
        while sim.sample_index < n:
            sim.advance(min(1000, n - sim.sample_index))
        site.finish()
        out.append(np.median(site.state.ks[site.on_lift()]))
    assert out[1] > out[0] * 1.1


# --------------------------------------------------------------------------- plans, gnss
def test_lanes_cover_the_width_with_the_overlap():
    plan = build_plan(SiteConfig(width=6.0, overlap=0.15), 2.13, 1.0)
    y = plan.lanes
    assert len(y) == 3 and y[0] == pytest.approx(1.065) and y[-1] == pytest.approx(6.0 - 1.065)
    assert np.all(np.diff(y) <= 2.13 - 0.15 + 1e-9)
    fr = build_plan(SiteConfig(length=30.0, width=6.0, passes_per_lane=4), 2.13, 1.0)
    straight = 3 * 4 * (30.0 + 2 * 1.5)
    # + 2 lane changes: an S-curve of 3 m and back on the next lane's first pass
    assert straight + 2 * (3.0 + math.hypot(3.0, 1.98)) < fr.s[-1] < straight + 2 * (3.0 + 4.5)
    assert fr.duration == pytest.approx(fr.s[-1])
    assert set(fr.gear) == {1.0, -1.0}
    ta = build_plan(SiteConfig(pattern="turn_around", passes_per_lane=2), 2.13, 2.0)
    assert set(ta.gear) == {1.0} and ta.duration == pytest.approx(ta.s[-1] / 2.0)
    with pytest.raises(ValueError, match="two lanes"):
        build_plan(SiteConfig(pattern="turn_around", width=2.0), 2.13, 1.0)


def test_gnss_fixes_at_the_rate_with_the_noise_and_in_place():
    cfg = SiteConfig(azimuth=30.0, gnss_noise=0.02)
    site = Site(cfg, UniformProfile(50e6, 2e5), 2.13, 1.0, W_STATIC)
    fixes = site.fixes_until(20.0, start_time_ns=5 * 10**9)
    assert len(fixes) == 200 and site.fixes_until(20.0) == []
    assert np.diff([f.stamp_ns for f in fixes]).tolist() == [10**8] * 199
    assert fixes[0].stamp_ns == 5 * 10**9 and fixes[0].status == 2 and fixes[0].position_covariance_type == 2
    f = LocalFrame(cfg.latitude, cfg.longitude, cfg.altitude)
    e, n, u = f.to_enu([x.latitude for x in fixes], [x.longitude for x in fixes],
                       [x.altitude for x in fixes])
    x, y, *_ = site.plan.at(np.arange(200) / 10.0)
    ee, nn = site.lift.to_enu(x, y)
    err = np.concatenate([e - ee, n - nn])
    assert 0.015 < err.std() < 0.025 and abs(err.mean()) < 0.005
    # the lift's x axis points 30 degrees east of north
    assert math.degrees(math.atan2(ee[50] - ee[0], nn[50] - nn[0])) == pytest.approx(30.0, abs=0.01)


# --------------------------------------------------------------------------- 2-D soil
def test_one_dimensional_profiles_are_unchanged_over_an_area():
    values = {"soil.profile.type": "patches", "soil.profile.ks": 6e7, "soil.profile.random.cov": 0.2,
              "soil.profile.random.length": 50.0, "soil.profile.random.seed": 4}
    prof = profile_from_params(values)
    x = np.linspace(0, 40, 400)
    ks1, cs1 = prof.ks_cs(x)
    for y in (0.0, 3.7):
        ks2, cs2 = prof.ks_cs_xy(x, np.full_like(x, y))
        assert np.array_equal(ks1, ks2) and np.array_equal(cs1, cs2)
    again = RandomFieldProfile(1.0, 1.0, 0.2, 2.0, seed=4, length=50.0, width=10.0)
    plain = RandomFieldProfile(1.0, 1.0, 0.2, 2.0, seed=4, length=50.0)
    assert np.array_equal(again.ks(x), plain.ks(x))     # the 1-D draw does not move


def test_patch_limited_across():
    p = PatchProfile(UniformProfile(40e6, 2e5), [2.0], [4.0], [20e6], y_starts=[1.0], y_ends=[2.0])
    ks, _ = p.ks_cs_xy([3.0, 3.0, 5.0], [1.5, 2.5, 1.5])
    assert list(ks) == [20e6, 40e6, 40e6]
    assert p.ks(3.0) == 20e6                            # 1-D use: the whole width


def test_two_dimensional_random_field_statistics():
    f = RandomFieldProfile(50e6, 2e5, 0.25, 2.0, seed=3, length=120.0, width=120.0)
    xs = np.arange(0, 120, 0.5)
    X, Y = np.meshgrid(xs, xs, indexing="ij")
    ks, _ = f.ks_cs_xy(X, Y)
    g = np.log(ks)
    assert np.exp(g).mean() == pytest.approx(50e6, rel=0.06)
    assert g.std() == pytest.approx(math.sqrt(math.log1p(0.25 ** 2)), rel=0.1)
    z = (g - g.mean()) / g.std()
    for lag in (2, 4):   # 1 m and 2 m: exp(-d / L) along x and along y
        rx = np.mean(z[lag:, :] * z[:-lag, :])
        ry = np.mean(z[:, lag:] * z[:, :-lag])
        want = math.exp(-lag * 0.5 / 2.0)
        assert rx == pytest.approx(want, abs=0.08) and ry == pytest.approx(want, abs=0.08)


def test_config_records_default_to_their_param_specs():
    assert SiteConfig.from_params({}) == SiteConfig()
    assert CompactionParams.from_params({}) == CompactionParams()
    with pytest.raises(ValueError, match="site.plan.pattern|plan.pattern"):
        SiteConfig.from_params({"site.plan.pattern": "spiral"})
    with pytest.raises(ValueError, match="plateau_ratio"):
        SiteConfig.from_params({"site.compaction.plateau_ratio": 0.5})
    from roller_twin.params import ParamError
    with pytest.raises(ParamError) as err:   # own and compaction values, all named at once
        SiteConfig.from_params({"site.width": 0.0, "site.gnss.seed": -1, "site.compaction.loosening": -1.0,
                                "site.origin.lattitude": 47.0})
    assert [p.split(" ")[0] for p in err.value.problems] == ["width", "gnss.seed",
                                                             "compaction.loosening", "unknown"]
    assert SiteConfig.from_params({"site.origin.latitude": 46.5, "site.compaction.enabled": False,
                                   "x.y": 1}) == SiteConfig(latitude=46.5,
                                                            compaction=CompactionParams(enabled=False))


def test_plan_duration_of_scenario_values():
    from roller_twin.model.site import plan_duration
    from roller_twin.closed_loop.scenario import SIMULATOR_PARAMS, build_simulator, load_scenario
    from roller_twin.params import validate
    values = load_scenario("site_lift")
    sim = build_simulator(validate(SIMULATOR_PARAMS, values))
    assert plan_duration(values) == pytest.approx(sim.site.duration) and 400 < sim.site.duration < 420
