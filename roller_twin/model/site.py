"""A compaction site: a rectangular lift driven lane by lane, pass by pass, over a 2-D soil field
that stiffens with every pass (:mod:`.compaction`), and the GNSS receiver on the drum.

Geometry. The lift is ``length`` x ``width`` m. Its local frame: x along the lift from the start
corner (the WGS84 ``origin``) in the direction ``azimuth`` (degrees clockwise from north), y
across to the left; east = x sin(az) - y cos(az), north = x cos(az) + y sin(az). The drum
(width W = ``machine.drum_length``) drives lanes parallel to x: lane i's centre at
y_i = W/2 + i (W - overlap), as many as cover the width (the last one moved in to end at the
edge). Passes run from ``run_out`` m before the lift to ``run_out`` m beyond it, so the whole
lift gets full passes.

Pass plans (``pattern``):

- ``forward_reverse`` — lane by lane: forward along the lane, reverse back, ... until
  ``passes_per_lane``; then the roller changes lane in the run-out, moving on in the direction it
  was travelling over ``lane_change_length`` m along an S-curve, and starts the next lane from
  there (a reversal).
- ``turn_around`` — always forward, one pass per lane per coverage, ``passes_per_lane``
  coverages: at each end the roller turns around on a semicircle in the run-out onto the next
  lane (the first lane again after the last; at least two lanes).

The drum travels the plan's polyline at ``travel_speed`` (positive; reverse passes report a
negative speed). At every sample the drum meets the soil of the site-grid cells (``cell`` m,
covering everything driven) under its contact line: every cell the line crosses (points spaced
at most cell/2 along the line, W wide across the direction of travel, each in the cell it falls
in: :meth:`Site.cells_under`); its ks and cs are their means weighted by the length of line in
each cell (springs in parallel along the drum), and every such cell is loaded. This is not the
IC map's coverage rule (a cell's centre under the footprint), on purpose: the map's module
docstring, :mod:`roller_twin.site.map`, says why. The cells' state advances as
:mod:`.compaction` describes.

GNSS (``gnss.*``): a fix of the drum centre every 1 / ``rate`` s with white position noise
(``noise`` m per horizontal axis, ``vertical_noise`` m), status GBAS_FIX (RTK fixed) by default,
services GPS + GLONASS + Galileo, diagonal covariance of the noise (type DIAGONAL_KNOWN).
Altitude = the origin's altitude (the ground under the drum centre; the lift is flat).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from ..params import Param, ParamError, param, record_from_params, record_params, validate
from ..geo import LocalFrame
from ..streams import FIX_STATUS, GnssFix
from .compaction import CompactionParams, CompactionState

__all__ = ["SITE_PARAMS", "SITE_PREFIX", "SiteConfig", "Lift", "PassPlan", "Site", "GnssReceiver",
           "build_plan", "site_from_params", "plan_of", "plan_duration"]

SITE_PREFIX = "site."
PATTERNS = ("forward_reverse", "turn_around")

_POS = dict(min=0.0, min_exclusive=True)


@dataclass(frozen=True)
class SiteConfig:
    """The lift, its pass plan, the site grid and the GNSS receiver (parameters ``site.*``),
    each declared once; ``compaction``: the record of ``site.compaction.*``."""

    enabled: bool = param(False, "scenario has a site: a lift driven lane by lane (then "
                          "travel_speed is the speed along the pass plan and duration 0 means the "
                          "plan's duration)")
    length: float = param(30.0, "lift length (along x, the azimuth)", "m", min=1.0, max=5000.0)
    width: float = param(6.0, "lift width (across, y to the left)", "m", min=0.1, max=500.0)
    latitude: float = param(47.3769, "WGS84 latitude of the lift's start corner (x = y = 0)",
                            "deg", name="origin.latitude", min=-89.0, max=89.0)
    longitude: float = param(8.5417, "WGS84 longitude of the start corner", "deg",
                             name="origin.longitude", min=-180.0, max=180.0)
    altitude: float = param(400.0, "height of the lift above the WGS84 ellipsoid", "m",
                            name="origin.altitude", min=-500.0, max=9000.0)
    azimuth: float = param(90.0, "direction of the lift's x axis, clockwise from north (90: east)",
                           "deg", min=0.0, max=360.0)
    overlap: float = param(0.15, "overlap of neighbouring lanes", "m", name="lanes.overlap",
                           min=0.0, max=2.0)
    pattern: str = param("forward_reverse", "forward_reverse: forward and reverse on each lane, "
                         "then the next; turn_around: always forward, one pass per lane per "
                         "coverage", name="plan.pattern", choices=PATTERNS)
    passes_per_lane: int = param(4, "passes of every lane", "", name="plan.passes_per_lane",
                                 min=1, max=100)
    run_out: float = param(1.5, "passes start and end this far beyond the lift ends", "m",
                           name="plan.run_out", min=0.0, max=50.0)
    lane_change_length: float = param(3.0, "forward_reverse: S-curve length of a lane change in "
                                      "the run-out", "m", name="plan.lane_change_length",
                                      min=0.5, max=50.0)
    cell: float = param(0.25, "site grid (compaction state) cell size", "m", min=0.05, max=2.0)
    target_ks: float = param(50.0e6, "acceptance target of the job: ks on 90 % of the lift "
                             "(roller-twin site --target-ks overrides)", "N/m", **_POS)
    gnss_rate: float = param(10.0, "GNSS fixes per second", "Hz", name="gnss.rate",
                             min=0.1, max=100.0)
    gnss_noise: float = param(0.02, "horizontal position noise, 1 sigma per axis (RTK: "
                              "~0.01-0.03)", "m", name="gnss.noise", min=0.0, max=100.0)
    gnss_vertical_noise: float = param(0.04, "vertical position noise, 1 sigma", "m",
                                       name="gnss.vertical_noise", min=0.0, max=100.0)
    gnss_status: str = param("GBAS_FIX", "NavSatStatus reported (GBAS_FIX: RTK fixed)",
                             name="gnss.status", choices=("FIX", "SBAS_FIX", "GBAS_FIX"))
    gnss_seed: int = param(7, "seed of the position noise", "", name="gnss.seed", min=0)
    compaction: CompactionParams = CompactionParams()

    @classmethod
    def from_params(cls, values: Mapping[str, Any], prefix: str = SITE_PREFIX) -> "SiteConfig":
        """Build from flat parameters (keys ``prefix + name``, others ignored); every bad or
        unknown value under the prefix, compaction ones included, named in one ParamError."""
        mine = {k[len(prefix):]: v for k, v in values.items() if k.startswith(prefix)}
        v = validate(SITE_PARAMS, mine, source="site parameters")
        own = {p.name: v[p.name] for p in record_params(cls)}
        return record_from_params(cls, own, source="site parameters",
                                  compaction=CompactionParams.from_params(v, prefix="compaction."))


SITE_PARAMS: tuple[Param, ...] = (record_params(SiteConfig)
                                  + record_params(CompactionParams, prefix="compaction."))


class Lift:
    """The lift's frame: lift (x, y) <-> local ENU (east, north) <-> WGS84."""

    def __init__(self, cfg: SiteConfig):
        self.cfg = cfg
        self.frame = LocalFrame(cfg.latitude, cfg.longitude, cfg.altitude)
        a = math.radians(cfg.azimuth)
        self._sa, self._ca = math.sin(a), math.cos(a)

    def to_enu(self, x, y):
        x, y = np.asarray(x, float), np.asarray(y, float)
        return x * self._sa - y * self._ca, x * self._ca + y * self._sa

    def from_enu(self, east, north):
        e, n = np.asarray(east, float), np.asarray(north, float)
        return e * self._sa + n * self._ca, -e * self._ca + n * self._sa

    def to_geodetic(self, x, y, up=0.0):
        e, n = self.to_enu(x, y)
        return self.frame.to_geodetic(e, n, up)

    def contains(self, x, y):
        x, y = np.asarray(x, float), np.asarray(y, float)
        return (x >= 0) & (x <= self.cfg.length) & (y >= 0) & (y <= self.cfg.width)


