"""Offline replay: estimates independent of message size and merging, outputs (bag, CSV, copied
input) readable by rosbags, and every bad input of issue 6 handled without a traceback."""
from __future__ import annotations

import csv
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from roller_twin.bag.convert import deserialize, encode_vibration
from roller_twin.bag.reader import BagReader
from roller_twin.bag.replay import CSV_COLUMNS, estimate_bag, replay
from roller_twin.bag.typestore import IMU, STIFFNESS, VIBRATION, typestore
from roller_twin.bag.writer import BagWriter
from roller_twin.cli.main import main
from roller_twin.model.integrate import simulate
from roller_twin.model.soil import SoilParams
from roller_twin.streams import STATUS, VibrationBlock

REPO = Path(__file__).resolve().parents[1]
FS = 2000.0
T0 = 1_700_000_000 * 10**9


@pytest.fixture(scope="module")
def trajectory():
    """6 s of the 3DOF model in steady contact (ks 58 MN/m, 30 Hz, m0e0 0.98)."""
    return simulate(soil=SoilParams(ks=58e6, cs=210e3), t_end=6.0, frequency=30.0, eccentric_moment=0.98,
                    output_rate=FS)


def blocks_of(tr, n: int, start: int = 0, stop: int | None = None):
    """VibrationBlocks of n samples (REP 103: accelerations up = -physics down)."""
    stop = len(tr.t) - 1 if stop is None else stop
    out = []
    for a in range(start, stop, n):
        b = min(a + n, stop)
        out.append(VibrationBlock(stamp_ns=T0 + round(a * 1e9 / FS), first_index=a, sample_rate=FS,
                                  eccentric_moment=0.98, drum_acceleration=-tr.ad[a:b],
                                  frame_acceleration=-tr.af[a:b], eccentric_angle=tr.theta[a:b].copy(),
                                  excitation_frequency=tr.frequency[a:b].copy()))
    return out


def write_bag(path, blocks, topic="/roller/vibration", extra=(), chunk_size=1 << 20):
    with BagWriter(path, chunk_size=chunk_size) as w:
        for b in blocks:
            w.write_record(topic, b)
        for t, msgtype, stamp, data in extra:
            if t not in w.topics:
                w.add_topic(t, msgtype)
            w.write(t, stamp, data)
    return Path(path)


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == CSV_COLUMNS
    return rows[1:]


def test_estimates_do_not_depend_on_message_size_or_merging(tmp_path, trajectory):
    blk = write_bag(tmp_path / "blk", blocks_of(trajectory, 200))
    one = write_bag(tmp_path / "one", blocks_of(trajectory, 1))
    r1 = replay(blk, tmp_path / "o1", csv_path=tmp_path / "o1.csv")
    r2 = replay(one, tmp_path / "o2", csv_path=tmp_path / "o2.csv")
    r3 = replay(one, None, csv_path=tmp_path / "o3.csv", merge=False)
    assert r1.messages == 60 and r2.messages == 12000 and r1.samples == r2.samples == 12000
    assert r1.problems == r2.problems == []
    rows = read_csv(tmp_path / "o1.csv")
    assert rows == read_csv(tmp_path / "o2.csv") == read_csv(tmp_path / "o3.csv")
    # ~30 cycles per second; the model's soil stiffness is recovered (independent expectation)
    ks = np.array([float(r[CSV_COLUMNS.index("ks")]) for r in rows if r[CSV_COLUMNS.index("valid")] == "1"])
    assert len(rows) == r1.estimates and 170 <= r1.estimates <= 181 and len(ks) >= 170
    assert abs(np.median(ks) / 58e6 - 1) < 0.1
    # the output bag holds the same estimates, readable by rosbags
    from rosbags.rosbag2 import Reader
    ts = typestore()
    with Reader(tmp_path / "o2") as reader:
        got = [ts.deserialize_cdr(raw, c.msgtype).ks for c, _, raw in reader.messages()]
        assert [c.topic for c in reader.connections] == ["/roller/soil_stiffness"]
    np.testing.assert_array_equal(got, [float(r[CSV_COLUMNS.index("ks")]) for r in rows])


