"""The estimator's results, reproduced.

- Replaying the sample bags reproduces the estimates the twin recorded in them: every field,
  decisions (valid, status, method, reason, counts) exactly, floats within a relative 1e-9 of the
  stored value, with an absolute floor of 1e-9 of the field's scale for values near zero (its
  largest magnitude in the bag; for the ICMVs at least their physical scale: RMV 1, CMV and CCV
  100 — in steady linear contact they are noise-level numbers such as CMV 6e-10, whose own
  digits carry the rounding of the harmonic fit). The stored values were computed on another machine: the CPU's BLAS kernel and numpy's
  SIMD paths change the last bits (about 1e-16 relative), so bit-identity cannot be asked of a
  stored result; 1e-9 is seven orders above that noise and far below any change of the
  arithmetic or of a decision (a deliberate change of the estimator's results needs the bags
  regenerated: bags/make_samples.py).
- Within one run on one machine the estimator is exact: the one-sample-per-message bag gives the
  same estimates bit for bit fed sample by sample as merged into blocks.
"""
from __future__ import annotations

import dataclasses
import math
import struct
from pathlib import Path

import pytest

from roller_twin.bag.convert import deserialize
from roller_twin.bag.reader import BagReader
from roller_twin.bag.replay import estimate_bag

BAGS = Path(__file__).resolve().parents[1] / "bags"
ESTIMATES = "/roller/soil_stiffness"


def _bits(x):
    if isinstance(x, float):
        return "nan" if math.isnan(x) else struct.pack("<d", x)
    return (type(x).__name__, x)


REL_TOL = 1e-9     # stored (another machine) vs replayed here; see the module docstring


ICMV_SCALE = {"rmv": 1.0, "cmv": 100.0, "ccv": 100.0}


def _scales(records: list) -> dict:
    """Scale of every float field over ``records`` (absolute-tolerance floor): its largest finite
    magnitude, for the ICMVs at least their physical scale."""
    out: dict = dict(ICMV_SCALE)
    for r in records:
        for f in dataclasses.fields(r):
            v = getattr(r, f.name)
            if isinstance(v, float) and math.isfinite(v):
                out[f.name] = max(out.get(f.name, 0.0), abs(v))
    return out


def _close(u, v, scale: float) -> bool:
    if isinstance(u, float) and isinstance(v, float):
        if math.isnan(u) or math.isnan(v):
            return math.isnan(u) and math.isnan(v)
        return math.isclose(u, v, rel_tol=REL_TOL, abs_tol=REL_TOL * scale)
    return _bits(u) == _bits(v)


def deviations(stored: list, replayed: list) -> list:
    """(index, field, stored, replayed) of every field outside the tolerance of the docstring."""
    scales = _scales(stored)
    out = []
    for i, (x, y) in enumerate(zip(stored, replayed)):
        for f in dataclasses.fields(x):
            u, v = getattr(x, f.name), getattr(y, f.name)
            if not _close(u, v, scales.get(f.name, 0.0)):
                out.append((i, f.name, u, v))
    return out


def differences(a: list, b: list) -> list:
    """(index, field, a value, b value) of every field differing in bits."""
    out = []
    for i, (x, y) in enumerate(zip(a, b)):
        for f in dataclasses.fields(x):
            u, v = getattr(x, f.name), getattr(y, f.name)
            if _bits(u) != _bits(v):
                out.append((i, f.name, u, v))
    return out


@pytest.mark.parametrize("bag", ["twin_steady", "twin_pass"])
def test_replay_reproduces_the_recorded_estimates(bag):
    with BagReader(BAGS / bag) as reader:
        msgs = list(reader.messages([ESTIMATES]))
        definition = reader.topics[ESTIMATES].definition     # the schema the bag was recorded with
        recorded = [deserialize(m.msgtype, m.data, definition) for m in msgs]
    replayed = estimate_bag(BAGS / bag)
    assert len(recorded) > 200
    # the recording stops before the end-of-stream record of the unfinished interval
    assert len(replayed) == len(recorded) + 1
    assert replayed[-1].reason == "end of stream: interval incomplete"
    assert deviations(recorded, replayed[:-1]) == []


def test_deviations_sees_a_change_above_the_tolerance_and_not_the_last_bits():
    a = estimate_bag(BAGS / "twin_per_sample")[:3]
    last_bits = [dataclasses.replace(e, ks=e.ks * (1 + 4e-16), cs=math.nextafter(e.cs, 0.0)) for e in a]
    assert deviations(a, last_bits) == []
    changed = [dataclasses.replace(e) for e in a]
    changed[1] = dataclasses.replace(changed[1], ks=changed[1].ks * (1 + 1e-8))
    assert [d[:2] for d in deviations(a, changed)] == [(1, "ks")]
    flipped = [dataclasses.replace(e) for e in a]
    flipped[2] = dataclasses.replace(flipped[2], valid=not flipped[2].valid)
    assert [d[:2] for d in deviations(a, flipped)] == [(2, "valid")]


def test_per_sample_bag_same_estimates_sample_by_sample_and_in_blocks():
    one = estimate_bag(BAGS / "twin_per_sample", merge=False)
    merged = estimate_bag(BAGS / "twin_per_sample", merge=True)
    assert len(one) == len(merged) > 50
    assert sum(e.valid for e in one) > 50
    assert differences(one, merged) == []


def test_differences_sees_one_bit():
    a = estimate_bag(BAGS / "twin_per_sample")[:3]
    b = [dataclasses.replace(e) for e in a]
    b[1] = dataclasses.replace(b[1], ks=math.nextafter(b[1].ks, math.inf))
    assert [d[:2] for d in differences(a, b)] == [(1, "ks")]
