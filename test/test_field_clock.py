"""A calendar epoch for simulated time (issue 24 §2): ``clock_start`` dates every stamp, /clock,
fix, map time and Veta export, and changes no result: the estimator works on sample indices and
the controller on time since the origin, so a run with ``clock_start`` gives the estimates and
commands of the run without it, value for value (float seconds of 1.7e9 would lose the last
bits: the old absolute time base changed 122 of 124 estimates of this run)."""
from __future__ import annotations

import csv
import math
from dataclasses import astuple, replace

import pytest

from roller_twin.bag.metadata import read_bag_metadata
from roller_twin.bag.reader import BagReader
from roller_twin.cli.main import main
from roller_twin.loop import BagSink, Collector, LoopConfig, run_loop, twin_sections
from roller_twin.params import ParamError
from roller_twin.utc import format_utc, parse_utc

START = "2026-06-15T06:30:00Z"
T0 = parse_utc(START)


def test_utc_text_and_nanoseconds():
    assert T0 == 1_781_505_000 * 10**9                      # date -u -d 2026-06-15T06:30:00Z +%s
    assert parse_utc("2026-06-15T08:30:00.000000001+02:00") == T0 + 1
    assert parse_utc("2026-06-15 06:30") == T0 and parse_utc("2026-06-15") == T0 - 23_400 * 10**9
    assert format_utc(T0 + 50_000_000) == "2026-06-15T06:30:00.050Z"
    assert format_utc(T0 + 1, 9) == "2026-06-15T06:30:00.000000001Z"
    for bad in ("15.06.2026", "2026-13-01T00:00Z", "2026-06-15T25:00Z"):
        with pytest.raises(ValueError):
            parse_utc(bad)
    with pytest.raises(ParamError, match="clock_start = 'tomorrow': must be an ISO 8601"):
        LoopConfig.from_files(None, duration=1.0, overrides={"simulator": {"clock_start": "tomorrow"}})


def _run(clock_start, scenario="dd138_sand_bed", duration=4.0, sinks=()):
    cfg = LoopConfig.from_files(None, scenario, duration=duration,
                                overrides={"simulator": {"clock_start": clock_start}})
    rec = Collector()
    run_loop(cfg, on_message=[rec, *sinks])
    return rec


def _same(a, b) -> bool:
    return all(x == y or (isinstance(x, float) and math.isnan(x) and math.isnan(y))
               for x, y in zip(astuple(a), astuple(b)))


def test_results_do_not_depend_on_the_epoch():
    plain, dated = _run(""), _run(START)
    assert len(dated.estimates) == len(plain.estimates) > 100
    assert all(_same(replace(e, stamp_ns=e.stamp_ns - T0), p) for e, p in zip(dated.estimates, plain.estimates))
    assert len(dated.commands) == len(plain.commands) > 100
    assert [(c.stamp_ns - T0, c.frequency, c.eccentric_moment) for c in dated.commands] == \
        [(c.stamp_ns, c.frequency, c.eccentric_moment) for c in plain.commands]
    assert len({c.frequency for c in plain.commands}) > 10        # resonance tracking moved it
    assert dated.vibration[0].stamp_ns == T0 and dated.truth[0].stamp_ns == T0


def test_site_job_bag_map_and_veta_export_carry_the_date(tmp_path, capsys):
    bag = tmp_path / "job"
    with BagSink(bag) as sink:
        _run(START, "site_lift", 3.0, [sink])                     # site_lift's own clock_start
    with BagReader(bag) as r:
        msgs = list(r.messages())
    clock = [m for m in msgs if m.topic == "/clock"]
    assert clock[0].log_time == T0 and all(T0 <= m.log_time <= T0 + 3 * 10**9 for m in msgs)
    md = read_bag_metadata(bag)
    assert md.nodes()["simulator"]["clock_start"] == START and md.nodes()["simulator"]["scenario"] == "site_lift"
    assert main(["map", str(bag), "-o", str(tmp_path / "m")]) == 0
    rows = [r for r in (tmp_path / "m" / "points_veta.csv").read_text().splitlines() if not r.startswith("#")]
    stamps = [r["timestamp"] for r in csv.DictReader(rows)]
    assert stamps[0].startswith("2026-06-15T06:30:0") and stamps[-1] < "2026-06-15T06:30:03.001Z"
    cells = list(csv.DictReader((tmp_path / "m" / "cells.csv").open()))
    assert all(T0 / 1e9 <= float(c["last_time_s"]) <= T0 / 1e9 + 3 for c in cells if c["last_time_s"])
    assert main(["info", str(bag)]) == 0
    assert f"start       {format_utc(T0)}" in capsys.readouterr().out


def test_ros_twin_with_clock_start_equals_the_loop_and_records_its_parameters(ros_context, tmp_path):
    """The one-process ROS twin on clock_start: the loop's estimates and commands exactly, a bag
    stamped from clock_start, and every node's parameters in its metadata record."""
    from roller_twin.nodes.probe import TopicProbe
    from roller_twin.nodes.simulator import recording
    from roller_twin.nodes.twin import Twin

    s = twin_sections(None, overrides={"simulator": {"duration": 3.0, "clock_start": START}})
    twin = Twin(context=ros_context, simulator={**s["simulator"], "clock": "sim_time"}, estimator=s["estimator"],
                controller=s["controller"])
    live = []
    twin.estimator.on_estimate = live.append
    probe = TopicProbe(ros_context, topics=("command",))
    twin.executor.add_node(probe)
    with recording(twin.estimator, tmp_path / "rec", ("/roller/vibration", "/roller/soil_stiffness", "/clock")):
        twin.run()
    commands = probe.get("command")
    twin.destroy()
    probe.destroy_node()
    rec = Collector()
    run_loop(LoopConfig.from_sections(s["simulator"], s["estimator"], s["controller"]), on_message=rec)
    assert len(live) == len(rec.estimates) > 60 and all(_same(a, b) for a, b in zip(live, rec.estimates))
    assert [(c.stamp_ns, c.frequency, c.eccentric_moment) for c in commands] == \
        [(c.stamp_ns, c.frequency, c.eccentric_moment) for c in rec.commands]
    with BagReader(tmp_path / "rec") as r:
        assert r.start_ns >= T0 and r.end_ns <= T0 + 4 * 10**9
    nodes = read_bag_metadata(tmp_path / "rec").nodes()
    assert {"simulator", "estimator", "controller"} <= set(nodes)
    assert nodes["simulator"]["clock_start"] == START and nodes["controller"]["strategy"] == "resonance_tracking"