def test_copy_input_and_foreign_topics(tmp_path, trajectory):
    clock = ts_clock = typestore()
    clock_msg = ts_clock.types["rosgraph_msgs/msg/Clock"](
        clock=ts_clock.types["builtin_interfaces/msg/Time"](sec=1, nanosec=5))
    data = bytes(clock.serialize_cdr(clock_msg, "rosgraph_msgs/msg/Clock"))
    src = write_bag(tmp_path / "in", blocks_of(trajectory, 400, stop=4000),
                    extra=[("/clock", "rosgraph_msgs/msg/Clock", T0 + k, data) for k in range(3)])
    r = replay(src, tmp_path / "out", copy_input=True)
    with BagReader(tmp_path / "out") as reader:
        counts = {t: i.count for t, i in reader.topics.items()}
        first = next(m for m in reader.messages(["/roller/vibration"]))
    assert counts == {"/roller/soil_stiffness": r.estimates, "/roller/vibration": 10, "/clock": 3}
    assert first.data == encode_vibration(blocks_of(trajectory, 400)[0])


def run_cli(argv, capsys):
    code = main(argv)
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    for line in err.splitlines():
        assert line.startswith("roller-twin replay:"), line
    return code, out, err


def statuses(csv_path):
    rows = read_csv(csv_path)
    i = CSV_COLUMNS.index("status")
    return [int(r[i]) for r in rows], rows


def test_bad_input_cannot_be_read(tmp_path, trajectory, capsys):
    good = write_bag(tmp_path / "good", blocks_of(trajectory, 200, stop=2000))
    code, _, err = run_cli(["replay", str(good), "--topic", "/missing"], capsys)
    assert code == 1 and "no topic /missing" in err and len(err.splitlines()) == 1
    (tmp_path / "nometa").mkdir()
    (tmp_path / "nometa" / "x.mcap").write_bytes(next(good.glob("*.mcap")).read_bytes())
    code, _, err = run_cli(["replay", str(tmp_path / "nometa")], capsys)
    assert code == 1 and "no metadata.yaml" in err and "recover" in err and len(err.splitlines()) == 1
    # unknown message type on the topic (a type of no roller_twin adapter, definition embedded)
    foreign = tmp_path / "foreign"
    with BagWriter(foreign) as w:
        w.add_topic("/roller/vibration", "acme_msgs/msg/Shake", definition="float64 g\n")
        w.write("/roller/vibration", T0, b"\x00\x01\x00\x00" + bytes(8))
    code, _, err = run_cli(["replay", str(foreign)], capsys)
    assert code == 1 and "acme_msgs/msg/Shake" in err and len(err.splitlines()) == 1
    imu = write_bag(tmp_path / "imu", [], extra=[("/roller/vibration", IMU, T0, b"")])
    code, _, err = run_cli(["replay", str(imu)], capsys)
    assert code == 1 and "--imu-drum" in err
    # same type name, another definition (recorded type hash differs)
    other = tmp_path / "other_def"
    with BagWriter(other) as w:
        w.add_topic("/roller/vibration", VIBRATION, definition="std_msgs/Header header\nfloat64[] drum\n",
                    rihs01="RIHS01_" + "0" * 64)
        w.write("/roller/vibration", T0, b"\x00\x01\x00\x00" + bytes(16))
    code, _, err = run_cli(["replay", str(other)], capsys)
    assert code == 1 and "different message definition" in err and len(err.splitlines()) == 1
    (tmp_path / "junk.mcap").write_bytes(b"\x89MCAX" + bytes(100))
    code, _, err = run_cli(["replay", str(tmp_path / "junk.mcap")], capsys)
    assert code == 1 and "not an MCAP" in err
    assert not (tmp_path / "never").exists()
    code, _, err = run_cli(["replay", str(good), "-o", str(good)], capsys)
    assert code == 1


