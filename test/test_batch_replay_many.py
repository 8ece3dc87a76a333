"""`roller-twin replay-many`: each bag through replay's code on Dask (threads), the fleet tables,
damaged and unreadable bags in their rows, exit status 3, the output never over an input."""
from __future__ import annotations

import math
import shutil
from dataclasses import fields

import pytest

from roller_twin.bag.replay import replay
from roller_twin.batch.replay_many import BAG_COLUMNS, ReplayOptions, replay_many
from roller_twin.batch.tables import read_table
from roller_twin.cli.main import main
from roller_twin.report.run_report import read_estimates
from roller_twin.streams import StiffnessEstimate

from conftest import REPO

BAGS = REPO / "bags"


@pytest.fixture
def fleet(tmp_path):
    """Two sample bags, a truncated copy of one (a bare .mcap) and a path that does not exist."""
    src = tmp_path / "in"
    src.mkdir()
    for name in ("twin_steady", "twin_per_sample"):
        shutil.copytree(BAGS / name, src / name)
    data = (BAGS / "twin_steady" / "twin_steady_0.mcap").read_bytes()
    (src / "cut.mcap").write_bytes(data[:len(data) * 2 // 3])
    return src, [str(src / "twin_*"), str(src / "cut.mcap"), str(src / "missing")]


def _key(e):
    return tuple("nan" if isinstance(v, float) and math.isnan(v) else v
                 for v in (getattr(e, f.name) for f in fields(e)))


def test_fleet_tables_match_replay_bag_by_bag(fleet, tmp_path):
    src, inputs = fleet
    res = replay_many(inputs, tmp_path / "out", workers=2, processes=False, show_progress=False)
    rows = read_table(tmp_path / "out" / "bags.parquet")
    assert [list(r) for r in rows][0] == [c for c, _ in BAG_COLUMNS]
    assert [(r["bag"], r["status"]) for r in rows] == [("twin_per_sample", "ok"), ("twin_steady", "ok"),
                                                       ("cut", "damaged"), ("missing", "failed")]
    assert "truncated" in rows[2]["problems"] and "no such file" in rows[3]["problems"]
    assert [r["bag"] for r in res.bad] == ["cut", "missing"]
    est = read_table(tmp_path / "out" / "estimates.parquet")
    assert list(est[0])[:3] == ["bag", "stamp_ns", "cycle_index"]
    for row in rows[:3]:
        # OUT/<bag>/ is what `replay IN -o` writes, and the table holds the same estimates
        ref = replay(row["input"], tmp_path / f"ref_{row['bag']}")
        assert (row["messages"], row["samples"], row["estimates"], row["valid"]) == \
            (ref.messages, ref.samples, ref.estimates, ref.valid)
        expected = read_estimates(tmp_path / f"ref_{row['bag']}")
        assert [_key(e) for e in read_estimates(tmp_path / "out" / row["bag"])] == [_key(e) for e in expected]
        mine = [r for r in est if r["bag"] == row["bag"]]
        assert len(mine) == len(expected) > 50
        for r, e in zip(mine, expected):
            got = StiffnessEstimate(stamp_ns=r["stamp_ns"], frame_id=r["frame_id"],
                                    **{n: r[n] for n in StiffnessEstimate.field_names()})
            assert _key(got) == _key(e)
    # the same tables with one worker (str: NaN fields compare equal)
    replay_many(inputs, tmp_path / "one", workers=1, processes=False, show_progress=False)
    assert [str(r) for r in read_table(tmp_path / "one" / "estimates.parquet")] == [str(r) for r in est]


def test_command_reports_bad_bags_in_one_line_each_and_exits_3(fleet, tmp_path, capsys, monkeypatch):
    import roller_twin.batch.cluster as cluster
    threads = cluster.dask_client
    monkeypatch.setattr(cluster, "dask_client", lambda *a, **k: threads(*a, **{**k, "processes": False}))
    src, inputs = fleet
    out = tmp_path / "out"
    assert main(["replay-many", *inputs, "-o", str(out), "--workers", "2", "-q"]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and err[0].startswith("roller-twin replay-many: cut (") and "damaged" in err[0]
    assert "missing" in err[1] and "failed" in err[1]
    # OUT exists: refused without --overwrite; an output inside an input: refused; nothing touched
    before = sorted(p.name for p in out.iterdir())
    assert main(["replay-many", *inputs, "-o", str(out), "-q"]) == 1
    assert "exists already" in capsys.readouterr().err
    assert main(["replay-many", str(src / "twin_steady"), "-o", str(src / "twin_steady" / "x"), "-q"]) == 1
    assert "lies inside the input" in capsys.readouterr().err
    assert main(["replay-many", str(src / "nothing_*"), "-o", str(tmp_path / "o2"), "-q"]) == 1
    assert "no bag matches" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == before and not (tmp_path / "o2").exists()
    # only good bags: exit 0; --overwrite replaces OUT
    assert main(["replay-many", str(src / "twin_steady"), "-o", str(out), "--overwrite", "-q"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["bags.parquet", "estimates.parquet", "twin_steady"]
    assert ReplayOptions().topic == "/roller/vibration"


def test_a_rerun_replaces_its_part_whole_and_the_parts_merge_in_bag_order(tmp_path):
    """A task rerun (its worker was lost after writing) leaves one complete part; the merged
    table is the parts in the order given, each bag's rows once, as the estimates replay wrote."""
    from roller_twin.batch.replay_many import ESTIMATE_COLUMNS, replay_one
    from roller_twin.batch.tables import merge_parquet

    parts = tmp_path / "parts"
    parts.mkdir()
    tasks = [{"bag": name, "input": str(BAGS / name), "output": str(tmp_path / name),
              "part": str(parts / f"{i}.parquet"), "options": ReplayOptions()}
             for i, name in enumerate(("twin_steady", "twin_per_sample"))]
    first = replay_one(tasks[0])
    again = replay_one(tasks[0])   # the rerun: the same row, the part (and OUT/<bag>) replaced
    assert {k: v for k, v in first.items() if k != "wall_s"} == {k: v for k, v in again.items() if k != "wall_s"}
    rows = [again, replay_one(tasks[1])]
    assert sorted(p.name for p in parts.iterdir()) == ["0.parquet", "1.parquet"]   # no temporaries left
    n = merge_parquet([tasks[1]["part"], None, str(parts / "missing.parquet"), tasks[0]["part"]],
                      ESTIMATE_COLUMNS, tmp_path / "all.parquet")
    merged = read_table(tmp_path / "all.parquet")
    assert n == len(merged) == rows[0]["estimates"] + rows[1]["estimates"]
    assert list(merged[0]) == [c for c, _ in ESTIMATE_COLUMNS]
    for bag, row in (("twin_per_sample", rows[1]), ("twin_steady", rows[0])):
        mine = [r for r in merged if r["bag"] == bag]
        expected = read_estimates(tmp_path / bag)
        assert len(mine) == row["estimates"] == len(expected) > 50
        assert [r["stamp_ns"] for r in mine] == [e.stamp_ns for e in expected]
        assert [str(r["ks"]) for r in mine] == [str(e.ks) for e in expected]
    assert [r["bag"] for r in merged] == ["twin_per_sample"] * rows[1]["estimates"] + ["twin_steady"] * rows[0]["estimates"]


def test_bag_names_never_take_a_table_or_scratch_name():
    from pathlib import Path

    from roller_twin.batch.replay_many import PARTS_DIR, bag_names
    paths = [Path("a/estimates.parquet"), Path("b/run.mcap"), Path("c/run"), Path(f"d/{PARTS_DIR}"),
             Path("e/bags.parquet")]
    assert bag_names(paths) == ["a_estimates.parquet", "b_run", "c_run", f"d_{PARTS_DIR}", "e_bags.parquet"]


def test_the_parameter_file_is_checked_in_the_client_without_loading_the_estimator(tmp_path):
    import subprocess
    import sys

    from roller_twin.estimation.param_file import check_estimator_params, make_estimator
    bad = tmp_path / "bad.yaml"
    bad.write_text("estimator:\n  ros__parameters:\n    window.cycles: 0\n    use_sim_time: true\n")
    warned = []
    with pytest.raises(ValueError) as built:
        make_estimator(str(bad))
    with pytest.raises(ValueError) as checked:
        check_estimator_params(str(bad), warned.append)
    assert str(checked.value) == str(built.value) and "window.cycles" in str(checked.value)
    assert warned == ["ignoring parameters that are not estimator settings: use_sim_time"]
    nodes = tmp_path / "nodes.yaml"
    nodes.write_text("controller:\n  ros__parameters:\n    strategy: fixed\n")
    with pytest.raises(ValueError, match="no 'estimator' section"):
        check_estimator_params(str(nodes))
    # cheap: the compiled kernels (numba) are not even imported
    code = ("import sys; from roller_twin.estimation.param_file import check_estimator_params; "
            f"check_estimator_params({str(REPO / 'config' / 'demo.yaml')!r}); print('numba' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, check=True)
    assert out.stdout.strip() == "False"


def test_relative_inputs_and_output_reach_the_workers_absolute(tmp_path, monkeypatch):
    """A worker (on another host) has its own working directory: the tasks carry absolute
    paths, the rows show the input as given."""
    shutil.copytree(BAGS / "twin_steady", tmp_path / "twin_steady")
    monkeypatch.chdir(tmp_path)
    res = replay_many(["twin_steady"], "out", workers=1, processes=False, show_progress=False)
    assert [(r["bag"], r["input"], r["status"]) for r in res.rows] == [("twin_steady", "twin_steady", "ok")]
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["bags.parquet", "estimates.parquet", "twin_steady"]
    assert len(read_table(tmp_path / "out" / "estimates.parquet")) == res.rows[0]["estimates"] > 50


@pytest.fixture
def threads_only(monkeypatch):
    """The commands' embedded cluster with threads (no worker processes to start)."""
    import roller_twin.batch.cluster as cluster
    threads = cluster.dask_client
    monkeypatch.setattr(cluster, "dask_client", lambda *a, **k: threads(*a, **{**k, "processes": False}))


def test_colliding_names_each_get_their_own_row_directory_and_estimates(tmp_path, monkeypatch):
    """d1/x d2/x-2 d3/x (three different bags): three rows, three directories, every estimate
    labelled with the name of the bag it came from; the names do not depend on the order."""
    monkeypatch.chdir(tmp_path)
    for d, name, bag in (("d1", "x", "twin_steady"), ("d2", "x-2", "twin_per_sample"), ("d3", "x", "twin_pass")):
        shutil.copytree(BAGS / bag, tmp_path / d / name)
    inputs = ["d1/x", "d2/x-2", "d3/x"]
    res = replay_many(inputs, "out", workers=2, processes=False, show_progress=False)
    rows = read_table(tmp_path / "out" / "bags.parquet")
    assert [(r["bag"], r["input"], r["status"]) for r in rows] == [("d1_x", "d1/x", "ok"), ("x-2", "d2/x-2", "ok"),
                                                                   ("d3_x", "d3/x", "ok")]
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["bags.parquet", "d1_x", "d3_x",
                                                                      "estimates.parquet", "x-2"]
    est = read_table(tmp_path / "out" / "estimates.parquet")
    for row, bag in zip(rows, ("twin_steady", "twin_per_sample", "twin_pass")):
        mine = [r["stamp_ns"] for r in est if r["bag"] == row["bag"]]
        # the table's rows of that name are the estimates of that input, as OUT/<name>/ holds them
        assert mine == [e.stamp_ns for e in read_estimates(tmp_path / "out" / row["bag"])]
        assert len(mine) == row["estimates"] == replay(BAGS / bag, tmp_path / f"ref_{bag}").estimates
    assert len(est) == sum(r["estimates"] for r in rows) and [r["bag"] for r in res.rows] == ["d1_x", "x-2", "d3_x"]
    # stable: the same names in another order (and with a trailing slash)
    from roller_twin.batch.replay_many import bag_names, expand_inputs
    assert bag_names(expand_inputs(["d3/x/", "d2/x-2", "d1/x"])) == ["d3_x", "x-2", "d1_x"]


def test_a_bag_given_twice_or_with_its_mcap_file_is_replayed_once_with_one_line(tmp_path, capsys, threads_only):
    bag = tmp_path / "in" / "twin_steady"
    shutil.copytree(BAGS / "twin_steady", bag)
    ref = replay(bag, tmp_path / "ref")
    cases = {"file": [str(bag / "twin_steady_0.mcap"), str(bag)], "twice": [str(bag), str(bag) + "/"]}
    for case, inputs in cases.items():
        out = tmp_path / case
        assert main(["replay-many", *inputs, "-o", str(out), "--workers", "1", "-q"]) == 0
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "replayed once" in err[0], err
        assert ("is a file of the bag" if case == "file" else "is given twice") in err[0]
        rows = read_table(out / "bags.parquet")
        assert [(r["bag"], r["input"]) for r in rows] == [("twin_steady", str(bag))]
        assert len(read_table(out / "estimates.parquet")) == rows[0]["estimates"] == ref.estimates
        assert sorted(p.name for p in out.iterdir()) == ["bags.parquet", "estimates.parquet", "twin_steady"]


def test_an_output_that_cannot_be_written_fails_the_command_and_leaves_nothing(tmp_path, capsys, threads_only,
                                                                              monkeypatch):
    """Disk full while a bag's output is written (simulated in the bag writer: in-process, the
    workers are threads): exit 1, one line naming the output, nothing committed; and a run
    whose only bag cannot be read is exit 1 (not 3), nothing written."""
    import errno

    from roller_twin.bag import writer

    def full(self, *args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    shutil.copytree(BAGS / "twin_steady", tmp_path / "twin_steady")
    shutil.copytree(BAGS / "twin_per_sample", tmp_path / "twin_per_sample")
    out = tmp_path / "out"
    with monkeypatch.context() as m:
        m.setattr(writer.BagWriter, "write_many", full)
        assert main(["replay-many", str(tmp_path / "twin_*"), "-o", str(out), "--workers", "2", "-q"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("roller-twin replay-many: error: cannot write "), err
    assert str(out / "twin_") in err[0] and "No space left on device" in err[0]
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["twin_per_sample", "twin_steady"]
    assert main(["replay-many", str(tmp_path / "missing"), "-o", str(out), "--workers", "1", "-q"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "missing" in err[0] and "no such file" in err[0], err
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["twin_per_sample", "twin_steady"]
