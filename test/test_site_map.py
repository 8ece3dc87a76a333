"""IC map core: pass counts on synthetic tracks with known answers, ks per pass, bad fixes,
and the WGS84 <-> ENU / UTM conversions."""
from __future__ import annotations

import math

import numpy as np
import pytest

from roller_twin.geo import LocalFrame, utm_from_geodetic
from roller_twin.site.map import MapConfig, build_map
from roller_twin.streams import FIX_STATUS
from site_tracks import ORIGIN, T0_NS, Track, estimates_along, expected_passes, fixes_of

W = 2.0
CELL = 0.5
LANES = (1.0, 2.5, 4.0)            # band edges on cell edges: centres 0.25 m from every edge
LIFT_X, LIFT_Y = (0.0, 12.0), (0.0, 5.0)
CFG = MapConfig(cell=CELL, drum_width=W, origin=ORIGIN)


def map_of(track: Track, noise=0.0, ks=lambda t: 40e6 + 1e5 * t, cfg=CFG, seed=0):
    t, x, y = track.sample(speed=1.0, rate=10.0, noise=noise, seed=seed)
    return build_map(fixes_of(t, x, y), estimates_along(t, ks), cfg)


def counts(m):
    return {(int(i), int(j)): int(p) for i, j, p in zip(m.i, m.j, m.passes)}


def assert_passes(m, track):
    want = expected_passes(track, CELL, W, LIFT_X, LIFT_Y)
    got = counts(m)
    wrong = {k: (got.get(k, 0), v) for k, v in want.items() if got.get(k, 0) != v}
    assert not wrong, f"(got, expected) per cell: {wrong}"
    return want


def forward_reverse(passes_per_lane=2, lanes=LANES):
    tr = Track(-2.0, lanes[0])
    for n, y in enumerate(lanes):
        if n:
            start = tr.end[0]
            tr.s_curve(-3.0 if start < 0 else 3.0, y)
        near = tr.end[0]
        far = 14.0 if near < 6 else -2.0
        for k in range(passes_per_lane):
            tr.lane(far if k % 2 == 0 else near)
    return tr


def test_forward_reverse_with_overlap():
    tr = forward_reverse()
    want = assert_passes(map_of(tr), tr)
    assert set(want.values()) == {2, 4}            # overlaps of neighbouring lanes: 4 passes
    assert sum(v == 4 for v in want.values()) == 2 * 24


def test_forward_reverse_with_rtk_noise():
    tr = forward_reverse(passes_per_lane=4)
    assert_passes(map_of(tr, noise=0.02, seed=5), tr)


def test_turn_arounds_between_lanes_and_coverages():
    tr = Track(-2.0, LANES[0])
    order = list(LANES) + list(LANES)             # two coverages, always driving forward
    for n, y in enumerate(order):
        if n:
            tr.u_turn(y)
        tr.lane(14.0 if tr.end[0] < 6 else -2.0)
    want = assert_passes(map_of(tr), tr)
    assert set(want.values()) == {2, 4}


def test_a_lane_skipped():
    tr = forward_reverse(lanes=(LANES[0], LANES[2]))
    m = map_of(tr)
    assert_passes(m, tr)
    got = counts(m)
    skipped = [(i, j) for i in range(24) for j in range(10) if abs((j + 0.5) * CELL - LANES[1]) < 0.5]
    assert skipped and all(got.get(k, 0) == 0 for k in skipped)


def test_reversal_mid_lane_is_the_next_pass():
    tr = Track(-2.0, LANES[0]).lane(8.0).lane(3.0).lane(14.0)
    want = assert_passes(map_of(tr), tr)
    assert want[(10, 1)] == 3 and want[(6, 1)] == 3 and want[(5, 1)] == 1 and want[(16, 1)] == 1


def test_ks_per_pass_is_that_pass_median():
    """ks rises with time (1e5 N/m per s): the pass-2 value of a lane-1 cell exceeds pass 1 by
    1e5 x the time between the drum's two crossings of the cell centre, 2 (14 - x) s at 1 m/s."""
    tr = forward_reverse()
    m = map_of(tr)
    for i in (2, 10, 21):
        xc = (i + 0.5) * CELL
        k = np.flatnonzero((m.i == i) & (m.j == 1))[0]
        t1 = xc + 2.0                        # first crossing: started at x = -2 at t = 0
        assert m.ks_pass[k, 0] == pytest.approx(40e6 + 1e5 * t1, abs=3e3)
        assert m.ks_pass[k, 1] - m.ks_pass[k, 0] == pytest.approx(1e5 * 2 * (14 - xc), abs=3e3)
        assert m.ks[k] == m.ks_pass[k, 1]
        assert m.frequency_hz[k] == 30.0 and m.eccentric_moment[k] == 0.98 and m.cmv[k] == 12.0
        assert m.speed_m_s[k] == pytest.approx(1.0, rel=1e-3)
    assert m.area == pytest.approx(np.count_nonzero(m.passes) * CELL ** 2)


