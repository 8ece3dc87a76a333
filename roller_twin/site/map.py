"""Intelligent-compaction map: pass count and stiffness per grid cell from a fix track and the
estimate stream (pure core: no ROS, no files).

Input: GNSS fixes of the drum centre (:class:`~roller_twin.streams.GnssFix`) and soil
stiffness estimates (:class:`~roller_twin.streams.StiffnessEstimate`); output: a
:class:`CellMap` on a grid of ``cell`` m squares aligned with east/north of a local ENU frame
(:mod:`roller_twin.geo`; origin given or the first usable fix; cell (i, j) spans
east [i c, (i+1) c), north [j c, (j+1) c)).

Steps (one function each):

1. :func:`clean_fixes` — drop fixes with status NO_FIX/UNKNOWN or non-finite positions, and
   *jumps*: a fix implying a speed above ``max_speed`` from the last kept fix (a multipath or
   re-convergence outlier). Each kind of drop is counted and reported in one line.
2. :func:`build_track` — split the kept fixes into *segments* where fixes are more than
   ``max_gap`` s apart (no coverage is inferred across an outage) and each segment into
   *traverses*: stretches of one direction of travel. The direction of travel is taken between
   positions at least ``min_step`` m apart (hysteresis against the noise while standing); a
   turn of more than 120 degrees between consecutive such steps is a reversal, split at the
   point furthest along (where the roller stood). A forward turn-around is a gradual turn and
   stays one traverse.
3. Each traverse is resampled every ``ds`` (<= cell / 4) along its arc length s; the heading
   at s is the direction from p(s - b) to p(s + b) (b = ``heading_baseline``, clipped to the
   traverse). The drum footprint at a sample is the rectangle ``drum_width`` across the heading
   and 2 ``ds`` along it (consecutive rectangles overlap, so GNSS noise cannot let a centre slip
   between two of them): a cell is *covered* when its centre lies in it.
4. **A pass** of a cell is one contiguous traverse of the footprint over it: its coverage hits
   of one traverse whose arc lengths are within ``pass_gap`` of each other. Reversing and
   coming back is a new traverse, hence the next pass; a turn-around that brings the drum back
   over the cell later in the same traverse (arc length more than ``pass_gap`` further on) is
   the next pass too. Passes of a cell are numbered 1, 2, ... in time order.
5. Each estimate is placed at its analysed interval's centre (stamp - duration / 2), position
   interpolated in time along its traverse; it covers the cells whose centres lie within the
   drum width across and half a cell along the heading (so along the track an estimate counts
   in the cell it falls in), and belongs to the pass of each such cell in its traverse whose
   arc-length span is nearest (within ``pass_gap``). Estimates outside every segment's time
   range are dropped and counted: as damage (a problem) when farther than 1.5 fix intervals
   (the median fix spacing) from the fixes, as a note when just beyond the start or end of a
   stretch of fixes (the estimate and fix streams never end at the same instant: outside their
   common span, not damage). The travel speed at an estimate is the chord of the track
   over +-0.5 s divided by the time (the arc length of noisy fixes would overstate it).
6. Per cell and pass: ks = median of the pass's *valid* estimates (NaN when none), and medians
   of cmv, frequency, eccentric moment (all estimates of the pass with finite values) and of the
   travel speed (from the track at the estimates' times).

**The coverage rule** (the one statement of it; the README repeats it): a cell is passed when
the drum's footprint covers its *centre*, as IC servers record cell passes (the TRex swather,
Trimble/VSS, takes the cells whose centres lie in the swath between two epochs). A cell no
wider than the drum (``cell <= drum_width``, enforced) makes every lane leave at least one row of
passed cells; a wider one could let a lane pass between centres, so it is refused. The twin's
truth grid (:meth:`roller_twin.model.site.Site.cells_under`) follows another rule on purpose:
it is the soil under the drum, so every cell the contact line crosses bears the drum (weighted
by the length of line in it) and is compacted. The two meet only in the job's shares of the lift.

**Size** (:func:`grid_size`): before the track is resampled, the cells of the grid it spans and
its cell passes (drum width x path length / cell^2) are compared with ``max_cells``; the error
names both and the memory the map would take.

Units: m, s, N/m, Hz, kg*m, m/s; times in integer ns internally, seconds in the results.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from ..model.machine import DD138
from ..streams import FIX_STATUS, GnssFix, StiffnessEstimate
from ..geo import LocalFrame

__all__ = ["MapConfig", "GridSize", "grid_size", "human_bytes", "FixTrack", "Traverse", "CellMap", "EstimatePoints", "clean_fixes",
           "build_track", "coverage_hits", "count_passes", "build_map", "gps_quality"]

_REVERSAL_COS = math.cos(math.radians(120.0))
#: m, farthest fix from the origin: the tangent plane's scale error (d / R)^2 / 2 stays < 1.3e-4
MAX_REACH = 100e3


@dataclass(frozen=True)
class MapConfig:
    """Map options (see the module docstring). ``target_band``: (lo, hi) in per cent of
    ``target_ks`` (a cell is under / on / over the band); ``target_passes``: (min, max or None)
    passes (under / on / over); ``max_cells``: the largest map (:func:`grid_size`)."""

    cell: float = 0.5                  # m, grid cell size
    drum_width: float = DD138.drum_length  # m, footprint across the heading (DD138 drum)
    target_ks: float | None = None     # N/m, for the coverage table
    origin: tuple[float, float] | None = None  # (lat, lon) deg; None: the first usable fix
    max_speed: float = 6.0             # m/s, faster apparent motion between fixes = a jump
    max_gap: float = 2.0               # s, fixes further apart split the track
    min_step: float = 0.15             # m, least displacement that gives a direction of travel
    heading_baseline: float = 0.5      # m, half the chord used for the heading
    pass_gap: float = 1.0              # m of arc length: farther-apart hits are different passes
    start_ns: int | None = None        # only fixes and estimates stamped in [start_ns, end_ns)
    end_ns: int | None = None
    target_band: tuple[float, float] | None = None     # % of target_ks
    target_passes: tuple[int, int | None] | None = None
    max_cells: float = 1e6             # grid cells or cell passes (whichever is larger): ~1.5 GB

    def __post_init__(self):
        for name in ("cell", "drum_width", "max_speed", "max_gap", "min_step", "heading_baseline",
                     "pass_gap", "max_cells"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} = {v!r}: must be a number > 0")
        if self.cell > self.drum_width:
            raise ValueError(f"cell {self.cell:g} m is wider than the drum ({self.drum_width:g} m): a cell "
                             "counts a pass when the drum covers its centre, so wider cells miss lanes; "
                             f"use a cell <= {self.drum_width:g} m (IC practice: 0.25-1 m)")
        if self.target_ks is not None and not (math.isfinite(self.target_ks) and self.target_ks > 0):
            raise ValueError(f"target_ks = {self.target_ks!r}: must be > 0 N/m")
        if self.origin is not None:
            LocalFrame(float(self.origin[0]), float(self.origin[1]))  # validates
        _check_bands(self)


def _check_bands(c: MapConfig) -> None:
    if c.target_band is not None:
        lo, hi = c.target_band
        if c.target_ks is None:
            raise ValueError("a target band (per cent of the target ks) needs a target ks")
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo < hi):
            raise ValueError(f"target band {lo:g},{hi:g}: must be LO,HI per cent with 0 <= LO < HI")
    if c.target_passes is not None:
        lo, hi = c.target_passes
        if not (int(lo) == lo >= 1 and (hi is None or int(hi) == hi >= lo)):
            raise ValueError(f"target passes {lo},{hi if hi is not None else ''}: must be MIN[,MAX] "
                             "whole passes with 1 <= MIN <= MAX")


@dataclass
class FixTrack:
    """Kept fixes in the local frame: t (s), east, north (m), status, per fix."""

    t: np.ndarray
    east: np.ndarray
    north: np.ndarray
    status: np.ndarray
    frame: LocalFrame
    t0_ns: int                          # s = 0 of ``t``
    problems: list[str] = field(default_factory=list)


@dataclass
class Traverse:
    """One direction of travel: times, positions and the arc-length resampling."""

    index: int
    segment: int
    t: np.ndarray          # s, fix times
    east: np.ndarray
    north: np.ndarray
    s: np.ndarray          # m, arc length at the fixes
    # resampled every ds along s
    rs: np.ndarray = field(default_factory=lambda: np.zeros(0))
    re: np.ndarray = field(default_factory=lambda: np.zeros(0))
    rn: np.ndarray = field(default_factory=lambda: np.zeros(0))
    rt: np.ndarray = field(default_factory=lambda: np.zeros(0))
    rh: np.ndarray = field(default_factory=lambda: np.zeros(0))   # heading, rad from east (CCW)
    ds: float = 0.0

    @property
    def t_start(self) -> float:
        return float(self.t[0])

    @property
    def t_end(self) -> float:
        return float(self.t[-1])


@dataclass
class EstimatePoints:
    """The estimate stream placed on the track (one entry per estimate kept)."""

    t: np.ndarray               # s (interval centre) relative to t0_ns
    stamp_ns: np.ndarray        # int64, the estimate's stamp
    east: np.ndarray
    north: np.ndarray
    heading: np.ndarray
    speed: np.ndarray           # m/s
    traverse: np.ndarray        # int
    ks: np.ndarray
    valid: np.ndarray           # bool
    cmv: np.ndarray
    frequency: np.ndarray
    eccentric_moment: np.ndarray
    drum_amplitude: np.ndarray  # m
    status: np.ndarray          # gnss status of the nearest fix
    pass_number: np.ndarray     # pass of the cell under the drum centre (0: none)


@dataclass
class CellMap:
    """Per-cell results (arrays of length n_cells, ``ks_pass`` n_cells x max_passes)."""

    config: MapConfig
    frame: LocalFrame
    t0_ns: int
    i: np.ndarray               # east index
    j: np.ndarray               # north index
    passes: np.ndarray          # int
    ks_pass: np.ndarray         # N/m, NaN where a pass had no valid estimate
    cmv: np.ndarray             # last pass
    frequency_hz: np.ndarray
    eccentric_moment: np.ndarray
    speed_m_s: np.ndarray
    last_time_s: np.ndarray     # s since t0_ns: end of the last pass
    points: EstimatePoints
    problems: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)      # left out on purpose (not damage)

    @property
    def n_cells(self) -> int:
        return int(self.i.size)

    @property
    def max_passes(self) -> int:
        return int(self.ks_pass.shape[1]) if self.ks_pass.ndim == 2 else 0

    @property
    def ks(self) -> np.ndarray:
        """ks of each cell's last pass (N/m; NaN without a valid estimate in it)."""
        if self.n_cells == 0:
            return np.zeros(0)
        return self.ks_pass[np.arange(self.n_cells), np.maximum(self.passes - 1, 0)]

    @property
    def east(self) -> np.ndarray:
        """Cell centres, m east of the origin."""
        return (self.i + 0.5) * self.config.cell

    @property
    def north(self) -> np.ndarray:
        return (self.j + 0.5) * self.config.cell

    @property
    def area(self) -> float:
        """Mapped area (cells with at least one pass), m^2."""
        return float(np.count_nonzero(self.passes > 0)) * self.config.cell ** 2


