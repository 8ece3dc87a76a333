"""PNG plots of a run along the bed: ks estimate vs truth, excitation, phase lag, contact loss, ICMVs.

matplotlib with the Agg backend (no screen needed). x axis: travel distance (m) from the truth.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

import numpy as np

from ..streams import ExcitationCommand, StiffnessEstimate
from .metrics import TruthSeries

__all__ = ["plot_run", "run_figure"]


def _distance(truth: TruthSeries, indices) -> np.ndarray:
    return np.array([truth.distance_at(int(i)) for i in indices], dtype=float)


def plot_run(path: str | Path, estimates: Sequence[StiffnessEstimate], truth: TruthSeries,
             commands: Sequence[ExcitationCommand] = (), title: str = "",
             phase_setpoint_deg: float | None = None) -> Path:
    """Write :func:`run_figure` as a PNG and return its path."""
    import matplotlib.pyplot as plt

    path = Path(path)
    fig = run_figure(estimates, truth, commands, title, phase_setpoint_deg)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def run_figure(estimates: Sequence[StiffnessEstimate], truth: TruthSeries,
               commands: Sequence[ExcitationCommand] = (), title: str = "",
               phase_setpoint_deg: float | None = None):
    """The 6-panel matplotlib Figure of a run: ks, excitation, phase lag (with the controller's
    set point when it has one: resonance tracking), contact loss, CMV/CCV, RMV; every series in
    a legend."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    end_idx = [e.first_sample_index + max(e.sample_count - 1, 0) for e in estimates]
    x = _distance(truth, end_idx)
    valid = np.array([bool(e.valid) for e in estimates], dtype=bool)

    def col(name):
        return np.array([getattr(e, name) for e in estimates], dtype=float)

    fig, axes = plt.subplots(6, 1, figsize=(11, 15), sharex=True, constrained_layout=True)
    _ks_panel(axes[0], x, valid, col, truth)
    _excitation_panel(axes[1], x, col, truth, commands)
    _phase_panel(axes[2], x, col, phase_setpoint_deg)
    _contact_panel(axes[3], x, col, truth)
    _icmv_panels(axes[4], axes[5], x, col)
    axes[5].set_xlabel("travel distance (m)")
    if title:
        fig.suptitle(title)
    return fig


def _ks_panel(ax, x, valid, col, truth: TruthSeries) -> None:
    step = max(1, len(truth.ks) // 4000)
    ax.plot(truth.travel_distance[::step], truth.ks[::step] / 1e6, "k-", lw=1.2, label="truth")
    for name, style, label in [("ks_harmonic", "c.", "harmonic"), ("ks_regression", "g.", "regression"),
                               ("ks_model_fit", "m.", "model fit"), ("ks", "r.", "published ks")]:
        y = col(name)
        sel = valid & np.isfinite(y)
        if sel.any():
            ax.plot(x[sel], y[sel] / 1e6, style, ms=2.5 if name == "ks" else 1.5, alpha=0.8, label=label)
    ax.set_ylabel("ks (MN/m)")
    ax.legend(loc="upper right", ncol=5, fontsize=8, markerscale=3)
    ax.grid(alpha=0.3)


def _excitation_panel(ax, x, col, truth: TruthSeries, commands) -> None:
    handles = []
    if commands:
        cx = _distance(truth, [truth.index_of(c.stamp_ns) for c in commands])
        handles += ax.step(cx, [c.frequency for c in commands], "b-", where="post", label="frequency commanded")
        ax2 = ax.twinx()
        handles += ax2.step(cx, [c.eccentric_moment for c in commands], "tab:orange", where="post",
                            label="m0e0 commanded (right)")
        ax2.set_ylabel("m0e0 (kg·m)", color="tab:orange")
    handles += ax.plot(x, col("frequency"), "b.", ms=1, alpha=0.4, label="frequency applied")
    ax.set_ylabel("frequency (Hz)", color="b")
    ax.legend(handles=handles, loc="upper right", fontsize=8, markerscale=4)
    ax.grid(alpha=0.3)


def _phase_panel(ax, x, col, setpoint_deg: float | None) -> None:
    ax.plot(x, np.degrees(col("phase_lag")), "k.", ms=1.5, label="phase lag (estimated per cycle)")
    if setpoint_deg is not None and math.isfinite(setpoint_deg):
        ax.axhline(setpoint_deg, color="tab:red", lw=1.2, ls="--",
                   label=f"set point {setpoint_deg:g}° (resonance tracking)")
    ax.set_ylabel("phase lag (deg)")
    ax.legend(loc="upper right", fontsize=8, markerscale=4)
    ax.grid(alpha=0.3)


def _contact_panel(ax, x, col, truth: TruthSeries) -> None:
    ax.plot(x, 100 * col("contact_loss_fraction"), "r.", ms=1.5, label="estimated per cycle")
    sep = 1.0 - truth.in_contact
    if np.isfinite(sep).any():
        n = max(1, int(round(truth.sample_rate / 10)))   # 0.1 s moving share (truth)
        k = len(sep) // n * n
        if k:
            share = np.nanmean(sep[:k].reshape(-1, n), axis=1)
            xd = np.nanmean(truth.travel_distance[:k].reshape(-1, n), axis=1)
            ax.plot(xd, 100 * share, "k-", lw=0.8, label="truth (0.1 s share)")
    ax.set_ylabel("contact loss (%)")
    ax.legend(loc="upper right", fontsize=8, markerscale=4)
    ax.grid(alpha=0.3)


def _icmv_panels(ax, ax_rmv, x, col) -> None:
    """CMV and CCV on one panel, RMV (another scale) on its own: overlaid on a second axis its
    dots covered the other two."""
    ax.plot(x, col("cmv"), "b.", ms=1.5, label="CMV")
    ax.plot(x, col("ccv"), "g.", ms=1.5, alpha=0.7, label="CCV")
    ax.set_ylabel("CMV, CCV")
    ax.legend(loc="upper right", fontsize=8, markerscale=4)
    ax.grid(alpha=0.3)
    ax_rmv.plot(x, col("rmv"), "r.", ms=1.5, label="RMV")
    ax_rmv.set_ylabel("RMV")
    ax_rmv.legend(loc="upper right", fontsize=8, markerscale=4)
    ax_rmv.grid(alpha=0.3)
