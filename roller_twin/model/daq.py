"""The simulated roller's DAQ: the sensor chain (:mod:`.sensor_chain`) applied to the continuous
response of the stepping simulator.

The analog filters act on the true accelerations between the samples, not on the samples: each
sample interval [t_k, t_k + dt) of a block carries a local grid of L instants t_k + o_i
(o_0 = 0 < o_1 < ... < dt: ``M`` equal sub-steps of at most ``MAX_SUBSTEP`` when a channel is
filtered, and each channel's delay fraction d_f of :func:`.sensor_chain.delay_split`). The
integrator gives the true drum and frame accelerations at every grid instant from its dense
output, and at every switching event the drum velocity and both accelerations just before and
after it (:func:`.block_run.run_block_grid`); between grid instants and events the input is
taken linear (first-order hold, exact for the filter: :func:`.sensor_chain.propagate`), the
merge's velocity jump dv enters as the impulse it is. The error of the hold is that of linear
interpolation of a smooth signal over <= 62.5 us (relative ~(w h)^2/12 at w: 1e-5 at 30 Hz,
3e-4 at 150 Hz); an input that changes at a sample instant (a new ks from the profile, an
actuator ramp) jumps there and is held from its new value over the piece before it (a few
mN/s^2 per sample).

Sample k reports each channel at t_k - d (whole samples from a :class:`.sensor_chain.DelayLine`,
carried across blocks) and the eccentric angle at t_k - d_a: theta(t_j + d_f) =
theta_j + d_f (Omega_j + Omega'_j d_f / 2) on its interval (the integrator's own angle law), then
wrapped into [0, 2 pi). Before the first sample (t < 0) the machine was on its periodic steady
state when the simulator starts settled (:meth:`SimulatedDaq.preroll`: the chain runs over a
stretch of that orbit before t = 0, long enough for the filters to forget their start,
e^{-35}), else at rest (zero accelerations, the angle turning at the start speed).
"""
from __future__ import annotations

import math

import numpy as np

from .block_run import run_block_grid
from .segments import ModelSetup, wrap_angle
from .sensor_chain import ChannelChain, DelayLine, SensorChain, delay_split
from .sensor_kernel import piece_table, propagate

__all__ = ["MAX_SUBSTEP", "ChannelStream", "SimulatedDaq"]

MAX_SUBSTEP = 62.5e-6   # s: sub-steps of the filter's input grid (16 kHz)
_SETTLE = 35.0          # filter time constants of the pre-roll


class ChannelStream:
    """One filtered channel's modal state (complex, see the module docstring), carried from
    block to block; starts at rest (:meth:`reset`)."""

    def __init__(self, channel: ChannelChain):
        self.channel = channel
        self.p, self.r, self.w = channel.modes()
        self.reset()

    def reset(self) -> None:
        self.xi = np.zeros(self.p.shape[0], complex)

    def table(self, taus: np.ndarray) -> np.ndarray:
        """Coefficients of the nominal piece lengths ``taus`` (s) for :meth:`run`."""
        return piece_table(self.p, self.r, np.ascontiguousarray(taus, float))

    def run(self, tg, ug, pieces, table, ev_t, ev_du, ev_u0, ev_u1) -> np.ndarray:
        """The filter's output at the grid times tg[:-1] (:func:`propagate`); the state moves
        to tg[-1]."""
        out = np.empty(tg.shape[0] - 1)
        propagate(self.xi, self.p, self.r, self.w, tg, ug, pieces, table, ev_t, ev_du, ev_u0, ev_u1, out)
        return out


class _Channel:
    """Drum or frame: its grid column, filter stream (None: unfiltered), delay line, table."""

    def __init__(self, chain, dt, offsets):
        self.m, off = delay_split(chain.delay, dt)
        self.col = int(np.flatnonzero(offsets == off)[0])
        self.stream = ChannelStream(chain) if chain.filtered else None
        taus = np.diff(np.append(offsets, dt))
        self.table = self.stream.table(taus) if self.stream is not None else None
        self.line = DelayLine(self.m)


