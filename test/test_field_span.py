"""Stream ends are not damage (issue 24 §1): samples outside the common span of the streams are
trimmed and said in the summary (exit 0); damage inside the span is still damage (exit 3).
Replay of a 2 kHz Imu + 500 Hz JointState bag, and `map` of a job whose estimates outlast its
fixes."""
from __future__ import annotations

import numpy as np
import pytest

from roller_twin.bag.typestore import IMU, JOINT_STATE, typestore
from roller_twin.bag.writer import BagWriter
from roller_twin.cli.main import main
from roller_twin.model.integrate import simulate
from roller_twin.model.soil import SoilParams
from site_tracks import T0_NS, Track, estimates_along, fixes_of

FS, G = 2000.0, 9.81
ADAPTER_ARGS = ["--imu-drum", "/drum/imu", "--imu-frame", "/frame/imu", "--joint-name", "eccentric"]


@pytest.fixture(scope="module")
def tr():
    return simulate(soil=SoilParams(ks=58e6, cs=210e3), t_end=2.0, frequency=30.0, eccentric_moment=0.98,
                    output_rate=FS)


def imu_bag(path, tr, joint_ks):
    """Drum and frame IMU (z up, gravity included) at every sample k; the eccentric joint at the
    samples ``joint_ks`` (every 4th: 500 Hz)."""
    ts = typestore()
    T = ts.types
    V = T["geometry_msgs/msg/Vector3"]

    def header(stamp):
        sec, nsec = divmod(stamp, 10**9)
        return T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec), frame_id="")

    def imu(stamp, up):
        return T[IMU](header=header(stamp), orientation=T["geometry_msgs/msg/Quaternion"](x=0, y=0, z=0, w=1),
                      orientation_covariance=np.zeros(9), angular_velocity=V(x=0, y=0, z=0),
                      angular_velocity_covariance=np.zeros(9), linear_acceleration=V(x=0, y=0, z=up),
                      linear_acceleration_covariance=np.zeros(9))

    joints = set(joint_ks)
    with BagWriter(path) as w:
        for topic, kind in (("/drum/imu", IMU), ("/frame/imu", IMU), ("/eccentric/joint_states", JOINT_STATE)):
            w.add_topic(topic, kind)
        for k in range(len(tr.t) - 1):
            stamp = T0_NS + round(k * 1e9 / FS)
            w.write("/drum/imu", stamp, bytes(ts.serialize_cdr(imu(stamp, -tr.ad[k] + G), IMU)))
            w.write("/frame/imu", stamp, bytes(ts.serialize_cdr(imu(stamp, -tr.af[k] + G), IMU)))
            if k in joints:
                js = T[JOINT_STATE](header=header(stamp), name=["eccentric"], position=np.array([tr.theta[k]]),
                                    velocity=np.array([2 * np.pi * tr.frequency[k]]), effort=np.zeros(0))
                w.write("/eccentric/joint_states", stamp, bytes(ts.serialize_cdr(js, JOINT_STATE)))
    return str(path)


def test_clean_imu_bag_ends_are_trimmed_not_damage(tmp_path, tr, capsys):
    n = len(tr.t) - 1                       # 4000 drum samples
    # the encoder starts 4 ms (8 samples) after the IMUs and stops at its last 500 Hz sample, 3996
    bag = imu_bag(tmp_path / "clean", tr, range(8, n, 4))
    assert main(["replay", bag, *ADAPTER_ARGS, "--csv", str(tmp_path / "e.csv")]) == 0
    out, err = capsys.readouterr()
    # samples more than 1.5 periods (0.75 ms) from the encoder's range: 0..6 before, 3998..3999 after
    assert ("trimmed 7 drum sample(s) (3.5 ms) before and 2 drum sample(s) (1.0 ms) after the "
            "streams' common span") in out
    assert "3991 samples" in out and err == ""
    rows = (tmp_path / "e.csv").read_text().splitlines()
    first = dict(zip(rows[0].split(","), rows[1].split(",")))
    assert int(first["first_sample_index"]) >= 7 and first["valid"] == "1"


def test_gap_inside_the_span_is_still_damage(tmp_path, tr, capsys):
    n = len(tr.t) - 1
    # the encoder is silent for 0.2 s in the middle (samples 2000..2399): never interpolated across
    bag = imu_bag(tmp_path / "gap", tr, [k for k in range(0, n, 4) if not 2000 <= k < 2400])
    assert main(["replay", bag, *ADAPTER_ARGS]) == 3
    out, err = capsys.readouterr()
    # NaN where no encoder sample lies within 0.75 ms: samples 1998 .. 2398; the ends are trimmed
    assert "401 NaN/inf sample(s)" in err and "input damaged" in err
    assert "trimmed 2 drum sample(s) (1.0 ms) after" in out


def _map_bag(path, extra_s):
    """A 10 s lane (10 Hz fixes, 30 Hz estimates) plus one estimate whose centre lies
    ``extra_s`` after the last fix."""
    t, x, y = Track(0.0, 1.0).lane(10.0).sample()
    est = estimates_along(t, lambda s: 50e6)
    late = est[-1]
    late.stamp_ns = T0_NS + int(round((t[-1] + extra_s + late.duration / 2) * 1e9))
    with BagWriter(path) as w:
        for f in fixes_of(t, x, y):
            w.write_record("/roller/fix", f)
        for e in est:
            w.write_record("/roller/soil_stiffness", e)
    return str(path)


def test_map_estimate_just_after_the_last_fix_is_not_damage(tmp_path, capsys):
    assert main(["map", _map_bag(tmp_path / "clean", 0.05), "-o", str(tmp_path / "m")]) == 0
    out, err = capsys.readouterr()
    assert "1 estimate(s) just beyond the start or end of the fixes" in out and err == ""
    # 5 s after the last fix: the GNSS is missing there, which is damage
    assert main(["map", _map_bag(tmp_path / "late", 5.0), "-o", str(tmp_path / "m2")]) == 3
    assert "1 of" in capsys.readouterr().err
