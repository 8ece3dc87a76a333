"""Synthetic roller tracks with known pass counts, for the IC map tests.

A track is a polyline of the drum centre in a local east/north frame, driven at constant speed
and sampled at the GNSS rate; reversals are simply the polyline turning back on itself, lane
changes S-curves in the run-out beyond the lift, turn-arounds semicircles off the lift. The
expected pass count of a cell is computed from the lane *bands* alone (independent of the map's
algorithm): every straight lane pass adds one to each cell whose centre lies inside the band
|y - lane_y| <= W / 2 and within the stretch the pass drives over.
"""
from __future__ import annotations

import math

import numpy as np

from roller_twin.geo import LocalFrame
from roller_twin.streams import FIX_STATUS, GnssFix, StiffnessEstimate

ORIGIN = (47.3769, 8.5417)     # deg
T0_NS = 1_767_225_600 * 10**9


class Track:
    """Polyline builder (east x, north y, metres)."""

    def __init__(self, x: float, y: float):
        self.pts = [(float(x), float(y))]
        self.passes: list[tuple[float, float, float]] = []   # (y, x_from, x_to) of straight passes

    @property
    def end(self):
        return self.pts[-1]

    def line_to(self, x: float, y: float, step: float = 0.05, lane_pass: bool = False):
        x0, y0 = self.end
        n = max(1, int(math.ceil(math.hypot(x - x0, y - y0) / step)))
        for k in range(1, n + 1):
            self.pts.append((x0 + (x - x0) * k / n, y0 + (y - y0) * k / n))
        if lane_pass:
            assert y == y0
            self.passes.append((y, min(x0, x), max(x0, x)))
        return self

    def lane(self, x: float):
        """Straight pass along the current lane to x."""
        return self.line_to(x, self.end[1], lane_pass=True)

    def s_curve(self, dx: float, y: float, step: float = 0.05):
        """Move dx along x while shifting smoothly to lane y (a lane change while driving)."""
        x0, y0 = self.end
        n = max(2, int(math.ceil(math.hypot(dx, y - y0) / step)))
        for k in range(1, n + 1):
            u = k / n
            self.pts.append((x0 + dx * u, y0 + (y - y0) * (3 * u * u - 2 * u ** 3)))
        return self

    def u_turn(self, y: float, step: float = 0.05):
        """Semicircle from the current point to (x, y), bulging in the current x direction."""
        x0, y0 = self.end
        prev = self.pts[-2]
        sign = 1.0 if x0 >= prev[0] else -1.0
        r = abs(y - y0) / 2.0
        n = max(4, int(math.ceil(math.pi * r / step)))
        for k in range(1, n + 1):
            phi = math.pi * k / n
            self.pts.append((x0 + sign * r * math.sin(phi), y0 + (y - y0) * (1 - math.cos(phi)) / 2))
        self.pts[-1] = (x0, y)
        return self

    def sample(self, speed: float = 1.0, rate: float = 10.0, noise: float = 0.0, seed: int = 0):
        """(t s, x, y) at the GNSS rate, constant speed along the polyline."""
        p = np.array(self.pts)
        s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(p, axis=0).T))])
        t = np.arange(0.0, s[-1] / speed + 1e-9, 1.0 / rate)
        x = np.interp(t * speed, s, p[:, 0])
        y = np.interp(t * speed, s, p[:, 1])
        if noise:
            rng = np.random.default_rng(seed)
            x = x + rng.normal(0, noise, x.size)
            y = y + rng.normal(0, noise, y.size)
        return t, x, y


def expected_passes(track: Track, cell: float, width: float, x_range, y_range) -> dict:
    """{(i, j): passes} for cells whose centres lie in x_range x y_range (from the bands)."""
    out = {}
    i0, i1 = int(math.floor(x_range[0] / cell)), int(math.ceil(x_range[1] / cell))
    j0, j1 = int(math.floor(y_range[0] / cell)), int(math.ceil(y_range[1] / cell))
    for i in range(i0, i1):
        for j in range(j0, j1):
            xc, yc = (i + 0.5) * cell, (j + 0.5) * cell
            if not (x_range[0] <= xc <= x_range[1] and y_range[0] <= yc <= y_range[1]):
                continue
            out[(i, j)] = sum(1 for (y, a, b) in track.passes
                              if abs(yc - y) <= width / 2 and a <= xc <= b)
    return out


def fixes_of(t, x, y, status=FIX_STATUS["GBAS_FIX"], origin=ORIGIN):
    frame = LocalFrame(*origin)
    lat, lon, _ = frame.to_geodetic(x, y, 0.0)
    return [GnssFix(T0_NS + int(round(tt * 1e9)), float(la), float(lo), 0.0, status, 11,
                    np.diag([4e-4, 4e-4, 1.6e-3]).ravel(), 2)
            for tt, la, lo in zip(t, lat, lon)]


def estimates_along(t, ks_of_t, rate: float = 30.0, **fields):
    """One valid estimate per 1/rate s (stamp = end of its cycle) with ks from ks_of_t(centre)."""
    out = []
    for k in range(1, int(t[-1] * rate)):
        end = k / rate
        centre = end - 0.5 / rate
        out.append(StiffnessEstimate(T0_NS + int(round(end * 1e9)), cycle_index=k, duration=1 / rate,
                                     ks=float(ks_of_t(centre)), valid=True, frequency=30.0,
                                     eccentric_moment=0.98, cmv=12.0, drum_amplitude=1e-3, **fields))
    return out


def write_bag(path, fixes, estimates, fix_topic="/roller/fix"):
    """A bag directory with the fixes and estimates (the project's bag writer)."""
    from roller_twin.bag.writer import BagWriter
    with BagWriter(path) as w:
        for f in fixes:
            w.write_record(fix_topic, f)
        for e in estimates:
            w.write_record("/roller/soil_stiffness", e)
    return str(path)
