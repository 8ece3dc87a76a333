"""`roller-twin info BAG...` (issue 24 §2): storage, duration, start/end as UTC and seconds,
topics with type, count and rate — checked against the mcap library's own reading of the file
— and the recorded configuration in words; exit status 1 / 3 as `replay`; --start/--end."""
from __future__ import annotations

import re
import shutil

import pytest

from roller_twin.bag.metadata import nodes_from_yaml, read_bag_metadata
from roller_twin.cli.main import main
from roller_twin.loop import BagSink, LoopConfig, run_loop
from roller_twin.utc import format_utc

START = "2026-06-15T06:30:00Z"


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    path = tmp_path_factory.mktemp("info") / "run"
    cfg = LoopConfig.from_files(None, duration=2.0, overrides={"simulator": {"clock_start": START}})
    with BagSink(path) as sink:
        run_loop(cfg, on_message=sink)
    return path


def mcap_topics(bag):
    """{topic: (schema name, count, first, last log time)} as the mcap library reads the file."""
    from mcap.reader import make_reader
    out = {}
    with open(next(bag.glob("*.mcap")), "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            name, n, first, last = out.get(channel.topic, (schema.name, 0, message.log_time, message.log_time))
            out[channel.topic] = (name, n + 1, min(first, message.log_time), max(last, message.log_time))
    return out


def test_info_shows_what_ros2_bag_info_shows_and_the_configuration(bag, capsys):
    assert main(["info", str(bag)]) == 0
    out = capsys.readouterr().out
    topics = mcap_topics(bag)
    first = min(v[2] for v in topics.values())
    last = max(v[3] for v in topics.values())
    assert f"  start       {format_utc(first)}  ({first // 10**9}.{first % 10**9:09d} s)" in out
    assert f"  end         {format_utc(last)}" in out and f"  duration    {(last - first) / 1e9:.3f} s" in out
    assert "storage     mcap, rosbag2 v9, ROS 2 jazzy; 1 file(s): run_0.mcap" in out
    assert f"messages    {sum(v[1] for v in topics.values())} on {len(topics)} topic(s)" in out
    for topic, (msgtype, n, t0, t1) in topics.items():
        line = next(ln for ln in out.splitlines() if ln.split()[:1] == [topic])
        assert line.split()[1:4] == [msgtype, str(n), "msgs"]
        assert float(line.split()[4]) == pytest.approx((n - 1) / ((t1 - t0) * 1e-9), rel=1e-3)
    assert re.search(r"/roller/vibration .* 80 msgs +40\.000 Hz", out)       # 50-sample blocks at 2 kHz
    assert f"clock sim_time from {START}" in out and "scenario dd138_sand_bed" in out
    assert "strategy resonance_tracking at 20 Hz" in out and "machine md 2638 kg, mf 4565 kg" in out
    assert "made by     roller_twin loop" in out


def test_info_parameters_in_full_and_time_range(bag, capsys):
    assert main(["info", str(bag), "--parameters"]) == 0
    text = capsys.readouterr().out.split("# parameters\n", 1)[1]
    assert nodes_from_yaml(text) == read_bag_metadata(bag).nodes()
    # 0.5 s to 1.5 s from the bag's start (seconds or ISO): the messages logged in that second
    topics = mcap_topics(bag)
    start = min(v[2] for v in topics.values())
    iso = format_utc(start + 1_500_000_000, 9)
    assert main(["info", str(bag), "--start", "0.5", "--end", iso]) == 0
    out = capsys.readouterr().out
    assert "range       from" in out and re.search(r"/roller/vibration .* 40 msgs", out)


def test_info_exit_status_as_replay(bag, tmp_path, capsys):
    cut = tmp_path / "cut.mcap"
    data = next(bag.glob("*.mcap")).read_bytes()
    cut.write_bytes(data[:len(data) // 2])
    assert main(["info", str(cut)]) == 3
    captured = capsys.readouterr()
    assert "truncated at byte" in captured.err and "messages" in captured.out
    assert main(["info", str(tmp_path / "none"), str(bag)]) == 1        # the other bag is still shown
    captured = capsys.readouterr()
    assert captured.err.count("error:") == 1 and "no such file" in captured.err and str(bag) in captured.out
    shutil.copytree(bag, tmp_path / "nometa")
    (tmp_path / "nometa" / "metadata.yaml").write_text(": not yaml [")
    assert main(["info", str(tmp_path / "nometa")]) == 1
    assert "not a valid rosbag2 metadata file" in capsys.readouterr().err
