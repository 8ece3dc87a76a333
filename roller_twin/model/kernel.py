"""Compiled core: equations of motion (paper Eqs. 1–9) and an event-locating DOP853 integrator.

State vector (physics convention, z positive DOWN, from each body's unloaded position):
``y = [zd, vd, zf, vf, zs, vs]`` (m, m/s) for drum, frame and soil mass. ``mode`` is 1 in
contact (zs = zd, vs = vd are carried along) and 0 during loss of contact.

Equations (md, mf, ms, kdf, cdf = kdf·η/Ω, soil spring P(z) from :mod:`.soil`, dashpot cs):

- contact (Eqs. 1–3):  (md+ms) z̈d = Fe + (md+ms) g − P(zd) − cs żd − Fm,
  mf z̈f = mf g + Fm,  Fc = ms z̈d − ms g + P(zd) + cs żd,
  with Fm = kdf (zd − zf) + cdf (żd − żf) and Fe = m0e0 Ω² sin θ.
- loss of contact (Eqs. 4–6): md z̈d = Fe − Fm + md g,  ms z̈s = ms g − P(zs) − cs żs.
  (ms = 0: massless soil relaxes, cs żs = −P(zs).)
- lift-off when Fc reaches 0; re-contact when zd reaches zs: the masses merge with momentum
  conserved, v = (ms vs + md vd)/(ms + md) (Eq. 7; positions already coincide at the located
  instant, Eq. 8 averaging is then immaterial). If the merged state still has Fc ≤ 0 the bodies
  only touch and stay separated (grazing). Fc = −μ (z̈s − z̈d)|sep with μ = md ms/(md+ms), so the
  two switching rules are consistent and cannot chatter.
- model 1 = 2DOF: drum+soil merged, always in contact (Fc is reported, may go negative).

Inputs on segments [tseg[i], tseg[i+1]): m0e0, ks, cs (and the Lundberg coefficients) are
constant; the eccentric speed ramps linearly, Ω(τ) = om[i] + dom[i] τ (τ = t − tseg[i]), so
θ(τ) = th[i] + om[i] τ + ½ dom[i] τ² with th[i] continuous across segments (computed by the
caller; frequency changes never jump the phase), and the eccentric force includes the
tangential term of a changing speed, Fe = m0e0 (Ω² sin θ − Ω̇ cos θ) (:func:`eccentric_force`;
dom = 0 gives the constant-speed force bit for bit). The hysteretic mount damping
cdf = kdf η / om[i] is held at the segment's start speed. Not modelled: the force of a
changing eccentric moment (−2 ṁ Ω cos θ − m̈ sin θ for m = m0e0(t), which depends on how the
adjustable eccentric moves its masses).

Integration: DOP853 (8th order, embedded 5th/3rd error estimate, 7th-order dense output) with
steps clipped to segment ends. After every accepted step the event function (Fc in contact,
gap zs − zd separated) is checked at the step end and — unless both ends are far from zero
relative to the change across the step — at 3 interior dense-output points, plus a golden-section
search for an interior minimum when a sampled value comes close to zero, so short dips are not
stepped over. The crossing is bracketed and refined by bisection on the dense output to
1e-13 s; the switch is applied on the side of the root where the new mode is consistent.
Right after a lift-off the gap grows like t³ and is below the interpolation noise, so
re-contact is armed only once the gap exceeds 100·rtol·z0 (z0 the static deflection; 1.2e-11 m
at rtol 1e-10) — or the drum penetrates the soil by more than that.

:func:`rk4_steps` is the paper's reference scheme (fixed-step RK4, switching tested at the
steps only) for comparison.
"""
from __future__ import annotations

import math

import numpy as np

from . import soil as _soil
from ._jit import drop_stale_cache, njit
from .dop853_tables import A as _A, B as _B, C as _C, D as _D, E3 as _E3, E5 as _E5
from .soil import soil_force

