"""Bag I/O: CDR against rosbags' serializer, streams -> bag -> streams round trips read by our
reader, rosbags and mcap + mcap-ros2-support; damage (cut, corrupt bytes, SIGKILLed writer)."""
from __future__ import annotations

import dataclasses
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from roller_twin.bag.convert import (decode_vibration, decode_vibrations, deserialize, encode_vibration,
                                     from_message, merge_vibrations, to_message)
from roller_twin.bag.reader import BagError, BagReader
from roller_twin.bag.recover import recover_bag
from roller_twin.bag.typestore import (EXCITATION, STIFFNESS, TRUTH, VIBRATION, message_definition,
                                       type_hash, typestore)
from roller_twin.bag.writer import SENSOR_DATA, BagWriter
from roller_twin.streams import ExcitationCommand, StiffnessEstimate, TruthBlock, VibrationBlock

REPO = Path(__file__).resolve().parents[1]
CHANNELS = ("drum_acceleration", "frame_acceleration", "eccentric_angle", "excitation_frequency",
            "contact_force")


def vib(k: int, n: int = 200, fs: float = 2000.0, present=(1, 1, 1, 1, 0), frame="drum", t0=10**18):
    rng = np.random.default_rng(k)
    arrays = {c: (rng.normal(size=n) if p else np.zeros(0)) for c, p in zip(CHANNELS, present)}
    return VibrationBlock(stamp_ns=t0 + round(k * n * 1e9 / fs), first_index=k * n, sample_rate=fs,
                          eccentric_moment=0.98, frame_id=frame, **arrays)


def records(seed: int = 0):
    """One record of each type with every field set to a non-default value."""
    rng = np.random.default_rng(seed)
    est = StiffnessEstimate(stamp_ns=1_700_000_000_123_456_789, frame_id="drum_x")
    for i, name in enumerate(StiffnessEstimate.field_names()):
        cur = getattr(est, name)
        if isinstance(cur, bool):
            setattr(est, name, True)
        elif isinstance(cur, int):
            setattr(est, name, int(rng.integers(1, 2**31)))
        elif isinstance(cur, float):
            setattr(est, name, float(rng.normal() * 10 ** (i % 7)))
        elif isinstance(cur, str):
            setattr(est, name, f"{name} µ")
    truth = TruthBlock(stamp_ns=1_700_000_000_000_000_001, first_index=2**35, sample_rate=1000.0,
                       model="4dof")
    for name in ("ks", "cs", "soil_mass", "drum_displacement", "soil_displacement", "frame_displacement",
                 "drum_velocity", "contact_force", "drum_roll", "frame_roll", "travel_distance",
                 "travel_speed"):
        setattr(truth, name, rng.normal(size=7))
    truth.in_contact = rng.random(7) > 0.5
    return [vib(3, present=(1, 1, 1, 1, 1)), est, truth,
            ExcitationCommand(stamp_ns=1_700_000_000_5, frequency=28.5, eccentric_moment=2.32)]


def assert_record_equal(a, b):
    assert type(a) is type(b)
    for name, va in vars(a).items():
        vb = getattr(b, name)
        if isinstance(va, np.ndarray):
            assert va.dtype == vb.dtype or (va.dtype.kind == vb.dtype.kind == "f"), name
            np.testing.assert_array_equal(va, vb, err_msg=name)
        else:
            assert va == vb, name


@pytest.mark.parametrize("present", [(1, 1, 1, 1, 0), (0, 1, 0, 1, 1), (1, 0, 0, 0, 0), (0,) * 5, (1,) * 5])
@pytest.mark.parametrize("frame", ["", "d", "drum", "drum_link7"])
def test_vibration_cdr_matches_rosbags(present, frame):
    ts = typestore()
    for n in (1, 3):
        b = vib(1, n=n, present=present, frame=frame, t0=-1_500_000_001)
        mine = encode_vibration(b)
        assert mine == bytes(ts.serialize_cdr(to_message(b), VIBRATION))
        assert_record_equal(decode_vibration(mine), from_message(ts.deserialize_cdr(mine, VIBRATION)))
        assert_record_equal(decode_vibration(mine), b)


