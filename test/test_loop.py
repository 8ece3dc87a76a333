"""The in-process closed loop (roller_twin.loop) against the ROS twin, and on its own.

The ROS twin in sim time is deterministic in its ordering (one executor drained after every
chunk: estimator, then the controller's timer, then its estimate callbacks, then the simulator's
command callbacks), so the loop must publish the *same* estimates field by field and the same
commands — which only holds if every command reached the simulator at the same sample.
"""
from __future__ import annotations

import math
import subprocess
import sys
from dataclasses import fields

import numpy as np
import pytest

from roller_twin.loop import BagSink, ClockTick, Collector, LoopConfig, run_loop, twin_sections
from roller_twin.params import ParamError
from roller_twin.report.run_report import compare_estimates, read_run
from roller_twin.streams import ExcitationCommand, StiffnessEstimate


def _sections(duration, strategy, m0e0=None, ks=None):
    over = {"simulator": {"duration": duration}, "controller": {"strategy": strategy}}
    if ks is not None:
        over["simulator"]["soil.profile.ks"] = ks
    if m0e0 is not None:
        over["controller"]["nominal.eccentric_moment"] = m0e0
    return twin_sections(None, overrides=over)


def _run_ros(context, s):
    from roller_twin.nodes.probe import TopicProbe
    from roller_twin.nodes.twin import Twin

    twin = Twin(context=context, simulator={**s["simulator"], "clock": "sim_time"}, estimator=s["estimator"],
                controller=s["controller"])
    live = []
    twin.estimator.on_estimate = live.append
    probe = TopicProbe(context, topics=("command",))
    twin.executor.add_node(probe)
    twin.run()
    applied = twin.simulator.commands
    commands = probe.get("command")
    twin.destroy()
    probe.destroy_node()
    return live, commands, applied


@pytest.mark.parametrize("strategy, m0e0, ks", [("resonance_tracking", None, None),
                                                 ("decoupling_guard", 2.32, 1.1e8)])   # loses contact
def test_loop_publishes_exactly_what_the_ros_twin_publishes(ros_context, strategy, m0e0, ks):
    s = _sections(4.0, strategy, m0e0, ks)
    live, ros_commands, ros_applied = _run_ros(ros_context, s)
    rec = Collector()
    res = run_loop(LoopConfig.from_sections(s["simulator"], s["estimator"], s["controller"]), on_message=rec)
    # same estimates, every field bit for bit (NaN = NaN), in the same order
    same, compared, diffs = compare_estimates(live, rec.estimates)
    assert len(live) == len(rec.estimates) >= 90 and same == compared, diffs
    # the controller moved the excitation (else the test would not exercise the loop)
    channel = "frequency" if strategy == "resonance_tracking" else "eccentric_moment"
    values = [getattr(c, channel) for c in rec.commands]
    assert max(values) - min(values) > (2.0 if channel == "frequency" else 0.3)
    # the same commands reached the simulator (the probe may miss none: reliable, depth 10 per chunk)
    assert res.commands_applied == ros_applied
    key = [(c.stamp_ns, c.frequency, c.eccentric_moment) for c in rec.commands]
    assert [(c.stamp_ns, c.frequency, c.eccentric_moment) for c in ros_commands] == key


