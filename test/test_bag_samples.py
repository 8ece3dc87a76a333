"""The sample bags in bags/ (made by bags/make_samples.py with the twin's simulator) replay to the
soil stiffness the simulator put in (its /twin/truth), through every input path."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from roller_twin.bag.adapters import AdapterConfig
from roller_twin.bag.convert import deserialize
from roller_twin.bag.import_csv import CsvImportConfig, import_csv
from roller_twin.bag.reader import BagReader
from roller_twin.bag.replay import estimate_bag
from roller_twin.bag.typestore import TRUTH

BAGS = Path(__file__).resolve().parents[1] / "bags"
pytestmark = pytest.mark.skipif(not (BAGS / "twin_steady" / "metadata.yaml").exists(),
                                reason="sample bags not generated (python bags/make_samples.py)")


def truth_ks(bag: Path) -> np.ndarray:
    """ks in force at every sample index, from the bag's /twin/truth."""
    parts = []
    with BagReader(bag) as r:
        for m in r.messages(["/twin/truth"]):   # recorded before TwinTruth had site_x/y: own schema
            t = deserialize(TRUTH, m.data, r.topics[m.topic].definition)
            parts.append((t.first_index, t.ks))
    parts.sort()
    assert all(a[0] + len(a[1]) == b[0] for a, b in zip(parts, parts[1:]))
    return np.concatenate([p[1] for p in parts])


def relative_errors(estimates, ks_true):
    out = []
    for e in estimates:
        if e.valid:
            seg = ks_true[e.first_sample_index:e.first_sample_index + e.sample_count]
            if seg.size and seg.min() == seg.max():       # not across a soil change
                out.append(e.ks / seg[0] - 1)
    return np.array(out)


def test_twin_steady_and_pass_recover_the_truth():
    for name, n_min in (("twin_steady", 290), ("twin_pass", 280)):
        bag = BAGS / name
        err = relative_errors(estimate_bag(bag), truth_ks(bag))
        assert err.size >= n_min, name
        assert np.percentile(np.abs(err), 95) < 0.02, (name, np.percentile(np.abs(err), 95))
    # the pass goes from 30 to 70 MN/m: both levels are seen
    ks = np.array([e.ks for e in estimate_bag(BAGS / "twin_pass") if e.valid])
    assert abs(np.median(ks[:100]) / 30e6 - 1) < 0.03 and abs(np.median(ks[-100:]) / 70e6 - 1) < 0.03


def test_per_sample_bag_and_measured_imu_bag():
    est = [e for e in estimate_bag(BAGS / "twin_per_sample") if e.valid]
    assert len(est) >= 75 and abs(np.median([e.ks for e in est]) / 58e6 - 1) < 0.01
    with BagReader(BAGS / "twin_per_sample") as r:
        assert r.topics["/roller/vibration"].count == 6000
    adapter = AdapterConfig(frame_axis="x", frame_sign=-1, joint_name="eccentric")
    est = [e for e in estimate_bag(BAGS / "measured_imu", adapter=adapter) if e.valid]
    ks = np.array([e.ks for e in est])
    assert len(est) >= 80 and abs(np.median(ks) / 45e6 - 1) < 0.01 and np.std(ks) / 45e6 < 0.02


def test_daq_csv_sample_imports(tmp_path):
    cfg = CsvImportConfig(time_col="time_ms", time_unit="ms", drum_col="drum_g", frame_col="frame_g",
                          acc_unit="g", gravity="included", angle_col="eccentric_deg", angle_unit="deg",
                          eccentric_moment=0.98, start_time=1_767_225_600.0)
    rep = import_csv(BAGS / "daq_export.csv", tmp_path / "daq", cfg)
    assert rep.rows == rep.samples == 4000
    est = [e for e in estimate_bag(tmp_path / "daq") if e.valid]
    assert len(est) >= 55 and abs(np.median([e.ks for e in est]) / 58e6 - 1) < 0.01


def test_sample_bags_read_by_rosbags():
    from rosbags.rosbag2 import Reader
    for bag in (BAGS / name for name in ("twin_steady", "twin_pass", "twin_per_sample", "measured_imu")):
        with Reader(bag) as reader, BagReader(bag) as ours:
            assert reader.message_count == ours.message_count == sum(1 for _ in ours.messages())