@dataclass
class PassPlan:
    """The drum centre's path: polyline vertices (lift frame), arc length, gear (+1 forward,
    -1 reverse) of the segment starting at each vertex, the lane centres and the speed."""

    x: np.ndarray
    y: np.ndarray
    s: np.ndarray
    gear: np.ndarray
    lanes: np.ndarray
    speed: float

    @property
    def duration(self) -> float:
        return float(self.s[-1] / self.speed)

    def at(self, t):
        """(x, y, s, heading of travel rad from +x CCW, signed speed) at times t (s)."""
        s = np.clip(np.asarray(t, float) * self.speed, 0.0, self.s[-1])
        k = np.clip(np.searchsorted(self.s, s, side="right") - 1, 0, self.s.size - 2)
        u = (s - self.s[k]) / np.maximum(self.s[k + 1] - self.s[k], 1e-12)
        x = self.x[k] + u * (self.x[k + 1] - self.x[k])
        y = self.y[k] + u * (self.y[k + 1] - self.y[k])
        heading = np.arctan2(self.y[k + 1] - self.y[k], self.x[k + 1] - self.x[k])
        return x, y, s, heading, self.gear[k] * self.speed


def _lanes(width: float, drum: float, overlap: float) -> np.ndarray:
    if width <= drum:
        return np.array([width / 2.0])
    step = drum - overlap
    if step <= 0:
        raise ParamError([f"site.lanes.overlap = {overlap:g} m: must be less than the drum width {drum:g} m"])
    n = int(math.ceil((width - drum) / step - 1e-9)) + 1
    y = drum / 2.0 + step * np.arange(n)
    y[-1] = min(y[-1], width - drum / 2.0)
    return y