def test_damaged_files_are_processed_as_far_as_readable(tmp_path, trajectory, capsys):
    src = write_bag(tmp_path / "src", blocks_of(trajectory, 20), chunk_size=64 * 1024)
    data = next(src.glob("*.mcap")).read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.6)])
    code, out, err = run_cli(["replay", str(cut), "-o", str(tmp_path / "o_cut"), "--csv",
                              str(tmp_path / "cut.csv")], capsys)
    assert code == 3 and "truncated" in err and "error: input damaged" in err.splitlines()[-1]
    st, rows = statuses(tmp_path / "cut.csv")
    assert 60 < len(rows) < 140 and (tmp_path / "o_cut" / "metadata.yaml").exists()
    bad = bytearray(data)
    bad[len(data) // 2: len(data) // 2 + 40] = b"\xff" * 40
    (tmp_path / "bad.mcap").write_bytes(bad)
    code, out, err = run_cli(["replay", str(tmp_path / "bad.mcap"), "--csv", str(tmp_path / "bad.csv")],
                             capsys)
    assert code == 3 and "damaged chunk" in err
    st, rows = statuses(tmp_path / "bad.csv")
    assert any(s & STATUS["GAP"] for s in st) and sum(1 for r in rows if r[CSV_COLUMNS.index("valid")] == "1") > 100


def test_nan_gap_backwards_and_undecodable_are_flagged(tmp_path, trajectory, capsys):
    blocks = blocks_of(trajectory, 100, stop=6000)
    blocks[10].drum_acceleration[5:9] = np.nan                 # NaNs
    del blocks[20]                                              # 100 lost samples: a gap
    blocks[30].stamp_ns -= 50_000_000                           # time goes backwards by 50 ms
    extra = [("/roller/vibration", VIBRATION, T0 + 4_000_000_000, b"\x00\x01\x00\x00garbage")]
    bag = write_bag(tmp_path / "flags", blocks, extra=extra)
    code, out, err = run_cli(["replay", str(bag), "--csv", str(tmp_path / "f.csv")], capsys)
    assert code == 3 and "did not decode" in err         # the garbage message, reported
    st, rows = statuses(tmp_path / "f.csv")
    reasons = " | ".join(r[CSV_COLUMNS.index("reason")] for r in rows)
    assert any(s & STATUS["BAD_SAMPLES"] for s in st) and "non-finite" in reasons
    assert "100 lost sample(s)" in reasons and "timestamp jump of -50.000 ms" in reasons
    valid = [r for r in rows if r[CSV_COLUMNS.index("valid")] == "1"]
    assert len(valid) > 60 and all(math.isfinite(float(r[CSV_COLUMNS.index("ks")])) for r in valid)
    # without the garbage message: still damaged (README: exit 3), one line per kind with counts
    bag2 = write_bag(tmp_path / "flags2", blocks)
    code, out, err = run_cli(["replay", str(bag2)], capsys)
    lines = err.splitlines()
    assert code == 3 and "estimates" in out and "Traceback" not in err
    assert any("4 NaN/inf sample(s) in 1 message(s)" in x for x in lines)
    assert any("first_index jumps forward 1 time(s)" in x and "100 sample(s) missing" in x for x in lines)
    assert any("time goes backwards 1 time(s)" in x for x in lines)
    assert lines[-1].startswith("roller-twin replay: error: input damaged (3 problem(s))")


def test_cli_subprocess_one_line_error(tmp_path):
    """The installed entry point path: a real process, exit status and stderr."""
    (tmp_path / "empty").mkdir()
    proc = subprocess.run([sys.executable, "-m", "roller_twin.cli.main", "replay", str(tmp_path / "empty")],
                          capture_output=True, text=True, cwd=REPO, timeout=60)
    assert proc.returncode == 1
    assert proc.stderr.strip().count("\n") == 0 and "no metadata.yaml" in proc.stderr


def test_estimate_bag_matches_replay(tmp_path, trajectory):
    bag = write_bag(tmp_path / "b", blocks_of(trajectory, 50, stop=3000))
    est = estimate_bag(bag)
    r = replay(bag, tmp_path / "o")
    with BagReader(tmp_path / "o") as reader:
        back = [deserialize(STIFFNESS, m.data) for m in reader.messages()]
    assert len(est) == len(back) == r.estimates
    for a, b in zip(est, back):
        assert a.stamp_ns == b.stamp_ns and a.status == b.status
        assert (a.ks == b.ks) or (math.isnan(a.ks) and math.isnan(b.ks))
