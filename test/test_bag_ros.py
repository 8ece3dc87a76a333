"""Over ROS: `play` publishes a bag to the estimator node with the same estimates as the offline
replay (bit for bit); the `recorder` executable writes the CDR bytes unchanged and closes the
bag on SIGTERM and SIGINT. Each test runs in its own rclpy Context on its own ROS domain."""
from __future__ import annotations

import math
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from conftest import ros_env
from roller_twin.bag.reader import BagReader
from roller_twin.bag.replay import estimate_bag
from roller_twin.bag.writer import BagWriter
from roller_twin.model.integrate import simulate
from roller_twin.model.soil import SoilParams
from roller_twin.streams import VibrationBlock

REPO = Path(__file__).resolve().parents[1]
FS = 2000.0
T0 = 1_700_000_000 * 10**9


def make_bag(path, seconds=3.0, spm=100):
    tr = simulate(soil=SoilParams(ks=40e6, cs=210e3), t_end=seconds, frequency=28.0, eccentric_moment=0.98,
                  output_rate=FS)
    n = len(tr.t) - 1
    with BagWriter(path) as w:
        for a in range(0, n, spm):
            b = min(a + spm, n)
            block = VibrationBlock(stamp_ns=T0 + round(a * 1e9 / FS), first_index=a, sample_rate=FS,
                                   eccentric_moment=0.98, drum_acceleration=-tr.ad[a:b],
                                   frame_acceleration=-tr.af[a:b], eccentric_angle=tr.theta[a:b].copy(),
                                   excitation_frequency=tr.frequency[a:b].copy())
            w.write_record("/roller/vibration", block)
    return Path(path)


def same(a: float, b: float) -> bool:
    return a == b or (math.isnan(a) and math.isnan(b))


def test_play_to_estimator_node_equals_offline_replay(tmp_path, ros_context):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    from roller_twin.nodes.common import event_qos
    from roller_twin.nodes.convert import estimate_from_msg
    from roller_twin.nodes.estimator import EstimatorNode
    from roller_twin.nodes.play import BagPlayer
    from roller_twin_msgs.msg import SoilStiffness

    bag = make_bag(tmp_path / "in")
    offline = estimate_bag(bag)

    estimator = EstimatorNode(context=ros_context)
    listener = Node("listener", context=ros_context)
    got = []
    listener.create_subscription(SoilStiffness, "/roller/soil_stiffness",
                                 lambda m: got.append(estimate_from_msg(m)), event_qos(1000))
    player_node = Node("player", context=ros_context)
    player = BagPlayer(player_node, bag, rate=10.0)
    executor = SingleThreadedExecutor(context=ros_context)
    for n in (estimator, listener):
        executor.add_node(n)
    end = time.monotonic() + 10
    while time.monotonic() < end and (player.publishers["/roller/vibration"].get_subscription_count() == 0
                                      or not listener.count_publishers("/roller/soil_stiffness")):
        executor.spin_once(timeout_sec=0.05)
    thread = threading.Thread(target=player.play)
    thread.start()
    live = [e for e in offline if not e.reason.startswith("end of stream")]
    end = time.monotonic() + 30
    while time.monotonic() < end and (thread.is_alive() or len(got) < len(live)):
        executor.spin_once(timeout_sec=0.02)
    thread.join(5)
    assert player.published == 60
    assert len(live) >= 80 and len(got) == len(live)
    for a, b in zip(got, live):
        for name, va in vars(b).items():
            vb = getattr(a, name)
            assert (same(va, vb) if isinstance(va, float) else va == vb), name
    for n in (estimator, listener, player_node):
        n.destroy_node()


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_recorder_writes_raw_bytes_and_closes_on_signal(tmp_path, ros_context, ros_domain_id, sig):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    from roller_twin.nodes.play import BagPlayer

    bag = make_bag(tmp_path / "in", seconds=1.0)
    out = tmp_path / "rec"
    proc = subprocess.Popen([sys.executable, "-m", "roller_twin.cli.record", str(out), "/roller/vibration"],
                            env=ros_env(ros_domain_id), cwd=REPO, stderr=subprocess.PIPE, text=True)
    try:
        node = Node("publisher", context=ros_context)
        player = BagPlayer(node, bag, rate=5.0)
        executor = SingleThreadedExecutor(context=ros_context)
        executor.add_node(node)
        assert player.wait_for_subscribers(20), "recorder did not subscribe"
        time.sleep(0.3)
        player.play()
        time.sleep(1.0)   # delivery
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert "Traceback" not in err and "wrote 20 messages" in err
    assert (out / "metadata.yaml").exists()
    with BagReader(bag) as a, BagReader(out) as b:
        sent = [m.data for m in a.messages()]
        recorded = [m.data for m in b.messages()]
        assert b.topics["/roller/vibration"].count == 20 and b.problems == []
    assert recorded == sent
    node.destroy_node()


