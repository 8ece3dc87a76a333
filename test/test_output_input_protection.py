"""Issue 13 (a): no command writes over, into or around its input (resolved real paths,
symlinks and hard links included); the input is byte for byte unchanged afterwards."""
from __future__ import annotations

import hashlib
import os
import shutil
from pathlib import Path

import pytest

from roller_twin.cli.main import main
from roller_twin.output import OutputError, check_not_input

REPO = Path(__file__).resolve().parents[1]
BAG = REPO / "bags" / "twin_steady"
CSV = REPO / "bags" / "daq_export.csv"
IMPORT = ["--time-col", "time_ms", "--time-unit", "ms", "--drum-col", "drum_g", "--acc-unit", "g",
          "--gravity", "included", "--angle-col", "eccentric_deg", "--angle-unit", "deg",
          "--eccentric-moment", "0.98"]


def digest(path: Path) -> dict:
    files = [path] if path.is_file() else sorted(p for p in path.rglob("*") if p.is_file())
    return {str(p.relative_to(path.parent)): hashlib.sha256(p.read_bytes()).hexdigest() for p in files}


@pytest.fixture
def bag(tmp_path):
    d = tmp_path / "v"
    shutil.copytree(BAG, d)
    return d


def run(argv, capsys):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("case", ["csv_is_mcap", "csv_is_metadata", "o_contains_input", "o_is_input",
                                  "csv_via_symlink", "csv_hard_link", "o_inside_input"])
def test_replay_refuses_outputs_touching_the_input(bag, tmp_path, capsys, case):
    mcap = next(bag.glob("*.mcap"))
    before = digest(bag)
    (tmp_path / "link").symlink_to(bag)
    os.link(mcap, tmp_path / "hard.mcap")
    argv = {
        "csv_is_mcap": ["replay", str(mcap), "--csv", str(mcap)],
        "csv_is_metadata": ["replay", str(bag), "--csv", str(bag / "metadata.yaml"), "--overwrite"],
        "o_contains_input": ["replay", str(mcap), "-o", str(bag), "--overwrite"],
        "o_is_input": ["replay", str(bag), "-o", str(bag), "--overwrite"],
        "csv_via_symlink": ["replay", str(bag), "--csv", str(tmp_path / "link" / "est.csv")],
        "csv_hard_link": ["replay", str(mcap), "--csv", str(tmp_path / "hard.mcap"), "--overwrite"],
        "o_inside_input": ["replay", str(bag), "-o", str(bag / "out")],
    }[case]
    code, out, err = run(argv, capsys)
    assert code == 1 and len(err.splitlines()) == 1 and "Traceback" not in err
    assert "input" in err and ("is the input" in err or "inside" in err or "contains" in err)
    assert digest(bag) == before                     # nothing touched, nothing added
    # the bag still replays
    assert run(["replay", str(bag), "--csv", str(tmp_path / "ok.csv")], capsys)[0] == 0


def test_import_csv_refuses_its_own_file_and_its_directory(tmp_path, capsys):
    src = tmp_path / "daq" / "export.csv"
    src.parent.mkdir()
    shutil.copy(CSV, src)
    before = digest(src.parent)
    for out in (src, src.parent, tmp_path):
        code, _, err = run(["import-csv", str(src), "-o", str(out), "--overwrite"] + IMPORT, capsys)
        assert code == 1 and len(err.splitlines()) == 1 and "input" in err, err
    assert digest(src.parent) == before


def test_demo_refuses_its_parameter_file_as_output(tmp_path, capsys):
    params = tmp_path / "demo.yaml"
    shutil.copy(REPO / "config" / "demo.yaml", params)
    code, _, err = run(["demo", "--params-file", str(params), "--out", str(tmp_path), "--bag",
                        str(tmp_path / "b"), "--overwrite", "--quiet"], capsys)
    assert code == 1 and "contains the input" in err and len(err.splitlines()) == 1
    assert params.read_text() == (REPO / "config" / "demo.yaml").read_text()


def test_check_not_input_cases(tmp_path):
    (tmp_path / "in").mkdir()
    (tmp_path / "in" / "a.mcap").write_bytes(b"x")
    check_not_input(tmp_path / "other", [tmp_path / "in"])          # a sibling is fine
    check_not_input(tmp_path / "in2", [tmp_path / "in"])            # a name prefix is not containment
    for bad in (tmp_path / "in", tmp_path / "in" / "x.csv", tmp_path, tmp_path / "in" / "a.mcap"):
        with pytest.raises(OutputError):
            check_not_input(bad, [tmp_path / "in" / "a.mcap", tmp_path / "in"])
