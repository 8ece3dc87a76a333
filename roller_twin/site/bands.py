"""Acceptance of a lift by IC practice: the value of each cell after pass k, and target bands.

*The value after pass k* (one rule for every share the map reports): the ks of the cell's k-th
pass (median of its valid estimates); a cell with fewer passes keeps the value of its last one,
and a pass without a valid estimate carries the latest valid value before it (the latest
non-null value, as the TRex server's cell statistics). NaN where the cell has no valid value yet.

*Target bands* (AASHTO PP 81 acceptance as the TRex server reports it: the share of the area
under / on / over a target range):

- ks band ``(lo, hi)`` in per cent of the target ks: a cell is ``under`` when its value is
  below lo % of the target, ``over`` above hi %, ``on`` otherwise (edges included); no band
  (``""``) where it has no value. Only cells with both a value and a target count in the
  shares, so the area counted after pass k is the area whose cells have a value by then.
- passes band ``(min, max)``: ``under`` below min passes, ``over`` above max (no max: never),
  ``on`` otherwise; every mapped cell has at least one pass, so all of them count.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .map import CellMap

__all__ = ["UNDER", "ON", "OVER", "ks_after_pass", "classify", "ks_band", "passes_band",
           "BandShares", "ks_band_shares", "passes_band_shares"]

UNDER, ON, OVER = "under", "on", "over"


def ks_after_pass(m: CellMap, cells: np.ndarray | None = None) -> np.ndarray:
    """(selected cells, max passes): the value of each cell after pass k (module docstring), N/m."""
    sel = np.ones(m.n_cells, dtype=bool) if cells is None else np.asarray(cells, bool)
    filled = m.ks_pass[sel].copy()
    n = m.passes[sel]
    for k in range(1, filled.shape[1]):
        gap = np.isnan(filled[:, k])
        filled[gap, k] = filled[gap, k - 1]
    rows = np.arange(n.size)
    cols = np.arange(filled.shape[1])
    return filled[rows[:, None], np.minimum(cols[None, :], np.maximum(n, 1)[:, None] - 1)]


def classify(values: np.ndarray, lo: float, hi: float | None) -> np.ndarray:
    """under / on / over of each value against [lo, hi] (hi None: no upper edge); "" for NaN."""
    v = np.asarray(values, float)
    out = np.where(v < lo, UNDER, ON).astype(object)
    if hi is not None:
        out[v > hi] = OVER
    out[np.isnan(v)] = ""
    return out


def _ks_limits(m: CellMap) -> tuple[float, float]:
    lo, hi = m.config.target_band
    return m.config.target_ks * lo / 100.0, m.config.target_ks * hi / 100.0


def ks_band(m: CellMap) -> np.ndarray:
    """Band of each cell's value after its last pass (``target_band`` column)."""
    after = ks_after_pass(m)
    last = after[:, -1] if after.shape[1] else np.full(m.n_cells, np.nan)
    return classify(last, *_ks_limits(m))


def passes_band(m: CellMap) -> np.ndarray:
    """Band of each cell's pass count (``passes_band`` column)."""
    lo, hi = m.config.target_passes
    return classify(m.passes.astype(float), lo, hi)


@dataclass(frozen=True)
class BandShares:
    """Shares of the counted area under / on / over, and that area (m^2, cells)."""

    under: float
    on: float
    over: float
    area_m2: float
    cells: int


def _shares(bands: np.ndarray, cell: float) -> BandShares:
    counted = bands != ""
    n = int(np.count_nonzero(counted))
    if n == 0:
        return BandShares(float("nan"), float("nan"), float("nan"), 0.0, 0)
    return BandShares(*(float(np.count_nonzero(bands == b)) / n for b in (UNDER, ON, OVER)),
                      n * cell ** 2, n)


def ks_band_shares(m: CellMap) -> list[BandShares]:
    """After pass k = 1 .. max passes: shares of the mapped area with a value by then."""
    after = ks_after_pass(m)
    limits = _ks_limits(m)
    return [_shares(classify(after[:, k], *limits), m.config.cell) for k in range(m.max_passes)]


def passes_band_shares(m: CellMap) -> BandShares:
    return _shares(passes_band(m), m.config.cell)
