"""Independent reference solution with SciPy: ``solve_ivp`` (DOP853) with terminal events.

A deliberately separate, plain-numpy restatement of paper Eqs. 1–7 (constant excitation),
used by tests and benchmarks to check the compiled event-locating kernel. Each contact phase
is a separate ``solve_ivp`` call ended by a terminal event (Fc = 0 falling in contact; gap
zs − zd = 0 falling when separated), then the bodies are split or merged (Eq. 7) and the
integration restarts. Slow (pure Python right-hand side) but straightforward.
z positive down, SI units.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from .machine import DD138, MachineParams
from .soil import SoilParams

__all__ = ["reference_trajectory"]


def reference_trajectory(machine: MachineParams = DD138, soil: SoilParams | None = None, *,
                         frequency: float, eccentric_moment: float, y0, t_end: float, t_eval,
                         theta0: float = 0.0, rtol: float = 1e-10, atol: float | None = None,
                         max_step: float = np.inf):
    """3DOF with loss of contact. Returns (t_eval, states (n, 6), contact (n,), event times,
    number of right-hand-side evaluations). y0 = [zd, vd, zf, vf, zs, vs]; contact at the start
    if zs == zd. ``max_step`` bounds the step so that short switching episodes cannot be
    stepped over (solve_ivp only tests events at step ends)."""
    soil = SoilParams() if soil is None else soil
    md, mf, g = machine.drum_mass, machine.frame_mass, machine.gravity
    ms = soil.ms_ratio * md
    kdf = machine.mount_stiffness
    om = 2 * math.pi * frequency
    cdf = kdf * machine.mount_loss_factor / om
    amp = eccentric_moment * om * om
    ks, cs = soil.ks, soil.cs

    def P(z):
        return soil.force(z, machine) if soil.law != "linear" else ks * z

    def fe(t):
        return amp * math.sin(theta0 + om * t)

    def contact_rhs(t, u):
        zd, vd, zf, vf = u
        fm = kdf * (zd - zf) + cdf * (vd - vf)
        ad = (fe(t) + (md + ms) * g - P(zd) - cs * vd - fm) / (md + ms)
        return [vd, ad, vf, g + fm / mf]

    def contact_force(t, u):
        ad = contact_rhs(t, u)[1]
        return ms * ad - ms * g + P(u[0]) + cs * u[1]

    def sep_rhs(t, u):
        zd, vd, zf, vf, zs, vs = u
        fm = kdf * (zd - zf) + cdf * (vd - vf)
        return [vd, (fe(t) - fm) / md + g, vf, g + fm / mf, vs, g - (P(zs) + cs * vs) / ms]

    def gap(t, u):
        return u[4] - u[0]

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
