"""Issue 13 items 5, 6, 9: bad arguments and files give one line in words and the documented
exit status (README: roller-twin 1, executables 2), never a traceback; a second twin on the
same ROS domain is refused; the controller's fallback reason tells the real time since the
last usable estimate."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from roller_twin.cli.main import main

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("ros_args, words", [
    (["--params-file", "/no/such.yaml"], "--params-file /no/such.yaml: no such file"),
    (["--params-file", "LIST"], "the top level must map node names"),
    (["--params-file", "BADYAML"], "not valid YAML (line "),
    (["--params-file", "NOPARAMS"], "expected a 'ros__parameters' mapping"),
    (["-p", "window.cycles"], "-p window.cycles: expected NAME:=VALUE"),
    (["-r", "/a"], "-r /a: expected FROM:=TO"),
    (["--params-file"], "needs a value"),
])
def test_node_ros_argument_errors_are_one_line_exit_2(tmp_path, capsys, ros_args, words):
    from roller_twin.nodes.estimator import main as estimator_main
    files = {"LIST": "- 1\n- 2\n", "BADYAML": "estimator:\n  ros__parameters: {a: [1,\n", "NOPARAMS": "estimator: 3\n"}
    args = [str(tmp_path / "f.yaml") if a in files else a for a in ros_args]
    for a in ros_args:
        if a in files:
            (tmp_path / "f.yaml").write_text(files[a])
    rc = estimator_main(["estimator", "--ros-args"] + args)
    err = capsys.readouterr().err
    assert rc == 2 and words in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_node_error_in_a_real_process(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "roller_twin.nodes.controller", "--ros-args", "-p", "strategy"],
                          capture_output=True, text=True, cwd=REPO, timeout=60)
    assert proc.returncode == 2 and proc.stderr.strip() == "controller: error: -p strategy: expected NAME:=VALUE"


@pytest.mark.parametrize("value", ["-3", "nan", "inf"])
def test_record_duration_must_be_finite_and_not_negative(tmp_path, capsys, value):
    assert main(["record", str(tmp_path / "r"), "--duration", value]) == 1
    err = capsys.readouterr().err
    assert "--duration" in err and "finite" in err and len(err.splitlines()) == 1
    assert list(tmp_path.iterdir()) == []
    from roller_twin.cli.record import node_main
    assert node_main(["recorder", str(tmp_path / "r"), "--duration", value]) == 2


@pytest.mark.parametrize("text, words", [
    ("rosbag2_bagfile_information: [1, 2\n", "not readable as YAML"),
    ("just a string\n", "no 'rosbag2_bagfile_information' mapping"),
    ("rosbag2_bagfile_information:\n  topics_with_message_count: [{topic_metadata: 3}]\n",
     "topic entry 1 is missing or malformed"),
    ("rosbag2_bagfile_information:\n  message_count: lots\n", "message_count is missing or malformed"),
])
def test_garbage_metadata_is_explained_in_words(tmp_path, capsys, text, words):
    bag = tmp_path / "b"
    bag.mkdir()
    (bag / "metadata.yaml").write_text(text)
    assert main(["replay", str(bag)]) == 1
    err = capsys.readouterr().err
    assert words in err and "recover" in err and len(err.splitlines()) == 1
    assert "Error:" not in err and "'NoneType'" not in err and "string indices" not in err


def test_second_twin_on_the_domain_is_refused(ros_context, ros_domain_id, tmp_path, monkeypatch, capsys):
    """Another publisher of /roller/vibration on the domain: the demo refuses to start, in one
    line naming ROS_DOMAIN_ID, and writes nothing."""
    from rclpy.node import Node

    from roller_twin.cli.demo import run_demo
    from roller_twin.nodes.common import DomainBusy
    from roller_twin.nodes.common import sensor_qos
    from roller_twin_msgs.msg import RollerVibration
    monkeypatch.setenv("ROS_DOMAIN_ID", str(ros_domain_id))
    other = Node("other_twin", context=ros_context)
    other.create_publisher(RollerVibration, "/roller/vibration", sensor_qos())
    try:
        with pytest.raises(DomainBusy, match=rf"ROS_DOMAIN_ID={ros_domain_id} is in use: (/other_twin|another process) already publishes /roller/vibration"):
            run_demo(duration=1.0, bag=tmp_path / "bag", out=tmp_path / "out", quiet=True, context=ros_context)
    finally:
        other.destroy_node()
    assert list(tmp_path.iterdir()) == []


def test_report_counts_lost_samples_from_the_status_bits():
    from roller_twin.report.metrics import run_metrics, truth_series
    from roller_twin.streams import STATUS, StiffnessEstimate, VibrationBlock
    import numpy as np
    est = [StiffnessEstimate(stamp_ns=k, status=STATUS["GAP"] if k % 3 == 0 else 0) for k in range(9)]
    # two sources interleaved: sorting by first_index would hide both the gaps and the restarts
    vib = [VibrationBlock(stamp_ns=0, first_index=i, sample_rate=2000.0, eccentric_moment=0.98,
                          drum_acceleration=np.zeros(10)) for i in (0, 0, 10, 10, 30, 20)]
    m = run_metrics(est, truth_series([]), vib)
    assert m.gap_estimates == 3 and m.index_restarts == 3 and m.lost_samples > 0
    assert "estimates reporting lost samples (GAP bit) | 3" in m.table()


def test_fallback_reason_reports_the_time_since_the_last_usable_estimate():
    from roller_twin.control.supervisor import FALLBACK, SafetySupervisor as Supervisor
    s = Supervisor(stale_timeout=0.5, hold_time=1.0, recover_count=2)
    s.step(0.0, None, True, 0.0)
    for k in range(1, 31):
        s.step(0.1 * k, None, False)
    assert s.mode == FALLBACK and s.reason == "no usable estimate for 3 s"   # before: "0.6 s" forever


def test_twin_refuses_a_busy_domain(ros_context, ros_domain_id, tmp_path, monkeypatch, capfd):
    from rclpy.node import Node

    from roller_twin.nodes.common import sensor_qos
    from roller_twin.nodes.twin import main as twin_main
    from roller_twin_msgs.msg import RollerVibration
    monkeypatch.setenv("ROS_DOMAIN_ID", str(ros_domain_id))
    other = Node("first_twin", context=ros_context)
    other.create_publisher(RollerVibration, "/roller/vibration", sensor_qos())
    try:
        rc = twin_main(["twin", "--record", str(tmp_path / "r"), "--ros-args", "-p", "clock:=sim_time",
                        "-p", "duration:=1.0"])
    finally:
        other.destroy_node()
    err = capfd.readouterr().err
    assert rc == 2 and f"twin: error: ROS_DOMAIN_ID={ros_domain_id} is in use" in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []
