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
two periods; if shooting fails, a long run is used until successive (1 or 2) periods agree.
Physics convention inside (z positive down).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .integrate import TWO_PI, ModelSetup, run_segments
from .machine import DD138, MachineParams
from .soil import SoilParams

__all__ = ["PeriodicOrbit", "SteadyResponse", "linear_contact_response", "periodic_orbit",
           "steady_response", "cycle_metrics"]


@dataclass
class PeriodicOrbit:
    """A periodic solution: state ``y_start`` (contact, [zd, vd, zf, vf, zs, vs], z down) at
    eccentric angle ``theta_start``; period = ``periods`` · 2π/Ω."""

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
    steady: bool           # successive periods agree
    iterations: int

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


def _scales(setup, omega):
    z = setup.z0
    return np.array([z, z * omega, z, z * omega])


def _map(setup, u, theta, omega, me, ks, cs, periods, rtol):
    y0 = np.array([u[0], u[1], u[2], u[3], u[0], u[1]])
    T = periods * TWO_PI / omega
    r = run_segments(setup, y0, 1, np.array([0.0, T]), omega, theta, me, ks, cs, np.zeros(0),
                     rtol=rtol, event_capacity=64 * periods)
    return r.y_end, r.mode_end


def _shoot(setup, u0, theta, omega, me, ks, cs, periods, rtol, tol, max_iter):
    sc = _scales(setup, omega)
    u = u0.copy()
    J = None
    res = math.inf
    for it in range(1, max_iter + 1):
        y1, _ = _map(setup, u, theta, omega, me, ks, cs, periods, rtol)
        r = (y1[:4] - u) / sc
        res = float(np.max(np.abs(r)))
        if res < tol and J is not None:
            return u, res, J, it, True
        J = np.empty((4, 4))
        for j in range(4):
            du = np.zeros(4)
            du[j] = 1e-6 * sc[j]
            yj, _ = _map(setup, u + du, theta, omega, me, ks, cs, periods, rtol)
            J[:, j] = ((yj[:4] - y1[:4]) / sc) / 1e-6
        if res < tol:
            return u, res, J, it, True
        try:
            step = np.linalg.solve(J - np.eye(4), -r)
        except np.linalg.LinAlgError:
            return u, res, J, it, False
        lam = 1.0
        for _ in range(8):
            un = u + lam * step * sc
            yn, _ = _map(setup, un, theta, omega, me, ks, cs, periods, rtol)
            rn = float(np.max(np.abs((yn[:4] - un) / sc)))
            if rn < res or lam < 0.02:
                break
            lam *= 0.5
        u = un
    return u, res, J, max_iter, False


def _verify(setup, u, theta, omega, me, ks, cs, periods, rtol, n_check=3, agree=1e-6):
    """Integrate n_check more orbits; successive boundary states must agree (scaled)."""
    sc = _scales(setup, omega)
    T = periods * TWO_PI / omega
    y0 = np.array([u[0], u[1], u[2], u[3], u[0], u[1]])
    r = run_segments(setup, y0, 1, np.array([0.0, n_check * T]), omega, theta, me, ks, cs,
                     np.arange(n_check + 1) * T, rtol=rtol, event_capacity=64 * n_check * periods)
    d = np.max(np.abs(np.diff(r.y[:, :4], axis=0)) / sc)
    return bool(d < agree and np.all(r.mode == 1)), float(d)


def periodic_orbit(machine: MachineParams = DD138, soil: SoilParams | None = None, *,
                   model: str = "3dof", frequency: float, eccentric_moment: float,
                   ks: float | None = None, cs: float | None = None, rtol: float = 1e-10,
                   tol: float = 1e-8, max_iter: int = 25, long_run_max: float = 200.0) -> PeriodicOrbit:
    """Periodic steady state for constant excitation (frequency Hz, m0e0 kg·m) and soil (ks, cs
    default to soil.ks/cs). See the module docstring for the method and its verification."""
    setup = ModelSetup(machine, soil, model)
    return _orbit(setup, frequency, eccentric_moment, ks, cs, rtol, tol, max_iter, long_run_max)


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
    last = None
    for periods in (1, 2):
        u, res, J, it, ok = _shoot(setup, u0, theta, omega, me, ks, cs, periods, rtol, tol, max_iter)
        if ok:
            fl = float(np.max(np.abs(np.linalg.eigvals(J)))) if J is not None else math.nan
            steady, _ = _verify(setup, u, theta, omega, me, ks, cs, periods, rtol)
            orbit = PeriodicOrbit(frequency, me, ks, cs, theta,
                                  np.array([u[0], u[1], u[2], u[3], u[0], u[1]]), periods,
                                  "shooting", res, fl, steady and fl < 1.0, it)
            if orbit.steady:
                return orbit
            last = orbit
        if setup.model == "2dof":
            break
    return _long_run(setup, u0, theta, omega, frequency, me, ks, cs, rtol, long_run_max) or last


def _long_run(setup, u0, theta, omega, frequency, me, ks, cs, rtol, t_max, agree=1e-6):
    """Fallback: integrate from the linear guess until successive 1- or 2-period states agree."""
    T = TWO_PI / omega
    sc = _scales(setup, omega)
    y = np.array([u0[0], u0[1], u0[2], u0[3], u0[0], u0[1]])
    mode = 1
    gap = np.zeros(1)
    chunk = 64
    prev = []
    t_done = 0.0
    while t_done < t_max:
        r = run_segments(setup, y, mode, np.array([0.0, chunk * T]), omega, theta, me, ks, cs,
                         np.arange(1, chunk + 1) * T, rtol=rtol, event_capacity=64 * chunk,
                         gap_state=gap)
        y, mode = r.y_end, r.mode_end
        t_done += chunk * T
        states = list(zip(r.y[:, :4], r.mode))
        prev.extend(states)
        for periods in (1, 2):
            if len(prev) > 2 * periods:
                a, ma = prev[-1]
                b, mb = prev[-1 - periods]
                c, mc = prev[-1 - 2 * periods]
                if ma == mb == mc == 1 and np.max(np.abs(a - b) / sc) < agree and \
                        np.max(np.abs(b - c) / sc) < agree:
                    return PeriodicOrbit(frequency, me, ks, cs, theta,
                                         np.array([a[0], a[1], a[2], a[3], a[0], a[1]]), periods,
                                         "long_run", float(np.max(np.abs(a - b) / sc)), math.nan,
                                         True, int(t_done / T))
        prev = prev[-4:]
    return None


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
    r = run_segments(setup, orbit.y_start, 1, np.array([0.0, T]), om, orbit.theta_start,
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
        t_lift = None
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
