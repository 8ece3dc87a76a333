"""Fast replay output and per-sample input paths (issue 6 performance): each fast path gives
exactly what the reference path gives — rosbags' serializer for SoilStiffness CDR, the csv
module for CSV text, mcap's Writer.add_message for the MCAP file, one-by-one decoding plus
merge_vibrations for decode_vibrations — and a whole replay's outputs equal the reference
outputs built from the same estimates."""
from __future__ import annotations

import csv
import io
import math
from types import SimpleNamespace

import numpy as np
import pytest

from roller_twin.bag.convert import (CdrError, decode_vibration, decode_vibrations, deserialize,
                                     encode_stiffness, encode_vibration, merge_vibrations, serialize,
                                     to_message)
from roller_twin.bag.reader import BagReader
from roller_twin.bag.replay import CSV_COLUMNS, EstimateCsv, estimate_bag, estimate_row, replay
from roller_twin.bag.typestore import STIFFNESS, VIBRATION, typestore
from roller_twin.bag.writer import BagWriter
from roller_twin.model.integrate import simulate
from roller_twin.model.soil import SoilParams
from roller_twin.streams import StiffnessEstimate, VibrationBlock

FS = 2000.0
T0 = 1_700_000_000 * 10**9
TEXTS = ["", "a", "ab", "abc", "abcd", "harmonic", "regression", "model_fit", "héllo wörld ✓", "日本語",
         "x" * 13, 'comma, "quote"', "line\nbreak", "cr\rhere", "100% sure"]
FLOATS = [math.nan, math.inf, -math.inf, 0.0, -0.0, 0.1, 1e16, 1e-5, 5e-324, 1.7976931348623157e308,
          58e6, 30.0]
INT_FIELDS = {"cycle_index": 2**64 - 1, "first_sample_index": 2**64 - 1, "sample_count": 2**64 - 1,
              "status": 2**32 - 1, "pooled_cycles": 2**32 - 1}


def random_estimate(rng) -> StiffnessEstimate:
    kw = {}
    for name in StiffnessEstimate.field_names():
        default = getattr(StiffnessEstimate(0), name)
        if name in INT_FIELDS:
            kw[name] = [0, 1, INT_FIELDS[name], int(rng.random() * INT_FIELDS[name])][rng.integers(4)]
        elif isinstance(default, bool):
            kw[name] = bool(rng.integers(2))
        elif isinstance(default, str):
            kw[name] = TEXTS[rng.integers(len(TEXTS))]
        else:
            kw[name] = float(FLOATS[rng.integers(len(FLOATS))] if rng.random() < 0.4 else rng.normal() * 1e7)
    stamp = [0, T0 + int(rng.integers(0, 10**12)), 2**31 * 10**9 - 1, -(2**31) * 10**9][rng.integers(4)]
    return StiffnessEstimate(stamp_ns=stamp, frame_id=TEXTS[rng.integers(len(TEXTS))], **kw)


def test_soil_stiffness_cdr_identical_to_rosbags():
    rng = np.random.default_rng(6)
    ts = typestore()
    for _ in range(1500):
        e = random_estimate(rng)
        data = encode_stiffness(e)
        assert data == bytes(ts.serialize_cdr(to_message(e), STIFFNESS))
        assert serialize(e) == (STIFFNESS, data)
        back = deserialize(STIFFNESS, data)
        for name in StiffnessEstimate.field_names() + ["stamp_ns", "frame_id"]:
            a, b = getattr(back, name), getattr(e, name)
            assert a == b or (isinstance(a, float) and math.isnan(a) and math.isnan(b)), name


@pytest.mark.parametrize("bad", [dict(cycle_index=-1), dict(status=2**32), dict(stamp_ns=2**31 * 10**9),
                                 dict(ks="x"), dict(reason="\udcff")])
def test_soil_stiffness_cdr_bad_values_are_clear_errors(bad):
    e = StiffnessEstimate(**{"stamp_ns": T0, **bad})
    with pytest.raises(ValueError, match="cannot serialize StiffnessEstimate"):
        serialize(e)


