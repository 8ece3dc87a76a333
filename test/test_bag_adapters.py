"""Measured-bag input: sensor_msgs/Imu + JointState (REP 145, axes/signs, slower joint, gaps) and
DAQ CSV import (angle or pulse, units) give the estimates of the equivalent RollerVibration data."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from roller_twin.bag.adapters import AdapterConfig, decode_imu_accels
from roller_twin.bag.convert import decode_vibration
from roller_twin.bag.import_csv import CsvImportConfig, import_csv
from roller_twin.bag.reader import BagReader
from roller_twin.bag.replay import estimate_bag
from roller_twin.bag.typestore import IMU, JOINT_STATE, typestore
from roller_twin.bag.writer import BagWriter
from roller_twin.cli.main import main
from roller_twin.model.integrate import simulate
from roller_twin.model.soil import SoilParams
from roller_twin.streams import STATUS, VibrationBlock

FS = 2000.0
T0 = 1_700_000_000 * 10**9
G = 9.81


@pytest.fixture(scope="module")
def tr():
    return simulate(soil=SoilParams(ks=58e6, cs=210e3), t_end=4.0, frequency=30.0, eccentric_moment=0.98,
                    output_rate=FS)


def reference(tmp_path, tr):
    with BagWriter(tmp_path / "ref") as w:
        n = len(tr.t) - 1
        w.write_record("/roller/vibration", VibrationBlock(
            stamp_ns=T0, first_index=0, sample_rate=FS, eccentric_moment=0.98, drum_acceleration=-tr.ad[:n],
            frame_acceleration=-tr.af[:n], eccentric_angle=tr.theta[:n].copy(),
            excitation_frequency=tr.frequency[:n].copy()))
    return estimate_bag(tmp_path / "ref")


def imu_bag(path, tr, joint_every=1, drop=None, joint_wrapped=True, with_velocity=True):
    ts = typestore()
    T = ts.types
    n = len(tr.t) - 1

    def header(k, frame):
        sec, nsec = divmod(T0 + round(k * 1e9 / FS), 10**9)
        return T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec),
                                        frame_id=frame)

    def imu(k, acc, frame):
        V = T["geometry_msgs/msg/Vector3"]
        return T[IMU](header=header(k, frame), orientation=T["geometry_msgs/msg/Quaternion"](x=0, y=0, z=0, w=1),
                      orientation_covariance=np.zeros(9), angular_velocity=V(x=0, y=0, z=0),
                      angular_velocity_covariance=np.zeros(9), linear_acceleration=V(x=acc[0], y=acc[1], z=acc[2]),
                      linear_acceleration_covariance=np.zeros(9))

    with BagWriter(path) as w:
        w.add_topic("/drum/imu", IMU)
        w.add_topic("/frame/imu", IMU)
        w.add_topic("/eccentric/joint_states", JOINT_STATE)
        theta_cont = tr.theta[0] + np.concatenate([[0], np.cumsum(np.mod(np.diff(tr.theta) + np.pi, 2 * np.pi) - np.pi)])
        for k in range(n):
            if drop is not None and drop[0] <= k < drop[1]:
                continue
            stamp = T0 + round(k * 1e9 / FS)
            up_d = -tr.ad[k] + G      # drum IMU z axis up, gravity included
            up_f = -tr.af[k] + G      # frame IMU x axis pointing DOWN
            w.write("/drum/imu", stamp, bytes(ts.serialize_cdr(imu(k, (0.1, -0.2, up_d), "drum_imu"), IMU)))
            w.write("/frame/imu", stamp, bytes(ts.serialize_cdr(imu(k, (-up_f, 0.3, 0.0), "frame_imu"), IMU)))
            if k % joint_every == 0:
                pos = tr.theta[k] if joint_wrapped else theta_cont[k]
                js = T[JOINT_STATE](header=header(k, ""), name=["steer", "eccentric"],
                                    position=np.array([0.0, pos]),
                                    velocity=np.array([0.0, 2 * np.pi * tr.frequency[k]]) if with_velocity
                                    else np.zeros(0),
                                    effort=np.zeros(0))
                w.write("/eccentric/joint_states", stamp, bytes(ts.serialize_cdr(js, JOINT_STATE)))
    return Path(path)


ADAPTER = AdapterConfig(frame_axis="x", frame_sign=-1, joint_name="eccentric", gravity=G, sample_rate=FS)


def assert_close(got, ref, rtol):
    valid_ref = [e for e in ref if e.valid]
    valid = [e for e in got if e.valid]
    assert abs(len(valid) - len(valid_ref)) <= 1 and len(valid) > 100
    by_index = {e.first_sample_index: e for e in valid_ref}
    matched = [(e, by_index[e.first_sample_index]) for e in valid if e.first_sample_index in by_index]
    assert len(matched) >= len(valid) - 1
    for e, r in matched:
        assert e.stamp_ns == r.stamp_ns
        assert abs(e.ks / r.ks - 1) < rtol, (e.ks, r.ks)
        assert abs(e.phase_lag - r.phase_lag) < 10 * rtol


def test_imu_jointstate_equal_rollervibration(tmp_path, tr):
    ref = reference(tmp_path, tr)
    got = estimate_bag(imu_bag(tmp_path / "imu", tr), adapter=ADAPTER)
    assert_close(got, ref, 1e-9)          # only rounding: g added and removed, same samples


def test_slow_unwrapped_joint_without_velocity_and_estimated_rate(tmp_path, tr):
    """JointState at 500 Hz (interpolated), continuous position, no velocity; rate from stamps."""
    ref = reference(tmp_path, tr)
    cfg = AdapterConfig(frame_axis="x", frame_sign=-1, joint_name="eccentric", gravity=G)
    got = estimate_bag(imu_bag(tmp_path / "imu", tr, joint_every=4, joint_wrapped=False, with_velocity=False),
                       adapter=cfg)
    assert_close(got, ref, 2e-3)


def test_imu_gap_is_flagged_and_missing_topic_is_an_error(tmp_path, tr, capsys):
    bag = imu_bag(tmp_path / "gap", tr, drop=(3000, 3100))
    out = estimate_bag(bag, adapter=ADAPTER)
    assert any(e.status & STATUS["GAP"] and "100 lost sample(s)" in e.reason for e in out)
    code = main(["replay", str(bag), "--imu-drum", "/drum/imu", "--imu-frame", "/nope"])
    err = capsys.readouterr().err
    assert code == 1 and "no topic /nope" in err and len(err.splitlines()) == 1
    # the CLI path with axes/signs: same numbers as the API
    code = main(["replay", str(bag), "--imu-drum", "/drum/imu", "--imu-frame", "/frame/imu", "--frame-axis",
                 "x", "--frame-sign", "-1", "--joint-name", "eccentric", "--gravity", "9.81", "--csv",
                 str(tmp_path / "gap.csv")])
    err = capsys.readouterr().err
    assert code == 3 and "100 sample(s) missing" in err   # lost samples: damaged but processed (README)
    assert len((tmp_path / "gap.csv").read_text().splitlines()) == len(out) + 1


def test_decode_imu_matches_rosbags():
    ts = typestore()
    T = ts.types
    V = T["geometry_msgs/msg/Vector3"]
    msgs = []
    for k, frame in enumerate(["", "a", "imu_link", "imu_link"]):
        m = T[IMU](header=T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=k, nanosec=7),
                                                 frame_id=frame),
                   orientation=T["geometry_msgs/msg/Quaternion"](x=1, y=2, z=3, w=4),
                   orientation_covariance=np.arange(9.0), angular_velocity=V(x=5, y=6, z=7),
                   angular_velocity_covariance=np.arange(9.0), linear_acceleration=V(x=k, y=-k, z=9.81 + k),
                   linear_acceleration_covariance=np.arange(9.0))
        msgs.append(bytes(ts.serialize_cdr(m, IMU)))
    stamps, acc = decode_imu_accels(msgs)
    assert stamps.tolist() == [k * 10**9 + 7 for k in range(4)]
    np.testing.assert_array_equal(acc, [[k, -k, 9.81 + k] for k in range(4)])


def write_daq_csv(path, tr, pulse=False):
    g0 = 9.80665
    drum_g = (-tr.ad + g0) / g0
    frame_mg = -(-tr.af) * 1e3          # frame sensor axis down, AC-coupled, mm/s^2 (no gravity)
    with open(path, "w") as f:
        f.write("# DAQ export\ntime_ms;drum_g;frame;angle_deg;tacho\n")
        for i in range(len(tr.t) - 1):
            tacho = 5.0 if (tr.theta[i] - np.pi / 2) % (2 * np.pi) < 0.4 else 0.0
            f.write(f"{tr.t[i] * 1e3:.4f};{drum_g[i]:.12g};{frame_mg[i]:.12g};{np.degrees(tr.theta[i]):.10f};"
                    f"{tacho}\n")
    return path


def read_samples(bag):
    """(sample stamps ns, blocks concatenated per channel) of a RollerVibration bag."""
    with BagReader(bag) as r:
        blocks = [decode_vibration(m.data) for m in r.messages()]
    stamps = np.concatenate([b.stamp_ns + np.round(np.arange(len(b)) * 1e9 / b.sample_rate).astype(np.int64)
                             for b in blocks])
    cols = {c: np.concatenate([getattr(b, c) for b in blocks]) for c in
            ("drum_acceleration", "frame_acceleration", "eccentric_angle", "excitation_frequency")}
    return blocks, stamps, cols


def test_import_csv_angle_and_pulse(tmp_path, tr):
    csv_path = write_daq_csv(tmp_path / "daq.csv", tr)
    common = dict(time_col="time_ms", time_unit="ms", start_time=T0 * 1e-9, drum_col="drum_g", acc_unit="g",
                  gravity="included", frame_col="frame", frame_acc_unit="mm/s2", frame_gravity="excluded",
                  frame_sign=-1, eccentric_moment=0.98, samples_per_message=50)
    rep = import_csv(csv_path, tmp_path / "a", CsvImportConfig(angle_col="angle_deg", angle_unit="deg", **common),
                     chunk_rows=1500)
    assert rep.rows == 8000 and rep.samples == 8000 and rep.messages == 160 and rep.sample_rate == FS
    blocks, stamps, cols = read_samples(tmp_path / "a")
    assert [b.first_index for b in blocks] == list(range(0, 8000, 50))
    np.testing.assert_array_equal(stamps, T0 + np.arange(8000) * 500_000)
    np.testing.assert_allclose(cols["drum_acceleration"], -tr.ad[:8000], atol=1e-9)
    np.testing.assert_allclose(cols["frame_acceleration"], -tr.af[:8000], rtol=1e-9, atol=1e-9)
    err = np.angle(np.exp(1j * (cols["eccentric_angle"] - tr.theta[:8000])))
    assert np.max(np.abs(err)) < 1e-9
    np.testing.assert_allclose(cols["excitation_frequency"], 30.0, rtol=1e-6)
    # pulse import: rows before the first and after the last pulse dropped, channels aligned by time
    rep_p = import_csv(csv_path, tmp_path / "p", CsvImportConfig(pulse_col="tacho", **common), chunk_rows=1500)
    assert 0 < rep_p.dropped < 70 and rep_p.revolutions >= 118
    _, st_p, cols_p = read_samples(tmp_path / "p")
    k = ((st_p - T0) // 500_000).astype(int)
    np.testing.assert_array_equal(st_p, T0 + k * 500_000)
    np.testing.assert_allclose(cols_p["drum_acceleration"], -tr.ad[k], atol=1e-9)
    np.testing.assert_allclose(cols_p["frame_acceleration"], -tr.af[k], rtol=1e-9, atol=1e-9)
    err = np.angle(np.exp(1j * (cols_p["eccentric_angle"] - tr.theta[k])))
    assert np.degrees(np.max(np.abs(err))) < 2.7      # square pulse edges: below half a sample (2.7 deg)
    a = [e for e in estimate_bag(tmp_path / "a") if e.valid]
    p = [e for e in estimate_bag(tmp_path / "p") if e.valid]
    assert len(a) > 100 and len(p) > 100
    assert abs(np.median([e.ks for e in a]) / 58e6 - 1) < 0.01            # the model's ks
    assert abs(np.median([e.ks for e in p]) / 58e6 - 1) < 0.01


def test_import_csv_cli_errors(tmp_path, tr, capsys):
    csv_path = write_daq_csv(tmp_path / "daq.csv", tr)
    base = ["import-csv", str(csv_path), "-o", str(tmp_path / "o"), "--time-col", "time_ms", "--time-unit", "ms",
            "--drum-col", "drum_g", "--acc-unit", "g", "--gravity", "included", "--eccentric-moment", "0.98"]
    assert main(base + ["--angle-col", "nope"]) == 1
    err = capsys.readouterr().err
    assert "no column 'nope'" in err and len(err.splitlines()) == 1
    assert main(base + ["--angle-col", "angle_deg", "--angle-unit", "deg", "--frame-col", "frame",
                        "--frame-acc-unit", "mm/s2", "--frame-gravity", "excluded", "--frame-sign", "-1"]) == 0
    assert "8000 rows" in capsys.readouterr().out
    with BagReader(tmp_path / "o") as r:
        blocks = [decode_vibration(m.data)
                  for m in r.messages()]
    np.testing.assert_allclose(np.concatenate([b.frame_acceleration for b in blocks]), -tr.af[:8000],
                               rtol=1e-9, atol=1e-9)
