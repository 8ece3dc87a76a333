"""Steady-state frequency response (paper Figs. 3 and 5): one periodic orbit per frequency.

Each point is an independent shooting solution (:mod:`.steady_state`), so the result does not
depend on sweep direction or on how long a frequency is held (no hysteresis is modelled: where
several periodic states coexist, the one reached from the linear contact response is returned).
CSV columns (contract of ``roller-twin sweep``): :data:`SWEEP_COLUMNS`.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Callable, Iterable, Sequence

import numpy as np

from .segments import ModelSetup
from .machine import DD138, MachineParams
from .soil import SoilParams
from .steady_state import SteadyResponse, _orbit, cycle_metrics

__all__ = ["SWEEP_COLUMNS", "parse_frequencies", "frequency_sweep", "write_csv", "plot_sweep"]

SWEEP_COLUMNS = ("frequency_hz", "top_mm", "bottom_mm", "phase_bot_deg", "separated_fraction",
                 "fc_min_kn", "fc_max_kn")


def parse_frequencies(spec: str) -> np.ndarray:
    """'start:stop:step' (Hz, stop included when on the grid) or a comma list '20,25,30'."""
    spec = str(spec).strip()
    try:
        if ":" in spec:
            parts = [float(p) for p in spec.split(":")]
            if len(parts) != 3:
                raise ValueError
            a, b, s = parts
            if not (s > 0 and b >= a):
                raise ValueError(f"frequency range {spec!r}: need start <= stop and step > 0")
            n = int(math.floor((b - a) / s + 1e-9)) + 1
            freqs = a + s * np.arange(n)
        else:
            freqs = np.array([float(p) for p in spec.split(",") if p.strip()])
    except ValueError as exc:
        if str(exc).startswith("frequency range"):
            raise
        raise ValueError(f"frequencies {spec!r}: expected start:stop:step or a comma list (Hz)") from None
    if freqs.size == 0 or not np.all(np.isfinite(freqs)) or np.any(freqs <= 0):
        raise ValueError(f"frequencies {spec!r}: every frequency must be > 0 Hz")
    if freqs.size > 100000:
        raise ValueError(f"frequencies {spec!r}: too many points ({freqs.size})")
    return freqs


def frequency_sweep(machine: MachineParams = DD138, soil: SoilParams | None = None, *,
                    model: str = "3dof", frequencies: Iterable[float], eccentric_moment: float,
                    rtol: float = 1e-10, n_points: int = 2048,
                    progress: Callable[[int, int, SteadyResponse], None] | None = None
                    ) -> list[SteadyResponse]:
    """Steady response at each frequency (Hz) for one eccentric moment (kg·m)."""
    setup = ModelSetup(machine, soil, model)
    if not (eccentric_moment >= 0 and math.isfinite(eccentric_moment)):
        raise ValueError(f"eccentric_moment = {eccentric_moment!r} kg*m: must be >= 0")
    freqs = [float(f) for f in frequencies]
    out = []
    for i, f in enumerate(freqs):
        orbit = _orbit(setup, f, eccentric_moment, None, None, rtol, 1e-8, 25, 200.0)
        if orbit is None:
            raise RuntimeError(f"no steady state found at {f:g} Hz")
        r = cycle_metrics(setup, orbit, n_points, rtol)
        out.append(r)
        if progress is not None:
            progress(i + 1, len(freqs), r)
    return out


def write_csv(responses: Sequence[SteadyResponse], path: str | Path) -> None:
    """Write the contract columns (one row per frequency)."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(SWEEP_COLUMNS)
        for r in responses:
            w.writerow([f"{getattr(r, c):.10g}" for c in SWEEP_COLUMNS])


def plot_sweep(curves: dict[str, Sequence[SteadyResponse]], path: str | Path, title: str = "") -> None:
    """PNG: top/bottom amplitude (|z̈d|/Ω², mm) and φ_bot (deg) against frequency."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 7), sharex=True)
    for label, rs in curves.items():
        f = [r.frequency_hz for r in rs]
        l1, = ax1.plot(f, [r.top_mm for r in rs], "-", label=f"{label} top")
        ax1.plot(f, [r.bottom_mm for r in rs], "--", color=l1.get_color(), label=f"{label} bottom")
        ax2.plot(f, [r.phase_bot_deg for r in rs], "-", color=l1.get_color(), label=label)
        sep = [r.frequency_hz for r in rs if r.separated_fraction > 0]
        if sep:
            ax1.plot(sep, [r.top_mm for r in rs if r.separated_fraction > 0], "o", ms=3,
                     color=l1.get_color())
    ax1.set_ylabel("|z̈d|/Ω² (mm)")
    ax1.legend(fontsize=8)
    ax1.grid(True, alpha=0.3)
    ax2.set_ylabel("φ_bot (deg)")
    ax2.set_xlabel("excitation frequency (Hz)")
    ax2.grid(True, alpha=0.3)
    if title:
        ax1.set_title(title + "  (dots: loss of contact)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