# the compiled integrator inlines soil_force: recompile when soil.py is newer than the cache
drop_stale_cache(__file__, [_soil.__file__])

# indices into the parameter vector p
P_MD, P_MF, P_MS, P_KDF, P_ETA, P_G, P_LAW, P_K2, P_W, P_MODEL, P_OMFLOOR, P_FSCALE, P_ZSCALE = range(13)
N_PARAMS = 13
EV_LIFTOFF, EV_IMPACT, EV_TOUCH = 1, 2, 3
NSUB = 4  # dense-output sub-samples per step for the event check
K_LIFT, K_TOUCH = EV_LIFTOFF, EV_TOUCH

_AA = np.ascontiguousarray(_A)
_BB = np.ascontiguousarray(_B)
_CC = np.ascontiguousarray(_C)
_DD = np.ascontiguousarray(_D)
_EE3 = np.ascontiguousarray(_E3)
_EE5 = np.ascontiguousarray(_E5)


@njit
def deriv(mode, y, fe, cdf, ks, cs, la, lc, p, dy):
    """Fill dy = dy/dt; return the contact force Fc (N, compression > 0; 0 when separated)."""
    md = p[0]
    mf = p[1]
    ms = p[2]
    kdf = p[3]
    g = p[5]
    law = int(p[6])
    k2 = p[7]
    W = p[8]
    zd = y[0]
    vd = y[1]
    fm = kdf * (y[0] - y[2]) + cdf * (y[1] - y[3])
    dy[0] = vd
    dy[2] = y[3]
    dy[3] = g + fm / mf
    if mode == 1:
        P, _k = soil_force(zd, law, ks, k2, W, la, lc)
        ad = (fe + (md + ms) * g - P - cs * vd - fm) / (md + ms)
        dy[1] = ad
        dy[4] = vd
        dy[5] = ad
        return ms * ad - ms * g + P + cs * vd
    dy[1] = (fe - fm) / md + g
    P, _k = soil_force(y[4], law, ks, k2, W, la, lc)
    if ms > 0.0:
        dy[4] = y[5]
        dy[5] = g - (P + cs * y[5]) / ms
    else:
        dy[4] = -P / cs
        dy[5] = 0.0
    return 0.0


@njit
def eccentric_force(me, om, dom, th0, tau):
    """Fe (N, down) at time tau (s) into a segment whose speed ramps linearly,
    Ω = om + dom·tau (rad/s, rad/s²), θ = th0 + om·tau + ½ dom·tau²:
    Fe = m0e0 (Ω² sin θ − Ω̇ cos θ) (the reaction of the eccentric mass's centripetal and
    tangential acceleration; θ = π/2 at the bottom)."""
    if dom == 0.0:
        return me * om * om * math.sin(th0 + tau * om)
    w = om + dom * tau
    th = th0 + tau * (om + 0.5 * dom * tau)
    return me * (w * w * math.sin(th) - dom * math.cos(th))


@njit
def _event_value(mode, y, fe, cdf, ks, cs, la, lc, p, work, gap_off):
    """Fc in contact; gap zs − zd (+ gap_off while re-contact is not yet armed) when separated."""
    if mode == 1:
        return deriv(1, y, fe, cdf, ks, cs, la, lc, p, work)
    return y[4] - y[0] + gap_off


@njit
def _merge(y, p):
    """Momentum-conserving merge of drum and soil (Eq. 7); positions averaged (Eq. 8)."""
    md = p[0]
    ms = p[2]
    z = 0.5 * (y[0] + y[4])
    v = (ms * y[5] + md * y[1]) / (ms + md)
    y[0] = z
    y[4] = z
    y[1] = v
    y[5] = v