class _Path:
    def __init__(self, x, y, step=0.05):
        self.x, self.y, self.g = [float(x)], [float(y)], []
        self.step = step

    def _add(self, xs, ys, gear):
        self.x.extend(map(float, xs))
        self.y.extend(map(float, ys))
        self.g.extend([gear] * len(xs))

    def line(self, x, gear):
        x0 = self.x[-1]
        n = max(1, int(math.ceil(abs(x - x0) / self.step)))
        u = np.arange(1, n + 1) / n
        self._add(x0 + (x - x0) * u, np.full(n, self.y[-1]), gear)

    def s_curve(self, dx, y, gear):
        x0, y0 = self.x[-1], self.y[-1]
        n = max(2, int(math.ceil(math.hypot(dx, y - y0) / self.step)))
        u = np.arange(1, n + 1) / n
        self._add(x0 + dx * u, y0 + (y - y0) * (3 * u ** 2 - 2 * u ** 3), gear)

    def u_turn(self, y, outward):
        x0, y0 = self.x[-1], self.y[-1]
        r = abs(y - y0) / 2.0
        n = max(8, int(math.ceil(math.pi * r / self.step)))
        phi = math.pi * np.arange(1, n + 1) / n
        xs = x0 + outward * r * np.sin(phi)
        ys = y0 + (y - y0) * (1 - np.cos(phi)) / 2
        xs[-1], ys[-1] = x0, y
        self._add(xs, ys, +1)


def build_plan(cfg: SiteConfig, drum_width: float, speed: float) -> PassPlan:
    """The pass plan's path (see the module docstring)."""
    if not (math.isfinite(speed) and speed > 0):
        raise ParamError([f"travel_speed = {speed!r}: a site needs a travel speed > 0 m/s"])
    lanes = _lanes(cfg.width, drum_width, cfg.overlap)
    a, b = -cfg.run_out, cfg.length + cfg.run_out
    if cfg.pattern == "forward_reverse":
        p = _Path(a, lanes[0])
        for i, y in enumerate(lanes):
            if i:
                outward = -1.0 if p.x[-1] < cfg.length / 2 else 1.0
                p.s_curve(outward * cfg.lane_change_length, y, p.g[-1])
            near = a if p.x[-1] < cfg.length / 2 else b   # reversals at the run-out end
            far = b if near == a else a
            for k in range(cfg.passes_per_lane):
                target = far if k % 2 == 0 else near
                gear = 1 if k % 2 == 0 else -1
                p.line(target, gear)
    else:
        if lanes.size < 2:
            raise ParamError(["site.plan.pattern = turn_around needs at least two lanes (the lift is "
                              "narrower than the drum: use forward_reverse)"])
        p = _Path(a, lanes[0])
        order = np.tile(np.arange(lanes.size), cfg.passes_per_lane)
        for k, lane in enumerate(order):
            if k:
                p.u_turn(lanes[lane], 1.0 if p.x[-1] > cfg.length / 2 else -1.0)
            p.line(b if p.x[-1] < cfg.length / 2 else a, +1)
    x, y = np.array(p.x), np.array(p.y)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    gear = np.array(p.g + [p.g[-1]], dtype=float)
    return PassPlan(x, y, s, gear, lanes, float(speed))


