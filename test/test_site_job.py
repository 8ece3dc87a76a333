"""`roller-twin site`: a small site job end to end (closed loop in simulated time, recorded,
mapped, passes to target next to the truth), and its bad input."""
import pytest

rclpy = pytest.importorskip("rclpy")
pytest.importorskip("roller_twin_msgs.msg")

from roller_twin.bag.reader import BagReader  # noqa: E402
from roller_twin.cli.main import main  # noqa: E402
from roller_twin.site.job import run_site_job  # noqa: E402

SMALL = """simulator:
  ros__parameters:
    travel_speed: 1.0
    soil:
      profile: {type: uniform, ks: 6.0e+7, cs: 2.1e+5, damping_exponent: 0.5}
    actuator: {frequency: 30.0, eccentric_moment: 0.98}
    sensors: {noise_rms: 0.05, seed: 3}
    site:
      enabled: true
      length: 5.0
      width: 2.0
      plan: {pattern: forward_reverse, passes_per_lane: 3, run_out: 0.5}
"""


def test_small_site_job_end_to_end(ros_context, tmp_path):
    scen = tmp_path / "small_site.yaml"
    scen.write_text(SMALL)
    out = tmp_path / "job"
    # 60 MN/m compacts to 60 (1.8 - 0.8 exp(-E / 1.5)): >= 70 MN/m after E = 0.3 (~ 1/3 pass)
    r = run_site_job(str(scen), out, strategy="fixed", target_ks=70e6, quiet=True, context=ros_context)
    names = {p.name for p in out.iterdir()}
    assert {"bag", "job.md", "cells.geojson", "cells.csv", "points_veta.csv", "passes.png", "ks.png",
            "coverage.md"} <= names
    with BagReader(out / "bag") as bag:
        assert bag.topics["/roller/fix"].msgtype == "sensor_msgs/msg/NavSatFix"
        assert bag.topics["/roller/fix"].count == pytest.approx(r.simulated_s * 10, abs=2)
    assert r.simulated_s == pytest.approx(3 * 6.0)
    assert len(r.estimated) == len(r.truth) == 3 and len(r.model) == 3
    # uniform soil, one lane: pass 1 meets 60 MN/m everywhere, pass 2 the state after pass 1
    assert r.truth[0] == 0.0 and r.estimated[0] < 0.1
    assert r.model[0] == 1.0 and r.truth[1] == 1.0 and r.estimated[1] > 0.9
    assert r.passes_truth == 2 and r.passes_estimated == 2 and r.passes_model == 1
    assert "| 2 |" in (out / "job.md").read_text()


def test_scenario_without_a_site_is_one_error(tmp_path, capsys):
    assert main(["site", "dd138_sand_bed", "-o", str(tmp_path / "x"), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert "has no site" in err and "Traceback" not in err and not (tmp_path / "x").exists()
