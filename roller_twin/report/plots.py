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

__all__ = ["plot_run"]


def _distance(truth: TruthSeries, indices) -> np.ndarray:
    return np.array([truth.distance_at(int(i)) for i in indices], dtype=float)


def plot_run(path: str | Path, estimates: Sequence[StiffnessEstimate], truth: TruthSeries,
             commands: Sequence[ExcitationCommand] = (), title: str = "") -> Path:
    """Write a 5-panel PNG of the run and return its path."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    end_idx = [e.first_sample_index + max(e.sample_count - 1, 0) for e in estimates]
    x = _distance(truth, end_idx)
    valid = np.array([bool(e.valid) for e in estimates], dtype=bool)

    def col(name):
        return np.array([getattr(e, name) for e in estimates], dtype=float)

    fig, axes = plt.subplots(5, 1, figsize=(11, 13), sharex=True, constrained_layout=True)
    # 1: ks
    ax = axes[0]
    step = max(1, len(truth.ks) // 4000)
    ax.plot(truth.travel_distance[::step], truth.ks[::step] / 1e6, "k-", lw=1.2, label="truth")
    for name, style, label in [("ks_harmonic", "c.", "harmonic"), ("ks_regression", "g.", "regression"),
                               ("ks_model_fit", "m.", "model fit"), ("ks", "r.", "published ks")]:
        y = col(name)
        sel = valid & np.isfinite(y)
        if sel.any():
            ax.plot(x[sel], y[sel] / 1e6, style, ms=2.5 if name == "ks" else 1.5, alpha=0.8, label=label)
    ax.set_ylabel("ks (MN/m)")
    ax.legend(loc="upper right", ncol=5, fontsize=8)
    ax.grid(alpha=0.3)
    # 2: excitation commanded
    ax = axes[1]
    if commands:
        cx = _distance(truth, [truth.index_of(c.stamp_ns) for c in commands])
        ax.step(cx, [c.frequency for c in commands], "b-", where="post", label="frequency commanded")
        ax2 = ax.twinx()
        ax2.step(cx, [c.eccentric_moment for c in commands], "tab:orange", where="post",
                 label="m0e0 commanded")
        ax2.set_ylabel("m0e0 (kg·m)", color="tab:orange")
    f = col("frequency")
    ax.plot(x, f, "b.", ms=1, alpha=0.4, label="frequency applied")
    ax.set_ylabel("frequency (Hz)", color="b")
    ax.grid(alpha=0.3)
    # 3: phase lag
    ax = axes[2]
    ax.plot(x, np.degrees(col("phase_lag")), "k.", ms=1.5)
    ax.set_ylabel("phase lag (deg)")
    ax.grid(alpha=0.3)
    # 4: contact loss
    ax = axes[3]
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
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)
    # 5: ICMVs
    ax = axes[4]
    ax.plot(x, col("cmv"), "b.", ms=1.5, label="CMV")
    ax.plot(x, col("ccv"), "g.", ms=1.5, label="CCV")
    ax.set_ylabel("CMV, CCV")
    ax2 = ax.twinx()
    ax2.plot(x, col("rmv"), "r.", ms=1.5, label="RMV")
    ax2.set_ylabel("RMV", color="r")
    ax.legend(loc="upper left", fontsize=8)
    ax.grid(alpha=0.3)
    ax.set_xlabel("travel distance (m)")
    if title:
        fig.suptitle(title)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