def gps_quality(status) -> np.ndarray:
    """NavSatStatus -> NMEA GGA fix quality: NO_FIX 0, FIX 1, SBAS (differential) 2, GBAS (RTK) 4."""
    st = np.asarray(status, int)
    return np.select([st == FIX_STATUS["FIX"], st == FIX_STATUS["SBAS_FIX"], st == FIX_STATUS["GBAS_FIX"]],
                     [1, 2, 4], 0)


# --------------------------------------------------------------------------- 1. fixes
def clean_fixes(fixes: Sequence[GnssFix], config: MapConfig) -> FixTrack:
    """Usable fixes in time order, in the local frame (see the module docstring, step 1)."""
    problems: list[str] = []
    fixes = sorted(fixes, key=lambda f: f.stamp_ns)
    if not fixes:
        raise ValueError("no GNSS fixes in the input")
    stamp = np.array([f.stamp_ns for f in fixes], dtype=np.int64)
    lat = np.array([f.latitude for f in fixes], float)
    lon = np.array([f.longitude for f in fixes], float)
    status = np.array([f.status for f in fixes], int)
    nofix = status < FIX_STATUS["FIX"]
    bad = ~(np.isfinite(lat) & np.isfinite(lon) & (np.abs(lat) < 90) & (np.abs(lon) <= 360)) & ~nofix
    if nofix.any():
        problems.append(f"{int(nofix.sum())} of {len(fixes)} fixes have status NO_FIX/UNKNOWN: skipped")
    if bad.any():
        problems.append(f"{int(bad.sum())} fixes with an invalid position: skipped")
    keep = ~nofix & ~bad
    dup = np.zeros_like(keep)
    dup[1:] = stamp[1:] == stamp[:-1]
    if (dup & keep).any():
        problems.append(f"{int((dup & keep).sum())} fixes repeat the previous stamp: skipped")
    keep &= ~dup
    if not keep.any():
        raise ValueError("no usable GNSS fix (all NO_FIX or invalid)")
    idx = np.flatnonzero(keep)
    if config.origin is not None:
        frame = LocalFrame(float(config.origin[0]), float(config.origin[1]))
    else:
        frame = LocalFrame(float(lat[idx[0]]), float(lon[idx[0]]))
    e, n, u = frame.to_enu(lat[idx], lon[idx], 0.0)
    far = float(np.max(np.sqrt(e * e + n * n + u * u)))   # chord: the plane folds beyond a quarter Earth
    if far > MAX_REACH:
        raise ValueError(f"the fixes lie up to {far / 1e3:.0f} km from the origin {frame.lat0:g},{frame.lon0:g}: "
                         f"the map's local east/north plane holds within {MAX_REACH / 1e3:.0f} km of it "
                         "(give an origin on the site)")
    t0 = int(stamp[idx[0]])
    t = (stamp[idx] - t0) * 1e-9
    # jumps: apparent speed from the last kept fix above max_speed (a gap > max_gap restarts)
    ok = np.ones(idx.size, dtype=bool)
    last = 0
    for k in range(1, idx.size):
        dt = t[k] - t[last]
        if dt > config.max_gap:
            last = k
            continue
        if math.hypot(e[k] - e[last], n[k] - n[last]) > config.max_speed * dt + 0.05:
            ok[k] = False
            continue
        last = k
    if not ok.all():
        problems.append(f"{int((~ok).sum())} fixes jump (faster than {config.max_speed:g} m/s from "
                        "the previous fix): skipped")
    return FixTrack(t[ok], e[ok], n[ok], status[idx][ok], frame, t0, problems)


