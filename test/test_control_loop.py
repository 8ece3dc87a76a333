"""Closed loops of the excitation controller around an independent analytic plant.

The plant is the linear 2DOF in contact (drum + apparent soil mass on ks, cs; frame on the
mounts with hysteretic damping), solved in the frequency domain: its phase lag between the
eccentric's lowest point and the drum's lowest point, and the contact-force amplitude A,
whose cycle fraction with Fc <= 0 around the static load W = (md + mf) g is acos(W / A) / pi.
The actuator follows the command with its own slew limit; each estimate describes the
previous excitation cycle (one-cycle delay) with a little seeded noise.
"""
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from roller_twin.control import ExcitationController
from roller_twin.streams import StiffnessEstimate

MD, MF, KDF, ETA, G = 2638.0, 4565.0, 3.4e6, 0.16, 9.81
MS = 0.2 * MD
W_STATIC = (MD + MF) * G


def drum_receptance(f, ks, cs):
    """Complex drum displacement per unit eccentric force (z down), 2DOF in contact."""
    w = 2 * np.pi * f
    kd = KDF * (1 + 1j * ETA)
    a = -w ** 2 * (MD + MS) + 1j * w * cs + ks + kd
    d = -w ** 2 * MF + kd
    return d / (a * d - kd * kd)


def phase_lag(f, ks, cs):
    """rad, drum lowest point behind eccentric lowest point, in [0, 2 pi)."""
    return float(-np.angle(drum_receptance(f, ks, cs))) % (2 * np.pi)


def contact_loss_fraction(f, m0e0, ks, cs):
    w = 2 * np.pi * f
    amp = abs(ks + 1j * w * cs - MS * w ** 2) * abs(drum_receptance(f, ks, cs)) * m0e0 * w ** 2
    return math.acos(min(1.0, W_STATIC / amp)) / math.pi


def frequency_for_phase(phase, ks, cs, lo=5.0, hi=60.0):
    return brentq(lambda f: phase_lag(f, ks, cs) - phase, lo, hi, xtol=1e-9)


class Loop:
    """Controller + actuator (slew-limited) + analytic plant, stepped one excitation cycle at a
    time, with controller ticks at 20 Hz in between (as the node's timer does)."""

    def __init__(self, params, f0=30.0, m0=0.98, actuator_rate=(5.0, 1.0), noise_deg=0.5, seed=1):
        self.ctl = ExcitationController(params)
        self.f, self.m = f0, m0
        self.rate = actuator_rate
        self.rng = np.random.default_rng(seed)
        self.noise = math.radians(noise_deg)
        self.t = 0.0
        self.log = []  # (t, cmd f, cmd m, actual f, actual m, phase, clf, mode)
        self.cmd = self.ctl.update(0.0)
        self._next_tick = 0.05

    def _actuate(self, dt):
        self.f += float(np.clip(self.cmd.frequency - self.f, -self.rate[0] * dt, self.rate[0] * dt))
        self.m += float(np.clip(self.cmd.eccentric_moment - self.m, -self.rate[1] * dt, self.rate[1] * dt))

    def run(self, duration, ks, cs, estimates=True):
        end = self.t + duration
        while self.t < end - 1e-12:
            f_cycle, m_cycle = self.f, self.m  # the cycle starting now, analysed at its end
            t_cycle_end = self.t + 1.0 / f_cycle
            while self._next_tick < t_cycle_end:  # timer ticks inside this cycle
                self._actuate(self._next_tick - self.t)
                self.t = self._next_tick
                self.cmd = self.ctl.update(self.t)
                self._next_tick += 0.05
            self._actuate(t_cycle_end - self.t)
            self.t = t_cycle_end
            ph = phase_lag(f_cycle, ks, cs) + self.noise * self.rng.standard_normal()
            clf = contact_loss_fraction(f_cycle, m_cycle, ks, cs)
            if estimates:
                est = StiffnessEstimate(stamp_ns=int(self.t * 1e9), phase_lag=ph, frequency=f_cycle,
                                        eccentric_moment=m_cycle, contact_loss_fraction=clf,
                                        valid=True, ks=ks, cs=cs)
                self.cmd = self.ctl.update(self.t, est)
            self.log.append((self.t, self.cmd.frequency, self.cmd.eccentric_moment, self.f, self.m,
                             ph, clf))
        return np.array(self.log)


RT = {"strategy": "resonance_tracking", "resonance_tracking.phase_setpoint": 100.0}
SETPOINT = math.radians(100.0)


def _settle_time(rows, t0, f_goal, tol):
    """First time after t0 from which the commanded frequency stays within tol of f_goal."""
    sel = rows[rows[:, 0] >= t0]
    outside = np.nonzero(np.abs(sel[:, 3] - f_goal) > tol)[0]
    if len(outside) == len(sel):
        return math.inf
    return (sel[outside[-1] + 1, 0] if len(outside) else sel[0, 0]) - t0


