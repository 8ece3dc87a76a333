"""Issue 13 (b), (c): nothing replaced without --overwrite; every output written under a
temporary name and renamed into place, so a failure (exception, Ctrl-C, full disk, read-only
directory) leaves no partial or empty output and the rerun works; errors name the path."""
from __future__ import annotations

import errno
import os
import shutil
from pathlib import Path

import pytest

from roller_twin.bag.reader import BagReader
from roller_twin.bag.replay import replay
from roller_twin.cli.main import main
from roller_twin.output import OutputError, atomic_output, check_outputs, prepare_output

REPO = Path(__file__).resolve().parents[1]
BAG = REPO / "bags" / "twin_steady"


def listing(d: Path) -> list[str]:
    return sorted(str(p.relative_to(d)) for p in d.rglob("*"))


def test_existing_outputs_are_kept_without_overwrite(tmp_path, capsys):
    csv = tmp_path / "est.csv"
    csv.write_text("precious\n")
    assert main(["replay", str(BAG), "--csv", str(csv)]) == 1
    err = capsys.readouterr().err
    assert "exists already" in err and str(csv) in err and len(err.splitlines()) == 1
    assert csv.read_text() == "precious\n"
    assert main(["replay", str(BAG), "--csv", str(csv), "--overwrite"]) == 0
    assert csv.read_text().startswith("stamp_ns,") and listing(tmp_path) == ["est.csv"]
    # a directory that is not a bag is never replaced, even with --overwrite
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("x")
    assert main(["replay", str(BAG), "-o", str(mine), "--overwrite"]) == 1
    assert "not replacing" in capsys.readouterr().err and (mine / "thesis.tex").exists()
    # sweep / transient outputs too
    assert main(["transient", "--steps=50", "--phases", "1", "--cycles", "10", "--csv", str(csv)]) == 1
    assert "exists already" in capsys.readouterr().err and csv.read_text().startswith("stamp_ns,")


def test_failure_midway_leaves_nothing_and_the_rerun_works(tmp_path):
    class Boom(Exception):
        pass

    calls = [0]

    def progress(*_):
        calls[0] += 1
        raise KeyboardInterrupt   # Ctrl-C in the middle of the replay

    with pytest.raises(KeyboardInterrupt):
        replay(BAG, tmp_path / "out", csv_path=tmp_path / "e.csv", progress=progress, progress_period=0.0)
    assert calls[0] == 1 and listing(tmp_path) == []

    with pytest.raises(Boom):
        with atomic_output(tmp_path / "f.csv") as tmp:
            Path(tmp).write_text("half")
            raise Boom
    assert listing(tmp_path) == []
    r = replay(BAG, tmp_path / "out", csv_path=tmp_path / "e.csv")
    assert r.estimates > 100 and listing(tmp_path) == ["e.csv", "out", "out/metadata.yaml", "out/out_0.mcap"]
    with BagReader(tmp_path / "out") as b:
        assert b.problems == [] and sum(1 for _ in b.messages()) == r.estimates


def test_disk_full_names_the_output_and_leaves_nothing(tmp_path):
    with pytest.raises(OutputError, match=r"cannot write .*full\.csv: No space left on device"):
        with atomic_output(tmp_path / "full.csv") as tmp:
            Path(tmp).write_text("part")
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    assert listing(tmp_path) == []


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only directories")
def test_read_only_directory_is_one_line_before_any_work(tmp_path, capsys):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        assert main(["replay", str(BAG), "--csv", str(ro / "e.csv")]) == 1
        err = capsys.readouterr().err
        assert "cannot write" in err and "e.csv" in err and "Permission denied" in err
        assert len(err.splitlines()) == 1 and listing(ro) == []
    finally:
        ro.chmod(0o755)


def test_stale_temporary_of_a_killed_run_is_removed(tmp_path):
    dead = 2 ** 22 + 12345        # above pid_max on most systems: no such process
    stale = tmp_path / f".e.csv.tmp-{dead}-abcdef12.csv"
    stale.write_text("left by a SIGKILL")
    with atomic_output(tmp_path / "e.csv") as tmp:
        Path(tmp).write_text("new")
    assert listing(tmp_path) == ["e.csv"]


def test_outputs_may_not_overlap(tmp_path):
    with pytest.raises(OutputError, match="overlap"):
        check_outputs([(tmp_path / "o", "dir", "-o"), (tmp_path / "o" / "e.csv", "file", "--csv")])


def test_replacing_a_directory_is_atomic(tmp_path):
    target = tmp_path / "bag"
    replay(BAG, target)
    first = listing(target)
    p = prepare_output(target, overwrite=True, kind="dir", replace_only=(".mcap", ".yaml"))
    p.tmp.mkdir()
    (p.tmp / "metadata.yaml").write_text("new")
    assert listing(target) == first            # untouched until commit
    p.commit()
    assert listing(target) == ["metadata.yaml"] and listing(tmp_path) == ["bag", "bag/metadata.yaml"]


def test_recorder_writes_partial_and_renames_on_close(tmp_path, ros_context):
    from rclpy.node import Node

    from roller_twin.nodes.recorder import BagRecorder
    node = Node("rec_host", context=ros_context)
    try:
        rec = BagRecorder(node, str(tmp_path / "rec"), ["/roller/vibration"])
        assert (tmp_path / "rec.partial").is_dir() and not (tmp_path / "rec").exists()
        with pytest.raises(OutputError, match="unfinished recording"):
            BagRecorder(node, str(tmp_path / "rec"), ["/roller/vibration"])
        rec.close()
        assert (tmp_path / "rec" / "metadata.yaml").exists() and not (tmp_path / "rec.partial").exists()
    finally:
        node.destroy_node()


def test_killed_recording_is_recovered_from_partial(tmp_path, capsys):
    """A SIGKILLed recorder leaves DIR.partial with an MCAP without summary (cut here):
    `roller-twin recover DIR` makes DIR of it; replay of DIR points to recover until then."""
    partial = tmp_path / "run.partial"
    partial.mkdir()
    data = next(BAG.glob("*.mcap")).read_bytes()
    (partial / "run_0.mcap").write_bytes(data[: len(data) * 2 // 3])
    assert main(["replay", str(tmp_path / "run")]) == 1
    assert "roller-twin recover" in capsys.readouterr().err
    assert main(["recover", str(tmp_path / "run")]) == 0
    capsys.readouterr()
    assert listing(tmp_path) == ["run", "run/metadata.yaml", "run/run_0.mcap", "run/run_0.mcap.unfinished"]
    with BagReader(tmp_path / "run") as r:
        assert r.problems == [] and sum(1 for _ in r.messages()) > 100