@njit
def _make_consistent(mode, y, fe, cdf, ks, cs, la, lc, p, work, gap_off):
    """Apply the switching rules to a state; return (new mode, event kind or 0)."""
    if p[9] != 0.0:
        return 1, 0
    if mode == 1:
        fc = deriv(1, y, fe, cdf, ks, cs, la, lc, p, work)
        if fc <= 0.0:
            y[4] = y[0]
            y[5] = y[1]
            return 0, EV_LIFTOFF
        return 1, 0
    if y[4] - y[0] + gap_off < 0.0:
        _merge(y, p)
        fc = deriv(1, y, fe, cdf, ks, cs, la, lc, p, work)
        if fc > 0.0:
            return 1, EV_IMPACT
        return 0, EV_TOUCH
    return 0, 0


@njit
def _stages(s0, s1, mode, y, K, ytmp, work, t, hh, me, om, dom, th0, t0, cdf, ks, cs, la, lc, p):
    """DOP853 stages K[s0:s1] of the step t -> t + hh from y and the stages before them."""
    ny = K.shape[1]
    for s in range(s0, s1):
        for k in range(ny):
            acc = 0.0
            for j in range(s):
                acc += _AA[s, j] * K[j, k]
            ytmp[k] = y[k] + hh * acc
        ts = t + _CC[s] * hh
        fe = eccentric_force(me, om, dom, th0, ts - t0)
        deriv(mode, ytmp, fe, cdf, ks, cs, la, lc, p, work)
        for k in range(ny):
            K[s, k] = work[k]


@njit
def _dense_coefficients(mode, y, ynew, K, F, ytmp, work, t, hh, me, om, dom, th0, t0, cdf, ks, cs,
                        la, lc, p):
    """DOP853 dense output of the step t -> t + hh (y -> ynew, stages K[0:13]): the three
    extra stages K[13:16] and the interpolation coefficients F (7 x ny) for _dense_eval."""
    ny = ynew.shape[0]
    _stages(13, 16, mode, y, K, ytmp, work, t, hh, me, om, dom, th0, t0, cdf, ks, cs, la, lc, p)
    for k in range(ny):
        dlt = ynew[k] - y[k]
        F[0, k] = dlt
        F[1, k] = hh * K[0, k] - dlt
        F[2, k] = 2.0 * dlt - hh * (K[12, k] + K[0, k])
        for r in range(4):
            acc = 0.0
            for j in range(16):
                acc += _DD[r, j] * K[j, k]
            F[3 + r, k] = hh * acc


@njit
def _dense_eval(x, y0, F, out):
    n = y0.shape[0]
    for k in range(n):
        v = 0.0
        for i in range(7):
            v += F[6 - i, k]
            if i % 2 == 0:
                v *= x
            else:
                v *= 1.0 - x
        out[k] = v + y0[k]


@njit
def _write_output(io, mode, y, fe, cdf, ks, cs, la, lc, p, work, yout, aout, fcout, modeout):
    fc = deriv(mode, y, fe, cdf, ks, cs, la, lc, p, work)
    for k in range(6):
        yout[io, k] = y[k]
    aout[io, 0] = work[1]
    aout[io, 1] = work[3]
    aout[io, 2] = work[5]
    fcout[io] = fc
    modeout[io] = mode