@dataclass(frozen=True)
class GridSize:
    """How big a map of a track would be, known before anything is allocated."""

    cells: float            # cells of the grid the track spans (bounding box +- half the drum)
    cell_passes: float      # drum width x path length / cell^2: each pass of each cell, about
    east_m: float           # extent of that grid
    north_m: float
    bytes: float            # memory the map would take, about

    def check(self, config: MapConfig) -> None:
        """ValueError (one line) when the map exceeds ``config.max_cells``."""
        if max(self.cells, self.cell_passes) <= config.max_cells:
            return
        raise ValueError(
            f"cell {config.cell:g} m: the map would span {self.cells:.3g} cells ({self.east_m:.1f} m x "
            f"{self.north_m:.1f} m) and hold about {self.cell_passes:.3g} cell passes, about "
            f"{human_bytes(self.bytes)} of memory; the limit is {config.max_cells:.3g} cells "
            "(raise it with --max-cells, or use a larger cell)")


def human_bytes(n: float) -> str:
    """1.23 MB style (powers of 1000)."""
    for unit in ("B", "kB", "MB", "GB", "TB"):
        if n < 1000.0:
            return f"{n:.3g} {unit}"
        n /= 1000.0
    return f"{n:.3g} PB"


def grid_size(east: np.ndarray, north: np.ndarray, n_estimates: int, config: MapConfig) -> GridSize:
    """The size of the map of a track (positions in m, in order; floats: no overflow whatever
    the cell).

    Memory, measured on the site_lift job (4094 fixes, 9811 estimates; peak RSS at 0.1, 0.05 and
    0.02 m cells less the 120 MB of the command at 0.5 m: 42, 218 and 1044 MB): about 1.5 kB
    per mapped cell (the texts of cells.geojson and cells.csv; mapped cells: at most the grid's
    and the cell passes), 60 bytes per grid cell (the rasters of the PNGs), 100 per cell pass
    (the coverage hits, two per pass, and their sort) and 120 per (estimate, cell) pair, drum
    width / cell of them per estimate."""
    c = config.cell
    pad = config.drum_width / 2.0 + c
    east, north = np.asarray(east, float), np.asarray(north, float)
    if east.size:
        w = float(np.ptp(east)) + 2 * pad
        h = float(np.ptp(north)) + 2 * pad
        length = float(np.sum(np.hypot(np.diff(east), np.diff(north))))
    else:
        w = h = 2 * pad
        length = 0.0
    with np.errstate(all="ignore"):
        cells = float(np.ceil(np.float64(w) / c) * np.ceil(np.float64(h) / c))
        passes = float(np.float64(config.drum_width) * length / np.float64(c) ** 2)
        pairs = float(n_estimates * (np.float64(config.drum_width) / c + 2.0))
        nbytes = 1500.0 * min(cells, passes) + 60.0 * cells + 100.0 * passes + 120.0 * pairs
    return GridSize(cells, passes, w, h, nbytes)


