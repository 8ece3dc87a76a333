"""Independent reference solution with SciPy: ``solve_ivp`` (DOP853) with terminal events.

A deliberately separate, plain-numpy restatement of paper Eqs. 1–7 (constant excitation),
used by tests and benchmarks to check the compiled event-locating kernel. Each contact phase
is a separate ``solve_ivp`` call ended by a terminal event (Fc = 0 falling in contact; gap
zs − zd = 0 falling when separated), then the bodies are split or merged (Eq. 7) and the
integration restarts. Slow (pure Python right-hand side) but straightforward.
z positive down, SI units.

The soil spring is restated here too (:func:`reference_soil_force`), not taken from
:mod:`.soil`: the curved-drum laws solve the paper's Eq. 10 (explicit in the force) for the
force at a given deflection with Brent's method, and the combined law applies the power-law
hardening as a deflection-dependent modulus E(z) = E (z/z0)^(k2−1) inside Eq. 10 — the
definition, rather than the kernel's equivalent closed form P = (z/z0)^(k2−1) P_L(z).
"""
from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from .machine import DD138, MachineParams
from .soil import SoilParams

__all__ = ["reference_trajectory", "reference_soil_force"]


def _eq10_stiffness(F: float, E: float, nu: float, L: float, R: float) -> float:
    """Paper Eq. 10: secant stiffness (N/m) of a rigid cylinder under force F (N) on (E, nu)."""
    b = math.sqrt(16.0 * R * (1.0 - nu * nu) * F / (math.pi * E * L))
    return math.pi * E * L / (2.0 * (1.0 - nu * nu) * (1.8864 + math.log(L / b)))


def _eq10_force(z: float, E: float, nu: float, L: float, R: float, W: float) -> float:
    """Force F (N) at deflection z > 0 (m): root of z − F / ks(F) = 0 (Brent, bracket grown)."""
    def g(F):
        return z - F / _eq10_stiffness(F, E, nu, L, R)

    hi = W
    while g(hi) > 0.0:
        hi *= 2.0
    lo = hi * 1e-12
    while g(lo) < 0.0:
        lo *= 1e-6
    return brentq(g, lo, hi, xtol=1e-300, rtol=1e-15, maxiter=500)


def reference_soil_force(soil: SoilParams, machine: MachineParams = DD138):
    """Soil spring force P(z) (N, compression > 0; z in m, down; odd in z) as a plain-Python
    callable, restated from the definitions of the laws (see the module docstring)."""
    ks, k2 = soil.ks, soil.k2
    W = (machine.drum_mass + machine.frame_mass + soil.ms_ratio * machine.drum_mass) * machine.gravity
    E, nu, L, R = soil.E, soil.nu, machine.drum_length, machine.drum_radius
    z0_drum = W / _eq10_stiffness(W, E, nu, L, R)   # static deflection of the curved drum

    def law(z):  # z > 0
        if soil.law == "linear":
            return ks * z
        if soil.law == "power":
            return W * (z / (W / ks)) ** k2
        if soil.law == "lundberg":
            return _eq10_force(z, E, nu, L, R, W)
        # lundberg+power: Eq. 10 with the modulus E (z / z0)^(k2 - 1)
        return _eq10_force(z, E * (z / z0_drum) ** (k2 - 1.0), nu, L, R, W)

    def P(z):
        z = float(z)
        if z == 0.0:
            return 0.0
        return law(z) if z > 0.0 else -law(-z)

    return P


def _phase_equations(machine, soil, frequency, eccentric_moment, theta0, frequency_rate,
                     tangential_force, hold_mount_damping):
    """Right-hand sides and event functions of the two phases for solve_ivp:
    (contact rhs of [zd, vd, zf, vf] (Eqs. 1–2), contact force Fc (Eq. 3), separated rhs of
    [zd, vd, zf, vf, zs, vs] (Eqs. 4–6), gap zs − zd); see :func:`reference_trajectory`."""
    md, mf, g = machine.drum_mass, machine.frame_mass, machine.gravity
    ms = soil.ms_ratio * md
    kdf = machine.mount_stiffness
    om0 = 2 * math.pi * frequency
    dom = 2 * math.pi * frequency_rate
    eta = machine.mount_loss_factor
    cs = soil.cs
    P = reference_soil_force(soil, machine)

    def fe(t):
        w = om0 + dom * t
        th = theta0 + om0 * t + 0.5 * dom * t * t
        return eccentric_moment * (w * w * math.sin(th) - (dom * math.cos(th) if tangential_force else 0.0))

    def cdf(t):
        return kdf * eta / (om0 if hold_mount_damping else om0 + dom * t)

    def contact_rhs(t, u):
        zd, vd, zf, vf = u
        fm = kdf * (zd - zf) + cdf(t) * (vd - vf)
        ad = (fe(t) + (md + ms) * g - P(zd) - cs * vd - fm) / (md + ms)
        return [vd, ad, vf, g + fm / mf]

    def contact_force(t, u):
        ad = contact_rhs(t, u)[1]
        return ms * ad - ms * g + P(u[0]) + cs * u[1]

    def sep_rhs(t, u):
        zd, vd, zf, vf, zs, vs = u
        fm = kdf * (zd - zf) + cdf(t) * (vd - vf)
        return [vd, (fe(t) - fm) / md + g, vf, g + fm / mf, vs, g - (P(zs) + cs * vs) / ms]

    def gap(t, u):
        return u[4] - u[0]

    return contact_rhs, contact_force, sep_rhs, gap