class SimulatedDaq:
    """What the DAQ makes of the true signals of one simulator (see the module docstring)."""

    def __init__(self, chain: SensorChain, dt: float):
        self.chain, self.dt = chain, float(dt)
        filtered = chain.drum.filtered or chain.frame.filtered
        M = int(math.ceil(self.dt / MAX_SUBSTEP - 1e-9)) if filtered else 1
        fractions = [delay_split(c.delay, self.dt)[1] for c in (chain.drum, chain.frame)]
        self.offsets = np.unique(np.array([j * self.dt / M for j in range(M)] + fractions))
        self.drum = _Channel(chain.drum, self.dt, self.offsets)
        self.frame = _Channel(chain.frame, self.dt, self.offsets)
        self.angle_m, self.angle_off = delay_split(chain.angle_delay, self.dt)
        self.angle_line = DelayLine(self.angle_m)
        self.grid = filtered or self.offsets.size > 1 or self.drum.m > 0 or self.frame.m > 0

    # ------------------------------------------------------------------ blocks
    def run(self, setup: ModelSetup, y0, mode0, om, dom, th, me, ks, cs, *, rtol, atol, gap_state):
        """Integrate one block on the grid (:func:`.block_run.run_block_grid`); returns
        (the result at the sample instants, drum and frame accelerations as measured, up)."""
        res, sides = run_block_grid(setup, y0, mode0, self.dt, self.offsets, om, dom, th, me, ks, cs,
                                    rtol=rtol, atol=atol, gap_state=gap_state)
        n, L = om.shape[0], self.offsets.size
        drum = self._measure(self.drum, -res.acc[:, 0], res, sides, 0, n, L)
        frame = self._measure(self.frame, -res.acc[:, 1], res, sides, 1, n, L)
        rows = slice(0, n * L, L)
        res.y, res.acc, res.fc, res.mode = res.y[rows], res.acc[rows], res.fc[rows], res.mode[rows]
        return res, drum, frame

    def _measure(self, ch: _Channel, u, res, sides, which, n, L):
        """The channel's delayed samples from its true acceleration u (up) on the grid."""
        if ch.stream is None:
            return ch.line.push(u[ch.col:n * L:L].copy())
        k = np.repeat(np.arange(n) * self.dt, L) + np.tile(self.offsets, n)
        tg = np.append(k, n * self.dt)
        pieces = np.tile(np.arange(L), n)
        jump = -(sides[:, 3] - sides[:, 0]) if which == 0 else np.zeros(sides.shape[0])
        out = ch.stream.run(tg, np.ascontiguousarray(u), pieces, ch.table, np.ascontiguousarray(res.event_t),
                            jump, -sides[:, 1 + which], -sides[:, 4 + which])
        return ch.line.push(out[ch.col::L].copy())

    def angle(self, theta, om, dom) -> np.ndarray:
        """The angle channel of a block (rad in [0, 2 pi)) from the per-interval angle, speed
        and its ramp at the interval starts (unwrapped theta)."""
        if self.angle_m == 0 and self.angle_off == 0.0:
            return None
        d = self.angle_off
        at = theta + d * (om + 0.5 * dom * d) if d > 0.0 else theta
        return self.angle_line.push(wrap_angle(np.asarray(at, float)))

    # ------------------------------------------------------------------ start
    def preroll_samples(self) -> int:
        """Samples of steady state the chain runs before t = 0 (filters forget their start,
        the delay lines fill)."""
        slow = [min(-ch.stream.p.real) for ch in (self.drum, self.frame) if ch.stream is not None]
        settle = int(math.ceil(_SETTLE / min(slow) / self.dt)) if slow else 0
        return settle + max(self.drum.m, self.frame.m, self.angle_m) + 1

    def at_rest(self, theta0: float, omega0: float) -> None:
        """t < 0 at rest: zero accelerations, the angle turning at omega0 (rad/s) to theta0."""
        m, d = self.angle_m, self.angle_off
        g = np.arange(-m, 0)
        self.angle_line = DelayLine(m, wrap_angle(theta0 + omega0 * (g * self.dt + d)) if m else None)

    def preroll(self, setup: ModelSetup, y, mode, period: float, omega: float, me: float, ks: float,
                cs: float, *, rtol, atol, gap_state) -> None:
        """Run the chain over n = :meth:`preroll_samples` samples of the orbit through state y
        (mode) at t = 0, angle 0 (``period`` s: the orbit's, possibly several excitation
        periods; constant omega rad/s, m0e0, ks, cs): its state at -n dt is the one
        period * ceil(n dt / period) - n dt later."""
        from .segments import run_segments
        n = self.preroll_samples()
        t_pre = n * self.dt
        ahead = period * math.ceil(t_pre / period) - t_pre
        gap = gap_state.copy()
        if ahead > 0.0:
            r = run_segments(setup, y, mode, np.array([0.0, ahead]), omega, 0.0, me, ks, cs, np.zeros(0),
                             rtol=rtol, gap_state=gap, atol=atol)
            y, mode = r.y_end, r.mode_end
        th = -omega * t_pre + omega * self.dt * np.arange(n)
        om, dom = np.full(n, omega), np.zeros(n)
        self.run(setup, y, mode, om, dom, th, np.full(n, me), np.full(n, ks), np.full(n, cs), rtol=rtol,
                 atol=atol, gap_state=gap)
        self.angle(th, om, dom)