def test_invalid_estimates_are_not_in_ks():
    tr = Track(-2.0, LANES[0]).lane(14.0)
    t, x, y = tr.sample()
    est = estimates_along(t, lambda t: 50e6)
    for e in est[::2]:
        e.valid, e.ks = False, 1e9
    m = build_map(fixes_of(t, x, y), est, CFG)
    assert np.nanmax(m.ks) == 50e6


def test_bad_fixes_are_skipped_and_reported():
    tr = forward_reverse()
    t, x, y = tr.sample()
    fixes = fixes_of(t, x, y)
    clean = counts(build_map(fixes, estimates_along(t, lambda t: 50e6), CFG))
    for f in fixes[100:108]:
        f.status = FIX_STATUS["NO_FIX"]
        f.latitude = f.longitude = 0.0
    lat, lon, _ = LocalFrame(*ORIGIN).to_geodetic(x[300] + 15.0, y[300], 0.0)
    fixes[300].latitude, fixes[300].longitude = float(lat), float(lon)   # a 15 m jump
    est = estimates_along(t, lambda t: 50e6)
    est[0].stamp_ns = T0_NS - 5 * 10**9                                  # before the first fix
    est[-1].stamp_ns = T0_NS + int((t[-1] + 10) * 1e9)                   # after the last
    m = build_map(fixes, est, CFG)
    assert counts(m) == clean
    text = " | ".join(m.problems)
    assert "8 of" in text and "NO_FIX" in text
    assert "1 fixes jump" in text
    assert "2 of" in text and "outside the time range" in text


def test_outage_longer_than_max_gap_maps_no_coverage_across_it():
    tr = Track(-2.0, LANES[0]).lane(14.0)
    t, x, y = tr.sample()
    keep = (t < 4.0) | (t > 9.0)                 # x from 2 to 7 m unseen
    m = build_map(fixes_of(t[keep], x[keep], y[keep]), [], CFG)
    got = counts(m)
    assert got.get((3, 1), 0) == 1 and got.get((8, 1), 0) == 0 and got.get((16, 1), 0) == 1


def test_no_usable_fix_is_one_error():
    tr = Track(0.0, 1.0).lane(5.0)
    t, x, y = tr.sample()
    with pytest.raises(ValueError, match="no usable GNSS fix"):
        build_map(fixes_of(t, x, y, status=FIX_STATUS["NO_FIX"]), [], CFG)
    with pytest.raises(ValueError, match="no GNSS fixes"):
        build_map([], [], CFG)


def test_origin_defaults_to_the_first_fix():
    tr = Track(3.0, 1.0).lane(9.0)
    t, x, y = tr.sample()
    m = build_map(fixes_of(t, x, y), [], MapConfig(cell=CELL, drum_width=W))
    assert m.frame.to_enu(*ORIGIN)[0] == pytest.approx(-3.0, abs=1e-6)


# --------------------------------------------------------------------------- geo
def test_enu_round_trip_and_distances():
    f = LocalFrame(-33.9, 151.2, 40.0)
    e = np.array([0.0, 12.5, -250.0, 1000.0])
    n = np.array([0.0, -3.0, 80.0, 1000.0])
    lat, lon, h = f.to_geodetic(e, n, 1.5)
    e2, n2, u2 = f.to_enu(lat, lon, h)
    assert np.max(np.abs(e2 - e)) < 1e-6 and np.max(np.abs(n2 - n)) < 1e-6
    assert np.allclose(u2, 1.5, atol=1e-6)
    # 1 m north at the equator is 1 / 110574.3 deg of latitude (meridian radius)
    lat1, _, _ = LocalFrame(0.0, 0.0).to_geodetic(0.0, 1.0)
    assert float(lat1) == pytest.approx(1.0 / 110574.3, rel=1e-5)