# --------------------------------------------------------------------------- 2. traverses
def _split_reversals(e: np.ndarray, n: np.ndarray, min_step: float) -> list[int]:
    """Indices (into the fixes) where a new direction of travel starts."""
    kept = [0]
    for k in range(1, e.size):
        if math.hypot(e[k] - e[kept[-1]], n[k] - n[kept[-1]]) >= min_step:
            kept.append(k)
    cuts = []
    for a, b, c in zip(kept, kept[1:], kept[2:]):
        u = np.array([e[b] - e[a], n[b] - n[a]])
        w = np.array([e[c] - e[b], n[c] - n[b]])
        cos = float(u @ w) / (np.linalg.norm(u) * np.linalg.norm(w))
        if cos < _REVERSAL_COS:
            # the turning point: the fix between a and c furthest along u
            span = np.arange(a, c + 1)
            along = (e[span] - e[a]) * u[0] + (n[span] - n[a]) * u[1]
            cuts.append(int(span[np.argmax(along)]))
    return sorted(set(c for c in cuts if 0 < c < e.size - 1))


def _resample(tr: Traverse, ds: float, baseline: float) -> None:
    if tr.s[-1] <= 0:
        tr.rs = np.zeros(1)
    else:
        m = max(1, int(math.ceil(tr.s[-1] / ds)))
        tr.rs = (np.arange(m) + 0.5) * (tr.s[-1] / m)
    tr.ds = float(tr.s[-1] / tr.rs.size) if tr.s[-1] > 0 else 0.0
    s, keep = np.unique(tr.s, return_index=True)
    e, n, t = tr.east[keep], tr.north[keep], tr.t[keep]
    if s.size < 2:
        tr.re, tr.rn, tr.rt = np.full(1, e[0]), np.full(1, n[0]), np.full(1, t[0])
        tr.rh = np.zeros(1)
        return
    tr.re, tr.rn, tr.rt = np.interp(tr.rs, s, e), np.interp(tr.rs, s, n), np.interp(tr.rs, s, t)
    lo = np.clip(tr.rs - baseline, s[0], s[-1])
    hi = np.clip(tr.rs + baseline, s[0], s[-1])
    de = np.interp(hi, s, e) - np.interp(lo, s, e)
    dn = np.interp(hi, s, n) - np.interp(lo, s, n)
    tr.rh = np.arctan2(dn, de)


