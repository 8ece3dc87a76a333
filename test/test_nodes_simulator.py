"""Simulator node: sensor-rate publishing without gaps (per-sample and block modes, real and
simulated time), commands through the actuator limits, parameters and scenarios, bad input.

Each test runs in its own rclpy Contexts on its own ROS domain (loopback discovery only); the
probe listens from a separate context, as another process would."""
import math
import time

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
pytest.importorskip("roller_twin_msgs.msg")

from roller_twin.nodes.common import make_executor  # noqa: E402
from roller_twin.nodes.probe import SpinThread, TopicProbe, isolated_domain  # noqa: E402
from roller_twin.closed_loop.scenario import SIMULATOR_PARAMS, load_scenario, scenario_dir  # noqa: E402
from roller_twin.nodes.simulator import SimulatorNode, main  # noqa: E402
from roller_twin.params import load_param_file, validate  # noqa: E402
from roller_twin.streams import ExcitationCommand  # noqa: E402


def _start(ros, sim_defaults, topics=("vibration", "truth"), probe_executor="single"):
    sim_ctx, probe_ctx = ros(), ros()
    sim = SimulatorNode(context=sim_ctx, defaults=sim_defaults)
    probe = TopicProbe(context=probe_ctx, topics=topics)
    pex = make_executor(probe_executor, probe_ctx)
    pex.add_node(probe)
    spinner = SpinThread(pex)
    sex = make_executor("single", sim_ctx)
    sex.add_node(sim)
    # both ends matched (writer sees the reader and the reader sees the writer), else the first
    # samples can be dropped by a half-matched reader
    assert probe.wait_for(lambda: sim.vib_pub.get_subscription_count() > 0
                          and all(s.get_publisher_count() > 0 for s in probe._subs if s.topic_name == "/roller/vibration"),
                          10.0), "no discovery"
    time.sleep(0.2)
    return sim, sex, probe, spinner


def _check_contiguous(blocks, spm, total):
    first = np.array([b.first_index for b in blocks])
    sizes = np.array([len(b) for b in blocks])
    assert first[0] == 0 and np.all(sizes == spm)
    assert np.array_equal(first, np.arange(0, total, spm))  # no gap, no duplicate, in order


# wall-clock real-time test on a shared 2-core machine: one rerun if the machine was busy
# (a real regression fails both runs)
@pytest.mark.flaky(reruns=1)
@pytest.mark.parametrize("spm", [1, 50])
def test_real_time_publishes_at_the_sample_rate_without_gaps(ros, spm):
    # per sample: 2000 messages/s into a probe in this same process (GIL shared with the
    # publisher): the probe uses the EventsExecutor and the truth topic is left out
    duration, fs = 1.0, 2000.0
    truth_on = spm > 1
    sim, sex, probe, spinner = _start(ros, {"clock": "real_time", "samples_per_message": spm,
                                            "duration": duration, "sample_rate": fs, "publish_truth": truth_on},
                                      probe_executor="single" if truth_on else "events")
    import gc
    gc.collect()  # not the garbage of earlier tests in this process: a full collection pauses
    gc.disable()  # every thread of it for 100+ ms
    try:
        sim.run(sex)
    finally:
        gc.enable()
    key = "truth" if truth_on else "vibration"
    probe.wait_for(lambda: len(probe.records[key]) >= duration * fs / spm, 5.0)
    spinner.stop()
    recv = probe.records["vibration"]
    blocks = [r for _, _, r in recv]
    _check_contiguous(blocks, spm, int(duration * fs))
    if truth_on:
        truth = probe.get("truth")
        assert [t.first_index for t in truth] == [b.first_index for b in blocks]
    # stamps: sample k of message i at t0 + (first_index + k) / fs, exactly on the sensor clock
    stamps = np.array([b.stamp_ns for b in blocks])
    assert np.all(np.diff(stamps) == int(spm * 1e9 / fs))
    assert stamps[0] == sim.start_time_ns, (stamps[:3], sim.start_time_ns, sim.sim.start_time_ns)
    # paced by the wall clock: the messages arrive over ~1 s, at the configured message rate
    # (the publisher's lateness behind each message's due time t0 + (last sample) / fs is the
    # rate/jitter measure; receipt times in this process are bunched by the GIL)
    wall = np.array([t for t, _, _ in recv])
    assert wall[-1] - wall[0] == pytest.approx(duration - spm / fs, abs=0.2)
    assert sim.wall_end - sim.wall_start == pytest.approx(duration, abs=0.15)
    level, message, diag = sim.diagnostics()
    assert diag["samples"] == int(duration * fs) and diag["messages"] == len(blocks)
    # publishing lateness behind the sensor clock (loose bounds: a shared 2-core machine; the
    # benchmark bench/bench_nodes.py measures it across processes)
    if truth_on:
        assert diag["lateness_p50_ms"] < 5.0 and diag["lateness_p99_ms"] < 50.0, diag
    else:  # the in-process probe takes 2000 callbacks/s from the publisher's GIL: only bounded
        assert diag["lateness_max_ms"] < 150.0, diag


