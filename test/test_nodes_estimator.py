"""Estimator node: its SoilStiffness output equals the pure estimator's on the same samples, bit
for bit (a round trip through ROS 2 between separate contexts), gaps are reported in the
diagnostics, message conversion is exact, bad parameters give a clear error."""
import math
from dataclasses import fields

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
pytest.importorskip("roller_twin_msgs.msg")

from roller_twin.estimation.estimator import SoilStiffnessEstimator  # noqa: E402
from roller_twin.nodes.common import make_executor  # noqa: E402
from roller_twin.nodes.convert import (estimate_from_msg, estimate_to_msg, truth_from_msg,  # noqa: E402
                                       truth_to_msg, vibration_from_msg, vibration_to_msg)
from roller_twin.nodes.estimator import EstimatorNode, main  # noqa: E402
from roller_twin.nodes.probe import SpinThread, TopicProbe, isolated_domain  # noqa: E402
from roller_twin.closed_loop.scenario import SIMULATOR_PARAMS, build_simulator  # noqa: E402
from roller_twin.params import validate  # noqa: E402
from roller_twin.streams import StiffnessEstimate, VibrationBlock  # noqa: E402


def _blocks(seconds=1.5, sizes=(1, 7, 20, 50, 13)):
    """Noisy 3DOF data with loss of contact, split into blocks of varying sizes."""
    v = validate(SIMULATOR_PARAMS, {"soil.profile.ks": 1.0e8, "soil.profile.cs": 2.3e5,
                                    "actuator.eccentric_moment": 2.32, "travel_speed": 0.0})
    sim = build_simulator(v, start_time_ns=1_700_000_000_000_000_000)
    out, k = [], 0
    while sim.time < seconds:
        out.append(sim.advance(sizes[k % len(sizes)])[0])
        k += 1
    return out


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return (a == b) or (math.isnan(a) and math.isnan(b))
    return a == b


def test_node_output_equals_the_pure_estimator_bit_for_bit(ros):
    blocks = _blocks()
    dropped = blocks[40]
    sent = blocks[:40] + blocks[41:]  # one gap: the node and the pure estimator see the same
    pure = SoilStiffnessEstimator()
    expected = [e for b in sent for e in pure.process(b)]
    assert len(expected) > 30 and any(e.valid for e in expected)
    assert any(e.status & 4 for e in expected)  # the gap is flagged

    est_ctx, probe_ctx = ros(), ros()
    node = EstimatorNode(context=est_ctx)
    eex = make_executor("events", est_ctx)
    eex.add_node(node)
    probe = TopicProbe(context=probe_ctx, topics=("estimate",))
    pex = make_executor("single", probe_ctx)
    pex.add_node(probe)
    spin_e, spin_p = SpinThread(eex), SpinThread(pex)
    try:
        assert probe.wait_for(lambda: probe.vibration_pub.get_subscription_count() > 0
                              and probe.count_subscribers("/roller/soil_stiffness") > 0
                              and node.pub.get_subscription_count() > 0, 10.0)
        for b in sent:
            probe.publish_block(b)
        assert probe.wait_for(lambda: len(probe.records["estimate"]) >= len(expected), 20.0)
    finally:
        spin_e.stop()
        spin_p.stop()
    got = probe.get("estimate")
    assert len(got) == len(expected)
    for g, e in zip(got, expected):
        for f in fields(StiffnessEstimate):
            assert _same(getattr(g, f.name), getattr(e, f.name)), (f.name, getattr(g, f.name), getattr(e, f.name))
    level, message, diag = node.diagnostics()
    assert diag["gaps"] == 1 and diag["lost_samples"] == len(dropped)
    assert diag["samples_in"] == sum(len(b) for b in sent)
    assert "lost" in message
    node.destroy_node()


def test_conversions_are_exact_round_trips():
    block = _blocks(0.05)[3]
    block.contact_force[1] = math.nan
    back = vibration_from_msg(vibration_to_msg(block))
    for f in fields(VibrationBlock):
        a, b = getattr(block, f.name), getattr(back, f.name)
        if isinstance(a, np.ndarray):
            assert a.tobytes() == b.tobytes()
        else:
            assert a == b
    v = validate(SIMULATOR_PARAMS, {})
    _, truth = build_simulator(v).advance(17)
    tb = truth_from_msg(truth_to_msg(truth))
    assert np.array_equal(tb.in_contact, truth.in_contact) and tb.ks.tobytes() == truth.ks.tobytes()
    est = StiffnessEstimate(stamp_ns=123_456_789_012, cycle_index=5, ks=7.5e7, valid=True, status=768,
                            method="regression", reason="", phase_lag=math.nan)
    back = estimate_from_msg(estimate_to_msg(est))
    assert all(_same(getattr(back, f.name), getattr(est, f.name)) for f in fields(StiffnessEstimate))


def test_bad_parameters_exit_nonzero_with_a_clear_message(capfd, monkeypatch):
    monkeypatch.setenv("ROS_DOMAIN_ID", str(isolated_domain()))
    rc = main(["estimator", "--ros-args", "-p", "window.cycles:=0", "-p", "machine.drum_mass:=-1.0"])
    err = capfd.readouterr().err
    assert rc != 0 and "window.cycles = 0" in err and "machine.drum_mass" in err
    assert "Traceback" not in err