def test_soil_stiffness_cdr_numpy_scalars_as_rosbags():
    e = StiffnessEstimate(stamp_ns=np.int64(T0), cycle_index=np.uint64(7), ks=np.float64(5e7),
                          cs=np.float32(2e5), valid=np.bool_(True), status=np.int32(4), sample_count=3)
    assert encode_stiffness(e) == bytes(typestore().serialize_cdr(to_message(e), STIFFNESS))


def csv_reference(rows) -> str:
    buf = io.StringIO()
    csv.writer(buf).writerows(rows)
    return buf.getvalue()


def test_estimate_csv_text_equals_csv_writer_of_estimate_row():
    rng = np.random.default_rng(11)
    es = [random_estimate(rng) for _ in range(400)]
    es += [StiffnessEstimate(stamp_ns=T0, status=np.uint32(3), valid=np.bool_(True), ks=np.float64(1.0)),
           StiffnessEstimate(stamp_ns=np.int64(T0), cycle_index=True, sample_count=np.uint64(2)),
           StiffnessEstimate(stamp_ns=-1, method="a,b", reason='say "no"', frame_id="f\n"),
           StiffnessEstimate(stamp_ns=T0, method=3, reason=None, frame_id=2.5)]
    buf = io.StringIO()
    out = EstimateCsv(buf)
    out.write(es[:150])
    out.write(es[150:])
    assert buf.getvalue() == csv_reference([CSV_COLUMNS] + [estimate_row(e) for e in es])


def test_write_many_gives_the_same_file_as_write(tmp_path):
    rng = np.random.default_rng(9)
    stamps = np.sort(rng.integers(0, 10**12, 2500)).tolist()
    datas = [rng.bytes(int(rng.integers(1, 3000))) for _ in stamps]
    for name, many in (("one", False), ("many", True)):
        with BagWriter(tmp_path / name, chunk_size=64 * 1024, flush_period=1e9, file_name="x.mcap") as w:
            w.add_topic("/a", STIFFNESS)
            w.add_topic("/b", VIBRATION)
            parts = [("/a", 0, 900), ("/b", 900, 1000), ("/a", 1000, 1001), ("/a", 1001, 2500)]
            for topic, i, j in parts:
                if many:
                    w.write_many(topic, stamps[i:j], datas[i:j])
                else:
                    for s, d in zip(stamps[i:j], datas[i:j]):
                        w.write(topic, s, d)
    assert (tmp_path / "one" / "x.mcap").read_bytes() == (tmp_path / "many" / "x.mcap").read_bytes()
    assert (tmp_path / "one" / "metadata.yaml").read_text() == (tmp_path / "many" / "metadata.yaml").read_text()
    with BagReader(tmp_path / "many") as r:
        got = [(m.log_time, m.data) for m in r.messages()]
    assert got == list(zip(stamps, datas))


def test_write_many_bad_input(tmp_path):
    with BagWriter(tmp_path / "b") as w:
        w.add_topic("/a", STIFFNESS)
        with pytest.raises(OSError, match="not declared"):
            w.write_many("/nope", [1], [b"x"])
        with pytest.raises(ValueError, match="2 stamps for 1 messages"):
            w.write_many("/a", [1, 2], [b"x"])
        with pytest.raises(ValueError, match="negative receive time"):
            w.write_many("/a", [1, -5], [b"x", b"y"])
    with BagReader(tmp_path / "b") as r:
        assert [m.log_time for m in r.messages()] == [1]  # what came before the bad one


def sample_messages(n_msgs=600, per=1, start=0):
    rng = np.random.default_rng(10)
    out = []
    for k in range(n_msgs):
        a = start + k * per
        out.append(VibrationBlock(stamp_ns=T0 + round(a * 1e9 / FS), first_index=a, sample_rate=FS,
                                  eccentric_moment=0.98, drum_acceleration=rng.normal(size=per),
                                  frame_acceleration=rng.normal(size=per), eccentric_angle=rng.random(per),
                                  excitation_frequency=np.full(per, 30.0)))
    return out