def test_resonance_tracking_reaches_and_holds_setpoint_through_ks_steps():
    loop = Loop(RT)
    beds = [(58e6, 210e3), (100e6, 230e3), (50e6, 210e3), (75e6, 220e3)]
    segment = 12.0
    for i, (ks, cs) in enumerate(beds):
        rows = loop.run(segment, ks, cs)
        t0 = i * segment
        f_goal = frequency_for_phase(SETPOINT, ks, cs)
        assert 20.0 < f_goal < 40.0
        # stated time: the rate limit (2 Hz/s) over the distance plus 4 s to settle
        seg = rows[rows[:, 0] >= t0]
        distance = abs(seg[0, 3] - f_goal)
        settle = _settle_time(rows, t0, f_goal, tol=0.25)
        assert settle <= distance / 2.0 + 4.0, (ks, settle, distance)
        # holds: last 3 s, actual phase within 3 deg of the set point on average, f within 0.25 Hz
        tail = seg[seg[:, 0] >= t0 + segment - 3.0]
        true_phase = np.array([phase_lag(f, ks, cs) for f in tail[:, 3]])
        assert abs(np.degrees(true_phase.mean() - SETPOINT)) < 3.0
        assert np.all(np.abs(tail[:, 3] - f_goal) < 0.25)


def test_resonance_tracking_does_not_wind_up_at_the_frequency_bound():
    loop = Loop(RT)
    soft = (20e6, 210e3)  # resonance below the 20 Hz bound: the set point is unreachable
    assert frequency_for_phase(SETPOINT, *soft) < 20.0
    rows = loop.run(15.0, *soft)
    assert rows[-1, 1] == pytest.approx(20.0)
    assert loop.ctl.strategy.state()["integrator"] >= 20.0  # clamped, not wound up
    stiff = (100e6, 230e3)
    f_goal = frequency_for_phase(SETPOINT, *stiff)
    rows = loop.run(10.0, *stiff)
    # leaves the bound at once: reaches the new goal at the rate limit plus the same 4 s margin
    assert _settle_time(rows, 15.0, f_goal, 0.25) <= (f_goal - 20.0) / 2.0 + 4.0


def test_commands_respect_envelope_and_rate_limits_in_closed_loop():
    loop = Loop(RT)
    rows = []
    for ks in (58e6, 120e6, 25e6, 90e6):
        rows = loop.run(5.0, ks, 220e3)
    t, fc, mc = rows[:, 0], rows[:, 1], rows[:, 2]
    assert fc.min() >= 20.0 and fc.max() <= 40.0
    dt = np.diff(t)
    assert np.all(np.abs(np.diff(fc)) <= 2.0 * dt + 1e-9)
    assert np.all(np.abs(np.diff(mc)) <= 0.5 * dt + 1e-9)


GUARD = {"strategy": "decoupling_guard", "nominal.eccentric_moment": 2.32,
         "decoupling_guard.contact_loss_max": 0.1}


@pytest.mark.parametrize("action", ["eccentric_moment", "frequency"])
def test_decoupling_guard_keeps_contact_loss_under_threshold_where_fixed_does_not(action):
    stiff = (100e6, 230e3)
    fixed = Loop({"strategy": "fixed", "nominal.eccentric_moment": 2.32}, m0=2.32)
    rows_fixed = fixed.run(10.0, *stiff)
    assert np.all(rows_fixed[rows_fixed[:, 0] > 2.0, 6] > 0.3)  # fixed loses contact a third of each cycle
    guard = Loop({**GUARD, "decoupling_guard.action": action}, m0=2.32)
    rows = guard.run(20.0, *stiff)
    tail = rows[rows[:, 0] > 8.0]
    assert tail[:, 6].max() <= 0.1 + 0.02  # small overshoot of the recovery probing allowed
    assert tail[:, 6].mean() <= 0.1
    # it does not give up more than needed: stays near the contact-loss boundary
    assert tail[:, 6].mean() > 0.0 or action == "frequency"
    if action == "eccentric_moment":
        assert np.all(np.abs(tail[:, 1] - 30.0) < 1e-9)   # frequency untouched
        assert 0.8 < tail[:, 4].mean() < 1.3               # ~1.0 kg*m keeps A/W ~ 1.05
    # soil softens: the guard recovers toward nominal (no loss of contact at 40 MN/m)
    rows = guard.run(30.0, 40e6, 210e3)
    assert rows[-1, 4] > 2.2 if action == "eccentric_moment" else rows[-1, 3] > 29.0
    assert rows[rows[:, 0] > 20.0, 6].max() <= 0.1 + 0.02