def test_batch_decode_and_merge_rules():
    blocks = [vib(k, n=1) for k in range(3000)]
    blocks[1000].stamp_ns += 100_000          # 0.2 sample of jitter: not merged with neighbours
    del blocks[2000]                          # lost sample: a first_index gap
    blocks[2500].eccentric_moment = 2.32      # moment change splits
    datas = [encode_vibration(b) for b in blocks]
    single = [decode_vibration(d) for d in datas]
    for a, b in zip(decode_vibrations(datas, merge=False), single):
        assert_record_equal(a, b)
    merged = decode_vibrations(datas)
    assert [(m.first_index, len(m)) for m in merged] == \
        [(0, 1000), (1000, 1), (1001, 999), (2001, 500), (2501, 1), (2502, 498)]
    assert [(m.first_index, len(m)) for m in merged] == [(m.first_index, len(m)) for m in merge_vibrations(single)]
    whole = np.concatenate([m.drum_acceleration for m in merged])
    np.testing.assert_array_equal(whole, np.concatenate([b.drum_acceleration for b in single]))
    # time going backwards is never merged
    back = [vib(0, n=10), vib(1, n=10)]
    back[1].stamp_ns = back[0].stamp_ns - 1
    assert len(decode_vibrations([encode_vibration(b) for b in back])) == 2


