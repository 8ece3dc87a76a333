"""Streaming behaviour of SoilStiffnessEstimator: block-split independence, gaps, bad input."""
from __future__ import annotations

import dataclasses
import math
import pickle

import numpy as np
import pytest

from roller_twin.estimation.estimator import (ESTIMATOR_PARAMS, EstimatorConfig,
                                              SoilStiffnessEstimator)
from roller_twin.params import ParamError, load_param_file
from roller_twin.streams import STATUS, StiffnessEstimate, VibrationBlock

from test_estimation_analytic import MS_TRUE, steady_2dof_record

FS = 2000.0


def split(block: VibrationBlock, size: int, start: int = 0, stop: int | None = None):
    n = len(block) if stop is None else stop
    out = []
    for a in range(start, n, size):
        b = min(a + size, n)
        frame = block.frame_acceleration[a:b] if len(block.frame_acceleration) else np.zeros(0)
        out.append(VibrationBlock(
            stamp_ns=block.stamp_ns + int(round(a * 1e9 / block.sample_rate)),
            first_index=block.first_index + a, sample_rate=block.sample_rate,
            eccentric_moment=block.eccentric_moment,
            drum_acceleration=block.drum_acceleration[a:b].copy(), frame_acceleration=frame.copy(),
            eccentric_angle=block.eccentric_angle[a:b].copy(),
            excitation_frequency=block.excitation_frequency[a:b].copy()))
    return out


def run(blocks, **params):
    est = SoilStiffnessEstimator(EstimatorConfig.from_params(params))
    out = []
    for b in blocks:
        out += est.process(b)
    out += est.flush()
    return out, est.stats


def as_bytes(results):
    return pickle.dumps([[getattr(r, f.name) for f in dataclasses.fields(r)] for r in results])


@pytest.fixture(scope="module")
def record():
    block, _ = steady_2dof_record(50e6, 200e3, MS_TRUE, 30.0, 0.98, 0.35, noise=0.02, offset=0.3)
    return block


@pytest.mark.parametrize("params", [{}, {"window.mode": "time", "window.duration": 0.05},
                                    {"window.cycles": 3, "window.context_cycles": 2}])
def test_estimates_do_not_depend_on_block_split(record, params):
    ref, _ = run(split(record, 1000), **params)
    assert sum(r.valid for r in ref) >= 2
    for size in (1, 7, 67):
        other, _ = run(split(record, size), **params)
        assert as_bytes(other) == as_bytes(ref)


def test_cycles_are_contiguous_and_time_stamped(record):
    res, stats = run(split(record, 50))
    valid = [r for r in res if r.valid]
    for a, b in zip(valid, valid[1:]):
        assert b.first_sample_index == a.first_sample_index + a.sample_count
        assert b.cycle_index == a.cycle_index + 1
    r = valid[0]
    assert r.stamp_ns == record.stamp_ns + round((r.first_sample_index + r.sample_count) * 1e9 / FS)
    assert r.duration == pytest.approx(r.sample_count / FS)
    assert 65 <= r.sample_count <= 68  # one 30 Hz revolution at 2 kHz
    assert stats["samples_in"] == len(record) and stats["estimates_out"] == len(res)


def _corrupt(record, **changes):
    blocks = split(record, 100)
    for i, fn in changes.items():
        fn(blocks[int(i[1:])])
    return blocks


def _check_no_estimate_across(res, lo, hi):
    """No valid estimate contains samples of [lo, hi)."""
    for r in res:
        if r.valid:
            a, b = r.first_sample_index, r.first_sample_index + r.sample_count
            assert b <= lo or a >= hi, (a, b, lo, hi)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_samples_give_one_invalid_record(record, bad):
    blocks = split(record, 1)
    for k in range(300, 305):
        blocks[k].drum_acceleration[0] = bad
    res, stats = run(blocks)
    flagged = [r for r in res if r.status & STATUS["BAD_SAMPLES"]]
    assert len(flagged) == 1 and not flagged[0].valid
    assert "5 non-finite" in flagged[0].reason
    assert stats["bad_samples"] == 5
    _check_no_estimate_across(res, 300, 305)
    assert sum(r.valid for r in res) >= 5  # recovers after the bad run


def test_nan_angle_or_frequency_is_bad_too(record):
    blocks = split(record, 100)
    blocks[2].eccentric_angle[10] = math.nan
    blocks[4].excitation_frequency[3] = math.nan
    res, stats = run(blocks)
    assert stats["bad_samples"] == 2
    assert sum(1 for r in res if r.status & STATUS["BAD_SAMPLES"]) == 2
    _check_no_estimate_across(res, 210, 211)