def assert_blocks_equal(got, want):
    assert len(got) == len(want)
    for g, w in zip(got, want):
        for name in ("stamp_ns", "first_index", "sample_rate", "eccentric_moment", "frame_id"):
            assert getattr(g, name) == getattr(w, name), name
        for name in ("drum_acceleration", "frame_acceleration", "eccentric_angle", "excitation_frequency",
                     "contact_force"):
            np.testing.assert_array_equal(getattr(g, name), getattr(w, name), err_msg=name)


def test_decode_vibrations_mixed_layouts_equal_one_by_one():
    blocks = sample_messages()
    # same length, other layouts: contact force instead of frame, another frame_id of equal length,
    # a gap, a NaN, a time jump, a changed rate
    blocks[100].contact_force, blocks[100].frame_acceleration = blocks[100].frame_acceleration, np.zeros(0)
    blocks[200].frame_id = "dru2"
    blocks[300].first_index += 5
    blocks[350].drum_acceleration = np.array([math.nan])
    blocks[400].stamp_ns += 2
    for i, b in enumerate(blocks[500:]):  # 1 kHz from message 500 on, on its own time line
        b.sample_rate, b.stamp_ns = 1000.0, blocks[500].stamp_ns + i * 10**6
    datas = [encode_vibration(b) for b in blocks]
    datas.insert(450, encode_vibration(VibrationBlock(T0, 10**6, FS, 0.98, *(np.ones(3),) * 4)))
    one_by_one = [decode_vibration(d) for d in datas]
    assert_blocks_equal(decode_vibrations(datas, merge=False), one_by_one)
    merged = decode_vibrations(datas, merge=True)
    assert_blocks_equal(merged, merge_vibrations(one_by_one))
    assert 8 < len(merged) < 20


def test_decode_vibrations_bad_header_inside_a_run():
    datas = [encode_vibration(b) for b in sample_messages(50)]
    datas[20] = b"\x00\x00" + datas[20][2:]  # big-endian/garbage encapsulation, same length
    with pytest.raises(CdrError, match="encapsulation"):
        decode_vibrations(datas)
    assert_blocks_equal(decode_vibrations(datas[:20]), merge_vibrations([decode_vibration(d) for d in datas[:20]]))


@pytest.fixture(scope="module")
def vib_bag(tmp_path_factory):
    tr = simulate(soil=SoilParams(ks=58e6, cs=210e3), t_end=3.0, frequency=30.0, eccentric_moment=0.98,
                  output_rate=FS)
    path = tmp_path_factory.mktemp("fast") / "in"
    with BagWriter(path) as w:
        for a in range(len(tr.t) - 1):
            w.write_record("/roller/vibration", VibrationBlock(
                stamp_ns=T0 + round(a * 1e9 / FS), first_index=a, sample_rate=FS, eccentric_moment=0.98,
                drum_acceleration=-tr.ad[a:a + 1], frame_acceleration=-tr.af[a:a + 1],
                eccentric_angle=tr.theta[a:a + 1].copy(), excitation_frequency=tr.frequency[a:a + 1].copy()))
    return path


def test_replay_outputs_equal_the_reference_outputs(vib_bag, tmp_path):
    """Bag and CSV of a replay (one message per sample) = rosbags serializer and csv.writer of
    the estimates estimate_bag gives for the same bag without merging."""
    res = replay(vib_bag, tmp_path / "out", csv_path=tmp_path / "e.csv")
    estimates = estimate_bag(vib_bag, merge=False)
    assert res.estimates == len(estimates) > 80 and res.valid == sum(e.valid for e in estimates)
    ts = typestore()
    with BagReader(tmp_path / "out") as r:
        got = [(m.log_time, m.data) for m in r.messages()]
    assert got == [(e.stamp_ns, bytes(ts.serialize_cdr(to_message(e), STIFFNESS))) for e in estimates]
    want = csv_reference([CSV_COLUMNS] + [estimate_row(e) for e in estimates])
    with open(tmp_path / "e.csv", newline="") as f:
        assert f.read() == want


