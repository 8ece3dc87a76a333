"""Periodic steady state at constant excitation: shooting (Newton on the period map), with a
long-run fallback, and the steady-state figures of the paper (Figs. 3 and 5).

The frame's ~4 Hz mount mode has ~1 % damping, so a run from rest needs tens of seconds to
settle. Instead the periodic orbit is found directly: the unknown is the contact state
u = [zd, żd, zf, żf] at an eccentric angle θs chosen mid-contact (where the linear response has
its largest Fc); Newton iterates on Φ(u) − u, Φ the exact (event-located) map over one period,
with a finite-difference Jacobian and a damped step. The result is then *verified*: the orbit
is integrated for further periods and successive period-boundary states must agree (relative
1e-6 of the static deflection); the Jacobian's eigenvalues (Floquet multipliers) tell whether
the orbit is stable. An unstable period-1 orbit (jump mode, period doubling) is retried with
two periods; if that fails too, a long run is used until the states 1–8 periods apart agree
(a subharmonic orbit, e.g. a period-6 bounce locked to the frame mode), then polished by
shooting with that period (reduced to the minimal period). Without agreement after 200 s the
final long-run state is returned with ``steady = False`` (chaotic or quasi-periodic motion).
Physics convention inside (z positive down).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .segments import TWO_PI, ModelSetup, run_segments
from .machine import DD138, MachineParams
from .soil import SoilParams

__all__ = ["PeriodicOrbit", "SteadyResponse", "linear_contact_response", "periodic_orbit",
           "steady_response", "cycle_metrics", "steady_state_at"]


@dataclass
class PeriodicOrbit:
    """A periodic solution: state ``y_start`` ([zd, vd, zf, vf, zs, vs], z down; in contact
    unless ``mode_start`` is 0) at eccentric angle ``theta_start``; period = ``periods`` · 2π/Ω."""

    frequency: float
    eccentric_moment: float
    ks: float
    cs: float
    theta_start: float
    y_start: np.ndarray
    periods: int
    method: str            # "shooting" or "long_run"
    residual: float        # scaled period-map residual
    floquet_max: float     # largest |multiplier| (NaN for long_run)
    steady: bool           # successive periods agree (and the orbit is stable)
    iterations: int
    mode_start: int = 1    # 1: in contact at theta_start (y_start has zs = zd), 0: separated

    @property
    def omega(self) -> float:
        return TWO_PI * self.frequency

    @property
    def period(self) -> float:
        return self.periods * TWO_PI / self.omega


@dataclass
class SteadyResponse:
    """Steady-state figures over one orbit (paper Figs. 3, 5). ``top_mm`` = max downward drum
    acceleration / Ω², ``bottom_mm`` = max upward / Ω² (mm); ``phase_bot_deg`` = lag of the
    drum's lowest point behind the eccentric's lowest point (θ = π/2), in [0, 360);
    ``separated_fraction`` = fraction of the cycle with Fc ≤ 0; contact force extremes in kN;
    ``amplitude_mm`` = half the drum's peak-to-peak displacement."""

    frequency_hz: float
    eccentric_moment: float
    top_mm: float
    bottom_mm: float
    phase_bot_deg: float
    separated_fraction: float
    fc_min_kn: float
    fc_max_kn: float
    amplitude_mm: float
    steady: bool
    periods: int
    orbit: PeriodicOrbit


def linear_contact_response(setup: ModelSetup, frequency: float, m0e0: float, ks: float | None = None,
                            cs: float | None = None):
    """Complex amplitudes (Zd, Zf) of the linear 2DOF contact response to Fe = m0e0Ω² sin θ:
    z(θ) = z_static + Im(Z e^{iθ}). Nonlinear laws use the tangent stiffness at the static point."""
    m, s = setup.machine, setup.soil
    ks = s.ks if ks is None else ks
    cs = s.cs if cs is None else cs
    kt = float(s.tangent_stiffness(s.static_deflection(m, ks), m, ks))
    om = TWO_PI * frequency
    cdf = m.mount_stiffness * m.mount_loss_factor / max(om, TWO_PI)
    M = np.diag([m.drum_mass + s.soil_mass(m), m.frame_mass])
    Km = np.array([[kt + m.mount_stiffness, -m.mount_stiffness], [-m.mount_stiffness, m.mount_stiffness]])
    Cm = np.array([[cs + cdf, -cdf], [-cdf, cdf]])
    Z = np.linalg.solve(Km - om * om * M + 1j * om * Cm, np.array([m0e0 * om * om, 0.0]))
    return Z[0], Z[1]