def test_play_timing_offset_loop_clock_and_remap(tmp_path, ros_context):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rosgraph_msgs.msg import Clock

    from roller_twin.nodes.common import sensor_qos
    from roller_twin.nodes.play import BagPlayer
    from roller_twin_msgs.msg import RollerVibration

    bag = make_bag(tmp_path / "in", seconds=2.0)         # 40 messages, 50 ms apart
    node = Node("sink", context=ros_context)
    got, clocks = [], []
    node.create_subscription(RollerVibration, "/remapped", lambda m: got.append(m.first_index), sensor_qos())
    node.create_subscription(Clock, "/clock", lambda m: clocks.append(m.clock.sec * 10**9 + m.clock.nanosec), 100)
    pnode = Node("player", context=ros_context)
    player = BagPlayer(pnode, bag, rate=4.0, start_offset=1.0, clock_hz=50.0, loop=True,
                       remap={"/roller/vibration": "/remapped"})
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    end = time.monotonic() + 10
    while time.monotonic() < end and player.publishers["/roller/vibration"].get_subscription_count() == 0:
        executor.spin_once(timeout_sec=0.05)
    thread = threading.Thread(target=player.play)
    t_start = time.monotonic()
    thread.start()
    while time.monotonic() < end and len(got) < 40:     # two passes of the last second
        executor.spin_once(timeout_sec=0.01)
    player.stop()
    thread.join(5)
    elapsed = time.monotonic() - t_start
    for _ in range(50):
        executor.spin_once(timeout_sec=0.01)
    # offset 1 s: each pass plays indices 2000..3900; 1 s of bag at rate 4 = 0.25 s per pass
    assert got[:40] == list(range(2000, 4000, 100)) * 2
    assert 0.4 < elapsed < 3.0
    t1 = T0 + 10**9
    assert len(clocks) >= 10 and all(t1 <= c <= T0 + 2 * 10**9 for c in clocks), [c - T0 for c in clocks]
    node.destroy_node()
    pnode.destroy_node()


# wall-clock real-time test on a shared 2-core machine: one rerun if the machine was busy
# (a real regression fails both runs)
@pytest.mark.flaky(reruns=1)
def test_twin_record_live_estimates_equal_offline_replay(tmp_path, ros_domain_id):
    """The real twin (simulator + estimator + controller, real time, 10-sample messages) recorded
    with --record: the estimates its estimator published live are those of the offline replay of
    the recorded vibration. (One message per sample live is covered by test_nodes_estimator and
    bench/bench_nodes.py; in one process on a loaded 2-core machine it can fall behind.)"""
    out = tmp_path / "twin"
    proc = subprocess.run([sys.executable, "-m", "roller_twin.nodes.twin", "--record", str(out),
                           "--ros-args", "-p", "duration:=2.0", "-p", "samples_per_message:=10"],
                          env=ros_env(ros_domain_id), cwd=REPO,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    from roller_twin.bag.convert import deserialize
    with BagReader(out) as r:
        vib = [deserialize(m.msgtype, m.data) for m in r.messages(["/roller/vibration"])]
        live = [deserialize(m.msgtype, m.data) for m in r.messages(["/roller/soil_stiffness"])]
    # nothing lost by the recorder: 2 s at 2 kHz, contiguous sample indices
    assert sum(len(v) for v in vib) == 4000
    assert all(a.first_index + len(a) == b.first_index for a, b in zip(vib, vib[1:]))
    offline = estimate_bag(out)
    assert len(live) >= 50 and len(offline) == len(live) + 1   # + the end-of-stream record
    for a, b in zip(live, offline):
        for name, va in vars(b).items():
            vb = getattr(a, name)
            assert (same(va, vb) if isinstance(va, float) else va == vb), name


def test_play_cli_process_into_in_process_recorder(tmp_path, ros_context, ros_domain_id):
    """`roller-twin play` as a process, recorded by a BagRecorder attached to a node here."""
    from rclpy.node import Node

    from roller_twin.nodes.recorder import BagRecorder

    bag = make_bag(tmp_path / "in", seconds=1.0)
    node = Node("host", context=ros_context)
    recorder = BagRecorder(node, tmp_path / "rec", ["/roller/vibration"])
    proc = subprocess.run([sys.executable, "-m", "roller_twin.cli.main", "play", str(bag), "--rate", "5",
                           "--wait-for-subscribers", "20"], env=ros_env(ros_domain_id), cwd=REPO,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert "published 20 messages" in proc.stderr and "Traceback" not in proc.stderr
    end = time.monotonic() + 5
    while recorder.message_count < 20 and time.monotonic() < end:
        time.sleep(0.05)
    recorder.close()
    with BagReader(bag) as a, BagReader(tmp_path / "rec") as b:
        assert [m.data for m in b.messages()] == [m.data for m in a.messages()]
    node.destroy_node()