@njit
def integrate(y, mode, tseg, om, dom, th, me, ks, cs, la, lc, p, atol, rtol, h0,
              tout, yout, aout, fcout, modeout, evt, evkind, max_steps, gapbuf):
    """Integrate across all segments; y is updated in place to the final state.

    Outputs (state, accelerations [z̈d, z̈f, z̈s], Fc, mode) at the sorted times ``tout``
    (within [tseg[0], tseg[-1]]); events (time, kind 1 lift-off / 2 impact / 3 touch) into
    ``evt``/``evkind`` up to their capacity. Returns (mode, n_events, status, h, n_steps,
    n_rejected); status 0 ok, 1 max_steps exceeded, 2 step size underflow, 3 non-finite state.

    gapbuf[0] (in/out) is the re-contact arming offset: right after a lift-off the gap is
    O(t³) and below the interpolation noise, so re-contact is only detected once the gap has
    exceeded gap_eps = 100·rtol·z0 (or the drum penetrates the soil by more than gap_eps).
    """
    n = om.shape[0]
    m = tout.shape[0]
    cap = evt.shape[0]
    ny = 6
    K = np.empty((16, ny))
    F = np.empty((7, ny))
    ynew = np.empty(ny)
    ytmp = np.empty(ny)
    work = np.empty(ny)
    f0 = np.empty(ny)
    gs = np.empty(NSUB + 1)
    io = 0
    nev = 0
    status = 0
    nsteps = 0
    nrej = 0
    h = h0
    is3 = p[9] == 0.0
    fscale = p[11]
    zscale = p[12]
    gap_eps = 100.0 * rtol * zscale
    gap_off = gapbuf[0]
    t = tseg[0]
    for i in range(n):
        t = tseg[i]
        tend = tseg[i + 1]
        omega = om[i]
        cdf = p[3] * p[4] / max(omega, p[10])
        mei = me[i]
        domi = dom[i]
        ksi = ks[i]
        csi = cs[i]
        lai = la[i]
        lci = lc[i]
        fe = eccentric_force(mei, omega, domi, th[i], 0.0)
        mode, kind = _make_consistent(mode, y, fe, cdf, ksi, csi, lai, lci, p, work, gap_off)
        if kind == K_LIFT or kind == K_TOUCH:
            gap_off = gap_eps
        if kind != 0:
            if nev < cap:
                evt[nev] = t
                evkind[nev] = kind
            nev += 1
        while io < m and tout[io] <= t:
            _write_output(io, mode, y, fe, cdf, ksi, csi, lai, lci, p, work, yout, aout, fcout, modeout)
            io += 1
        gscale = fscale if mode == 1 else zscale
        fe = eccentric_force(mei, omega, domi, th[i], 0.0)
        g0 = _event_value(mode, y, fe, cdf, ksi, csi, lai, lci, p, work, gap_off)
        deriv(mode, y, fe, cdf, ksi, csi, lai, lci, p, f0)
        while t < tend:
            if nsteps >= max_steps:
                return mode, nev, 1, h, nsteps, nrej
            clipped = False
            hh = h
            if t + hh >= tend or t + 1.000001 * hh >= tend:
                hh = tend - t
                clipped = True
            if hh <= 1e-14 * max(1.0, abs(t)):
                return mode, nev, 2, h, nsteps, nrej
            # ---- one DOP853 step -------------------------------------------------------
            for k in range(ny):
                K[0, k] = f0[k]
            _stages(1, 12, mode, y, K, ytmp, work, t, hh, mei, omega, domi, th[i], tseg[i], cdf,
                    ksi, csi, lai, lci, p)
            for k in range(ny):
                acc = 0.0
                for j in range(12):
                    acc += _BB[j] * K[j, k]
                ynew[k] = y[k] + hh * acc
            t1 = t + hh
            fe1 = eccentric_force(mei, omega, domi, th[i], t1 - tseg[i])
            deriv(mode, ynew, fe1, cdf, ksi, csi, lai, lci, p, work)
            for k in range(ny):
                K[12, k] = work[k]
            e5 = 0.0
            e3 = 0.0
            finite = True
            for k in range(ny):
                sc = atol[k] + rtol * max(abs(y[k]), abs(ynew[k]))
                a5 = 0.0
                a3 = 0.0
                for j in range(13):
                    a5 += _EE5[j] * K[j, k]
                    a3 += _EE3[j] * K[j, k]
                a5 /= sc
                a3 /= sc
                e5 += a5 * a5
                e3 += a3 * a3
                if not math.isfinite(ynew[k]):
                    finite = False
            if not finite:
                if hh < 1e-12:
                    return mode, nev, 3, h, nsteps, nrej
                h = 0.2 * hh
                nrej += 1
                continue
            if e5 == 0.0 and e3 == 0.0:
                errn = 0.0
            else:
                errn = hh * e5 / math.sqrt((e5 + 0.01 * e3) * ny)
            if errn > 1.0:
                h = hh * max(0.2, 0.9 * errn ** (-1.0 / 8.0))
                nrej += 1
                continue
            nsteps += 1
            # ---- accepted: events and outputs --------------------------------------------
            have_dense = False
            g1 = _event_value(mode, ynew, fe1, cdf, ksi, csi, lai, lci, p, work, gap_off) if is3 else 1.0
            xlo = 0.0
            xhi = -1.0
            if is3:
                if g1 <= 0.0:
                    xhi = 1.0
                    xlo = (NSUB - 1.0) / NSUB
                need_sub = min(g0, g1) < (4.0 * abs(g1 - g0) + 0.05 * gscale
                                          + (omega * hh) ** 2 * max(abs(g0), abs(g1)))
                if need_sub:
                    # dense-output coefficients (3 extra stages)
                    _dense_coefficients(mode, y, ynew, K, F, ytmp, work, t, hh, mei, omega, domi, th[i],
                                         tseg[i], cdf, ksi, csi, lai, lci, p)
                    have_dense = True
                    gmin = 1e300
                    jmin = -1
                    xprev = 0.0
                    gs[0] = g0
                    gs[NSUB] = g1
                    for j in range(1, NSUB):
                        x = j / NSUB
                        _dense_eval(x, y, F, ytmp)
                        fe = eccentric_force(mei, omega, domi, th[i], t + x * hh - tseg[i])
                        gv = _event_value(mode, ytmp, fe, cdf, ksi, csi, lai, lci, p, work, gap_off)
                        if gv <= 0.0:
                            xlo = xprev
                            xhi = x
                            break
                        gs[j] = gv
                        if gv < gmin:
                            gmin = gv
                            jmin = j
                        xprev = x
                    # only a sampled local minimum close to zero can hide a dip below it
                    if (xhi < 0.0 and jmin >= 1 and gmin < 0.05 * gscale
                            and gmin <= gs[jmin - 1] and gmin <= gs[jmin + 1]):
                        # golden-section search for an interior minimum near jmin
                        a = (jmin - 1) / NSUB
                        b = (jmin + 1) / NSUB
                        gr = 0.6180339887498949
                        c1 = b - gr * (b - a)
                        c2 = a + gr * (b - a)
                        _dense_eval(c1, y, F, ytmp)
                        fe = eccentric_force(mei, omega, domi, th[i], t + c1 * hh - tseg[i])
                        g_c1 = _event_value(mode, ytmp, fe, cdf, ksi, csi, lai, lci, p, work, gap_off)
                        _dense_eval(c2, y, F, ytmp)
                        fe = eccentric_force(mei, omega, domi, th[i], t + c2 * hh - tseg[i])
                        g_c2 = _event_value(mode, ytmp, fe, cdf, ksi, csi, lai, lci, p, work, gap_off)
                        for _it in range(40):
                            if g_c1 <= 0.0 or g_c2 <= 0.0:
                                break
                            if g_c1 < g_c2:
                                b = c2
                                c2 = c1
                                g_c2 = g_c1
                                c1 = b - gr * (b - a)
                                _dense_eval(c1, y, F, ytmp)
                                fe = eccentric_force(mei, omega, domi, th[i], t + c1 * hh - tseg[i])
                                g_c1 = _event_value(mode, ytmp, fe, cdf, ksi, csi, lai, lci, p, work, gap_off)
                            else:
                                a = c1
                                c1 = c2
                                g_c1 = g_c2
                                c2 = a + gr * (b - a)
                                _dense_eval(c2, y, F, ytmp)
                                fe = eccentric_force(mei, omega, domi, th[i], t + c2 * hh - tseg[i])
                                g_c2 = _event_value(mode, ytmp, fe, cdf, ksi, csi, lai, lci, p, work, gap_off)
                            if b - a < 1e-9:
                                break
                        if g_c1 <= 0.0:
                            xlo = (jmin - 1) / NSUB
                            xhi = c1
                        elif g_c2 <= 0.0:
                            xlo = (jmin - 1) / NSUB
                            xhi = c2
            if xhi > 0.0:
                if not have_dense:
                    # g1 <= 0 was found without sub-sampling; build the dense output now
                    _dense_coefficients(mode, y, ynew, K, F, ytmp, work, t, hh, mei, omega, domi, th[i],
                                         tseg[i], cdf, ksi, csi, lai, lci, p)
                    have_dense = True
                    xlo = 0.0
                # the lower end must have g > 0: step back through the sub-grid if needed
                # bisection to 1e-13 s
                for _it in range(200):
                    if (xhi - xlo) * hh <= 1e-13:
                        break
                    xm = 0.5 * (xlo + xhi)
                    _dense_eval(xm, y, F, ytmp)
                    fe = eccentric_force(mei, omega, domi, th[i], t + xm * hh - tseg[i])
                    gv = _event_value(mode, ytmp, fe, cdf, ksi, csi, lai, lci, p, work, gap_off)
                    if gv <= 0.0:
                        xhi = xm
                    else:
                        xlo = xm
                te = t + xhi * hh
                # outputs strictly before the event
                while io < m and tout[io] < te:
                    x = (tout[io] - t) / hh
                    _dense_eval(x, y, F, ytmp)
                    fe = eccentric_force(mei, omega, domi, th[i], tout[io] - tseg[i])
                    _write_output(io, mode, ytmp, fe, cdf, ksi, csi, lai, lci, p, work,
                                  yout, aout, fcout, modeout)
                    io += 1
                if xhi >= 1.0:
                    for k in range(ny):
                        y[k] = ynew[k]
                else:
                    _dense_eval(xhi, y, F, ytmp)
                    for k in range(ny):
                        y[k] = ytmp[k]
                t = te
                if xhi >= 1.0 and clipped:
                    t = tend
                fe = eccentric_force(mei, omega, domi, th[i], t - tseg[i])
                if mode == 1:
                    # lift-off: the soil leaves with the drum
                    y[4] = y[0]
                    y[5] = y[1]
                    mode = 0
                    kind = EV_LIFTOFF
                    gap_off = gap_eps
                else:
                    _merge(y, p)
                    fc = deriv(1, y, fe, cdf, ksi, csi, lai, lci, p, work)
                    if fc > 0.0:
                        mode = 1
                        kind = EV_IMPACT
                    else:
                        kind = EV_TOUCH
                        gap_off = gap_eps
                if nev < cap:
                    evt[nev] = t
                    evkind[nev] = kind
                nev += 1
                gscale = fscale if mode == 1 else zscale
                g0 = _event_value(mode, y, fe, cdf, ksi, csi, lai, lci, p, work, gap_off)
                if mode == 0 and g0 <= 0.0:
                    g0 = 0.0
                deriv(mode, y, fe, cdf, ksi, csi, lai, lci, p, f0)
                if xhi < 1.0 and not clipped:
                    h = max(hh * xhi, hh * 0.25)
                continue
            # ---- no event in this step ---------------------------------------------------
            while io < m and tout[io] < t1:
                if not have_dense:
                    _dense_coefficients(mode, y, ynew, K, F, ytmp, work, t, hh, mei, omega, domi, th[i],
                                         tseg[i], cdf, ksi, csi, lai, lci, p)
                    have_dense = True
                x = (tout[io] - t) / hh
                _dense_eval(x, y, F, ytmp)
                fe = eccentric_force(mei, omega, domi, th[i], tout[io] - tseg[i])
                _write_output(io, mode, ytmp, fe, cdf, ksi, csi, lai, lci, p, work,
                              yout, aout, fcout, modeout)
                io += 1
            for k in range(ny):
                y[k] = ynew[k]
                f0[k] = K[12, k]
            g0 = g1
            if mode == 0 and gap_off > 0.0 and y[4] - y[0] > gap_eps:
                gap_off = 0.0
                g0 = y[4] - y[0]
            t = tend if clipped else t1
            if errn == 0.0:
                fac = 10.0
            else:
                fac = min(10.0, 0.9 * errn ** (-1.0 / 8.0))
            if clipped:
                h = max(h, hh * fac)
            else:
                h = hh * fac
    # outputs at the very end
    if n > 0:
        i = n - 1
        omega = om[i]
        cdf = p[3] * p[4] / max(omega, p[10])
        fe = eccentric_force(me[i], omega, dom[i], th[i], t - tseg[i])
        while io < m:
            _write_output(io, mode, y, fe, cdf, ks[i], cs[i], la[i], lc[i], p, work,
                          yout, aout, fcout, modeout)
            io += 1
    gapbuf[0] = gap_off
    return mode, nev, status, h, nsteps, nrej


