"""Time ranges (issue 24 §2): --start/--end as seconds from the bag's start or ISO 8601 UTC on
replay, replay-many, map (and info, in test_field_info): only the samples / fixes / estimates
stamped in [start, end) are used."""
from __future__ import annotations

import csv

import numpy as np
import pytest

from roller_twin.bag.metadata import read_bag_metadata
from roller_twin.bag.timerange import TimeRange, cut_block
from roller_twin.bag.writer import BagWriter
from roller_twin.batch.replay_many import ReplayOptions, replay_one
from roller_twin.cli.main import main
from roller_twin.streams import VibrationBlock
from roller_twin.utc import format_utc
from site_tracks import ORIGIN, T0_NS, Track, estimates_along, fixes_of

REPO = __import__("pathlib").Path(__file__).resolve().parents[1]
BAG = REPO / "bags" / "twin_steady"            # samples from 2026-01-01T00:00:00Z, first log time 0.05 s
T0 = 1_767_225_600 * 10**9
FS = 2000.0


def test_cut_block_keeps_the_samples_in_the_range():
    b = VibrationBlock(T0, 100, FS, 0.98, drum_acceleration=np.arange(10.0), frame_acceleration=np.arange(10.0),
                       eccentric_angle=np.zeros(10), excitation_frequency=np.full(10, 30.0))
    c = cut_block(b, T0 + 1_000_000, T0 + 3_500_000)            # samples 2..6 (0.5 ms apart)
    assert c.first_index == 102 and c.stamp_ns == T0 + 1_000_000 and list(c.drum_acceleration) == [2, 3, 4, 5, 6]
    assert len(c.contact_force) == 0 and cut_block(b, None, None) is b and cut_block(b, T0 + 10**9, None) is None


def rows(path):
    return list(csv.DictReader(open(path)))


def test_replay_range_in_seconds_or_iso(tmp_path, capsys):
    assert main(["replay", str(BAG), "--start", "2", "--end", "5", "--csv", str(tmp_path / "s.csv")]) == 0
    assert "replayed from 2026-01-01T00:00:02.050Z (2 s) to 2026-01-01T00:00:05.050Z (5 s)" in capsys.readouterr().out
    lo, hi = T0 + 2_050_000_000, T0 + 5_050_000_000
    est = rows(tmp_path / "s.csv")
    assert 85 <= len(est) <= 90                                     # 3 s at 30 Hz
    for e in est:
        first = T0 + int(e["first_sample_index"]) * 10**9 // 2000
        assert lo <= first and first + int(e["sample_count"]) * 10**9 // 2000 <= hi
    assert main(["replay", str(BAG), "--start", format_utc(lo, 9), "--end", "2026-01-01T00:00:05.05Z",
                 "--csv", str(tmp_path / "i.csv")]) == 0
    assert (tmp_path / "i.csv").read_text() == (tmp_path / "s.csv").read_text()
    # replay-many's task: the same range per bag
    row = replay_one({"bag": "b", "input": str(BAG), "output": str(tmp_path / "many"), "part": str(tmp_path / "p"),
                      "options": ReplayOptions(time_range=TimeRange.parse("2", "5"))})
    assert row["status"] == "ok" and row["estimates"] == len(est)
    md = read_bag_metadata(tmp_path / "many")
    assert md.made_by == "roller-twin replay-many" and md.estimator()["window.cycles"] == 1 and "range" in md.input


def test_bad_ranges(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["replay", str(BAG), "--start", "yesterday"])
    assert exit_.value.code == 2 and "not an ISO 8601" in capsys.readouterr().err
    assert main(["replay", str(BAG), "--start", "5", "--end", "2"]) == 1
    assert "is not after --start" in capsys.readouterr().err
    assert main(["replay", str(BAG), "--start", "100"]) == 1          # the bag is 10 s long
    assert "no samples from 2026-01-01T00:01:40.050Z" in capsys.readouterr().err


def test_map_range(tmp_path, capsys):
    t, x, y = Track(0.0, 1.0).lane(20.0).sample()
    est = estimates_along(t, lambda s: 50e6)
    with BagWriter(tmp_path / "lane") as w:
        for f in fixes_of(t, x, y):
            w.write_record("/roller/fix", f)
        for e in est:
            w.write_record("/roller/soil_stiffness", e)
    # the bag starts at its first fix, T0_NS: estimates stamped in [5 s, 10 s)
    assert main(["map", str(tmp_path / "lane"), "-o", str(tmp_path / "m"), "--start", "5",
                 "--end", format_utc(T0_NS + 10 * 10**9), "--origin", f"{ORIGIN[0]},{ORIGIN[1]}"]) == 0
    text = (tmp_path / "m" / "points_veta.csv").read_text().splitlines()
    got = [r["timestamp"] for r in csv.DictReader([ln for ln in text if not ln.startswith("#")])]
    want = [e for e in est if T0_NS + 5 * 10**9 <= e.stamp_ns < T0_NS + 10 * 10**9]
    assert len(got) >= len(want) - 3 and got[0] >= format_utc(T0_NS + 5 * 10**9) and got[-1] < format_utc(T0_NS + 10**10)
    cells = rows(tmp_path / "m" / "cells.csv")
    east = [float(c["easting_m"]) for c in cells]
    assert 4.5 < min(east) < 5.5 and 9.5 < max(east) < 10.5              # 1 m/s from x = 0: 5 m .. 10 m
