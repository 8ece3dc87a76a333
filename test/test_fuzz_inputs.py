"""Issue 13: property-based fuzz (hypothesis) of import-csv and of the bag reader / replay:
random bad cells, random cuts, random byte flips. Never a traceback, never a silent loss
beyond the damaged part, never a damaged message passed on as good, exit codes as documented
(README: 0 ok, 1 error with nothing written, 3 damaged but processed). Bounded examples, no
deadline: seconds, not minutes."""
from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from roller_twin.bag.convert import decode_vibration
from roller_twin.bag.reader import BagError, BagReader
from roller_twin.bag.writer import BagWriter
from roller_twin.cli.main import main
from roller_twin.streams import VibrationBlock

REPO = Path(__file__).resolve().parents[1]
ROWS = 600
SETTINGS = dict(deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                      HealthCheck.too_slow], derandomize=True)
ARGS = ["--time-col", "time_ms", "--time-unit", "ms", "--drum-col", "drum_g", "--frame-col", "frame_g",
        "--acc-unit", "g", "--gravity", "included", "--angle-col", "eccentric_deg", "--angle-unit", "deg",
        "--eccentric-moment", "0.98"]
LINES = (REPO / "bags" / "daq_export.csv").read_text().splitlines()[:2 + ROWS]   # comment, header, rows

# cell texts: junk, empty, non-finite, overflowing, numbers in other notations; no delimiter/quote/#
CELL = st.one_of(st.sampled_from(["x", "", " ", "nan", "inf", "-inf", "1e999", "--", "1;5", "0x10", "½", "NaN"]),
                 st.text(alphabet=st.characters(blacklist_characters=',"#\r\n', blacklist_categories=("Cs",)),
                         max_size=4))


def _bad(text: str) -> bool:
    try:
        return not math.isfinite(float(text))
    except ValueError:
        return True


@st.composite
def damaged_csv(draw):
    cells = draw(st.dictionaries(st.tuples(st.integers(0, ROWS - 1), st.integers(0, 3)), CELL, max_size=12))
    # a time cell gets only junk (a number there would reorder the rows: refused, tested elsewhere)
    cells = {k: (v if k[1] or _bad(v) else "x") for k, v in cells.items()}
    return cells


def samples(bag):
    with BagReader(bag) as r:
        blocks = [decode_vibration(m.data) for m in r.messages()]
        assert r.problems == []
    return {c: np.concatenate([getattr(b, c) for b in blocks]) for c in
            ("drum_acceleration", "frame_acceleration", "eccentric_angle")}


@settings(max_examples=40, **SETTINGS)
@given(cells=damaged_csv())
def test_import_csv_bad_cells_cost_their_samples_only(tmp_path_factory, cells):
    tmp = tmp_path_factory.mktemp("csv")
    lines = list(LINES)
    for (row, col), text in cells.items():
        parts = lines[2 + row].split(",")
        parts[col] = text
        lines[2 + row] = ",".join(parts)
    src = tmp / "in.csv"
    src.write_text("\n".join(lines) + "\n")
    code = main(["import-csv", str(src), "-o", str(tmp / "bag")] + ARGS)     # raises nothing
    bad = {k for k, v in cells.items() if _bad(v)}
    no_time = {r for r, c in bad if c == 0}
    assert code == (3 if bad else 0)
    s = samples(tmp / "bag")
    assert len(s["drum_acceleration"]) == ROWS - len(no_time)             # only rows without a time go
    keep = [r for r in range(ROWS) if r not in no_time]
    for col, name in ((1, "drum_acceleration"), (2, "frame_acceleration"), (3, "eccentric_angle")):
        want = [i for i, r in enumerate(keep) if (r, col) in bad]
        assert np.flatnonzero(~np.isfinite(s[name])).tolist() == want, name   # exactly the bad cells


@settings(max_examples=25, **SETTINGS)
@given(cut=st.floats(0.0, 1.0), garbage=st.binary(max_size=40))
def test_import_csv_cut_or_garbage_tail_never_a_traceback(tmp_path_factory, cut, garbage):
    tmp = tmp_path_factory.mktemp("cut")
    data = ("\n".join(LINES) + "\n").encode()
    src = tmp / "in.csv"
    src.write_bytes(data[: int(len(data) * cut)] + garbage)
    code = main(["import-csv", str(src), "-o", str(tmp / "bag")] + ARGS)
    assert code in (0, 1, 3)
    if code == 1:
        assert not (tmp / "bag").exists()                                    # nothing half-written
    else:
        assert len(samples(tmp / "bag")["drum_acceleration"]) > 0