def test_sim_time_publishes_clock_and_runs_faster_than_real_time(ros):
    duration = 3.0
    sim, sex, probe, spinner = _start(ros, {"clock": "sim_time", "samples_per_message": 20,
                                            "duration": duration, "sim_time.max_lead": 0.0},
                                      topics=("vibration", "clock"))
    t0 = time.monotonic()
    sim.run(sex)
    wall = time.monotonic() - t0
    probe.wait_for(lambda: len(probe.records["vibration"]) >= 300, 5.0)
    spinner.stop()
    _check_contiguous(probe.get("vibration"), 20, 6000)
    clock = np.array(probe.get("clock"))
    assert np.all(np.diff(clock) > 0) and clock[-1] == 3_000_000_000
    assert probe.get("vibration")[0].stamp_ns == 0  # simulated time starts at 0
    assert wall < duration  # faster than real time (typically 10-30x)


def test_commands_go_through_the_actuator_limits(ros):
    """A step command to 36 Hz / 1.6 kg*m ramps at the actuator's 5 Hz/s and 0.5 kg*m/s;
    a command beyond the bounds is clamped to them, a NaN one rejected."""
    sim, sex, probe, spinner = _start(ros, {"clock": "sim_time", "samples_per_message": 20, "duration": 4.0,
                                            "sim_time.max_lead": 0.0, "sim_time.real_time_factor": 4.0,
                                            "actuator.frequency_max": 40.0})
    assert probe.wait_for(lambda: sim.cmd_sub.get_publisher_count() > 0, 10.0)

    def send_when_running():
        probe.wait_for(lambda: len(probe.records["vibration"]) > 0, 10.0)
        probe.publish_command(ExcitationCommand(0, math.nan, 1.0))  # rejected
        probe.publish_command(ExcitationCommand(0, 36.0, 1.6))
        probe.wait_for(lambda: probe.records["vibration"] and probe.records["vibration"][-1][2].stamp_ns > 2.5e9, 10.0)
        probe.publish_command(ExcitationCommand(0, 90.0, 1.6))  # clamped to 40 Hz

    import threading
    th = threading.Thread(target=send_when_running)
    th.start()
    sim.run(sex)
    th.join()
    probe.wait_for(lambda: len(probe.records["vibration"]) >= 400, 5.0)
    spinner.stop()
    blocks = probe.get("vibration")
    f = np.concatenate([b.excitation_frequency for b in blocks])
    me = np.array([b.eccentric_moment for b in blocks])
    t = np.arange(len(f)) / 2000.0
    assert sim.commands_rejected == 1 and sim.commands == 2
    assert np.all(np.abs(np.diff(f)) <= 5.0 / 2000.0 + 1e-9)      # frequency slew 5 Hz/s
    assert np.all(np.abs(np.diff(me)) <= 0.5 * 0.01 + 1e-9)        # 0.5 kg*m/s per 10 ms block
    rising = np.flatnonzero(f > 30.0 + 1e-9)
    t_start = t[rising[0]]
    assert f[np.searchsorted(t, t_start + 1.0)] == pytest.approx(35.0, abs=0.01)  # 5 Hz in 1 s
    assert np.any(np.isclose(f, 36.0)) and f.max() == pytest.approx(40.0) and f.max() <= 40.0
    assert me[-1] == pytest.approx(1.6)


def test_bad_parameters_exit_nonzero_with_a_clear_message(capfd, monkeypatch):
    monkeypatch.setenv("ROS_DOMAIN_ID", str(isolated_domain()))
    rc = main(["simulator", "--ros-args", "-p", "sample_rate:=-5.0", "-p", "soil.profile.type:=clay",
               "-p", "samples_per_mesage:=2"])
    err = capfd.readouterr().err
    assert rc != 0
    assert "sample_rate = -5" in err and "soil.profile.type = 'clay'" in err
    assert "unknown parameter 'samples_per_mesage'" in err
    assert "Traceback" not in err
    rc = main(["simulator", "--ros-args", "-p", "scenario:=/nonexistent/scenario.yaml"])
    err = capfd.readouterr().err
    assert rc != 0 and "cannot read parameter file" in err and "Traceback" not in err


def test_config_file_lists_every_default_and_scenarios_validate():
    import pathlib
    cfg = pathlib.Path(__file__).resolve().parents[1] / "config" / "simulator.yaml"
    from roller_twin.closed_loop.scenario import SCENARIO_PARAM
    specs = SIMULATOR_PARAMS + (SCENARIO_PARAM,)
    assert load_param_file(cfg, "simulator", specs, required=True) == validate(specs, {})
    files = sorted(scenario_dir().glob("*.yaml"))
    assert any(f.stem == "dd138_sand_bed" for f in files)
    for f in files:
        values = load_scenario(f)
        assert values  # non-empty and valid
    bed = load_scenario("dd138_sand_bed")
    assert bed["travel_speed"] == 1.0 and bed["duration"] == 100.0


def test_scenario_parameter_sets_defaults_and_ros_overrides_win(ros):
    ctx = ros()
    from rclpy.parameter import Parameter
    node = SimulatorNode(context=ctx, defaults={"scenario": "dd138_sand_bed"},
                         parameter_overrides=[Parameter("travel_speed", Parameter.Type.DOUBLE, 0.5)])
    assert node.values["soil.profile.type"] == "patches"      # from the scenario
    assert node.values["travel_speed"] == 0.5                  # ROS override beats the scenario
    d = node.describe_parameter("sample_rate")
    assert "Hz" in d.description and d.floating_point_range[0].from_value == 100.0
    node.destroy_node()