def build_track(track: FixTrack, config: MapConfig) -> list[Traverse]:
    """Segments and traverses of a cleaned track (module docstring, steps 2-3)."""
    out: list[Traverse] = []
    if track.t.size == 0:
        return out
    gaps = np.flatnonzero(np.diff(track.t) > config.max_gap) + 1
    bounds = np.concatenate([[0], gaps, [track.t.size]])
    ds = min(config.cell / 4.0, 0.25)
    for seg, (a, b) in enumerate(zip(bounds[:-1], bounds[1:])):
        e, n, t = track.east[a:b], track.north[a:b], track.t[a:b]
        cuts = _split_reversals(e, n, config.min_step)
        edges = [0] + cuts + [e.size - 1]
        for c0, c1 in zip(edges[:-1], edges[1:]):
            if c1 <= c0:
                continue
            sl = slice(c0, c1 + 1)   # the turning point belongs to both traverses
            te, tn = e[sl], n[sl]
            s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(te), np.diff(tn)))])
            tr = Traverse(len(out), seg, t[sl].copy(), te.copy(), tn.copy(), s)
            _resample(tr, ds, config.heading_baseline)
            out.append(tr)
        if len(edges) == 1 or e.size == 1:
            tr = Traverse(len(out), seg, t.copy(), e.copy(), n.copy(), np.zeros(e.size))
            _resample(tr, ds, config.heading_baseline)
            out.append(tr)
    return out


# --------------------------------------------------------------------------- 3.-4. passes
_CHUNK = 1 << 19   # candidate (sample, cell) pairs per block of the footprint search


