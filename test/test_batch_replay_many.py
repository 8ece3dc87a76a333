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

    from roller_twin.cli.replay import check_estimator_params, make_estimator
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
    code = ("import sys; from roller_twin.cli.replay import check_estimator_params; "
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