def test_lost_samples_break_the_stream(record):
    blocks = split(record, 50)
    del blocks[5]                           # samples 250..299 lost
    res, stats = run(blocks)
    assert stats["gaps"] == 1 and stats["lost_samples"] == 50
    gap = [r for r in res if r.status & STATUS["GAP"]]
    assert len(gap) == 1 and "50 lost sample" in gap[0].reason and not gap[0].valid
    _check_no_estimate_across(res, 249, 300)
    assert any(r.valid and r.first_sample_index >= 300 for r in res)


def test_non_monotonic_stamps_and_index_restart(record):
    blocks = split(record, 100)
    blocks[3].stamp_ns -= 50_000_000        # stamp jumps back 50 ms, index contiguous
    res, stats = run(blocks)
    assert stats["timestamp_jumps"] >= 1
    assert any("timestamp jump" in r.reason and r.status & STATUS["GAP"] for r in res)
    blocks = split(record, 100)
    blocks[4].first_index = 100             # index goes back (duplicate / restart)
    res, stats = run(blocks)
    assert stats["index_restarts"] == 1
    assert any("went back" in r.reason for r in res)


def test_zero_and_changing_sample_rate(record):
    blocks = split(record, 100)
    blocks[2].sample_rate = 0.0
    res, stats = run(blocks)
    assert stats["rejected_blocks"] == 1 and stats["rejected_samples"] == 100
    assert any("sample_rate" in r.reason and not r.valid for r in res)
    _check_no_estimate_across(res, 200, 300)
    blocks = split(record, 100)
    for b in blocks[3:]:
        b.sample_rate = 1000.0
    res, stats = run(blocks)
    assert stats["rate_changes"] == 1
    assert any("sample rate changed" in r.reason for r in res)


def test_length_mismatch_and_missing_frame(record):
    blocks = split(record, 100)
    blocks[1].frame_acceleration = blocks[1].frame_acceleration[:50]
    blocks[2].eccentric_angle = blocks[2].eccentric_angle[:10]
    res, stats = run(blocks)
    assert stats["rejected_blocks"] == 2
    reasons = " ".join(r.reason for r in res)
    assert "frame_acceleration has 50 samples" in reasons and "eccentric_angle has 10" in reasons
    blocks = split(record, 100)
    for b in blocks:
        b.frame_acceleration = np.zeros(0)
    res, stats = run(blocks)
    assert stats["no_frame_samples"] == len(record)
    assert all(r.status & STATUS["NO_FRAME"] for r in res if r.sample_count > 60)


def test_garbage_blocks_never_raise(record):
    est = SoilStiffnessEstimator()
    good = split(record, 100)
    weird = [
        VibrationBlock(stamp_ns=0, first_index=0, sample_rate=float("nan"), eccentric_moment=1.0),
        VibrationBlock(stamp_ns=0, first_index=0, sample_rate=2000.0, eccentric_moment=-1.0,
                       drum_acceleration=np.ones(3), eccentric_angle=np.ones(3),
                       excitation_frequency=np.ones(3)),
        VibrationBlock(stamp_ns=0, first_index=0, sample_rate=2000.0, eccentric_moment=1.0,
                       drum_acceleration=np.ones((2, 2)), eccentric_angle=np.ones(4),
                       excitation_frequency=np.ones(4)),
        VibrationBlock(stamp_ns="x", first_index=None, sample_rate=2000.0, eccentric_moment=1.0),
        VibrationBlock(stamp_ns=0, first_index=0, sample_rate=2000.0, eccentric_moment=1.0),
    ]
    out = []
    for b in good[:2] + weird + good[2:]:
        out += est.process(b)
    out += est.flush()
    assert all(isinstance(r, StiffnessEstimate) for r in out)
    assert all(r.reason for r in out if not r.valid)
    assert est.stats["rejected_blocks"] >= 3