class GnssReceiver:
    """Fixes of the drum centre (see the module docstring)."""

    def __init__(self, lift: Lift, cfg: SiteConfig):
        self.lift, self.cfg = lift, cfg
        self.rng = np.random.default_rng(cfg.gnss_seed)
        self.next_index = 0
        h, v = cfg.gnss_noise, cfg.gnss_vertical_noise
        self.covariance = np.diag([max(h, 1e-3) ** 2, max(h, 1e-3) ** 2, max(v, 1e-3) ** 2]).ravel()
        self.status = FIX_STATUS[cfg.gnss_status]

    def fixes_until(self, t_end: float, plan: PassPlan, start_time_ns: int = 0) -> list[GnssFix]:
        """The fixes due at times k / rate < t_end (s since the start) not yet produced, stamped
        ``start_time_ns`` + t."""
        rate = self.cfg.gnss_rate
        last = int(math.ceil(t_end * rate - 1e-9))
        if last <= self.next_index:
            return []
        k = np.arange(self.next_index, last)
        self.next_index = last
        t = k / rate
        x, y, _, _, _ = plan.at(t)
        e, n = self.lift.to_enu(x, y)
        e = e + self.rng.normal(0.0, self.cfg.gnss_noise, e.size)
        n = n + self.rng.normal(0.0, self.cfg.gnss_noise, n.size)
        u = self.rng.normal(0.0, self.cfg.gnss_vertical_noise, e.size)
        lat, lon, h = self.lift.frame.to_geodetic(e, n, u)
        return [GnssFix(int(start_time_ns) + int(round(tk * 1e9)), float(la), float(lo), float(hh),
                        self.status, 11, self.covariance.copy(), 2)
                for tk, la, lo, hh in zip(t, lat, lon, h)]