def test_round_trip_and_independent_readers(tmp_path):
    recs = records()
    bag = tmp_path / "rt"
    topics = ["/roller/vibration", "/roller/soil_stiffness", "/roller/truth", "/roller/excitation_command"]
    with BagWriter(bag, chunk_size=4096) as w:
        w.add_topic(topics[0], VIBRATION, qos=SENSOR_DATA)
        for rep in range(20):
            for topic, r in zip(topics, recs):
                w.write_record(topic, r, stamp_ns=r.stamp_ns + rep)
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap" and meta["message_count"] == 80
    by_topic = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    assert by_topic[topics[0]]["topic_metadata"]["offered_qos_profiles"][0]["reliability"] == "best_effort"
    # hashes equal those rosidl generated for the built interface package (when it is built)
    share = Path(sys.prefix) / "share" / "roller_twin_msgs" / "msg"
    for t in topics:
        msgtype = by_topic[t]["topic_metadata"]["type"]
        assert by_topic[t]["message_count"] == 20
        js = share / (msgtype.rsplit("/", 1)[1] + ".json")
        if js.exists():
            assert json.loads(js.read_text())["type_hashes"][0]["hash_string"] == type_hash(msgtype)

    # our reader
    with BagReader(bag) as reader:
        got = [deserialize(m.msgtype, m.data) for m in reader.messages()]
        assert reader.problems == []
    assert len(got) == 80
    for i, g in enumerate(got[:4]):
        assert_record_equal(g, recs[i])

    # rosbags
    from rosbags.rosbag2 import Reader
    ts = typestore()
    with Reader(bag) as reader:
        assert reader.message_count == 80
        seen = {}
        for conn, stamp, raw in reader.messages():
            seen.setdefault(conn.topic, from_message(ts.deserialize_cdr(raw, conn.msgtype), conn.msgtype))
    for t, r in zip(topics, recs):
        assert_record_equal(seen[t], r)

    # mcap + mcap-ros2-support, decoding from the definitions embedded in the file only
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    count = 0
    with open(next(bag.glob("*.mcap")), "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            assert schema.encoding == "ros2msg" and channel.message_encoding == "cdr"
            assert schema.data.decode() == message_definition(schema.name)
            assert channel.metadata["topic_type_hash"] == type_hash(schema.name)
            count += 1
            if schema.name == STIFFNESS:
                assert decoded.ks == recs[1].ks and decoded.reason == recs[1].reason
            elif schema.name == TRUTH:
                np.testing.assert_array_equal(np.asarray(decoded.in_contact, bool), recs[2].in_contact)
            elif schema.name == EXCITATION:
                assert decoded.frequency == 28.5
            else:
                np.testing.assert_array_equal(decoded.contact_force, recs[0].contact_force)
        assert {m.name for m in reader.iter_metadata()} == {"rosbag2", "roller_twin"}   # issue 24
    assert count == 80


def test_definition_is_complete_ros2msg():
    text = message_definition(VIBRATION)
    assert text.startswith((REPO / "msg_defs/msg/RollerVibration.msg").read_text().rstrip("\n"))
    assert "\nMSG: std_msgs/Header\n" in text and "\nMSG: builtin_interfaces/Time\n" in text
    assert "uint32 STATUS_GAP = 4" in message_definition(STIFFNESS)


def _write_bag(path, n=400, chunk_size=16 * 1024):
    with BagWriter(path, chunk_size=chunk_size) as w:
        for k in range(n):
            w.write_record("/roller/vibration", vib(k))
    return next(Path(path).glob("*.mcap"))


def test_cut_and_corrupt_files_read_what_is_readable(tmp_path):
    src = _write_bag(tmp_path / "good")
    data = src.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    with BagReader(cut) as r:
        got = [decode_vibration(m.data) for m in r.messages()]
    assert 100 < len(got) < 400 and [g.first_index for g in got] == [k * 200 for k in range(len(got))]
    assert any("truncated" in p for p in r.problems) and all("\n" not in p for p in r.problems)
    bad = bytearray(data)
    bad[len(data) // 3: len(data) // 3 + 64] = os.urandom(64)
    (tmp_path / "bad.mcap").write_bytes(bad)
    with BagReader(tmp_path / "bad.mcap") as r:
        got = [decode_vibration(m.data) for m in r.messages()]
    assert 300 < len(got) < 400 and r.problems
    idx = [g.first_index for g in got]
    assert idx == sorted(idx) and idx[-1] == 399 * 200    # chunks after the damage are read
    for b in (b"", b"not an mcap at all"):
        (tmp_path / "x.mcap").write_bytes(b)
        with pytest.raises(BagError, match="not an MCAP"):
            BagReader(tmp_path / "x.mcap")
    (tmp_path / "nometa").mkdir()
    with pytest.raises(BagError, match="no metadata.yaml"):
        BagReader(tmp_path / "nometa")


_CHILD = r"""
import sys, numpy as np
sys.path.insert(0, sys.argv[2])
from roller_twin.bag.writer import BagWriter
from roller_twin.streams import VibrationBlock
w = BagWriter(sys.argv[1], flush_period=0.02)
k = 0
while True:
    b = VibrationBlock(stamp_ns=10**18 + k * 10**8, first_index=k * 200, sample_rate=2000.0,
                       eccentric_moment=0.98, drum_acceleration=np.full(200, float(k)))
    w.write_record("/roller/vibration", b)
    k += 1
    if w._pending == 0:
        print(k, flush=True)
"""


def test_sigkilled_writer_is_readable_and_recoverable(tmp_path):
    bag = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-c", _CHILD, str(bag), str(REPO)], stdout=subprocess.PIPE,
                            text=True)
    flushed = 0
    try:
        for line in proc.stdout:
            flushed = int(line)
            if flushed >= 300:
                break
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    assert flushed >= 300 and not (bag / "metadata.yaml").exists()
    with pytest.raises(BagError, match="recover"):
        BagReader(bag)
    with BagReader(next(bag.glob("*.mcap"))) as r:
        got = [decode_vibration(m.data) for m in r.messages()]
    assert len(got) >= flushed
    assert [g.drum_acceleration[0] for g in got] == list(range(len(got)))
    report = recover_bag(bag)
    assert report.messages == len(got) and report.original.exists()
    from rosbags.rosbag2 import Reader
    with Reader(bag) as reader:
        assert reader.message_count == len(got)
        assert [c.topic for c in reader.connections] == ["/roller/vibration"]
    with BagReader(bag) as r:
        assert r.topics["/roller/vibration"].count == len(got)
        assert sum(1 for _ in r.messages()) == len(got) and r.problems == []


def test_sqlite3_bag_and_recover_cli(tmp_path, capsys):
    """A Humble-style .db3 bag (written by rosbags) reads like an MCAP one; `recover` on a cut file."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from roller_twin.cli.main import main

    ts = typestore()
    blocks = [vib(k) for k in range(5)]
    with Writer(tmp_path / "db", version=8, storage_plugin=StoragePlugin.SQLITE3) as w:
        conn = w.add_connection("/roller/vibration", VIBRATION, typestore=ts)
        for b in blocks:
            w.write(conn, b.stamp_ns, encode_vibration(b))
    with BagReader(tmp_path / "db") as r:
        assert r.storage == "sqlite3" and r.topics["/roller/vibration"].count == 5
        for m, b in zip(r.messages(), blocks):
            assert_record_equal(decode_vibration(m.data), b)
    src = _write_bag(tmp_path / "good", n=100)
    data = src.read_bytes()
    (tmp_path / "cut.mcap").write_bytes(data[: len(data) * 2 // 3])
    assert main(["recover", str(tmp_path / "cut.mcap")]) == 0
    out, err = capsys.readouterr()
    assert "recovered" in out and "truncated" in err and "Traceback" not in err
    with BagReader(tmp_path / "cut") as r:
        n = sum(1 for _ in r.messages())
        assert 40 < n < 100 and r.problems == [] and r.topics["/roller/vibration"].count == n
    assert main(["recover", str(tmp_path / "nothing")]) == 1
    assert "no such file" in capsys.readouterr().err


@pytest.mark.parametrize("cut,missing", [
    ("\n# pooling", ("pooled_cycles", "ks_secant")),    # v1: before pooled_cycles
    ("\n# secant", ("ks_secant",))])                    # v2: before ks_secant
def test_stiffness_of_a_previous_message_version_still_decodes(tmp_path, cut, missing):
    """A bag recorded with an earlier SoilStiffness (v1: before pooled_cycles, v2: before
    ks_secant) keeps decoding, with the definition the bag embeds (a type store per type
    hash): every other field as recorded, the missing ones at their defaults (pooled_cycles 0,
    ks_secant NaN); garbage still fails clearly."""
    from roller_twin.bag.convert import CdrError, deserialize, to_message
    from roller_twin.bag.typestore import STIFFNESS, definition_hash, message_definition, store_for, type_hash
    from roller_twin.bag.writer import BagWriter

    today = message_definition(STIFFNESS)
    separator = "\n" + "=" * 80 + "\n"
    own, dependencies = today.split(separator, 1)
    assert cut in own
    old_def = own.split(cut, 1)[0] + separator + dependencies   # without the later fields
    old_hash = definition_hash(STIFFNESS, old_def)
    assert old_hash.startswith("RIHS01_") and old_hash != type_hash(STIFFNESS)
    assert store_for(STIFFNESS, today) is store_for(STIFFNESS, "")     # today's schema: shared store
    old_store = store_for(STIFFNESS, old_def)
    est = records()[1]            # every field set
    assert est.pooled_cycles > 0 and np.isfinite(est.ks_secant)
    msg = to_message(est)
    cls = old_store.types[STIFFNESS]
    assert set(StiffnessEstimate.field_names()) - set(cls.__dataclass_fields__) == set(missing)
    old = cls(**{name: getattr(msg, name) for name in cls.__dataclass_fields__})
    data = bytes(old_store.serialize_cdr(old, STIFFNESS))
    with BagWriter(tmp_path / "old") as w:
        w.add_topic("/roller/soil_stiffness", STIFFNESS, definition=old_def, rihs01=old_hash)
        w.write("/roller/soil_stiffness", est.stamp_ns, data)
    with BagReader(tmp_path / "old") as r:
        info = r.topics["/roller/soil_stiffness"]
        (m,) = list(r.messages())
    assert info.type_hash == old_hash
    back = deserialize(m.msgtype, m.data, info.definition)
    default = StiffnessEstimate(stamp_ns=0)
    for name in missing:     # pooled_cycles 0, ks_secant NaN
        got, want = getattr(back, name), getattr(default, name)
        assert got == want or (np.isnan(got) and np.isnan(want)), (name, got)
    assert_record_equal(dataclasses.replace(back, **{n: getattr(est, n) for n in missing}), est)
    with pytest.raises(CdrError):
        deserialize(STIFFNESS, data, today)       # old bytes do not decode as today's version
    with pytest.raises(CdrError):
        deserialize(STIFFNESS, data[:40], info.definition)
