"""`twin --record DIR` and `simulator --record DIR` with an existing DIR (issue 22): refused with
advice that works (`--overwrite`, which both now have), checked before any node starts;
`--overwrite` replaces an earlier bag (and only a bag) when the new recording closes."""
from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("roller_twin_msgs.msg")

from roller_twin.nodes import simulator, twin  # noqa: E402
from roller_twin.report.run_report import read_run  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture
def domain(monkeypatch, ros_domain_id):
    monkeypatch.setenv("ROS_DOMAIN_ID", str(ros_domain_id))   # rclpy.init of main() reads it
    return ros_domain_id


def _old_bag(path: Path) -> Path:
    path.mkdir()
    (path / "metadata.yaml").write_text("old\n")
    (path / f"{path.name}_0.mcap").write_bytes(b"old")
    return path


@pytest.mark.parametrize("main, prog", [(twin.main, "twin"), (simulator.main, "simulator")])
def test_record_into_an_existing_bag_is_refused_with_working_advice(tmp_path, domain, capsys, main, prog):
    old = _old_bag(tmp_path / "run")
    assert main([prog, "--record", str(old)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"{prog}: error: --record {old} exists already; give --overwrite to replace it or "
                   "choose another output"]
    assert "--overwrite" in main.__globals__["build_parser"]().format_help()   # the advice exists
    assert (old / "metadata.yaml").read_text() == "old\n"
    assert main([prog, "--overwrite"]) == 2
    assert capsys.readouterr().err.strip() == f"{prog}: error: --overwrite needs --record DIR"
    (old / "notes.txt").write_text("mine")   # not a bag's file: never replaced
    assert main([prog, "--record", str(old), "--overwrite"]) == 2
    assert "holds files this command does not write (notes.txt)" in capsys.readouterr().err
    assert (old / "notes.txt").read_text() == "mine"


def test_twin_overwrite_replaces_an_earlier_bag(tmp_path, domain):
    old = _old_bag(tmp_path / "run")
    argv = ["twin", "--record", str(old), "--overwrite", "--ros-args", "--params-file",
            str(REPO / "config" / "twin.yaml"), "-p", "duration:=1.0"]
    assert twin.main(argv) == 0
    run = read_run(old)
    assert not run.problems and sum(len(v) for v in run.vibration) == 2000 and run.estimates
    assert sorted(p.name for p in old.iterdir()) == ["metadata.yaml", "run_0.mcap"]
    assert not (tmp_path / "run.partial").exists()