def reference_trajectory(machine: MachineParams = DD138, soil: SoilParams | None = None, *,
                         frequency: float, eccentric_moment: float, y0, t_end: float, t_eval,
                         theta0: float = 0.0, rtol: float = 1e-10, atol: float | None = None,
                         max_step: float = np.inf, frequency_rate: float = 0.0,
                         tangential_force: bool = True, hold_mount_damping: bool = False):
    """3DOF with loss of contact. Returns (t_eval, states (n, 6), contact (n,), event times,
    number of right-hand-side evaluations). y0 = [zd, vd, zf, vf, zs, vs]; contact at the start
    if zs == zd. ``max_step`` bounds the step so that short switching episodes cannot be
    stepped over (solve_ivp only tests events at step ends).

    ``frequency_rate`` (Hz/s): the eccentric speed ramps, f(t) = frequency + frequency_rate·t,
    θ(t) = θ0 + 2π (frequency·t + ½ frequency_rate·t²), and Fe = m0e0 (Ω² sin θ − Ω̇ cos θ)
    (the tangential term dropped with ``tangential_force=False``). The mount damping
    cdf = kdf η / Ω follows Ω(t), or stays at Ω(0) with ``hold_mount_damping``."""
    soil = SoilParams() if soil is None else soil
    md, ms = machine.drum_mass, soil.ms_ratio * machine.drum_mass
    contact_rhs, contact_force, sep_rhs, gap = _phase_equations(
        machine, soil, frequency, eccentric_moment, theta0, frequency_rate, tangential_force,
        hold_mount_damping)
    contact_force.terminal, contact_force.direction = True, -1
    gap.terminal, gap.direction = True, -1
    t_eval = np.asarray(t_eval, float)
    out = np.full((len(t_eval), 6), np.nan)
    contact = np.zeros(len(t_eval), bool)
    y = np.asarray(y0, float).copy()
    in_contact = abs(y[4] - y[0]) < 1e-15
    t = 0.0
    events = []
    nfev = 0
    sc = np.array([1e-3, 0.2, 1e-3, 0.2, 1e-3, 0.2])
    while t < t_end:
        mask = (t_eval >= t) & (t_eval <= t_end)
        if in_contact:
            u0 = y[:4]
            sol = solve_ivp(contact_rhs, (t, t_end), u0, method="DOP853", rtol=rtol,
                            atol=(atol if atol is not None else rtol * sc[:4]), events=contact_force,
                            dense_output=True, max_step=max_step)
        else:
            sol = solve_ivp(sep_rhs, (t, t_end), y, method="DOP853", rtol=rtol,
                            atol=(atol if atol is not None else rtol * sc), events=gap,
                            dense_output=True, max_step=max_step)
        nfev += sol.nfev
        t_stop = sol.t[-1]
        sel = mask & (t_eval <= t_stop)
        if np.any(sel):
            vals = sol.sol(t_eval[sel]).T
            if in_contact:
                vals = np.column_stack([vals, vals[:, 0], vals[:, 1]])
            out[sel] = vals
            contact[sel] = in_contact
        if sol.status == 1 and len(sol.t_events[0]):
            te = sol.t_events[0][0]
            ye = sol.y_events[0][0]
            events.append(te)
            if in_contact:
                y = np.array([ye[0], ye[1], ye[2], ye[3], ye[0], ye[1]])
                in_contact = False
            else:
                v = (ms * ye[5] + md * ye[1]) / (ms + md)
                z = 0.5 * (ye[0] + ye[4])
                y = np.array([z, v, ye[2], ye[3], z, v])
                in_contact = contact_force(te, y[:4]) > 0  # else: touch, stay separated
            t = te
        else:
            t = t_stop
            y = sol.y[:, -1] if not in_contact else np.concatenate([sol.y[:, -1], sol.y[:2, -1]])
            break
    return t_eval, out, contact, np.array(events), nfev
