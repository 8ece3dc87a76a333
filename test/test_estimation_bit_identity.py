"""The estimator's results bit for bit: replaying the sample bags reproduces the estimates the
twin recorded in them (every field, floats compared by their bits), and the one-sample-per-
message bag gives the same estimates fed sample by sample (live fast path) as merged into
blocks (bulk path). Guards the speed work on the per-cycle Python (analysis, front end):
any change of the arithmetic or of a decision shows here. A deliberate change of the
estimator's results needs the bags regenerated (bags/make_samples.py)."""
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
        recorded = [deserialize(m.msgtype, m.data) for m in msgs]
    replayed = estimate_bag(BAGS / bag)
    assert len(recorded) > 200
    # the recording stops before the end-of-stream record of the unfinished interval
    assert len(replayed) == len(recorded) + 1
    assert replayed[-1].reason == "end of stream: interval incomplete"
    assert differences(recorded, replayed) == []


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
