"""`roller-twin map` / `site` against inputs that would mix things up or run away (issue 22):
the same bag given twice, a topic of the wrong type, cells that would not fit in memory or are
wider than the drum, negative numbers as option values, bad `site` options refused before the
closed loop; and the footprint search against a brute-force reference."""
from __future__ import annotations

import math
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from roller_twin.cli.main import build_parser, main
from roller_twin.cli.options import negative_values
from roller_twin.site.map import MapConfig, _footprint_cells, grid_size
from site_tracks import Track, estimates_along, fixes_of, write_bag


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    tr = Track(-2.0, 1.0).lane(14.0).lane(-2.0).s_curve(-3.0, 2.5).lane(14.0)
    t, x, y = tr.sample()
    return write_bag(tmp_path_factory.mktemp("bags") / "job", fixes_of(t, x, y),
                     estimates_along(t, lambda t: 40e6 + 1e5 * t))


def summary(capsys):
    cap = capsys.readouterr()
    return cap.out.strip().splitlines()[-1] if cap.out.strip() else "", cap.err


def test_the_same_bag_twice_is_read_once(bag, tmp_path, capsys):
    assert main(["map", bag, "-o", str(tmp_path / "one")]) == 0
    once, _ = summary(capsys)
    os.symlink(bag, tmp_path / "link")
    for twice in ([bag, bag], [bag, os.path.join(bag, "job_0.mcap")], [str(tmp_path / "link"), bag]):
        out = tmp_path / f"m{len(list(tmp_path.iterdir()))}"
        assert main(["map", *twice, "-o", str(out)]) == 0
        line, err = summary(capsys)
        assert line.split(" from ")[1].split(";")[0] == once.split(" from ")[1].split(";")[0]   # fixes, estimates
        notes = err.strip().splitlines()
        assert len(notes) == 1 and "the same bag as" in notes[0] and "read once" in notes[0], err
        assert (out / "cells.csv").read_bytes() == (tmp_path / "one" / "cells.csv").read_bytes()


def test_estimate_topic_of_the_wrong_type_is_one_line(bag, tmp_path, capsys):
    assert main(["map", bag, "-o", str(tmp_path / "m"), "--estimate-topic", "/roller/fix"]) == 3
    line, err = summary(capsys)
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert "/roller/fix is sensor_msgs/msg/NavSatFix, not roller_twin_msgs/msg/SoilStiffness" in err
    assert "and 0 estimates" in line


def test_a_grid_too_large_is_refused_before_allocating(bag):
    """Run in a child process limited to 1.5 GB of address space: before the check, --cell 1e-6
    took 13.9 GB and a minute before a MemoryError."""
    code = textwrap.dedent(f"""
        import resource, sys
        resource.setrlimit(resource.RLIMIT_AS, (1_500_000_000, 1_500_000_000))
        from roller_twin.cli.main import main
        for cell in ("1e-6", "1e-300", "1e300", "10"):
            print("rc", cell, main(["map", {bag!r}, "-o", "/nonexistent/x", "--cell", cell]), flush=True)
        """)
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                         env={**os.environ, "MPLBACKEND": "Agg"})
    assert run.stdout.split() == ["rc", "1e-6", "1", "rc", "1e-300", "1", "rc", "1e300", "1", "rc", "10", "1"]
    err = run.stderr.strip().splitlines()
    assert len(err) == 4 and "Traceback" not in run.stderr, run.stderr
    # the track spans x -5..14 m, y 1..2.5 m; +- (1.065 + 1e-6) m of drum: 21.13 m x 3.63 m / 1e-12 m^2
    assert "would span 7.67e+13 cells (21.1 m x 3.6 m)" in err[0] and "PB of memory" in err[0]
    assert "--max-cells" in err[0]
    assert "would span inf cells" in err[1]
    assert all("wider than the drum (2.13 m)" in e for e in err[2:])