# ------------------------------------------------------------------------------------ bags
N_MSG = 240


@pytest.fixture(scope="module")
def clean_bag(tmp_path_factory):
    """240 RollerVibration messages of 20 samples in uncompressed chunks of ~1 kB (4 per chunk)."""
    path = tmp_path_factory.mktemp("bag") / "b"
    rng = np.random.default_rng(5)
    with BagWriter(path, chunk_size=1024, compression="none") as w:
        for k in range(N_MSG):
            w.write_record("/roller/vibration", VibrationBlock(
                stamp_ns=10**18 + k * 10**7, first_index=20 * k, sample_rate=2000.0, eccentric_moment=0.98,
                drum_acceleration=rng.normal(size=20)))
    mcap = next(path.glob("*.mcap"))
    with BagReader(mcap) as r:
        msgs = [(m.topic, m.log_time, m.data) for m in r.messages()]
    assert len(msgs) == N_MSG
    return mcap, msgs


@settings(max_examples=60, **SETTINGS)
@given(cut=st.one_of(st.none(), st.floats(0.0, 1.0)),
       flips=st.lists(st.tuples(st.floats(0.0, 1.0), st.integers(1, 255)), max_size=3))
def test_bag_reader_cuts_and_flips(clean_bag, tmp_path_factory, cut, flips):
    mcap, originals = clean_bag
    data = bytearray(mcap.read_bytes())
    size = len(data) if cut is None else int(len(data) * cut)
    for where, xor in flips:
        data[min(int(where * len(data)), len(data) - 1)] ^= xor
    del data[size:]
    path = tmp_path_factory.mktemp("dmg") / "x.mcap"
    path.write_bytes(bytes(data))
    try:
        reader = BagReader(path)
        got = [(m.topic, m.log_time, m.data) for m in reader.messages()]
    except BagError:      # not an MCAP any more (magic bytes hit, or cut before them): one line
        assert size < 8 or any(int(w * len(mcap.read_bytes())) < 8 for w, _ in flips)
        return
    known = set(originals)
    assert all(m in known for m in got)           # a damaged message is never passed on as good
    if len(got) < N_MSG:
        assert reader.problems                    # a loss is always reported
    clean = mcap.read_bytes()
    first_chunk_end = 8 + 9 + int.from_bytes(clean[9:17], "little")
    first_chunk_end += 9 + int.from_bytes(clean[first_chunk_end + 1:first_chunk_end + 9], "little")
    if any(int(w * len(clean)) < first_chunk_end for w, _ in flips):
        # the first chunk holds the channel's definition: without it (and with the summary cut
        # off) no message can be attributed; that is said, not hidden
        assert len(got) == N_MSG or any("definition" in p or "damaged" in p or "corrupt" in p
                                        for p in reader.problems)
        return
    per_chunk = 4
    if cut is None:                               # flips: at most the damaged chunks are lost
        assert len(got) >= N_MSG - (len(flips) + 1) * per_chunk * 2
    else:                                         # a cut: everything well before it is kept
        assert len(got) >= int(N_MSG * size / len(mcap.read_bytes())) - 4 * per_chunk


@settings(max_examples=8, **SETTINGS)
@given(cut=st.floats(0.05, 1.0), flips=st.lists(st.tuples(st.floats(0.01, 1.0), st.integers(1, 255)),
                                                 max_size=2))
def test_replay_of_damaged_bag_exit_codes(tmp_path_factory, cut, flips, capsys):
    src = next((REPO / "bags" / "twin_steady").glob("*.mcap")).read_bytes()
    data = bytearray(src[: int(len(src) * cut)])
    for where, xor in flips:
        if data:
            data[min(int(where * len(data)), len(data) - 1)] ^= xor
    tmp = tmp_path_factory.mktemp("rp")
    (tmp / "x.mcap").write_bytes(bytes(data))
    code = main(["replay", str(tmp / "x.mcap"), "--csv", str(tmp / "e.csv")])
    err = capsys.readouterr().err
    assert code in (0, 1, 3) and "Traceback" not in err
    assert (code == 1) == (not (tmp / "e.csv").exists())
    if code == 0:
        assert err == ""
    else:
        assert err.splitlines()[-1].startswith("roller-twin replay: error:")
