"""summary.png of a study (issue 22): percentages on axes from 0 — a column of zeros sat mid-axis
on -0.04 ... 0.04 %, a MAPE of 1.8-2.2 % was zoomed to fill the panel — and zeros said in words."""
from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import pytest

from roller_twin.batch import summary


def _rows():
    rows = []
    for i, (strategy, mape) in enumerate([("fixed", 1.79), ("fixed", 1.93), ("resonance_tracking", 2.21),
                                          ("resonance_tracking", 2.22)]):
        rows.append({"run": i, "controller.strategy": strategy, "status": "ok", "ks_mape_pct": mape,
                     "contact_loss_cycles_pct": 0.0})
    rows.append({"run": 4, "controller.strategy": "fixed", "status": "failed", "ks_mape_pct": float("nan"),
                 "contact_loss_cycles_pct": float("nan")})
    return rows


def test_summary_axes_start_at_zero_and_zeros_are_said(tmp_path, monkeypatch):
    from matplotlib.figure import Figure

    seen = {}
    save = Figure.savefig

    def record(fig, *args, **kwargs):
        for ax in fig.axes:
            seen[ax.get_ylabel()] = (ax.get_ylim(), [t.get_text() for t in ax.texts])
        return save(fig, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", record)
    spec = SimpleNamespace(varied=["controller.strategy"], grid={"controller.strategy": ["fixed",
                           "resonance_tracking"]}, uniform={}, path=Path("study.yaml"))
    summary._plot(tmp_path / "summary.png", spec, _rows())
    assert (tmp_path / "summary.png").read_bytes()[:4] == b"\x89PNG"
    (lo, hi), texts = seen["ks MAPE %"]
    assert lo == pytest.approx(-0.03 * hi) and hi == pytest.approx(1.15 * 2.22) and not texts
    (lo, hi), texts = seen["cycles with contact loss %"]
    assert (lo, hi) == (pytest.approx(-0.03), 1.0) and texts == ["0 in every run"]
