"""Correlation of an IC map with spot tests (plate load, LWD, nuclear gauge...): the IC target
value of AASHTO PP 81 (pure core: no files; reading and writing are in :mod:`.correlate_io`).

1. *Matching* (:func:`match_spots`): each spot (east, north in the map's local frame, m) gets
   the ks of the map cell containing it; with a radius R, the median ks of the mapped cells
   whose centres lie within R m of it (and of the cell containing it). A spot with no mapped
   cell there lies *outside the map*; a spot on mapped cells without a valid ks is unmatched.
2. *Regression* (:func:`regress`): ordinary least squares of the cell's ks (y, N/m) on the spot
   value (x, in the spot test's unit), y = a + b x, over the matched spots (n >= 3):
   b = Sxy / Sxx, a = y_mean - b x_mean; residuals e_i; the root mean square error
   s = sqrt(SSE / (n - 2)) (the residual standard error, "Root MSE"); R^2 = 1 - SSE / SST;
   standard errors se_b = s / sqrt(Sxx), se_a = s sqrt(1/n + x_mean^2 / Sxx) and 95 %
   confidence intervals with Student's t (n - 2 degrees of freedom).
   Outliers: |externally studentised residual| > 3, t_i = r_i sqrt((n - 3) / (n - 2 - r_i^2)),
   r_i = e_i / (s sqrt(1 - h_i)), h_i = 1/n + (x_i - x_mean)^2 / Sxx (the residual of spot i
   against the line fitted without it, in units of its own standard error; needs n >= 4).
   They are reported, not removed: check the spot and drop it from the file if it is wrong.
3. *Target* (AASHTO PP 81: the IC target is the regression's IC value at the target spot
   value x0): ks_t = a + b x0, its standard error s sqrt(1/n + (x0 - x_mean)^2 / Sxx) (where
   the line lies) and the 95 % prediction interval ks_t +- t s sqrt(1 + 1/n + (x0 - x_mean)^2
   / Sxx) (where the ks of one cell with spot value x0 lies).

Assumptions: a linear relation over the range of the spots (a target outside it is an
extrapolation: flagged); the spot values without error (ks is regressed on them); the spots and
the map measure the same state of the lift (the map's ``ks`` is each cell's last pass).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["MapCells", "SpotMatch", "Regression", "match_spots", "regress", "OUTLIER_T"]

OUTLIER_T = 3.0


@dataclass
class MapCells:
    """The cells of a map: centres (m, local frame), ks (N/m, NaN: no valid ks), cell size."""

    east: np.ndarray
    north: np.ndarray
    ks: np.ndarray
    cell: float

    def __post_init__(self):
        self.i = np.floor(self.east / self.cell).astype(np.int64)
        self.j = np.floor(self.north / self.cell).astype(np.int64)
        self._index = {(int(a), int(b)): k for k, (a, b) in enumerate(zip(self.i, self.j))}

    def containing(self, east: float, north: float) -> int | None:
        return self._index.get((math.floor(east / self.cell), math.floor(north / self.cell)))


@dataclass
class SpotMatch:
    """Per spot: matched ks (N/m, NaN: none), cells used, and whether it lies outside the map."""

    ks: np.ndarray
    cells: np.ndarray
    outside: np.ndarray


def match_spots(cells: MapCells, east: np.ndarray, north: np.ndarray, radius: float | None = None
                ) -> SpotMatch:
    """Step 1 of the module docstring."""
    east, north = np.asarray(east, float), np.asarray(north, float)
    ks = np.full(east.size, np.nan)
    used = np.zeros(east.size, dtype=int)
    outside = np.zeros(east.size, dtype=bool)
    tree = None
    if radius is not None and cells.ks.size:
        from scipy.spatial import cKDTree
        tree = cKDTree(np.column_stack([cells.east, cells.north]))
    for k, (e, n) in enumerate(zip(east, north)):
        own = cells.containing(e, n)
        near = set(tree.query_ball_point([e, n], radius)) if tree is not None else set()
        if own is not None:
            near.add(own)
        if not near:
            outside[k] = True
            continue
        vals = cells.ks[sorted(near)]
        vals = vals[np.isfinite(vals)]
        used[k] = vals.size
        if vals.size:
            ks[k] = float(np.median(vals))
    return SpotMatch(ks, used, outside)


@dataclass
class Regression:
    """ks = intercept + slope x (module docstring, step 2-3); ks in N/m, slope in N/m per unit
    of x. ``target_*`` NaN without a target."""

    n: int
    slope: float
    intercept: float
    r2: float
    rmse: float
    slope_se: float
    intercept_se: float
    slope_low: float
    slope_high: float
    t975: float
    x_mean: float
    sxx: float
    x_range: tuple[float, float]
    fitted: np.ndarray
    residuals: np.ndarray
    studentised: np.ndarray           # externally studentised (NaN for n < 4)
    target: float = math.nan
    target_ks: float = math.nan
    target_ks_se: float = math.nan
    target_ks_low: float = math.nan   # 95 % prediction interval
    target_ks_high: float = math.nan
    notes: list[str] = field(default_factory=list)

    @property
    def outliers(self) -> np.ndarray:
        return np.abs(np.nan_to_num(self.studentised)) > OUTLIER_T

    def prediction_interval(self, x) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(ks, low, high) of the 95 % prediction interval at spot values x."""
        x = np.asarray(x, float)
        y = self.intercept + self.slope * x
        half = self.t975 * self.rmse * np.sqrt(1 + 1 / self.n + (x - self.x_mean) ** 2 / self.sxx)
        return y, y - half, y + half