def test_loop_and_demo_engine_loop_run_without_rclpy(tmp_path):
    code = ("import sys\n"
            "from roller_twin.loop import LoopConfig, run_loop\n"
            "r = run_loop(LoopConfig.from_files(None, duration=0.5))\n"
            "assert r.samples == 1000 and r.messages == 20, r\n"
            "from roller_twin.cli.demo import run_demo\n"
            f"d = run_demo(duration=1.0, bag={str(tmp_path / 'bag')!r}, out={str(tmp_path / 'out')!r}, quiet=True, "
            "engine='loop')\n"
            "assert d['live_compared'] >= 20 and d['live_identical'] == d['live_compared'], d\n"
            "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('rclpy', 'rosidl_runtime_py', "
            "'roller_twin_msgs', 'rcl_interfaces'))\n"
            "print('ROS:', bad)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ROS: []"
    # the demo's report and plots from the loop's bag
    assert "| ks |" in (tmp_path / "out" / "report.md").read_text()
    assert (tmp_path / "out" / "run.png").read_bytes()[:4] == b"\x89PNG"


def _key(e: StiffnessEstimate):
    return tuple("nan" if isinstance(getattr(e, f.name), float) and math.isnan(getattr(e, f.name))
                 else getattr(e, f.name) for f in fields(e))


def test_loop_is_deterministic_per_seed_and_seeds_matter():
    def run(seed):
        s = _sections(2.0, "resonance_tracking")
        s["simulator"]["soil.profile.random.seed"] = seed
        rec = Collector()
        run_loop(LoopConfig.from_sections(**s), on_message=rec)
        return rec

    a, b, c = run(7), run(7), run(8)
    assert [_key(e) for e in a.estimates] == [_key(e) for e in b.estimates]
    assert [(x.frequency, x.eccentric_moment) for x in a.commands] == [(x.frequency, x.eccentric_moment)
                                                                       for x in b.commands]
    ks_a = np.concatenate([t.ks for t in a.truth])
    assert np.array_equal(ks_a, np.concatenate([t.ks for t in b.truth]))
    assert not np.array_equal(ks_a, np.concatenate([t.ks for t in c.truth]))   # another soil field


def test_message_semantics_blocks_clock_timer_and_rate_limits():
    s = _sections(2.0, "resonance_tracking")
    seen = []
    res = run_loop(LoopConfig.from_sections(**s), on_message=lambda topic, rec, ns: seen.append((topic, rec, ns)))
    vib = [r for t, r, _ in seen if t == "/roller/vibration"]
    assert len(vib) == 80 and all(len(v) == 50 for v in vib)                  # 50-sample blocks, 2 kHz
    assert [v.first_index for v in vib] == list(range(0, 4000, 50))
    clock = [r.stamp_ns for t, r, _ in seen if t == "/clock"]
    assert clock[0] == 1 and clock[1:] == [25_000_000 * k for k in range(1, 81)]   # end of each chunk
    # every message is received at the clock published before it; estimates are stamped at the
    # end of their interval and published as soon as the samples after it have arrived
    last_clock = None
    for topic, rec, ns in seen:
        if topic == "/clock":
            last_clock = rec.stamp_ns
        assert ns == last_clock
        if topic == "/roller/soil_stiffness":
            assert rec.stamp_ns == (rec.first_sample_index + rec.sample_count) * 500_000
            assert last_clock - 100_000_000 < rec.stamp_ns <= last_clock
    commands = [(r, ns) for t, r, ns in seen if t == "/roller/excitation_command"]
    estimates = [r for t, r, _ in seen if t == "/roller/soil_stiffness"]
    # commands: one per estimate plus one every 1/command_rate = 50 ms (the timer)
    assert len(commands) == len(estimates) + 2.0 / 0.05 and res.commands == len(commands)
    t = np.array([c.stamp_ns for c, _ in commands]) * 1e-9
    f = np.array([c.frequency for c, _ in commands])
    assert np.all(np.diff(t) >= 0) and np.all(np.abs(np.diff(f)) <= 2.0 * np.diff(t) + 1e-9)   # 2 Hz/s
    # the actuator follows within its own slew limit (5 Hz/s): the applied frequency per sample
    applied = np.concatenate([v.excitation_frequency for v in vib])
    assert np.all(np.abs(np.diff(applied)) <= 5.0 / 2000 + 1e-12)
    assert applied[0] == 30.0 and applied[-1] < 29.0


def test_bag_sink_records_what_the_twin_records_and_replay_reproduces_it(tmp_path):
    from roller_twin.bag.replay import estimate_bag

    s = _sections(2.0, "resonance_tracking")
    rec = Collector()
    with BagSink(tmp_path / "bag") as sink:
        run_loop(LoopConfig.from_sections(**s), on_message=[sink, rec])
    run = read_run(tmp_path / "bag")
    assert not run.problems
    assert len(run.vibration) == 80 and len(run.truth) == 80
    assert [_key(e) for e in run.estimates] == [_key(e) for e in rec.estimates]
    assert [(c.frequency, c.eccentric_moment) for c in run.commands] == [(c.frequency, c.eccentric_moment)
                                                                         for c in rec.commands]
    replayed = estimate_bag(tmp_path / "bag")
    same, compared, _ = compare_estimates(rec.estimates, replayed)
    assert compared == len(rec.estimates) and same == compared
    with pytest.raises(OSError, match="exists already"):
        BagSink(tmp_path / "bag")


def test_extra_publishers_run_every_chunk_and_are_recorded(tmp_path):
    s = _sections(1.0, "fixed")
    calls = []

    def gnss(loop, now_ns):
        calls.append((now_ns, loop.simulator.state()["travel_distance"]))
        return [("/roller/target", ExcitationCommand(now_ns, 31.0, 1.0))]

    with BagSink(tmp_path / "bag") as sink:
        run_loop(LoopConfig.from_sections(**s), on_message=sink, publishers=[gnss])
    assert len(calls) == 40 and calls[-1] == (1_000_000_000, pytest.approx(1.0))
    from roller_twin.bag.reader import BagReader
    with BagReader(tmp_path / "bag") as reader:
        assert "/roller/target" in reader.topics and "/clock" in reader.topics


def test_run_loop_finishes_the_bag_sinks_it_was_given(tmp_path):
    """Issue 22: a BagSink handed to run_loop without ``with`` (the README's first snippet) must
    not stay DIR.partial; inside ``with`` the second close is harmless; a failed run leaves
    nothing; a rerun with overwrite replaces the bag."""
    cfg = LoopConfig.from_sections(**_sections(0.5, "fixed"))
    rec = Collector()
    res = run_loop(cfg, on_message=[rec, BagSink(tmp_path / "bag")])
    assert (tmp_path / "bag" / "bag_0.mcap").is_file() and not (tmp_path / "bag.partial").exists()
    assert len(read_run(tmp_path / "bag").vibration) == res.messages == 20
    with BagSink(tmp_path / "bag", overwrite=True) as sink:       # rerun: replaced, closed once
        run_loop(cfg, on_message=sink)
        assert sink.close() == tmp_path / "bag"
    assert len(read_run(tmp_path / "bag").estimates) == len(rec.estimates) > 0
    with pytest.raises(OSError, match="closed already"):          # one sink per run
        run_loop(cfg, on_message=sink)

    def boom(loop, now_ns):
        raise RuntimeError("boom")

    with pytest.raises(RuntimeError, match="boom"):
        run_loop(cfg, on_message=BagSink(tmp_path / "failed"), publishers=[boom])
    assert not (tmp_path / "failed").exists() and not (tmp_path / "failed.partial").exists()
    stopped = BagSink(tmp_path / "stopped")
    res = run_loop(cfg, on_message=stopped, stop=lambda: True)     # stopped early: what ran is kept
    assert res.messages == 1 and len(read_run(tmp_path / "stopped").vibration) == 1


def test_loop_config_validates_like_the_parameter_files():
    with pytest.raises(ParamError) as info:
        LoopConfig.from_sections({"scenario": "dd138_sand_bed", "machine.drum_mass": -5.0},
                                 {"window.cycles": 0}, {"strategy": "bogus", "no_such": 1})
    text = str(info.value)
    assert "simulator: machine.drum_mass = -5 kg: must be > 0" in text
    assert "estimator: window.cycles" in text and "controller: strategy = 'bogus'" in text
    assert "controller: unknown parameter 'no_such'" in text
    with pytest.raises(ParamError, match="duration"):
        LoopConfig.from_sections({"scenario": "dd138_sand_bed", "duration": 0.0}, {}, {})
    # the demo's rule: the controller's nominal excitation is where the actuator starts
    cfg = LoopConfig.from_files(None, duration=1.0, overrides={"controller": {"nominal.frequency": 27.0}})
    assert cfg.simulator["actuator.frequency"] == 27.0 == cfg.controller["nominal.frequency"]
    assert cfg.simulator["actuator.eccentric_moment"] == 0.98   # config/demo.yaml over the scenario's 2.32
    assert isinstance(ClockTick(1), ClockTick)


def test_site_scenario_loop_equals_ros_twin_fixes_included(ros_context):
    from roller_twin.nodes.twin import Twin

    s = twin_sections(None, "site_lift", overrides={"simulator": {"duration": 3.0}})
    twin = Twin(context=ros_context, simulator={**s["simulator"], "clock": "sim_time"}, estimator=s["estimator"],
                controller=s["controller"])
    live = []
    twin.estimator.on_estimate = live.append
    twin.run()
    ros_fixes = twin.simulator.fixes
    twin.destroy()
    rec = Collector()
    run_loop(LoopConfig.from_sections(**s), on_message=rec)
    fixes = [r for t, r, _ in rec.other if t == "/roller/fix"]
    assert len(fixes) == ros_fixes == 30                      # 10 Hz RTK fixes, as the node publishes them
    assert all(f.stamp_ns <= ns for (t, f, ns) in rec.other if t == "/roller/fix")
    same, compared, diffs = compare_estimates(live, rec.estimates)
    assert len(live) == len(rec.estimates) > 60 and same == compared, diffs