def _scales(setup, omega, n=4):
    z = setup.z0
    return np.array([z, z * omega] * (n // 2))


def _full(u, mode):
    """Unknown vector -> 6-state: contact orbits use u = [zd, vd, zf, vf] (zs = zd, vs = vd)."""
    if mode == 1:
        return np.array([u[0], u[1], u[2], u[3], u[0], u[1]])
    return np.asarray(u, float).copy()


def _map(setup, u, mode, theta, omega, me, ks, cs, periods, rtol):
    T = periods * TWO_PI / omega
    r = run_segments(setup, _full(u, mode), mode, np.array([0.0, T]), omega, theta, me, ks, cs,
                     np.zeros(0), rtol=rtol, event_capacity=64 * periods)
    return r.y_end[:len(u)], r.mode_end


def _shoot(setup, u0, mode, theta, omega, me, ks, cs, periods, rtol, tol, max_iter):
    """Damped Newton on Φ(u) − u (finite-difference Jacobian). Returns (u, res, J, it, ok)."""
    n = len(u0)
    sc = _scales(setup, omega, n)
    u = np.asarray(u0, float).copy()
    J = None
    res = math.inf
    for it in range(1, max_iter + 1):
        y1, m1 = _map(setup, u, mode, theta, omega, me, ks, cs, periods, rtol)
        r = (y1 - u) / sc
        res = float(np.max(np.abs(r)))
        J = np.empty((n, n))
        for j in range(n):
            du = np.zeros(n)
            du[j] = 1e-6 * sc[j]
            yj, _ = _map(setup, u + du, mode, theta, omega, me, ks, cs, periods, rtol)
            J[:, j] = ((yj - y1) / sc) / 1e-6
        if res < tol:
            return u, res, J, it, m1 == mode
        try:
            step = np.linalg.solve(J - np.eye(n), -r)
        except np.linalg.LinAlgError:
            return u, res, J, it, False
        if not np.all(np.isfinite(step)):
            return u, res, J, it, False
        lam = 1.0
        for _ in range(8):
            un = u + lam * step * sc
            try:
                yn, _ = _map(setup, un, mode, theta, omega, me, ks, cs, periods, rtol)
            except RuntimeError:
                yn = np.full(n, np.inf)
            rn = float(np.max(np.abs((yn - un) / sc)))
            if rn < res or lam < 0.02:
                break
            lam *= 0.5
        u = un
    return u, res, J, max_iter, False


def _verify(setup, u, mode, theta, omega, me, ks, cs, periods, rtol, n_check=3, agree=1e-6):
    """Integrate n_check more orbits; successive boundary states (and modes) must agree."""
    n = len(u)
    sc = _scales(setup, omega, n)
    T = periods * TWO_PI / omega
    r = run_segments(setup, _full(u, mode), mode, np.array([0.0, n_check * T]), omega, theta, me,
                     ks, cs, np.arange(n_check + 1) * T, rtol=rtol,
                     event_capacity=64 * n_check * periods)
    d = np.max(np.abs(np.diff(r.y[:, :n], axis=0)) / sc)
    return bool(d < agree and np.all(r.mode == mode)), float(d)


def periodic_orbit(machine: MachineParams = DD138, soil: SoilParams | None = None, *,
                   model: str = "3dof", frequency: float, eccentric_moment: float,
                   ks: float | None = None, cs: float | None = None, rtol: float = 1e-10,
                   tol: float = 1e-8, max_iter: int = 25, long_run_max: float = 200.0) -> PeriodicOrbit:
    """Periodic steady state for constant excitation (frequency Hz, m0e0 kg·m) and soil (ks, cs
    default to soil.ks/cs). See the module docstring for the method and its verification."""
    setup = ModelSetup(machine, soil, model)
    return _orbit(setup, frequency, eccentric_moment, ks, cs, rtol, tol, max_iter, long_run_max)


def _accept(setup, frequency, me, ks, cs, u, mode, theta, omega, periods, rtol, res, J, it, method):
    fl = float(np.max(np.abs(np.linalg.eigvals(J)))) if J is not None else math.nan
    steady, _ = _verify(setup, u, mode, theta, omega, me, ks, cs, periods, rtol)
    return PeriodicOrbit(frequency, me, ks, cs, theta, _full(u, mode), periods, method, res, fl,
                         bool(steady and fl < 1.0), it, mode)


def _orbit(setup, frequency, me, ks, cs, rtol, tol, max_iter, long_run_max):
    if not (frequency > 0 and math.isfinite(frequency)):
        raise ValueError(f"frequency = {frequency!r} Hz: must be > 0")
    if not (me >= 0 and math.isfinite(me)):
        raise ValueError(f"eccentric_moment = {me!r} kg*m: must be >= 0")
    ks = setup.soil.ks if ks is None else float(ks)
    cs = setup.soil.cs if cs is None else float(cs)
    omega = TWO_PI * frequency
    Zd, Zf = linear_contact_response(setup, frequency, me, ks, cs)
    st = setup.static_state(ks)
    ms = setup.soil.soil_mass(setup.machine)
    kt = float(setup.soil.tangent_stiffness(st[0], setup.machine, ks))
    Fc1 = (kt + 1j * omega * cs - ms * omega ** 2) * Zd
    theta = (math.pi / 2 - np.angle(Fc1)) % TWO_PI  # largest linear Fc: safely mid-contact
    e = np.exp(1j * theta)
    u0 = np.array([st[0] + (Zd * e).imag, (1j * omega * Zd * e).imag,
                   st[2] + (Zf * e).imag, (1j * omega * Zf * e).imag])
    candidates = []
    for periods in (1, 2):
        u, res, J, it, ok = _shoot(setup, u0, 1, theta, omega, me, ks, cs, periods, rtol, tol, max_iter)
        if ok:
            orbit = _accept(setup, frequency, me, ks, cs, u, 1, theta, omega, periods, rtol, res, J,
                            it, "shooting")
            if orbit.steady:
                return orbit
            candidates.append(orbit)
        if setup.model == "2dof":
            break
    lr = _long_run(setup, u0, theta, omega, frequency, me, ks, cs, rtol, long_run_max)
    if lr is not None:
        if lr.steady:
            # polish the long-run state by shooting with the period found
            n = 4 if lr.mode_start == 1 else 6
            u, res, J, it, ok = _shoot(setup, lr.y_start[:n], lr.mode_start, theta, omega, me, ks,
                                       cs, lr.periods, rtol, tol, max_iter)
            if ok:
                periods = _minimal_period(setup, u, lr.mode_start, theta, omega, me, ks, cs,
                                          lr.periods, rtol)
                orbit = _accept(setup, frequency, me, ks, cs, u, lr.mode_start, theta, omega,
                                lr.periods, rtol, res, J, it + lr.iterations, "long_run+shooting")
                if orbit.steady:
                    orbit.periods = periods
                    return orbit
        return lr
    return candidates[0] if candidates else None


def _minimal_period(setup, u, mode, theta, omega, me, ks, cs, periods, rtol, agree=1e-6):
    """Smallest divisor p of ``periods`` after which the orbit returns to u."""
    n = len(u)
    sc = _scales(setup, omega, n)
    for p in range(1, periods):
        if periods % p == 0:
            y, m = _map(setup, u, mode, theta, omega, me, ks, cs, p, rtol)
            if m == mode and np.max(np.abs(y - u) / sc) < agree:
                return p
    return periods


def _long_run(setup, u0, theta, omega, frequency, me, ks, cs, rtol, t_max, agree=1e-5):
    """Fallback: integrate from the linear guess until the states at θ agree after 1–8 periods
    (three times in a row; e.g. a period-6 bounce locked to the ~4 Hz frame mode). Without agreement by t_max: the final state, steady=False, with the
    period count that matched best."""
    T = TWO_PI / omega
    sc = _scales(setup, omega, 6)
    y = _full(u0, 1)
    mode = 1
    gap = np.zeros(1)
    chunk = 64
    hist_y, hist_m = [], []
    t_done = 0.0
    best = (math.inf, 1)
    while t_done < t_max:
        r = run_segments(setup, y, mode, np.array([0.0, chunk * T]), omega, theta, me, ks, cs,
                         np.arange(1, chunk + 1) * T, rtol=rtol, event_capacity=64 * chunk,
                         gap_state=gap)
        y, mode = r.y_end, r.mode_end
        t_done += chunk * T
        hist_y.extend(r.y)
        hist_m.extend(r.mode)
        hist_y, hist_m = hist_y[-32:], hist_m[-32:]
        for periods in range(1, 9):
            if len(hist_y) < 3 * periods + 1:
                continue
            idx = [-1, -1 - periods, -1 - 2 * periods, -1 - 3 * periods]
            ms_ = {int(hist_m[i]) for i in idx}
            d = max(float(np.max(np.abs(hist_y[i] - hist_y[j]) / sc)) for i, j in zip(idx, idx[1:]))
            if len(ms_) == 1 and d < best[0]:
                best = (d, periods)
            if len(ms_) == 1 and d < agree:
                m0 = int(hist_m[-1])
                return PeriodicOrbit(frequency, me, ks, cs, theta, hist_y[-1].copy(), periods,
                                     "long_run", d, math.nan, True, int(round(t_done / T)), m0)
    return PeriodicOrbit(frequency, me, ks, cs, theta, y.copy(), best[1], "long_run", best[0],
                         math.nan, False, int(round(t_done / T)), int(mode))


def _peak(v, mode, j):
    """Parabolic refinement of a periodic sampled extremum at index j (same mode around it)."""
    n = len(v)
    a, b, c = v[(j - 1) % n], v[j], v[(j + 1) % n]
    if not (mode[(j - 1) % n] == mode[j] == mode[(j + 1) % n]):
        return b, 0.0
    den = a - 2 * b + c
    if den == 0:
        return b, 0.0
    off = 0.5 * (a - c) / den
    if abs(off) > 1:
        return b, 0.0
    return b - 0.25 * (a - c) * off, off


def cycle_metrics(setup: ModelSetup, orbit: PeriodicOrbit, n_points: int = 2048,
                  rtol: float = 1e-10) -> SteadyResponse:
    """Evaluate the steady-state figures on the orbit (n_points samples per period)."""
    om = orbit.omega
    T1 = TWO_PI / om
    N = n_points * orbit.periods
    T = orbit.period
    t = np.arange(N) * (T / N)
    r = run_segments(setup, orbit.y_start, orbit.mode_start, np.array([0.0, T]), om, orbit.theta_start,
                     orbit.eccentric_moment, orbit.ks, orbit.cs, t, rtol=rtol,
                     event_capacity=64 * orbit.periods)
    ad = r.acc[:, 0]
    zd = r.y[:, 0]
    fc = r.fc
    mode = r.mode
    top, _ = _peak(ad, mode, int(np.argmax(ad)))
    bot, _ = _peak(-ad, mode, int(np.argmax(-ad)))
    jb = int(np.argmax(zd[:n_points]))
    _, off = _peak(zd, mode, jb)
    theta_bot = orbit.theta_start + om * (jb + off) * (T / N)
    phase = math.degrees((theta_bot - math.pi / 2) % TWO_PI)
    if setup.model == "3dof":
        sep = 0.0
        t_lift = 0.0 if orbit.mode_start == 0 else None
        for te, k in zip(r.event_t, r.event_kind):
            if k == 1 and t_lift is None:
                t_lift = te
            elif k == 2 and t_lift is not None:
                sep += te - t_lift
                t_lift = None
        if t_lift is not None:
            sep += T - t_lift
        sep_frac = sep / T
    else:
        sep_frac = float(np.mean(fc <= 0.0))
    fmax, _ = _peak(fc, mode, int(np.argmax(fc)))
    fmin = float(np.min(fc)) if sep_frac > 0 and setup.model == "3dof" else -_peak(-fc, mode, int(np.argmax(-fc)))[0]
    amp = 0.5 * (_peak(zd, mode, int(np.argmax(zd)))[0] + _peak(-zd, mode, int(np.argmax(-zd)))[0])
    return SteadyResponse(orbit.frequency, orbit.eccentric_moment, 1e3 * top / om ** 2,
                          1e3 * bot / om ** 2, phase, float(sep_frac), fmin / 1e3, fmax / 1e3,
                          1e3 * amp, orbit.steady, orbit.periods, orbit)


def steady_response(machine: MachineParams = DD138, soil: SoilParams | None = None, *,
                    model: str = "3dof", frequency: float, eccentric_moment: float,
                    ks: float | None = None, cs: float | None = None, rtol: float = 1e-10,
                    n_points: int = 2048) -> SteadyResponse:
    """Periodic orbit + its figures (top/bottom amplitudes, phase lag, separation, Fc extremes)."""
    setup = ModelSetup(machine, soil, model)
    orbit = _orbit(setup, frequency, eccentric_moment, ks, cs, rtol, 1e-8, 25, 200.0)
    if orbit is None:
        raise RuntimeError(f"no steady state found at {frequency:g} Hz, m0e0 {eccentric_moment:g} kg*m")
    return cycle_metrics(setup, orbit, n_points, rtol)


def steady_state_at(setup: ModelSetup, frequency: float, eccentric_moment: float, ks: float,
                    cs: float, theta: float = 0.0, *, rtol: float = 1e-10,
                    gap_state: np.ndarray | None = None):
    """State on the steady state when the eccentric angle is ``theta`` (rad).

    Returns (y [zd, vd, zf, vf, zs, vs] z down, mode, orbit). Finds the orbit (shooting / long
    run, see :func:`periodic_orbit`) and integrates along it from its start angle to ``theta``.
    ``gap_state`` (the kernel's re-contact arming state) is updated for a caller that goes on
    integrating from the returned state.
    """
    orbit = _orbit(setup, frequency, eccentric_moment, ks, cs, rtol, 1e-8, 25, 200.0)
    om = TWO_PI * frequency
    gap = np.zeros(1) if gap_state is None else gap_state
    y, mode = orbit.y_start.copy(), orbit.mode_start
    t_more = ((theta - orbit.theta_start) % TWO_PI) / om
    if t_more > 0:
        r = run_segments(setup, y, mode, np.array([0.0, t_more]), om, orbit.theta_start,
                         eccentric_moment, ks, cs, np.zeros(0), rtol=rtol,
                         event_capacity=64 * orbit.periods, gap_state=gap)
        y, mode = r.y_end.copy(), r.mode_end
    return y, int(mode), orbit