def _studentised(e: np.ndarray, h: np.ndarray, s: float, n: int) -> np.ndarray:
    if n < 4 or s == 0:
        return np.full(e.size, np.nan if n < 4 else 0.0)
    r = e / (s * np.sqrt(1 - h))
    return r * np.sqrt((n - 3) / np.maximum(n - 2 - r * r, 1e-300))


def regress(x, y, target: float | None = None) -> Regression:
    """Steps 2-3 of the module docstring. ValueError (one line) with fewer than 3 points or a
    constant x."""
    from scipy.stats import t as student_t

    x, y = np.asarray(x, float), np.asarray(y, float)
    n = int(x.size)
    if n < 3:
        raise ValueError(f"{n} matched spot(s): a regression needs at least 3")
    xm, ym = float(x.mean()), float(y.mean())
    sxx = float(np.sum((x - xm) ** 2))
    if np.all(x == x[0]) or sxx == 0:
        raise ValueError(f"the spot values are all {xm:g}: a regression needs different values")
    b = float(np.sum((x - xm) * (y - ym)) / sxx)
    a = ym - b * xm
    fitted = a + b * x
    e = y - fitted
    sse, sst = float(e @ e), float(np.sum((y - ym) ** 2))
    s = math.sqrt(sse / (n - 2))
    t975 = float(student_t.ppf(0.975, n - 2))
    se_b = s / math.sqrt(sxx)
    h = 1 / n + (x - xm) ** 2 / sxx
    r = Regression(n, b, a, 1 - sse / sst if sst > 0 else math.nan, s, se_b,
                   s * math.sqrt(1 / n + xm * xm / sxx), b - t975 * se_b, b + t975 * se_b, t975, xm,
                   sxx, (float(x.min()), float(x.max())), fitted, e, _studentised(e, h, s, n))
    if n < 4:
        r.notes.append("outliers need at least 4 spots (the residual of each against the line of the others)")
    if target is not None:
        x0 = float(target)
        r.target, r.target_ks = x0, a + b * x0
        r.target_ks_se = s * math.sqrt(1 / n + (x0 - xm) ** 2 / sxx)
        _, r.target_ks_low, r.target_ks_high = (float(v) for v in r.prediction_interval(x0))
        if not r.x_range[0] <= x0 <= r.x_range[1]:
            r.notes.append(f"the target {x0:g} lies outside the spot values {r.x_range[0]:g}..{r.x_range[1]:g}: "
                           "an extrapolation of the line")
    return r
