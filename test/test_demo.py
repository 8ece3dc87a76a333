"""The demo's code path on a shortened scenario: closed loop in simulated time, recorded,
replayed offline, reported — and the report's numbers agree with the bags."""
from __future__ import annotations

import csv

import pytest

from roller_twin.cli.demo import list_scenarios, run_demo
from roller_twin.cli.main import main
from roller_twin.report.run_report import read_estimates, read_run


def test_demo_short_pass(tmp_path, ros_context):
    res = run_demo(duration=3.0, bag=tmp_path / "bag", out=tmp_path / "out", quiet=True, context=ros_context)
    # the run was recorded with every twin topic
    run = read_run(res["bag"])
    assert len(run.vibration) == 120 and sum(len(b) for b in run.vibration) == 6000   # 3 s at 2 kHz, 50/msg
    assert len(run.truth) == 120 and run.commands and run.estimates
    assert not run.problems
    # the controller did its job within the envelope (resonance tracking from 30 Hz, low m0e0)
    assert all(20.0 <= c.frequency <= 40.0 and 0.0 <= c.eccentric_moment <= 2.32 for c in run.commands)
    # the offline replay reproduces the live estimator bit for bit
    replayed = read_estimates(res["replay_bag"])
    assert res["live_compared"] >= 60 and res["live_identical"] == res["live_compared"]
    assert len(replayed) in (len(run.estimates), len(run.estimates) + 1)
    # the report: tables, plots, CSVs
    text = res["report"].read_text()
    for row in ("| ks |", "| ks_regression |", "| ks_harmonic |", "lost samples (gaps) | 0 (0)",
                "excitation frequency commanded"):
        assert row in text, row
    assert res["png"].read_bytes()[:4] == b"\x89PNG"
    with open(res["csv"]) as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(replayed) and {"ks", "cs", "valid", "cmv", "phase_lag"} <= set(rows[0])
    # and the published ks is accurate against the truth
    assert res["metrics"].methods[0].count >= 20
    assert res["ks_mape_pct"] < 6.0
    # one real-time factor, the simulator's (simulated s / wall s of its loop), start-up apart
    assert 0 < res["loop_wall_s"] < res["run_wall_s"]
    assert res["realtime_factor"] == pytest.approx(3.0 / res["loop_wall_s"])
    assert f"3 s simulated in {res['loop_wall_s']:.1f} s ({res['realtime_factor']:.1f}x real time)" in text


def test_demo_lists_scenarios_and_rejects_unknown_ones(capsys):
    assert "dd138_sand_bed" in list_scenarios() and "site_lift" in list_scenarios()
    assert main(["demo", "--list"]) == 0
    listed = capsys.readouterr()
    # the names demo runs as a pass; the site scenarios named apart, with the command that runs them
    assert listed.out.split() == [n for n in list_scenarios() if n != "site_lift"]
    assert "site_lift" in listed.err and "roller-twin site" in listed.err
    assert main(["demo", "--scenario", "site_lift", "--quiet"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "roller-twin site site_lift -o DIR" in err[0]
    assert main(["demo", "--scenario", "no_such_bed", "--quiet"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no_such_bed" in err[0]


@pytest.mark.parametrize("name", list_scenarios())
def test_every_shipped_scenario_builds_a_running_simulator(name):
    import numpy as np

    from roller_twin.closed_loop.scenario import SIMULATOR_PARAMS, build_simulator, load_scenario, run_duration
    from roller_twin.params import validate

    values = validate(SIMULATOR_PARAMS, load_scenario(name))
    # finite: a duration, or a site's pass plan (duration 0 = the plan's duration)
    assert (values["duration"] > 0 or values["site.enabled"]) and values["travel_speed"] > 0
    sim = build_simulator(values)
    assert run_duration(values, sim) > 0
    vib, truth = sim.advance(200)
    assert np.isfinite(vib.drum_acceleration).all() and np.isfinite(truth.ks).all()
    assert (truth.ks > 1e6).all() and (truth.ks < 1e9).all()
