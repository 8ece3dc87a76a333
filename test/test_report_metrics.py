"""Run metrics: each estimate is compared with the truth over exactly the samples it analysed."""
from __future__ import annotations

import math

import numpy as np
import pytest

from roller_twin.report.metrics import method_errors, run_metrics, stream_gaps, truth_series
from roller_twin.streams import ExcitationCommand, StiffnessEstimate, TruthBlock, VibrationBlock

RATE = 1000.0


def truth_blocks(n_blocks=10, per_block=100):
    """ks steps from 50 to 100 MN/m at sample 500; travel at 1 m/s; separated every 10th sample."""
    blocks = []
    for b in range(n_blocks):
        idx = np.arange(b * per_block, (b + 1) * per_block)
        ks = np.where(idx < 500, 50e6, 100e6)
        blocks.append(TruthBlock(stamp_ns=int(idx[0] * 1e9 / RATE), first_index=int(idx[0]), sample_rate=RATE,
                                 ks=ks, cs=np.full(per_block, 2e5), travel_distance=idx / RATE,
                                 in_contact=(idx % 10) != 0))
    return blocks


def test_truth_window_mean_spans_the_step():
    truth = truth_series(reversed(truth_blocks()))      # order does not matter
    assert truth.first_index == 0 and len(truth.ks) == 1000
    assert truth.mean_ks(0, 100) == 50e6
    assert truth.mean_ks(450, 100) == pytest.approx(75e6)   # half before, half after the step
    assert truth.distance_at(250) == pytest.approx(0.25)
    assert truth.index_of(int(0.3e9)) == 300


def test_method_errors_against_hand_computation():
    truth = truth_series(truth_blocks())
    ests = []
    # published ks +2 % before the step, -4 % after; harmonic +10 % everywhere; one invalid outlier
    for k, start in enumerate(range(0, 1000, 100)):
        t = 50e6 if start < 500 else 100e6
        ests.append(StiffnessEstimate(stamp_ns=0, first_sample_index=start, sample_count=100, valid=True,
                                      ks=t * (1.02 if start < 500 else 0.96), ks_harmonic=t * 1.10))
    ests.append(StiffnessEstimate(stamp_ns=0, first_sample_index=0, sample_count=100, valid=False, ks=1e9))
    errs = {e.method: e for e in method_errors(ests, truth)}
    assert errs["ks"].count == 10
    assert errs["ks"].mape_pct == pytest.approx(3.0)
    assert errs["ks"].worst_pct == pytest.approx(4.0)
    assert errs["ks"].bias_pct == pytest.approx(-1.0)
    assert errs["ks_harmonic"].mape_pct == pytest.approx(10.0)
    assert errs["ks_model_fit"].count == 0 and math.isnan(errs["ks_model_fit"].mape_pct)


def test_run_metrics_counts_gaps_contact_and_ranges():
    truth = truth_series(truth_blocks())
    vib = [VibrationBlock(stamp_ns=0, first_index=i, sample_rate=RATE, eccentric_moment=1.0,
                          drum_acceleration=np.zeros(100), excitation_frequency=np.full(100, 25.0 + i / 100))
           for i in (0, 100, 300, 400)]                      # block 200..299 lost
    assert stream_gaps(vib) == (400, 100, 1)
    cmds = [ExcitationCommand(stamp_ns=0, frequency=24.0, eccentric_moment=0.9),
            ExcitationCommand(stamp_ns=1, frequency=31.5, eccentric_moment=1.2)]
    ests = [StiffnessEstimate(stamp_ns=0, first_sample_index=0, sample_count=100, valid=True, ks=50e6,
                              contact_loss_fraction=f) for f in (0.0, 0.1, 0.0, 0.3)]
    m = run_metrics(ests, truth, vib, cmds)
    assert m.lost_samples == 100 and m.gaps == 1 and m.samples == 400
    assert m.contact_loss_share_cycles == pytest.approx(0.5)
    assert m.contact_loss_mean_fraction == pytest.approx(0.1)
    assert m.contact_loss_share_truth == pytest.approx(0.1)
    assert m.frequency_range_hz == (25.0, 29.0)
    assert m.commanded_frequency_range_hz == (24.0, 31.5)
    assert m.eccentric_moment_range == (0.9, 1.2)
    assert "| ks | 4 | 0.00 |" in m.table()


def test_plot_run_writes_png(tmp_path):
    from roller_twin.report.plots import plot_run
    truth = truth_series(truth_blocks())
    ests = [StiffnessEstimate(stamp_ns=0, first_sample_index=s, sample_count=100, valid=True, ks=60e6,
                              frequency=30.0, phase_lag=1.5, contact_loss_fraction=0.0, cmv=10.0, rmv=0.01,
                              ccv=5.0) for s in range(0, 1000, 100)]
    out = plot_run(tmp_path / "run.png", ests, truth,
                   [ExcitationCommand(stamp_ns=0, frequency=30.0, eccentric_moment=1.0)], title="t")
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000


def test_run_figure_has_every_series_in_a_legend_and_the_set_point(tmp_path):
    """Issue 22: the RMV dots had no legend entry and, on a second axis over the CMV/CCV panel,
    covered them; the phase panel lacked the controller's set point."""
    import matplotlib.pyplot as plt
    from roller_twin.report.plots import run_figure
    truth = truth_series(truth_blocks())
    ests = [StiffnessEstimate(stamp_ns=0, first_sample_index=s, sample_count=100, valid=True, ks=60e6,
                              frequency=30.0, phase_lag=1.7, contact_loss_fraction=0.0, cmv=10.0, rmv=0.01,
                              ccv=5.0) for s in range(0, 1000, 100)]
    fig = run_figure(ests, truth, [ExcitationCommand(stamp_ns=0, frequency=30.0, eccentric_moment=1.0)],
                     phase_setpoint_deg=100.0)
    try:
        panels = fig.axes[:6]
        legends = [[t.get_text() for t in ax.get_legend().get_texts()] for ax in panels]
        assert legends[2] == ["phase lag (estimated per cycle)", "set point 100° (resonance tracking)"]
        assert legends[4] == ["CMV", "CCV"] and legends[5] == ["RMV"]
        assert "m0e0 commanded (right)" in legends[1]
        set_point = [ln for ln in panels[2].get_lines() if ln.get_label().startswith("set point")][0]
        assert set(set_point.get_ydata()) == {100.0}
        # no axis shares the CMV/CCV panel's place (the twin axis is the excitation panel's only)
        boxes = [ax.get_position().bounds for ax in fig.axes]
        assert boxes.count(panels[4].get_position().bounds) == 1
    finally:
        plt.close(fig)
    fig = run_figure(ests, truth, phase_setpoint_deg=None)           # fixed strategy: no set point
    try:
        assert [t.get_text() for t in fig.axes[2].get_legend().get_texts()] == ["phase lag (estimated per cycle)"]
    finally:
        plt.close(fig)