def test_the_limit_can_be_raised(bag, tmp_path, capsys):
    assert main(["map", bag, "-o", str(tmp_path / "a"), "--cell", "0.05", "--max-cells", "1e4"]) == 1
    err = capsys.readouterr().err
    assert "the limit is 1e+04 cells" in err and err.count("\n") == 1
    assert main(["map", bag, "-o", str(tmp_path / "b"), "--cell", "0.05", "--max-cells", "1e6"]) == 0


def test_grid_size_counts():
    """A 20 m x 0.1 m track with a 2 m drum and 0.5 m cells: (20 + 2 x 1.5) / 0.5 = 46 by
    (0.1 + 3) / 0.5 -> 7 cells; cell passes 2 m x 20 m / 0.25 m^2 = 160."""
    e = np.linspace(0.0, 20.0, 201)
    n = np.linspace(0.0, 0.1, 201)
    g = grid_size(e, n, 0, MapConfig(cell=0.5, drum_width=2.0))
    assert g.cells == 46 * 7
    assert g.cell_passes == pytest.approx(2.0 * math.hypot(20.0, 0.1) / 0.25)


def test_cells_wider_than_the_drum_are_refused():
    MapConfig(cell=2.0, drum_width=2.0)     # one cell across a lane: every lane leaves a trace
    with pytest.raises(ValueError, match="wider than the drum"):
        MapConfig(cell=2.01, drum_width=2.0)


def _brute_force(east, north, heading, half_across, half_along, cell):
    """The centre rule by testing every cell of a square around each sample (the old search)."""
    out = set()
    reach = math.hypot(half_across, half_along)
    k = int(math.ceil(reach / cell)) + 1
    for r, (e, n, h) in enumerate(zip(east, north, heading)):
        ci, cj = math.floor(e / cell), math.floor(n / cell)
        for i in range(ci - k, ci + k + 1):
            for j in range(cj - k, cj + k + 1):
                dx, dy = (i + 0.5) * cell - e, (j + 0.5) * cell - n
                along, across = dx * math.cos(h) + dy * math.sin(h), -dx * math.sin(h) + dy * math.cos(h)
                if abs(across) <= half_across + 1e-9 and abs(along) <= half_along * (1 + 1e-9):
                    out.add((r, i, j))
    return out


@pytest.mark.parametrize("cell,half_along", [(0.5, 0.125), (0.5, 0.25), (0.1, 0.025), (2.0, 0.5), (0.25, 1.3)])
def test_footprint_search_finds_exactly_the_cells_of_the_centre_rule(cell, half_along):
    rng = np.random.default_rng(int(cell * 100 + half_along * 10))
    m = 300
    east, north = rng.uniform(-20, 20, m), rng.uniform(-20, 20, m)
    heading = np.concatenate([rng.uniform(-math.pi, math.pi, m - 4), [0.0, math.pi / 2, math.pi / 4, -math.pi]])
    rows, i, j = _footprint_cells(east, north, heading, 1.065, half_along, cell)
    got = set(zip(rows.tolist(), i.tolist(), j.tolist()))
    assert len(got) == rows.size                         # each cell once per sample
    assert got == _brute_force(east, north, heading, 1.065, half_along, cell)


# --------------------------------------------------------------------------- negative numbers
def test_negative_values_are_joined_to_their_option_only():
    argv = ["map", "b", "--target-ks", "-5e6", "--origin", "-33.9,151.2", "--cell", "-1", "-o", "-x",
            "--fix-topic", "-y", "--", "--z", "-5"]
    assert negative_values(argv) == ["map", "b", "--target-ks=-5e6", "--origin=-33.9,151.2", "--cell=-1",
                                     "-o", "-x", "--fix-topic", "-y", "--", "--z", "-5"]


NUMERIC = {
    "map": ["BAG", "-o", "OUT"], "site": ["site_lift", "-o", "OUT"], "correlate": ["MAP", "S.csv", "-o", "OUT"]}