def _footprint_cells(east, north, heading, half_across, half_along, cell):
    """(sample index, i, j) of the cells whose centres lie in the rectangles centred at
    (east, north) with the given half extents across/along ``heading`` (vectorised).

    Candidates: the cells holding a lattice of points spaced <= cell / 2 over each rectangle.
    Every cell whose centre c lies in the rectangle holds one of them (the lattice point nearest
    to c is within cell / (2 sqrt 2) of it, inside the cell), so the result is exactly the set
    of the centre rule, found with O(footprint area / cell^2) work per sample instead of the
    square of the drum width; samples go in blocks of at most ``_CHUNK`` candidates, so the
    temporaries stay small whatever the cell."""
    east, north, heading = (np.asarray(a, float) for a in (east, north, heading))
    half_along = np.broadcast_to(np.asarray(half_along, float), east.shape)
    if east.size == 0:
        z = np.zeros(0, dtype=np.int64)
        return z, z, z
    h = cell / 2.0
    across = np.linspace(-half_across, half_across, int(math.ceil(2 * half_across / h)) + 1)
    along = np.linspace(-1.0, 1.0, int(math.ceil(2 * float(half_along.max()) / h)) + 1)
    ua, ul = (a.ravel() for a in np.meshgrid(across, along, indexing="ij"))
    reach = int(math.ceil(math.hypot(half_across, float(half_along.max())) / cell)) + 1
    span = 2 * reach + 1
    step = max(1, _CHUNK // ua.size)
    out = [_footprint_block(east[k:k + step], north[k:k + step], heading[k:k + step],
                            half_along[k:k + step], ua, ul, half_across, cell, reach, span, k)
           for k in range(0, east.size, step)]
    return tuple(np.concatenate(parts) for parts in zip(*out))


def _footprint_block(east, north, heading, half_along, ua, ul, half_across, cell, reach, span, first):
    c, s = np.cos(heading)[:, None], np.sin(heading)[:, None]
    la = ul[None, :] * half_along[:, None]
    px = east[:, None] + la * c - ua[None, :] * s
    py = north[:, None] + la * s + ua[None, :] * c
    ci = np.floor(east / cell).astype(np.int64)
    cj = np.floor(north / cell).astype(np.int64)
    di = np.floor(px / cell).astype(np.int64) - ci[:, None] + reach
    dj = np.floor(py / cell).astype(np.int64) - cj[:, None] + reach
    code = np.unique((np.arange(east.size, dtype=np.int64)[:, None] * span + di) * span + dj)
    rows, rest = np.divmod(code, span * span)
    ii = ci[rows] + rest // span - reach
    jj = cj[rows] + rest % span - reach
    dx = (ii + 0.5) * cell - east[rows]
    dy = (jj + 0.5) * cell - north[rows]
    cr, sr = c[rows, 0], s[rows, 0]
    inside = ((np.abs(-dx * sr + dy * cr) <= half_across + 1e-9)
              & (np.abs(dx * cr + dy * sr) <= half_along[rows] * (1 + 1e-9)))
    return rows[inside] + first, ii[inside], jj[inside]


@dataclass
class Passes:
    """Every pass of every cell: parallel arrays, one entry per (cell, pass)."""

    key: np.ndarray        # int64 cell key
    number: np.ndarray     # 1-based pass number of the cell
    traverse: np.ndarray
    s_min: np.ndarray
    s_max: np.ndarray
    t_start: np.ndarray
    t_end: np.ndarray


def _key(i, j):
    return (np.asarray(i, np.int64) << 32) + (np.asarray(j, np.int64) + (1 << 31))


def _unkey(key):
    key = np.asarray(key, np.int64)
    return key >> 32, (key & 0xFFFFFFFF) - (1 << 31)


def coverage_hits(traverses: Sequence[Traverse], config: MapConfig):
    """(cell key, traverse, s, t) of every footprint sample over a cell centre."""
    keys, trs, ss, ts = [], [], [], []
    for tr in traverses:
        if tr.rs.size == 0:
            continue
        half_along = max(tr.ds, 1e-6)   # rectangles overlap twofold: no centre slips between
        rows, i, j = _footprint_cells(tr.re, tr.rn, tr.rh, config.drum_width / 2.0, half_along,
                                      config.cell)
        if tr.ds == 0:
            continue  # standing still: no traverse over any cell
        keys.append(_key(i, j))
        trs.append(np.full(rows.size, tr.index))
        ss.append(tr.rs[rows])
        ts.append(tr.rt[rows])
    if not keys:
        z = np.zeros(0)
        return z.astype(np.int64), z.astype(int), z, z
    return np.concatenate(keys), np.concatenate(trs), np.concatenate(ss), np.concatenate(ts)


def count_passes(traverses: Sequence[Traverse], config: MapConfig) -> Passes:
    """Every pass of every covered cell (module docstring, step 4)."""
    key, tr, s, t = coverage_hits(traverses, config)
    if key.size == 0:
        z = np.zeros(0)
        return Passes(z.astype(np.int64), z.astype(int), z.astype(int), z, z, z, z)
    order = np.lexsort((s, tr, key))
    key, tr, s, t = key[order], tr[order], s[order], t[order]
    new = np.ones(key.size, dtype=bool)
    new[1:] = (key[1:] != key[:-1]) | (tr[1:] != tr[:-1]) | (np.diff(s) > config.pass_gap)
    gid = np.cumsum(new) - 1
    starts = np.flatnonzero(new)
    g_key, g_tr = key[starts], tr[starts]
    g_smin = np.minimum.reduceat(s, starts)
    g_smax = np.maximum.reduceat(s, starts)
    g_t0 = np.minimum.reduceat(t, starts)
    g_t1 = np.maximum.reduceat(t, starts)
    del gid
    # number the passes of each cell in time order
    o = np.lexsort((g_t0, g_key))
    number = np.empty(o.size, dtype=int)
    ks = g_key[o]
    first = np.ones(o.size, dtype=bool)
    first[1:] = ks[1:] != ks[:-1]
    run_start = np.maximum.accumulate(np.where(first, np.arange(o.size), 0))
    number[o] = np.arange(o.size) - run_start + 1
    return Passes(g_key, number, g_tr, g_smin, g_smax, g_t0, g_t1)


# --------------------------------------------------------------------------- 5. estimates
def _near_track_ends(t: np.ndarray, track: FixTrack, traverses: Sequence[Traverse], max_gap: float
                     ) -> np.ndarray:
    """Mask of the times ``t`` (s, outside every traverse) within 1.5 fix intervals (the median
    fix spacing) before the start or after the end of a segment of the track."""
    steps = np.diff(track.t)
    steps = steps[(steps > 0) & (steps <= max_gap)]
    if steps.size == 0:
        return np.zeros(t.size, dtype=bool)
    tol = 1.5 * float(np.median(steps))
    near = np.zeros(t.size, dtype=bool)
    for seg in sorted({tr.segment for tr in traverses}):
        start = min(tr.t_start for tr in traverses if tr.segment == seg)
        end = max(tr.t_end for tr in traverses if tr.segment == seg)
        near |= ((t >= start - tol) & (t < start)) | ((t > end) & (t <= end + tol))
    return near


def _place_estimates(estimates: Sequence[StiffnessEstimate], track: FixTrack,
                     traverses: Sequence[Traverse], problems: list[str], notes: list[str] | None = None,
                     max_gap: float = MapConfig.max_gap):
    if not estimates:
        return None
    stamp = np.array([e.stamp_ns for e in estimates], dtype=np.int64)
    dur = np.array([e.duration for e in estimates], float)
    dur = np.where(np.isfinite(dur) & (dur > 0) & (dur < 10), dur, 0.0)
    tc = (stamp - track.t0_ns) * 1e-9 - dur / 2.0
    # traverses are in time order and meet only at their turning points: the last one that
    # starts at or before t holds t if it has not ended (else t lies in a gap of the fixes)
    starts = np.array([tr.t_start for tr in traverses])
    ends = np.array([tr.t_end for tr in traverses])
    tr_of = np.full(tc.size, -1)
    if starts.size:
        k = np.searchsorted(starts, tc, side="right") - 1
        ok = (k >= 0) & (tc <= ends[np.clip(k, 0, None)])
        tr_of[ok] = k[ok]
    outside = tr_of < 0
    if outside.any():
        near = _near_track_ends(tc[outside], track, traverses, max_gap)
        if (~near).any():
            problems.append(f"{int((~near).sum())} of {tc.size} estimates lie outside the time range of "
                            "the usable fixes: skipped")
        if near.any() and notes is not None:
            notes.append(f"{int(near.sum())} estimate(s) just beyond the start or end of the fixes (outside "
                         "the common span of fixes and estimates) left out")
    sel = np.flatnonzero(~outside)
    east, north, heading, speed, s_at = (np.zeros(sel.size) for _ in range(5))
    order = np.argsort(tr_of[sel], kind="stable")
    bounds = np.searchsorted(tr_of[sel][order], np.arange(len(traverses) + 1))
    for k, tr in enumerate(traverses):
        m = order[bounds[k]:bounds[k + 1]]
        if m.size == 0:
            continue
        tt = tc[sel][m]
        t_u, u = np.unique(tr.t, return_index=True)
        east[m] = np.interp(tt, t_u, tr.east[u])
        north[m] = np.interp(tt, t_u, tr.north[u])
        s_here = np.interp(tt, t_u, tr.s[u])
        s_at[m] = s_here
        heading[m] = np.interp(s_here, tr.rs, np.unwrap(tr.rh)) if tr.rs.size > 1 else tr.rh[0]
        # speed: chord over +-0.5 s (clipped to the traverse), not the noise-lengthened arc
        lo = np.clip(tt - 0.5, t_u[0], t_u[-1])
        hi = np.clip(tt + 0.5, t_u[0], t_u[-1])
        chord = np.hypot(np.interp(hi, t_u, tr.east[u]) - np.interp(lo, t_u, tr.east[u]),
                         np.interp(hi, t_u, tr.north[u]) - np.interp(lo, t_u, tr.north[u]))
        speed[m] = np.where(hi > lo, chord / np.maximum(hi - lo, 1e-9), 0.0)
    fix_idx = np.clip(np.searchsorted(track.t, tc[sel]), 0, track.t.size - 1)

    def col(name):
        return np.array([getattr(estimates[k], name) for k in sel], float)

    pts = EstimatePoints(
        t=tc[sel], stamp_ns=stamp[sel], east=east, north=north, heading=heading, speed=speed,
        traverse=tr_of[sel], ks=col("ks"),
        valid=np.array([bool(estimates[k].valid) for k in sel], dtype=bool), cmv=col("cmv"),
        frequency=col("frequency"), eccentric_moment=col("eccentric_moment"),
        drum_amplitude=col("drum_amplitude"), status=track.status[fix_idx],
        pass_number=np.zeros(sel.size, dtype=int))
    return pts, s_at


def _median_by(group: np.ndarray, values: np.ndarray, n_groups: int) -> np.ndarray:
    """Median of ``values`` (finite ones) per group id 0..n_groups-1 (NaN for none)."""
    out = np.full(n_groups, np.nan)
    ok = np.isfinite(values)
    g, v = group[ok], values[ok]
    if g.size == 0:
        return out
    o = np.lexsort((v, g))
    g, v = g[o], v[o]
    starts = np.flatnonzero(np.concatenate([[True], g[1:] != g[:-1]]))
    ends = np.concatenate([starts[1:], [g.size]])
    cnt = ends - starts
    lo = starts + (cnt - 1) // 2
    hi = starts + cnt // 2
    out[g[starts]] = 0.5 * (v[lo] + v[hi])
    return out


# --------------------------------------------------------------------------- 6. the map
def _in_time_range(records, config: MapConfig) -> list:
    """The records (fixes, estimates) stamped in [config.start_ns, config.end_ns)."""
    lo, hi = config.start_ns, config.end_ns
    if lo is None and hi is None:
        return list(records)
    return [r for r in records if (lo is None or r.stamp_ns >= lo) and (hi is None or r.stamp_ns < hi)]


def build_map(fixes: Sequence[GnssFix], estimates: Sequence[StiffnessEstimate],
              config: MapConfig | None = None) -> CellMap:
    """The IC map of one job (all steps of the module docstring, in the config's time range).
    Raises ValueError when no fix is usable; other problems are listed in ``CellMap.problems``."""
    config = config or MapConfig()
    fixes, estimates = _in_time_range(fixes, config), _in_time_range(estimates, config)
    track = clean_fixes(fixes, config)
    grid_size(track.east, track.north, len(estimates), config).check(config)
    problems = list(track.problems)
    traverses = build_track(track, config)
    passes = count_passes(traverses, config)
    # cells
    cell_keys, cell_of_pass = np.unique(passes.key, return_inverse=True)
    n_cells = cell_keys.size
    n_passes = np.zeros(n_cells, dtype=int)
    np.maximum.at(n_passes, cell_of_pass, passes.number)
    max_p = int(n_passes.max()) if n_cells else 0
    last_time = np.full(n_cells, np.nan)
    np.fmax.at(last_time, cell_of_pass, passes.t_end)
    ci, cj = _unkey(cell_keys)
    ks_pass = np.full((n_cells, max_p), np.nan)
    cmv = np.full(n_cells, np.nan)
    freq, me, speed = (np.full(n_cells, np.nan) for _ in range(3))
    placed = _place_estimates(estimates, track, traverses, problems, notes := [], config.max_gap)
    pts = placed[0] if placed else _empty_points()
    if placed and pts.t.size and n_cells:
        s_at = placed[1]
        rows, i, j = _footprint_cells(pts.east, pts.north, pts.heading, config.drum_width / 2.0,
                                      config.cell / 2.0, config.cell)
        ekey = _key(i, j)
        etr = pts.traverse[rows]
        es = s_at[rows]
        # candidate passes: same cell and traverse; choose the nearest arc-length span
        cidx = np.clip(np.searchsorted(cell_keys, ekey), 0, n_cells - 1)
        known = cell_keys[cidx] == ekey
        rows, i, j, etr, es, cidx = (a[known] for a in (rows, i, j, etr, es, cidx))
        n_tr = len(traverses) + 1
        pcomb = cell_of_pass.astype(np.int64) * n_tr + passes.traverse
        order = np.argsort(pcomb, kind="stable")
        ecomb = cidx.astype(np.int64) * n_tr + etr
        lo = np.searchsorted(pcomb[order], ecomb, side="left")
        hi = np.searchsorted(pcomb[order], ecomb, side="right")
        best = np.full(rows.size, -1)
        best_d = np.full(rows.size, np.inf)
        width = int((hi - lo).max()) if rows.size else 0
        for w in range(width):
            cand = lo + w
            ok = cand < hi
            c = order[np.minimum(cand, order.size - 1)]
            d = np.maximum.reduce([passes.s_min[c] - es, es - passes.s_max[c], np.zeros(es.size)])
            better = ok & (d < best_d)
            best[better], best_d[better] = c[better], d[better]
        good = (best >= 0) & (best_d <= config.pass_gap)
        rows, best = rows[good], best[good]
        pcell = cell_of_pass[best]
        pnum = passes.number[best]
        # ks per (cell, pass): valid estimates only
        flat = pcell * max_p + (pnum - 1)
        valid = pts.valid[rows] & np.isfinite(pts.ks[rows]) & (pts.ks[rows] > 0)
        ks_flat = _median_by(flat[valid], pts.ks[rows][valid], n_cells * max_p)
        ks_pass = ks_flat.reshape(n_cells, max_p)
        last = pnum == n_passes[pcell]
        for arr, vals in ((cmv, pts.cmv), (freq, pts.frequency), (me, pts.eccentric_moment),
                          (speed, np.abs(pts.speed))):
            arr[:] = _median_by(pcell[last], vals[rows][last], n_cells)
        # pass number of the cell under each estimate's drum centre
        ic = np.floor(pts.east / config.cell).astype(np.int64)
        jc = np.floor(pts.north / config.cell).astype(np.int64)
        centre = (i[good] == ic[rows]) & (j[good] == jc[rows])
        pts.pass_number[rows[centre]] = pnum[centre]
    return CellMap(config, track.frame, track.t0_ns, ci, cj, n_passes, ks_pass, cmv, freq, me, speed,
                   last_time, pts, problems, notes)


def _empty_points() -> EstimatePoints:
    z = np.zeros(0)
    return EstimatePoints(z, z.astype(np.int64), z, z, z, z, z.astype(int), z, z.astype(bool), z, z, z, z,
                          z.astype(int), z.astype(int))