@njit
def rk4_steps(y, mode, dt, om, dom, th, me, ks, cs, la, lc, p, yout, aout, fcout, modeout):
    """The paper's scheme: classical RK4 with fixed step dt, one step per input interval
    (inputs om = Ω at the step start, dom = Ω̇, th = θ at the step start, me, ks, cs, la, lc
    per step; Fe from :func:`eccentric_force`). Switching is tested only
    at step starts (lift-off when Fc ≤ 0; re-contact when zd ≥ zs, merged by Eqs. 7–8), so
    switching instants are quantised to dt. Output row k = state at the start of step k
    (len(om) rows); y is updated to the state after the last step. Returns the final mode."""
    n = om.shape[0]
    k1 = np.empty(6)
    k2 = np.empty(6)
    k3 = np.empty(6)
    k4 = np.empty(6)
    yt = np.empty(6)
    work = np.empty(6)
    for step in range(n + 1):
        i = min(step, n - 1)
        omega = om[i]
        cdf = p[3] * p[4] / max(omega, p[10])
        mei = me[i]
        domi = dom[i]
        th0 = th[i]
        fe = eccentric_force(mei, omega, domi, th0, 0.0 if step < n else dt)
        if p[9] == 0.0:
            if mode == 1:
                if deriv(1, y, fe, cdf, ks[i], cs[i], la[i], lc[i], p, work) <= 0.0:
                    mode = 0
                    y[4] = y[0]
                    y[5] = y[1]
            elif y[0] >= y[4]:
                _merge(y, p)
                mode = 1
        if step == n:
            break
        _write_output(step, mode, y, fe, cdf, ks[i], cs[i], la[i], lc[i], p, work, yout, aout,
                      fcout, modeout)
        deriv(mode, y, fe, cdf, ks[i], cs[i], la[i], lc[i], p, k1)
        for k in range(6):
            yt[k] = y[k] + 0.5 * dt * k1[k]
        fe = eccentric_force(mei, omega, domi, th0, 0.5 * dt)
        deriv(mode, yt, fe, cdf, ks[i], cs[i], la[i], lc[i], p, k2)
        for k in range(6):
            yt[k] = y[k] + 0.5 * dt * k2[k]
        deriv(mode, yt, fe, cdf, ks[i], cs[i], la[i], lc[i], p, k3)
        for k in range(6):
            yt[k] = y[k] + dt * k3[k]
        fe = eccentric_force(mei, omega, domi, th0, dt)
        deriv(mode, yt, fe, cdf, ks[i], cs[i], la[i], lc[i], p, k4)
        for k in range(6):
            y[k] += dt * (k1[k] + 2.0 * k2[k] + 2.0 * k3[k] + k4[k]) / 6.0
    return mode