VALUES = [  # command, option, value as typed, attribute, parsed value (None: refused by its type)
    ("map", "--cell", "-0.5", "cell", -0.5), ("map", "--drum-width", "-2e0", "drum_width", -2.0),
    ("map", "--max-cells", "-1e6", "max_cells", -1e6), ("map", "--target-ks", "-5e6", "target_ks", None),
    ("map", "--origin", "-33.9,151.2", "origin", (-33.9, 151.2)),
    ("map", "--origin", "-16.8,-179.9999", "origin", (-16.8, -179.9999)),
    ("map", "--target-band", "-80,130", "target_band", (-80.0, 130.0)),
    ("map", "--target-passes", "-1,4", "target_passes", (-1, 4)),
    ("site", "--cell", "-1e-1", "cell", -0.1), ("site", "--target-ks", "-5e6", "target_ks", None),
    ("site", "--frequency", "-30", "frequency", -30.0), ("site", "--eccentric-moment", "-.98", "eccentric_moment", -0.98),
    ("site", "--max-cells", "-5", "max_cells", -5.0),
    ("correlate", "--target", "-12.5", "target", -12.5), ("correlate", "--radius", "-1e0", "radius", -1.0)]


@pytest.mark.parametrize("command,option,text,attr,want", VALUES)
def test_every_numeric_option_takes_a_negative_number_after_a_space(command, option, text, attr, want, capsys):
    parser = build_parser(command)
    argv = negative_values([command, *NUMERIC[command], option, text])
    if want is None:
        with pytest.raises(SystemExit):
            parser.parse_args(argv)
        err = capsys.readouterr().err
        assert "expected one argument" not in err and f"{text}: the target ks must be a number > 0" in err
    else:
        assert getattr(parser.parse_args(argv), attr) == want


@pytest.mark.parametrize("argv,message", [
    (["--cell", "-0.5"], "cell = -0.5: must be a number > 0"),
    (["--target-band", "80,130"], "a target band (per cent of the target ks) needs a target ks"),
    (["--target-ks", "5e7", "--target-band", "130,80"], "target band 130,80: must be LO,HI"),
    (["--target-passes", "0"], "target passes 0,: must be MIN[,MAX]"),
    (["--max-cells", "-1"], "max_cells = -1.0: must be a number > 0")])
def test_bad_map_options_are_one_line(bag, tmp_path, capsys, argv, message):
    assert main(["map", bag, "-o", str(tmp_path / "x"), *argv]) == 1
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and not (tmp_path / "x").exists()


@pytest.mark.parametrize("argv,message", [
    (["--cell", "0"], "cell = 0.0: must be a number > 0"),
    (["--cell", "10"], "wider than the drum"),
    (["--cell", "1e-4"], "the map would span 2.29e+10 cells")])
def test_bad_site_options_are_refused_before_the_closed_loop(monkeypatch, tmp_path, capsys, argv, message):
    from roller_twin.closed_loop import run

    def never(*a, **k):
        raise AssertionError("the closed loop ran")
    monkeypatch.setattr(run, "run_closed_loop", never)
    assert main(["site", "site_lift", "-o", str(tmp_path / "j"), "--quiet", *argv]) == 1
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and not (tmp_path / "j").exists()


def test_a_file_of_a_split_bag_and_the_bag_are_not_both_read(bag, tmp_path, capsys):
    """A bag of two files (here the same messages twice) and one of its files: the second input
    shares a file with the first but is not the same bag: skipped with one line, exit 3."""
    import shutil
    split = tmp_path / "split"
    shutil.copytree(bag, split)
    (split / "job_0.mcap").rename(split / "split_0.mcap")
    shutil.copy(split / "split_0.mcap", split / "split_1.mcap")
    meta = (split / "metadata.yaml").read_text().replace("job_0.mcap", "split_0.mcap")
    (split / "metadata.yaml").write_text(meta.replace("  - split_0.mcap\n", "  - split_0.mcap\n  - split_1.mcap\n", 1))
    assert main(["map", str(split / "split_1.mcap"), str(split), "-o", str(tmp_path / "m")]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "shares files with" in err[0] and "not the same bag: skipped" in err[0]