def test_excitation_off_reports_low_amplitude():
    n = 3000
    block = VibrationBlock(stamp_ns=0, first_index=0, sample_rate=FS, eccentric_moment=0.98,
                           drum_acceleration=0.01 * np.random.default_rng(0).standard_normal(n),
                           frame_acceleration=np.zeros(n), eccentric_angle=np.full(n, 1.0),
                           excitation_frequency=np.zeros(n))
    res, stats = run([block])
    assert len(res) >= 7 and not any(r.valid for r in res)
    assert all(r.status & STATUS["LOW_AMPLITUDE"] for r in res[:-1])
    assert stats["excitation_off"] == 7   # 3000 samples / 401-sample guard (1 / 5 Hz)
    one, _ = run(split(block, 1))
    assert as_bytes(one) == as_bytes(res)


def test_excitation_switched_off_and_on_is_split_independent(record):
    """Vibration, then 0.3 s with the eccentric stopped, then vibration again (one-sample
    messages take the live fast path, blocks the general one)."""
    n_off = 600
    off = VibrationBlock(stamp_ns=0, first_index=0, sample_rate=FS, eccentric_moment=0.98,
                         drum_acceleration=np.zeros(n_off), frame_acceleration=np.zeros(n_off),
                         eccentric_angle=np.full(n_off, 2.0), excitation_frequency=np.zeros(n_off))
    cat = lambda name: np.concatenate([getattr(record, name), getattr(off, name),
                                       getattr(record, name)])
    whole = VibrationBlock(stamp_ns=record.stamp_ns, first_index=0, sample_rate=FS,
                           eccentric_moment=0.98, drum_acceleration=cat("drum_acceleration"),
                           frame_acceleration=cat("frame_acceleration"),
                           eccentric_angle=cat("eccentric_angle"),
                           excitation_frequency=cat("excitation_frequency"))
    ref, stats = run(split(whole, 1000))
    assert stats["excitation_off"] >= 1
    assert sum(r.valid for r in ref) >= 2 * sum(r.valid for r in run(split(record, 1000))[0]) - 2
    for size in (1, 3):
        assert as_bytes(run(split(whole, size))[0]) == as_bytes(ref)


def test_saturation_and_unsteady_excitation_are_flagged(record):
    blocks = split(record, 100)
    blocks[3].drum_acceleration[20] = 490.3325
    res, stats = run(blocks)
    assert stats["saturated_samples"] == 1
    sat = [r for r in res if r.status & STATUS["SATURATED"]]
    assert len(sat) == 1 and not sat[0].valid and "saturated" in sat[0].reason
    blocks = split(record, 100)
    blocks[4].excitation_frequency[:] = 33.0
    res, _ = run(blocks)
    assert any(r.status & STATUS["NOT_STEADY"] and not r.valid for r in res)


def test_parameter_file_and_validation(tmp_path):
    from pathlib import Path
    repo = Path(__file__).resolve().parents[1]
    values = load_param_file(repo / "config" / "estimator.yaml", "estimator",
                             ESTIMATOR_PARAMS + tuple(
                                 dataclasses.replace(p, name="machine." + p.name)
                                 for p in __import__("roller_twin.model.machine",
                                                     fromlist=["MACHINE_PARAMS"]).MACHINE_PARAMS))
    est = SoilStiffnessEstimator.from_params(values)
    assert est.config == EstimatorConfig() and est.machine.drum_mass == 2638.0
    with pytest.raises(ParamError, match="window.cycles"):
        EstimatorConfig.from_params({"window.cycles": 0})
    with pytest.raises(ParamError, match="unknown parameter 'window.cycle'"):
        EstimatorConfig.from_params({"window.cycle": 2})
    with pytest.raises(ParamError, match="window.mode"):
        EstimatorConfig.from_params({"window.mode": "sliding"})


def test_unreadable_payloads_are_reported_not_raised(record):
    est = SoilStiffnessEstimator()
    good = split(record, 100)
    bad = [VibrationBlock(stamp_ns=0, first_index=0, sample_rate=FS, eccentric_moment=1.0,
                          drum_acceleration=np.array(["a"]), eccentric_angle=np.array([1.0]),
                          excitation_frequency=np.array([30.0])),
           None,
           VibrationBlock(stamp_ns=0, first_index=0, sample_rate=FS, eccentric_moment=1.0,
                          drum_acceleration=None)]
    out = []
    for b in good[:3] + bad + good[3:]:
        out += est.process(b)
    out += est.flush()
    reasons = [r.reason for r in out if not r.valid]
    assert any("unreadable data" in r for r in reasons)
    assert any("AttributeError" in r for r in reasons)        # None instead of a record
    assert est.stats["rejected_blocks"] == 3
    assert sum(r.valid for r in out) >= 3                     # recovers on the good blocks