def test_replay_failing_midway_leaves_no_output(vib_bag, tmp_path):
    """An estimate that cannot be serialized stops the replay with a clear error, and neither
    output exists afterwards (nor a temporary): all or nothing (issue 13)."""
    class Breaking:
        def __init__(self):
            from roller_twin.estimation.estimator import SoilStiffnessEstimator
            self.inner, self.n = SoilStiffnessEstimator(), 0

        def process(self, block):
            out = self.inner.process(block)
            for e in out:
                self.n += 1
                if self.n == 20:
                    e.status = -1  # uint32 cannot hold it
            return out

        def flush(self):
            return self.inner.flush()

    with pytest.raises(ValueError, match="cannot serialize"):
        replay(vib_bag, tmp_path / "out", csv_path=tmp_path / "e.csv", estimator=Breaking())
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_soil_layout_follows_the_message_definition():
    """The encoder's layout is read from SoilStiffness.msg: its fields in message order, the
    strings between runs of primitives, the struct codes of the ROS types; a field added to
    the definition (and to StiffnessEstimate) is encoded with no change to the encoder."""
    from roller_twin.bag import convert
    layout = convert._soil_layout()
    names = StiffnessEstimate.field_names()
    assert [n for n, _ in layout.codes] == names
    assert layout.strings == ["method", "reason"]
    assert layout.fields == [n for n in names if n not in ("method", "reason")]
    codes = dict(layout.codes)
    assert (codes["cycle_index"], codes["status"], codes["valid"], codes["ks"]) == ("Q", "I", "?", "d")
    # empty frame_id/method/reason: 80 bytes up to status, the strings, then 8-aligned floats
    st = layout.struct_for(0, (0, 0))
    e = StiffnessEstimate(stamp_ns=T0, frame_id="", method="", reason="")
    assert st.size == len(bytes(typestore().serialize_cdr(to_message(e), STIFFNESS)))


def test_soil_stiffness_encoder_takes_a_new_field():
    """A SoilStiffness version with one more float64 after a new string: the layout built from
    its definition encodes byte for byte what rosbags serializes for it."""
    from rosbags.typesys import get_types_from_msg
    from roller_twin.bag import convert
    from roller_twin.bag.typestore import message_definition
    own = message_definition(STIFFNESS).split("\n" + "=" * 80)[0]
    name = "roller_twin_test/msg/SoilStiffnessPlus"
    plus = get_types_from_msg(own + "\nstring note\nfloat64 extra\n", name)
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(plus)
    layout = convert._SoilLayout(store.fielddefs[name][1])
    assert layout.strings == ["method", "reason", "note"] and layout.fields[-1] == "extra"
    cls = store.types[name]
    rng = np.random.default_rng(3)
    for _ in range(50):
        e = random_estimate(rng)
        note, extra = TEXTS[rng.integers(len(TEXTS))], float(rng.normal())
        msg = to_message(e)
        kw = {f: getattr(msg, f) for f in ["header"] + StiffnessEstimate.field_names()}
        want = bytes(store.serialize_cdr(cls(**kw, note=note, extra=extra), name))
        assert layout.encode(SimpleNamespace(**vars(e), note=note, extra=extra)) == want


def test_rosbag2_metadata_record_is_metadata_yaml(tmp_path):
    """The MCAP 'rosbag2' metadata record carries metadata.yaml's mapping (as rosbag2 writes it)."""
    import yaml
    from mcap.reader import make_reader

    from roller_twin.bag.writer import LATCHED, SENSOR_DATA
    with BagWriter(tmp_path / "b", custom_data={"replayed_from": "x: y"}) as w:
        w.add_topic("/a", STIFFNESS, qos=SENSOR_DATA)
        w.add_topic("/b", VIBRATION, qos=[LATCHED, SENSOR_DATA])
        w.add_topic("/c", STIFFNESS)
        w.write_many("/a", [5, 9], [b"ab", b"cd"])
        w.write("/b", 7, b"x")
    info = yaml.safe_load((tmp_path / "b" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    with open(tmp_path / "b" / "b_0.mcap", "rb") as f:
        records = {m.name: m.metadata for m in make_reader(f).iter_metadata()}
    assert records["rosbag2"]["serialized_metadata"] == yaml.safe_dump(info, sort_keys=False)
    assert info["message_count"] == 3 and info["duration"]["nanoseconds"] == 4
