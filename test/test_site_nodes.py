"""The simulator node in a site scenario publishes /roller/fix (sensor_msgs/NavSatFix) of the
drum centre at the GNSS rate, RTK-like, and /twin/truth carries the lift-frame position."""
import pytest

rclpy = pytest.importorskip("rclpy")
pytest.importorskip("roller_twin_msgs.msg")

from roller_twin.nodes.common import make_executor  # noqa: E402
from roller_twin.nodes.simulator import SimulatorNode  # noqa: E402
from roller_twin.geo import LocalFrame  # noqa: E402


def test_site_scenario_publishes_fixes_and_local_position(ros_context):
    from rclpy.node import Node
    from sensor_msgs.msg import NavSatFix
    from roller_twin_msgs.msg import TwinTruth

    sim = SimulatorNode(context=ros_context, defaults={"scenario": "site_lift", "clock": "sim_time",
                                                       "duration": 3.0, "samples_per_message": 100})
    listener = Node("listener", context=ros_context)
    fixes, truth = [], []
    listener.create_subscription(NavSatFix, "/roller/fix", fixes.append, 100)
    listener.create_subscription(TwinTruth, "/twin/truth", truth.append, 1000)
    ex = make_executor("single", ros_context)
    ex.add_node(sim)
    ex.add_node(listener)
    try:
        sim.run(ex)
        for _ in range(50):
            ex.spin_once(timeout_sec=0.01)
    finally:
        sim.destroy_node()
        listener.destroy_node()
    assert sim.fixes == 30 and len(fixes) == 30
    stamps = [f.header.stamp.sec * 10**9 + f.header.stamp.nanosec for f in fixes]
    # site_lift's clock_start 2026-06-15T06:30:00Z is simulated time 0 (issue 24)
    assert stamps[0] == 1_781_505_000 * 10**9 and all(b - a == 10**8 for a, b in zip(stamps, stamps[1:]))
    f = fixes[-1]
    assert f.status.status == 2 and f.position_covariance_type == 2
    assert f.position_covariance[0] == pytest.approx(0.02 ** 2)
    frame = LocalFrame(47.3769, 8.5417, 400.0)
    e, n, _ = frame.to_enu(f.latitude, f.longitude, f.altitude)
    # azimuth 90: x = east; at 2.9 s at 1 m/s from x = -1.5 m on lane 1 (y = 1.065 m)
    assert float(e) == pytest.approx(-1.5 + 2.9, abs=0.1) and float(n) == pytest.approx(1.065, abs=0.1)
    assert len(truth) == 60
    assert truth[-1].site_x[-1] == pytest.approx(-1.5 + 3.0 - 1 / 2000, abs=1e-9)
    assert truth[-1].site_y[0] == pytest.approx(1.065)
    assert truth[-1].travel_speed[0] == 1.0
