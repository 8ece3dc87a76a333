"""Issue 13 items 4 and 8: a bad cell costs its own sample; unsorted or duplicate times, a BOM,
';' with decimal commas and overflowing values are detected or handled, in one line each."""
from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from roller_twin.bag.convert import decode_vibration
from roller_twin.bag.import_csv import CsvImportConfig, import_csv
from roller_twin.bag.reader import BagReader
from roller_twin.bag.replay import estimate_bag
from roller_twin.cli.main import main

REPO = Path(__file__).resolve().parents[1]
DAQ = REPO / "bags" / "daq_export.csv"
CFG = CsvImportConfig(time_col="time_ms", time_unit="ms", drum_col="drum_g", frame_col="frame_g", acc_unit="g",
                      gravity="included", angle_col="eccentric_deg", angle_unit="deg", eccentric_moment=0.98)
ARGS = ["--time-col", "time_ms", "--time-unit", "ms", "--drum-col", "drum_g", "--frame-col", "frame_g",
        "--acc-unit", "g", "--gravity", "included", "--angle-col", "eccentric_deg", "--angle-unit", "deg",
        "--eccentric-moment", "0.98"]


def lines():
    return DAQ.read_text().splitlines()


def with_cell(row: int, col: int, text: str) -> list[str]:
    """The sample CSV with data row ``row`` (1-based), column ``col`` replaced."""
    ls = lines()
    cells = ls[1 + row].split(",")
    cells[col] = text
    ls[1 + row] = ",".join(cells)
    return ls


def samples(bag):
    with BagReader(bag) as r:
        blocks = [decode_vibration(m.data) for m in r.messages()]
    return {c: np.concatenate([getattr(b, c) for b in blocks]) for c in
            ("drum_acceleration", "eccentric_angle", "excitation_frequency")}


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    out = tmp_path_factory.mktemp("good") / "bag"
    import_csv(DAQ, out, CFG)
    return out, samples(out), [e for e in estimate_bag(out) if e.valid]


def test_one_bad_angle_cell_costs_one_sample(tmp_path, good, capsys):
    path = tmp_path / "bad.csv"
    path.write_text("\n".join(with_cell(1000, 3, "x")) + "\n")
    code = main(["import-csv", str(path), "-o", str(tmp_path / "bag")] + ARGS)
    out, err = capsys.readouterr()
    assert code == 3 and "4000 samples" in out
    assert "1 cell(s) in 1 row(s) unreadable" in err and "'eccentric_deg'" in err and "'x'" in err
    s, (_, ref, ref_valid) = samples(tmp_path / "bag"), good
    bad = ~np.isfinite(s["eccentric_angle"])
    assert bad.sum() == 1 and np.flatnonzero(bad)[0] == 999          # that sample only
    ok = ~bad
    d = np.angle(np.exp(1j * (s["eccentric_angle"][ok] - ref["eccentric_angle"][ok])))
    assert np.abs(d).max() < 1e-9                       # the rest as without it (up to unwrap rounding)
    assert np.isfinite(s["excitation_frequency"]).all()
    np.testing.assert_allclose(s["excitation_frequency"], ref["excitation_frequency"], rtol=1e-9)
    valid = [e for e in estimate_bag(tmp_path / "bag") if e.valid]
    assert len(valid) >= len(ref_valid) - 3                           # before: 12 of 57


@pytest.mark.parametrize("kind", ["backwards", "duplicate"])
def test_unsorted_or_duplicate_times_are_refused(tmp_path, capsys, kind):
    ls = lines()
    if kind == "backwards":
        ls[1 + 500], ls[1 + 501] = ls[1 + 501], ls[1 + 500]
    else:
        ls.insert(1 + 700, ls[1 + 700])
    path = tmp_path / "t.csv"
    path.write_text("\n".join(ls) + "\n")
    code = main(["import-csv", str(path), "-o", str(tmp_path / "bag")] + ARGS)
    err = capsys.readouterr().err
    word = "goes backwards at data row 501" if kind == "backwards" else "repeats at data row 701"
    assert code == 1 and word in err and len(err.splitlines()) == 1
    assert not (tmp_path / "bag").exists() and sorted(p.name for p in tmp_path.iterdir()) == ["t.csv"]


def test_overflowing_value_is_a_counted_bad_cell_without_warning(tmp_path, capsys):
    path = tmp_path / "o.csv"
    path.write_text("\n".join(with_cell(20, 1, "1e308")) + "\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")            # before: numpy RuntimeWarning with a source line
        code = main(["import-csv", str(path), "-o", str(tmp_path / "bag")] + ARGS)
    err = capsys.readouterr().err
    assert code == 3 and "1 cell(s)" in err and "Warning" not in err
    assert (~np.isfinite(samples(tmp_path / "bag")["drum_acceleration"])).sum() == 1


def test_bom_and_semicolon_decimal_comma(tmp_path, good, capsys):
    _, ref, _ = good
    bom = tmp_path / "bom.csv"
    bom.write_text("\n".join(l for l in lines() if not l.startswith("#")) + "\n", encoding="utf-8-sig")
    assert main(["import-csv", str(bom), "-o", str(tmp_path / "b1")] + ARGS) == 0
    eu = tmp_path / "eu.csv"
    eu.write_text("\n".join(l.replace(",", ";").replace(".", ",") for l in lines()[1:]) + "\n")
    assert main(["import-csv", str(eu), "-o", str(tmp_path / "b2")] + ARGS) == 0   # detected
    assert main(["import-csv", str(eu), "-o", str(tmp_path / "b3"), "--delimiter", ";", "--decimal", ","]
                + ARGS) == 0
    capsys.readouterr()
    for b in ("b1", "b2", "b3"):
        s = samples(tmp_path / b)
        np.testing.assert_array_equal(s["drum_acceleration"], ref["drum_acceleration"])


def test_undecodable_text_is_one_line(tmp_path, capsys):
    path = tmp_path / "latin.csv"
    path.write_bytes(DAQ.read_bytes().replace(b"synthetic", b"synth\xe9tic"))
    code = main(["import-csv", str(path), "-o", str(tmp_path / "bag")] + ARGS)
    err = capsys.readouterr().err
    assert code == 1 and "not UTF-8" in err and len(err.splitlines()) == 1


def test_replay_of_nan_samples_exits_3_with_counts(tmp_path, capsys):
    path = tmp_path / "n.csv"
    path.write_text("\n".join(with_cell(300, 1, "nan")) + "\n")
    assert main(["import-csv", str(path), "-o", str(tmp_path / "bag")] + ARGS) == 3
    capsys.readouterr()
    assert main(["replay", str(tmp_path / "bag")]) == 3
    err = capsys.readouterr().err
    assert "1 NaN/inf sample(s) in 1 message(s)" in err and "input damaged (1 problem(s))" in err