class Site:
    """Plan + lift + soil state: what the simulator asks at every block (see module docstring)."""

    def __init__(self, cfg: SiteConfig, profile, drum_width: float, speed: float, weight: float):
        self.cfg = cfg
        self.lift = Lift(cfg)
        self.plan = build_plan(cfg, drum_width, speed)
        self.drum_width = float(drum_width)
        c = cfg.cell
        pad = drum_width / 2.0 + c
        self.x0 = math.floor((self.plan.x.min() - pad) / c) * c
        self.y0 = math.floor((self.plan.y.min() - pad) / c) * c
        self.nx = int(math.ceil((self.plan.x.max() + pad - self.x0) / c))
        self.ny = int(math.ceil((self.plan.y.max() + pad - self.y0) / c))
        xc = self.x0 + (np.arange(self.nx) + 0.5) * c
        yc = self.y0 + (np.arange(self.ny) + 0.5) * c
        self.cell_x, self.cell_y = (a.ravel() for a in np.meshgrid(xc, yc, indexing="ij"))
        ks0, cs0 = profile.ks_cs_xy(self.cell_x, self.cell_y)
        self.state = CompactionState(ks0, cs0, c, weight, cfg.compaction)
        self.gnss = GnssReceiver(self.lift, cfg)
        m = max(2, int(math.ceil(drum_width / (c / 2.0))) + 1)
        self._across = (np.arange(m) / (m - 1) - 0.5) * drum_width   # points along the drum line

    @property
    def duration(self) -> float:
        return self.plan.duration

    def cells_under(self, x, y, heading):
        """(n, m) cell indices of the drum-line points at (x, y) (-1 off the grid) and the same
        with repeats within a row set to -1 (each cell once)."""
        px = x[:, None] - np.sin(heading)[:, None] * self._across[None, :]
        py = y[:, None] + np.cos(heading)[:, None] * self._across[None, :]
        ix = np.floor((px - self.x0) / self.cfg.cell).astype(np.int64)
        iy = np.floor((py - self.y0) / self.cfg.cell).astype(np.int64)
        ok = (ix >= 0) & (ix < self.nx) & (iy >= 0) & (iy < self.ny)
        cells = np.where(ok, ix * self.ny + iy, -1)
        uniq = np.sort(cells, axis=1)
        dup = np.zeros_like(uniq, dtype=bool)
        dup[:, 1:] = uniq[:, 1:] == uniq[:, :-1]
        uniq[dup] = -1
        return cells, uniq

    def soil_at(self, t):
        """Drum position and the soil it meets at sample times t: dict of arrays x, y, s,
        heading, speed (signed), ks, cs, and ``cells`` (unique cells under the drum)."""
        x, y, s, heading, speed = self.plan.at(t)
        cells, uniq = self.cells_under(x, y, heading)
        valid = cells >= 0
        safe = np.where(valid, cells, 0)
        cnt = np.maximum(valid.sum(axis=1), 1)
        ks = np.where(valid, self.state.ks[safe], 0.0).sum(axis=1) / cnt
        cs = np.where(valid, self.state.cs[safe], 0.0).sum(axis=1) / cnt
        off = ~valid.any(axis=1)
        if off.any():  # cannot happen on the plan (the grid covers it); keep the soil defined
            ks[off], cs[off] = float(np.mean(self.state.ks0)), float(np.mean(self.state.cs0))
        return {"x": x, "y": y, "s": s, "heading": heading, "speed": speed, "ks": ks, "cs": cs,
                "cells": uniq}

    def load(self, where: dict, dt: float, frequency, contact_force, in_contact) -> None:
        """The samples' load on the cells under the drum; passes end for cells it has left."""
        self.state.accumulate(where["cells"], dt, frequency, contact_force, in_contact)
        if len(where["x"]):
            now = where["cells"][-1]
            pend = self.state.pending()
            left = pend[~np.isin(pend, now[now >= 0])]
            self.state.commit(left)

    def finish(self) -> None:
        """End of the job: the passes still under the drum are complete."""
        self.state.commit(self.state.pending())

    def fixes_until(self, t_end: float, start_time_ns: int = 0) -> list[GnssFix]:
        """GNSS fixes due before t_end (s since the start), stamped start_time_ns + t."""
        return self.gnss.fixes_until(t_end, self.plan, start_time_ns)

    def on_lift(self) -> np.ndarray:
        """Cells whose centres lie on the lift."""
        return self.lift.contains(self.cell_x, self.cell_y)


def plan_of(values: Mapping[str, Any]):
    """(SiteConfig, MachineParams, PassPlan) of simulator values with a site (drum width
    ``machine.drum_length``, speed ``travel_speed``), as the simulator builds them."""
    from .machine import MachineParams
    cfg = SiteConfig.from_params({k: v for k, v in values.items() if k.startswith(SITE_PREFIX)})
    machine = MachineParams.from_params({k: v for k, v in values.items() if k.startswith("machine.")},
                                        prefix="machine.")
    return cfg, machine, build_plan(cfg, machine.drum_length, abs(float(values.get("travel_speed", 0.0))))


def plan_duration(values: Mapping[str, Any]) -> float:
    """Duration (s) of the pass plan of simulator values with a site (:func:`plan_of`)."""
    return plan_of(values)[2].duration


def site_from_params(values: Mapping[str, Any], profile, drum_width: float, speed: float,
                     weight: float) -> Site | None:
    """The Site of validated simulator values, or None when ``site.enabled`` is false."""
    cfg_vals = {k: v for k, v in values.items() if k.startswith(SITE_PREFIX)}
    if not cfg_vals.get(SITE_PREFIX + "enabled", False):
        return None
    cfg = SiteConfig.from_params(cfg_vals)
    return Site(cfg, profile, drum_width, abs(speed), weight)