def test_utm_known_points():
    e, n, zone, north = utm_from_geodetic(0.0, 3.0)
    assert (zone, north) == (31, True) and e == pytest.approx(500000.0) and n == pytest.approx(0.0)
    # scale on the central meridian is k0 = 0.9996: 1 km of latitude at 45 N
    f = LocalFrame(45.0, 9.0)
    lat, lon, _ = f.to_geodetic([0.0, 0.0], [0.0, 1000.0])
    e, n, zone, _ = utm_from_geodetic(lat, lon)
    assert zone == 32 and (n[1] - n[0]) == pytest.approx(999.6, abs=0.01)
    # 45 N 9 E in zone 32 (central meridian 9 E): easting 500 km, northing = k0 * meridian arc
    assert e[0] == pytest.approx(500000.0, abs=1e-6)
    assert n[0] == pytest.approx(0.9996 * 4984944.378, abs=0.01)
    _, ns, _, north = utm_from_geodetic(-10.0, 20.0)
    assert not north and 8_800_000 < float(ns) < 9_000_000
    assert math.isfinite(float(ns))


def test_truth_recorded_before_site_fields_still_decodes():
    from pathlib import Path

    from roller_twin.bag.convert import deserialize
    from roller_twin.bag.reader import BagReader
    from roller_twin.bag.typestore import TRUTH
    bag = Path(__file__).resolve().parents[1] / "bags" / "twin_pass"
    with BagReader(bag) as r:
        m = next(iter(r.messages(["/twin/truth"])))
        t = deserialize(TRUTH, m.data, r.topics[m.topic].definition)
    assert len(t.ks) > 0 and t.site_x.size == 0 and t.site_y.size == 0


def test_shares_after_each_pass_carry_the_last_value():
    from roller_twin.site.export import coverage_table, shares_at_target
    tr = Track(-2.0, LANES[0]).lane(14.0).lane(-2.0).s_curve(-3.0, LANES[1]).lane(14.0)
    t, x, y = tr.sample()
    # lane 1: pass 1 at 40, pass 2 at 60 MN/m; lane 2 (one pass, after t = 35 s) at 60 MN/m,
    # except x < 6 m where its estimates are invalid
    est = estimates_along(t, lambda tt: 40e6 if tt < 16.0 else 60e6)
    xe = np.interp([(e.stamp_ns - T0_NS) / 1e9 for e in est], t, x)
    ye = np.interp([(e.stamp_ns - T0_NS) / 1e9 for e in est], t, y)
    for e, a, b in zip(est, xe, ye):
        if b > 2.0 and a < 6.0:
            e.valid = False
    m = build_map(fixes_of(t, x, y), est, CFG)
    on = (m.east > 0) & (m.east < 12) & (m.north > 0) & (m.north < 3.5)
    lane1 = on & (m.north < 1.5)
    lane2 = on & (m.north > 2.0)
    assert shares_at_target(m, 50e6, lane1) == [0.0, 1.0, 1.0]   # 3: the overlap row
    # lane 2 cells have one pass: 60 MN/m where valid, no value (never reached) where invalid
    s2 = shares_at_target(m, 50e6, lane2)
    assert s2[0] == s2[1] == s2[2] == pytest.approx(np.mean(m.east[lane2] > 6.0), abs=0.05)
    cov = coverage_table(m, 50e6)
    assert cov["at_target"][2] >= cov["at_target"][1] and set(cov["passes"]) == {1, 2, 3}


def test_rotated_lane_footprint_follows_the_heading():
    """A lane at 30 degrees from east, forward and back: cells well inside the drum band have 2
    passes, cells well outside none (the grid stays east/north)."""
    a = math.radians(30.0)
    u = np.array([math.cos(a), math.sin(a)])
    v = np.array([-u[1], u[0]])
    p0 = np.array([3.0, 2.0])
    tr = Track(*p0)
    tr.line_to(*(p0 + 16.0 * u)).line_to(*p0)
    m = map_of(tr)
    got = counts(m)
    for i in range(-5, 40):
        for j in range(-5, 25):
            c = np.array([(i + 0.5) * CELL, (j + 0.5) * CELL]) - p0
            along, across = c @ u, c @ v
            if not 1.0 < along < 15.0:
                continue
            if abs(across) < W / 2 - 0.1:
                assert got.get((i, j), 0) == 2, (i, j, along, across)
            elif abs(across) > W / 2 + 0.1:
                assert got.get((i, j), 0) == 0, (i, j, along, across)
