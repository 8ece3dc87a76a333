"""`roller-twin replay`'s summary line (issue 22): beside the wall-clock real-time factor (which
on a 10 s sample bag is dominated by opening the bag and writing the outputs) it gives the
estimator's own time and rate, and the two agree with each other and with the bag."""
from __future__ import annotations

import re
from pathlib import Path

from roller_twin.cli.main import main

REPO = Path(__file__).resolve().parents[1]
LINE = re.compile(r"^200 messages, 20000 samples \(10\.0 s of data\) -> 298 estimates \(297 valid\) in "
                  r"(?P<wall>[\d.]+) s \((?P<rtf>\d+)x real time\); the estimator itself (?P<est>[\d.]+) s "
                  r"\((?P<rate>\d+)x real time\), the rest reading the bag and writing the outputs$")


def test_replay_summary_gives_the_estimators_own_rate(tmp_path, capsys):
    assert main(["replay", str(REPO / "bags" / "twin_steady"), "--csv", str(tmp_path / "est.csv")]) == 0
    lines = capsys.readouterr().out.splitlines()
    m = LINE.match(lines[0])
    assert m, lines[0]
    wall, rtf, est, rate = (float(m[k]) for k in ("wall", "rtf", "est", "rate"))
    assert 0 < est <= wall and rate >= rtf
    for seconds, factor in ((wall, rtf), (est, rate)):      # both: bag seconds / their seconds
        low, high = 10.0 / (seconds + 0.005), 10.0 / max(seconds - 0.005, 1e-3)   # seconds printed to 0.01
        assert low - 0.5 <= factor <= high + 0.5, (seconds, factor)
    assert lines[1:] == [f"wrote {tmp_path / 'est.csv'}"]
    assert len((tmp_path / "est.csv").read_text().splitlines()) == 299
