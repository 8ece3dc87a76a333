"""Controller and twin nodes: parameters declared with descriptions and ranges, run-time changes
validated as a whole and applied bumplessly, bad values rejected with the reason; the twin's
command line (`--record`, parameters shared by its three nodes) end to end."""
import math

import pytest

rclpy = pytest.importorskip("rclpy")
pytest.importorskip("roller_twin_msgs.msg")

from rclpy.parameter import Parameter  # noqa: E402

from roller_twin.nodes.controller import ControllerNode, main as controller_main  # noqa: E402
from roller_twin.nodes.probe import isolated_domain  # noqa: E402
from roller_twin.nodes.twin import main as twin_main  # noqa: E402
from roller_twin.streams import StiffnessEstimate  # noqa: E402


@pytest.fixture
def context():
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=isolated_domain())
    yield ctx
    if ctx.ok():
        rclpy.shutdown(context=ctx)


def test_parameters_have_descriptors_and_run_time_changes_are_validated(context):
    node = ControllerNode(context=context, parameter_overrides=[
        Parameter("strategy", Parameter.Type.STRING, "resonance_tracking")])
    d = node.describe_parameter("envelope.frequency_rate")
    assert "Hz/s" in d.description and d.floating_point_range[0].to_value == 100.0
    assert d.additional_constraints == "> 0 and <= 100"
    ctl = node.controller
    assert ctl.config.strategy == "resonance_tracking"
    for k in range(30):  # some history: the command moves down (lag 140 deg > 100 deg)
        t = 1.0 + k / 30
        ctl.update(t, StiffnessEstimate(stamp_ns=int(t * 1e9), phase_lag=math.radians(140.0)))
    before = ctl.command
    # a bad value is rejected with the validator's message, nothing changes
    res = node.set_parameters([Parameter("envelope.frequency_max", Parameter.Type.DOUBLE, 10.0)])
    assert not res[0].successful and "envelope.frequency_min = 20" in res[0].reason
    assert ctl.config.frequency_max == 40.0
    res = node.set_parameters([Parameter("strategy", Parameter.Type.STRING, "pid")])
    assert not res[0].successful and "one of" in res[0].reason
    # a good change applies without a bump: same command, new strategy
    res = node.set_parameters([Parameter("strategy", Parameter.Type.STRING, "fixed"),
                               Parameter("command_rate", Parameter.Type.DOUBLE, 50.0)])
    assert all(r.successful for r in res)
    assert node.controller.config.strategy == "fixed" and node.controller.command == before
    assert node.timer.timer_period_ns == 20_000_000
    node.destroy_node()


def test_controller_main_rejects_bad_parameters(capfd, monkeypatch):
    monkeypatch.setenv("ROS_DOMAIN_ID", str(isolated_domain()))
    rc = controller_main(["controller", "--ros-args", "-p", "nominal.frequency:=45.0"])
    err = capfd.readouterr().err
    assert rc == 2 and "nominal.frequency = 45 Hz: must be inside the envelope [20, 40]" in err
    assert "Traceback" not in err


def test_twin_command_line_records_a_bag(tmp_path, capfd, monkeypatch):
    monkeypatch.setenv("ROS_DOMAIN_ID", str(isolated_domain()))
    out = tmp_path / "bag"
    rc = twin_main(["twin", "--record", str(out), "--ros-args", "-p", "clock:=sim_time", "-p", "duration:=1.0",
                    "-p", "samples_per_message:=20", "-p", "strategy:=resonance_tracking"])
    assert rc == 0, capfd.readouterr().err
    meta = (out / "metadata.yaml").read_text()
    for topic in ("/roller/vibration", "/twin/truth", "/roller/soil_stiffness", "/roller/excitation_command",
                  "/clock"):
        assert topic in meta
    # read back: every sample, in order, stamped and recorded on simulated time (0..1 s)
    from roller_twin.bag.convert import decode_vibration
    from roller_twin.bag.reader import BagReader
    msgs = list(BagReader(out).messages(["/roller/vibration"]))
    blocks = [decode_vibration(m.data) for m in msgs]
    assert [b.first_index for b in blocks] == list(range(0, 2000, 20))
    assert all(0 < m.log_time <= 1_000_000_000 for m in msgs)
    assert all(m.log_time >= b.stamp_ns for m, b in zip(msgs, blocks))


def test_twin_rejects_a_parameter_no_node_has(capfd, monkeypatch):
    monkeypatch.setenv("ROS_DOMAIN_ID", str(isolated_domain()))
    rc = twin_main(["twin", "--ros-args", "-p", "clock:=sim_time", "-p", "stratgy:=fixed"])
    err = capfd.readouterr().err
    assert rc == 2 and "unknown parameter 'stratgy'" in err and "Traceback" not in err


def test_twin_config_sections_validate_against_each_node():
    from pathlib import Path

    from roller_twin.nodes.controller import CONTROLLER_NODE_PARAMS
    from roller_twin.nodes.estimator import ESTIMATOR_NODE_PARAMS
    from roller_twin.closed_loop.scenario import SCENARIO_PARAM, SIMULATOR_PARAMS
    from roller_twin.params import load_param_file

    cfg = Path(__file__).resolve().parents[1] / "config" / "twin.yaml"
    sim = load_param_file(cfg, "simulator", SIMULATOR_PARAMS + (SCENARIO_PARAM,), required=True)
    assert sim["clock"] == "sim_time" and sim["scenario"] == "dd138_sand_bed"
    load_param_file(cfg, "estimator", ESTIMATOR_NODE_PARAMS, required=True)
    ctl = load_param_file(cfg, "controller", CONTROLLER_NODE_PARAMS, required=True)
    assert ctl["strategy"] == "decoupling_guard"


def test_latency_window_whole_run_percentiles_match_numpy():
    import numpy as np

    from roller_twin.nodes.stats import Window
    x = np.random.default_rng(3).lognormal(np.log(0.004), 0.8, 50000)
    w = Window(size=1000)
    for v in x:
        w.add(float(v))
    assert w.percentile_all(50) == pytest.approx(np.percentile(x, 50), rel=0.03)
    assert w.percentile_all(99) == pytest.approx(np.percentile(x, 99), rel=0.03)
    assert w.max_all == x.max() and w.percentile(50) == pytest.approx(np.percentile(x[-1000:], 50))
