"""Run metrics of degenerate runs: a truth ks so small (1e-300 N/m) that relative errors
overflow, runs without (valid) estimates: NaN statistics with the reason, no RuntimeWarning,
no 300-digit numbers in the tables."""
from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from roller_twin.report.metrics import method_errors, pct, run_metrics, truth_series
from roller_twin.streams import StiffnessEstimate, TruthBlock

RATE = 1000.0


def _truth(ks: float):
    idx = np.arange(1000)
    return truth_series([TruthBlock(stamp_ns=0, first_index=0, sample_rate=RATE, ks=np.full(1000, ks),
                                    cs=np.full(1000, 2e5), travel_distance=idx / RATE, in_contact=np.ones(1000, bool))])


def _estimates(ks: float, valid: bool = True, n: int = 5):
    return [StiffnessEstimate(stamp_ns=i, first_sample_index=100 * i, sample_count=100, valid=valid, ks=ks,
                              ks_regression=ks, contact_loss_fraction=0.0) for i in range(n)]


@pytest.fixture(autouse=True)
def no_runtime_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        yield


def test_a_vanishing_truth_ks_gives_nan_errors_with_the_reason_not_overflow():
    m = run_metrics(_estimates(5.0e7), _truth(1e-300))
    ks = m.methods[0]
    assert ks.count == 5 and all(math.isnan(x) for x in (ks.mape_pct, ks.worst_pct, ks.bias_pct, ks.p95_pct))
    assert ks.reason == "relative errors overflow: the truth ks is as low as 1e-300 N/m"
    table = m.table()
    assert "| ks | 5 | – | – | – | – |" in table and max(len(w) for w in table.split()) < 40
    # a tiny but not overflowing truth: a finite error, printed in three digits
    (small,) = method_errors(_estimates(5.0e7), _truth(1e-290), methods=("ks",))
    assert small.reason == "" and small.mape_pct == pytest.approx(5e299, rel=1e-9)
    assert pct(small.mape_pct) == "5e+299" and pct(-small.bias_pct, "+.2f") == "-5e+299"
    assert pct(2.5) == "2.50" and pct(math.nan) == "–"


def test_runs_without_valid_estimates_or_any_estimate_say_why():
    none_valid = run_metrics(_estimates(5.0e7, valid=False), _truth(5e7))
    assert none_valid.methods[0].reason == "no valid estimate (5 estimates, none valid)"
    assert math.isnan(none_valid.methods[0].mape_pct) and none_valid.valid_estimates == 0
    empty = run_metrics([], _truth(5e7))
    assert [m.reason for m in empty.methods] == ["no estimates"] * 4
    assert math.isnan(empty.contact_loss_share_cycles) and math.isnan(empty.methods[0].mape_pct)
    no_truth = run_metrics(_estimates(5.0e7), truth_series([]))
    assert no_truth.methods[0].reason == "no truth ks > 0 over the samples the valid estimates analysed"
    nan_ks = run_metrics(_estimates(math.nan), _truth(5e7))
    assert nan_ks.methods[0].reason == "no finite value among the 5 valid estimates"
    ok = run_metrics(_estimates(5.1e7), _truth(5e7))
    assert ok.methods[0].reason == "" and ok.methods[0].mape_pct == pytest.approx(2.0)
