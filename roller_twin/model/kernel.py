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

Integration, in the shape of SciPy's ``OdeSolver``: :func:`dop853_step` makes one accepted
DOP853 step (8th order, embedded 5th/3rd error estimate; steps clipped to segment ends),
:func:`dense_coefficients` / :func:`dense_state` give its 7th-order dense output, and
:func:`locate_event` finds the first zero of the event function g on the step (g = Fc in
contact, the gap zs − zd when separated; one locator for both kinds). :func:`integrate` is the
outer loop: it runs the segments, applies the switching rules at located events and writes the
outputs. Event search: g is checked at the step end and — unless both ends are far from zero
relative to the change across the step — at NSUB − 1 interior dense-output points, plus a
golden-section search for an interior minimum when a sampled value comes close to zero, so
short dips are not stepped over; the first crossing is bracketed and refined by bisection on
the dense output to 1e-13 s, and the switch is applied on the side of the root where the new
mode is consistent. Right after a lift-off the gap grows like t³ and is below the interpolation
noise, so re-contact is armed only once the gap exceeds 100·rtol·z0 (z0 the static deflection;
1.2e-11 m at rtol 1e-10) — or the drum penetrates the soil by more than that.

:func:`rk4_steps` is the paper's reference scheme (fixed-step RK4, switching tested at the
steps only) for comparison.
"""
from __future__ import annotations

import math
from collections import namedtuple

import numpy as np

from . import soil as _soil
from ._jit import drop_stale_cache, njit
from .dop853_tables import A as _A, B as _B, C as _C, D as _D, E3 as _E3, E5 as _E5
from .soil import soil_force

# the compiled integrator inlines soil_force: recompile when soil.py is newer than the cache
drop_stale_cache(__file__, [_soil.__file__])

# indices into the parameter vector p (filled by segments.ModelSetup)
P_MD, P_MF, P_MS, P_KDF, P_ETA, P_G, P_LAW, P_K2, P_W, P_MODEL, P_OMFLOOR, P_FSCALE, P_ZSCALE = range(13)
N_PARAMS = 13
# indices into the state vector y and the acceleration output
Y_ZD, Y_VD, Y_ZF, Y_VF, Y_ZS, Y_VS = range(6)
N_STATE = 6
A_DRUM, A_FRAME, A_SOIL = range(3)
# models (p[P_MODEL]), modes, event kinds, integrate() status codes
MODEL_3DOF, MODEL_2DOF = 0, 1
SEPARATED, CONTACT = 0, 1
EV_LIFTOFF, EV_IMPACT, EV_TOUCH = 1, 2, 3
ST_OK, ST_MAX_STEPS, ST_UNDERFLOW, ST_NONFINITE = 0, 1, 2, 3
NSUB = 4  # dense-output sub-samples per step for the event check
GOLDEN = 0.6180339887498949  # (√5 − 1)/2
T_RESOLUTION = 1e-13  # s: event times are bisected to this

# The per-stage and per-event-sample functions are inlined into their callers at numba's IR
# level: LLVM alone leaves deriv() and its callers as calls, which doubles the run time.
_HOT = "always"

_AA = np.ascontiguousarray(_A)
_BB = np.ascontiguousarray(_B)
_CC = np.ascontiguousarray(_C)
_DD = np.ascontiguousarray(_D)
_EE3 = np.ascontiguousarray(_E3)
_EE5 = np.ascontiguousarray(_E5)

Segment = namedtuple("Segment", "t0 me om dom th0 cdf ks cs la lc")
Segment.__doc__ = """Inputs constant on one segment starting at t0 (s): m0e0 me (kg·m), Ω = om + dom·τ
(rad/s, rad/s²), θ0 th0 (rad), mount damping cdf (N·s/m), soil ks, cs, Lundberg la, lc."""
EventFunction = namedtuple("EventFunction", "mode gap_off scale")
EventFunction.__doc__ = """The event function g of one mode: Fc in contact, the gap (+ gap_off while
re-contact is not armed) when separated; scale = the size of g (W or z0) for the dip search."""
# Only scalars go into these tuples: numba reference-counts an array each time it is taken out
# of a tuple (in the per-step helpers that makes the run ~10 % slower). Arrays are passed as
# arguments: the stages K (16 x ny), dense coefficients F (7 x ny), the step's end state ynew,
# a trial state ytmp, a derivative dy, the event samples gs.


@njit(inline=_HOT)
def deriv(mode, y, fe, cdf, ks, cs, la, lc, p, dy):
    """Fill dy = dy/dt; return the contact force Fc (N, compression > 0; 0 when separated)."""
    md = p[P_MD]
    mf = p[P_MF]
    ms = p[P_MS]
    g = p[P_G]
    zd = y[Y_ZD]
    vd = y[Y_VD]
    fm = p[P_KDF] * (zd - y[Y_ZF]) + cdf * (vd - y[Y_VF])
    dy[Y_ZD] = vd
    dy[Y_ZF] = y[Y_VF]
    dy[Y_VF] = g + fm / mf
    law = int(p[P_LAW])
    if mode == CONTACT:
        P, _k = soil_force(zd, law, ks, p[P_K2], p[P_W], la, lc)
        ad = (fe + (md + ms) * g - P - cs * vd - fm) / (md + ms)
        dy[Y_VD] = ad
        dy[Y_ZS] = vd
        dy[Y_VS] = ad
        return ms * ad - ms * g + P + cs * vd
    dy[Y_VD] = (fe - fm) / md + g
    P, _k = soil_force(y[Y_ZS], law, ks, p[P_K2], p[P_W], la, lc)
    if ms > 0.0:
        dy[Y_ZS] = y[Y_VS]
        dy[Y_VS] = g - (P + cs * y[Y_VS]) / ms
    else:
        dy[Y_ZS] = -P / cs
        dy[Y_VS] = 0.0
    return 0.0


@njit(inline=_HOT)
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
def segment_inputs(t0, i, om, dom, th, me, ks, cs, la, lc, p):
    """The :data:`Segment` of row i of the per-segment input arrays, starting at t0 (s); the
    hysteretic mount damping cdf = kdf η / max(Ω, Ω_floor) is held at the start speed."""
    omega = om[i]
    cdf = p[P_KDF] * p[P_ETA] / max(omega, p[P_OMFLOOR])
    return Segment(t0, me[i], omega, dom[i], th[i], cdf, ks[i], cs[i], la[i], lc[i])


@njit(inline=_HOT)
def rhs(mode, seg, p, t, y, dy):
    """dy/dt at time t (s, on the segment's clock) into dy; returns Fc (:func:`deriv`)."""
    fe = eccentric_force(seg.me, seg.om, seg.dom, seg.th0, t - seg.t0)
    return deriv(mode, y, fe, seg.cdf, seg.ks, seg.cs, seg.la, seg.lc, p, dy)


# ------------------------------------------------------------------------ switching rules
@njit
def _merge(y, p):
    """Momentum-conserving merge of drum and soil (Eq. 7); positions averaged (Eq. 8)."""
    md = p[P_MD]
    ms = p[P_MS]
    z = 0.5 * (y[Y_ZD] + y[Y_ZS])
    v = (ms * y[Y_VS] + md * y[Y_VD]) / (ms + md)
    y[Y_ZD] = z
    y[Y_ZS] = z
    y[Y_VD] = v
    y[Y_VS] = v


@njit
def _lift_off(y):
    """The soil leaves with the drum: zs = zd, vs = vd."""
    y[Y_ZS] = y[Y_ZD]
    y[Y_VS] = y[Y_VD]


@njit
def _recontact(seg, p, t, y, dy):
    """Merge drum and soil; (mode, kind): an impact when the merged Fc > 0, else a touch
    (the bodies only graze and stay separated)."""
    _merge(y, p)
    if rhs(CONTACT, seg, p, t, y, dy) > 0.0:
        return CONTACT, EV_IMPACT
    return SEPARATED, EV_TOUCH


@njit
def _switch(mode, seg, p, t, y, dy):
    """Apply the switch at a located event; returns (new mode, event kind)."""
    if mode == CONTACT:
        _lift_off(y)
        return SEPARATED, EV_LIFTOFF
    return _recontact(seg, p, t, y, dy)


@njit
def _make_consistent(mode, seg, p, t, y, dy, gap_off):
    """Apply the switching rules to a state (at a segment start); (new mode, event kind or 0)."""
    if p[P_MODEL] != MODEL_3DOF:
        return CONTACT, 0
    if mode == CONTACT:
        if rhs(CONTACT, seg, p, t, y, dy) <= 0.0:
            _lift_off(y)
            return SEPARATED, EV_LIFTOFF
        return CONTACT, 0
    if y[Y_ZS] - y[Y_ZD] + gap_off < 0.0:
        return _recontact(seg, p, t, y, dy)
    return SEPARATED, 0


@njit
def _armed_offset(kind, gap_off, gap_eps):
    """The re-contact arming offset after an event: disarmed (gap_eps) after a lift-off or a
    touch, as the gap then starts from zero below the interpolation noise."""
    if kind == EV_LIFTOFF or kind == EV_TOUCH:
        return gap_eps
    return gap_off


# ------------------------------------------------------------------------ DOP853 step
@njit(inline=_HOT)
def _stages(s0, s1, mode, seg, p, t, hh, y, K, ytmp, dy):
    """DOP853 stages K[s0:s1] of the step t -> t + hh from y and the stages before them."""
    ny = K.shape[1]
    for s in range(s0, s1):
        for k in range(ny):
            acc = 0.0
            for j in range(s):
                acc += _AA[s, j] * K[j, k]
            ytmp[k] = y[k] + hh * acc
        rhs(mode, seg, p, t + _CC[s] * hh, ytmp, dy)
        for k in range(ny):
            K[s, k] = dy[k]


@njit(inline=_HOT)
def _attempt(mode, seg, p, t, hh, y, f0, atol, rtol, K, ynew, ytmp, dy):
    """One DOP853 step t -> t + hh from y (f0 = f(t, y)): ynew, stages K[0:13]
    (K[12] = f(t + hh, ynew)). Returns (error norm, ynew finite, Fc at ynew); the norm is
    Hairer's combined 5th/3rd-order estimate (accept when <= 1)."""
    ny = y.shape[0]
    for k in range(ny):
        K[0, k] = f0[k]
    _stages(1, 12, mode, seg, p, t, hh, y, K, ytmp, dy)
    for k in range(ny):
        acc = 0.0
        for j in range(12):
            acc += _BB[j] * K[j, k]
        ynew[k] = y[k] + hh * acc
    fc_new = rhs(mode, seg, p, t + hh, ynew, dy)
    e5 = 0.0
    e3 = 0.0
    finite = True
    for k in range(ny):
        K[12, k] = dy[k]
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
    if e5 == 0.0 and e3 == 0.0:
        return 0.0, finite, fc_new
    return hh * e5 / math.sqrt((e5 + 0.01 * e3) * ny), finite, fc_new


@njit(inline=_HOT)
def dop853_step(mode, seg, p, t, tend, y, f0, h, atol, rtol, K, ynew, ytmp, dy):
    """One accepted DOP853 step from t with proposed size h, clipped to end at tend (a step
    within 1e-6·h of tend is stretched to it); a rejected attempt is retried smaller.

    Returns (status, hh taken, next proposal h, error norm, clipped, rejections, Fc at the
    end); the end state is ynew, its derivative K[12]. Status ST_OK, ST_UNDERFLOW (the
    step became < 1e-14 of t) or ST_NONFINITE (a non-finite state at a step < 1e-12 s)."""
    nrej = 0
    while True:
        hh = h
        clipped = t + 1.000001 * hh >= tend
        if clipped:
            hh = tend - t
        if hh <= 1e-14 * max(1.0, abs(t)):
            return ST_UNDERFLOW, hh, h, 0.0, clipped, nrej, 0.0
        errn, finite, fc_new = _attempt(mode, seg, p, t, hh, y, f0, atol, rtol, K, ynew, ytmp, dy)
        if not finite:
            if hh < 1e-12:
                return ST_NONFINITE, hh, h, errn, clipped, nrej, fc_new
            h = 0.2 * hh
        elif errn > 1.0:
            h = hh * max(0.2, 0.9 * errn ** (-1.0 / 8.0))
        else:
            return ST_OK, hh, h, errn, clipped, nrej, fc_new
        nrej += 1


@njit
def _next_step_size(h, hh, errn, clipped):
    """Step size after an accepted step of hh with error norm errn (growth at most 10×; a step
    clipped to a segment end does not shrink the proposal)."""
    fac = 10.0 if errn == 0.0 else min(10.0, 0.9 * errn ** (-1.0 / 8.0))
    if clipped:
        return max(h, hh * fac)
    return hh * fac


# ------------------------------------------------------------------------ dense output
@njit
def dense_coefficients(mode, seg, p, t, hh, y, ynew, K, F, ytmp, dy):
    """DOP853 dense output of the step t -> t + hh (y -> ynew, stages K[0:13]): the three
    extra stages K[13:16] and the interpolation coefficients F (7 x ny) for dense_state."""
    _stages(13, 16, mode, seg, p, t, hh, y, K, ytmp, dy)
    for k in range(y.shape[0]):
        dlt = ynew[k] - y[k]
        F[0, k] = dlt
        F[1, k] = hh * K[0, k] - dlt
        F[2, k] = 2.0 * dlt - hh * (K[12, k] + K[0, k])
        for r in range(4):
            acc = 0.0
            for j in range(16):
                acc += _DD[r, j] * K[j, k]
            F[3 + r, k] = hh * acc


@njit(inline=_HOT)
def dense_state(x, y0, F, out):
    """The state at the fraction x (0 <= x <= 1) of the step from y0 with dense coefficients F,
    into out."""
    for k in range(y0.shape[0]):
        v = 0.0
        for i in range(7):
            v += F[6 - i, k]
            if i % 2 == 0:
                v *= x
            else:
                v *= 1.0 - x
        out[k] = v + y0[k]


# ------------------------------------------------------------------------ events
@njit(inline=_HOT)
def event_value(g, seg, p, t, y, dy):
    """The event function at time t, state y: Fc in contact, gap zs − zd (+ offset) separated."""
    if g.mode == CONTACT:
        return rhs(CONTACT, seg, p, t, y, dy)
    return y[Y_ZS] - y[Y_ZD] + g.gap_off


@njit(inline=_HOT)
def _g_at(g, seg, p, t, hh, y0, F, x, ytmp, dy):
    """The event function at the fraction x of the step t -> t + hh, on its dense output."""
    dense_state(x, y0, F, ytmp)
    return event_value(g, seg, p, t + x * hh, ytmp, dy)


@njit
def may_cross(g0, g1, scale, om_h):
    """Whether g can reach 0 inside a step with end values g0, g1 (om_h = Ω·step, the phase
    advance): false only when both ends are far from zero relative to the change across the
    step and the curvature an excitation cycle can add."""
    return min(g0, g1) < 4.0 * abs(g1 - g0) + 0.05 * scale + om_h * om_h * max(abs(g0), abs(g1))


@njit
def _golden_dip(g, seg, p, t, hh, y0, F, a, b, ytmp, dy):
    """Golden-section search on [a, b] for the minimum of g, stopped as soon as g <= 0:
    (a, x) with g(x) <= 0 — a bracket whose lower end has g > 0 — or (0, -1) if g stays > 0."""
    a0 = a
    c1 = b - GOLDEN * (b - a)
    c2 = a + GOLDEN * (b - a)
    g1 = _g_at(g, seg, p, t, hh, y0, F, c1, ytmp, dy)
    g2 = _g_at(g, seg, p, t, hh, y0, F, c2, ytmp, dy)
    for _it in range(40):
        if g1 <= 0.0 or g2 <= 0.0:
            break
        if g1 < g2:
            b, c2, g2 = c2, c1, g1
            c1 = b - GOLDEN * (b - a)
            g1 = _g_at(g, seg, p, t, hh, y0, F, c1, ytmp, dy)
        else:
            a, c1, g1 = c1, c2, g2
            c2 = a + GOLDEN * (b - a)
            g2 = _g_at(g, seg, p, t, hh, y0, F, c2, ytmp, dy)
        if b - a < 1e-9:
            break
    if g1 <= 0.0:
        return a0, c1
    if g2 <= 0.0:
        return a0, c2
    return 0.0, -1.0


@njit
def _bracket(g, seg, p, t, hh, y0, F, g0, g1, ytmp, dy, gs):
    """(xlo, xhi): step fractions with g(xlo) > 0 >= g(xhi) around the first zero, from
    NSUB − 1 interior samples (and a golden-section search at a sampled minimum close to
    zero); xhi = -1 when no zero is found."""
    xlo = 0.0
    xhi = -1.0
    if g1 <= 0.0:
        xlo = (NSUB - 1.0) / NSUB
        xhi = 1.0
    gs[0] = g0
    gs[NSUB] = g1
    gmin = 1e300
    jmin = -1
    xprev = 0.0
    for j in range(1, NSUB):
        x = j / NSUB
        gv = _g_at(g, seg, p, t, hh, y0, F, x, ytmp, dy)
        if gv <= 0.0:
            return xprev, x
        gs[j] = gv
        if gv < gmin:
            gmin = gv
            jmin = j
        xprev = x
    # only a sampled local minimum close to zero can hide a dip below it
    if (xhi < 0.0 and jmin >= 1 and gmin < 0.05 * g.scale
            and gmin <= gs[jmin - 1] and gmin <= gs[jmin + 1]):
        return _golden_dip(g, seg, p, t, hh, y0, F, (jmin - 1) / NSUB, (jmin + 1) / NSUB, ytmp, dy)
    return xlo, xhi


@njit
def _bisect(g, seg, p, t, hh, y0, F, xlo, xhi, ytmp, dy):
    """Bisection of the bracket g(xlo) > 0 >= g(xhi) to T_RESOLUTION; returns the upper end."""
    for _it in range(200):
        if (xhi - xlo) * hh <= T_RESOLUTION:
            break
        xm = 0.5 * (xlo + xhi)
        if _g_at(g, seg, p, t, hh, y0, F, xm, ytmp, dy) <= 0.0:
            xhi = xm
        else:
            xlo = xm
    return xhi


@njit
def locate_event(g, seg, p, t, hh, y0, F, g0, g1, ytmp, dy, gs):
    """The first zero of the event function g on the step t -> t + hh with dense output
    (y0, F) and end values g0 > 0, g1: the step fraction x in (0, 1] of the switch
    (g(x) <= 0, g > 0 less than T_RESOLUTION before it), or -1.0 when g stays positive."""
    xlo, xhi = _bracket(g, seg, p, t, hh, y0, F, g0, g1, ytmp, dy, gs)
    if xhi < 0.0:
        return -1.0
    return _bisect(g, seg, p, t, hh, y0, F, xlo, xhi, ytmp, dy)


# ------------------------------------------------------------------------ output
@njit
def _put_row(yout, aout, fcout, modeout, io, mode, y, f, fc):
    """Row io of the outputs: state y, the accelerations of its derivative f, Fc and the mode."""
    for k in range(N_STATE):
        yout[io, k] = y[k]
    aout[io, A_DRUM] = f[Y_VD]
    aout[io, A_FRAME] = f[Y_VF]
    aout[io, A_SOIL] = f[Y_VS]
    fcout[io] = fc
    modeout[io] = mode


@njit
def _write_output(yout, aout, fcout, modeout, io, mode, seg, p, t, y, dy):
    """Row io of the outputs: state y at time t, its accelerations, Fc and the mode."""
    fc = rhs(mode, seg, p, t, y, dy)
    _put_row(yout, aout, fcout, modeout, io, mode, y, dy, fc)


@njit
def _emit_known(tout, yout, aout, fcout, modeout, io, t_last, mode, y, f, fc):
    """Outputs at the times tout[io:] <= t_last from the state y with its derivative f and
    contact force fc already evaluated; returns the next io."""
    while io < tout.shape[0] and tout[io] <= t_last:
        _put_row(yout, aout, fcout, modeout, io, mode, y, f, fc)
        io += 1
    return io


@njit
def _emit_state(tout, yout, aout, fcout, modeout, io, t_last, mode, seg, p, t, y, dy):
    """Outputs at the times tout[io:] <= t_last from the state y at time t (its derivative
    evaluated once); returns the next io."""
    if io >= tout.shape[0] or tout[io] > t_last:
        return io
    fc = rhs(mode, seg, p, t, y, dy)
    return _emit_known(tout, yout, aout, fcout, modeout, io, t_last, mode, y, dy, fc)


@njit
def _emit_dense(tout, yout, aout, fcout, modeout, io, t_stop, mode, seg, p, t, hh, y, ynew, K, F,
                have_dense, ytmp, dy):
    """Outputs at the times tout[io:] < t_stop inside the step t -> t + hh, from its dense
    output (built here if it is not yet); returns the next io."""
    if io < tout.shape[0] and tout[io] < t_stop and not have_dense:
        dense_coefficients(mode, seg, p, t, hh, y, ynew, K, F, ytmp, dy)
    while io < tout.shape[0] and tout[io] < t_stop:
        dense_state((tout[io] - t) / hh, y, F, ytmp)
        _write_output(yout, aout, fcout, modeout, io, mode, seg, p, tout[io], ytmp, dy)
        io += 1
    return io


@njit
def _copy(src, dst):
    """dst[:] = src, as a loop (a slice assignment costs more for 6 numbers)."""
    for k in range(src.shape[0]):
        dst[k] = src[k]


@njit
def _record_event(evt, evkind, nev, t, kind):
    """Store event number nev (time, kind) while there is room; returns the new count."""
    if nev < evt.shape[0]:
        evt[nev] = t
        evkind[nev] = kind
    return nev + 1


@njit
def _event_sides(evs, nev, col, mode, seg, p, t, y, dy):
    """Row nev of ``evs``, columns col .. col + 2: the drum velocity and the drum and frame
    accelerations of state y at time t in ``mode`` (dy: scratch)."""
    rhs(mode, seg, p, t, y, dy)
    evs[nev, col] = y[Y_VD]
    evs[nev, col + 1] = dy[Y_VD]
    evs[nev, col + 2] = dy[Y_VF]


@njit
def _switch_recorded(mode, seg, p, t, y, dy, gap_off, gap_eps, evt, evkind, evs, nev):
    """The switch at a located event (:func:`_switch`), recorded with its two sides; returns
    (new mode, re-contact arming offset, event count)."""
    keep = nev < evs.shape[0]
    if keep:
        _event_sides(evs, nev, 0, mode, seg, p, t, y, dy)
    mode, kind = _switch(mode, seg, p, t, y, dy)
    if keep:
        _event_sides(evs, nev, 3, mode, seg, p, t, y, dy)
    return mode, _armed_offset(kind, gap_off, gap_eps), _record_event(evt, evkind, nev, t, kind)


@njit
def _start_recorded(mode, seg, p, t, y, f0, dy, ytmp, gap_off, gap_eps, evt, evkind, evs, nev):
    """:func:`_start_segment` with a switch it applies recorded (its two sides, ytmp: scratch);
    returns (mode, event kind or 0, Fc at t, re-contact arming offset, event count)."""
    mode_before = mode
    keep = nev < evs.shape[0]
    if keep:
        _copy(y, ytmp)
    mode, kind, fc0 = _start_segment(mode, seg, p, t, y, f0, dy, gap_off)
    if kind != 0:
        gap_off = _armed_offset(kind, gap_off, gap_eps)
        if keep:
            _event_sides(evs, nev, 0, mode_before, seg, p, t, ytmp, dy)
            _event_sides(evs, nev, 3, mode, seg, p, t, y, dy)
        nev = _record_event(evt, evkind, nev, t, kind)
    return mode, kind, fc0, gap_off, nev


@njit
def _g_start(mode, gap_off, y, fc):
    """The event function value g0 at a (re)start of the stepping (Fc = fc in contact)."""
    if mode == CONTACT:
        return fc
    return max(y[Y_ZS] - y[Y_ZD] + gap_off, 0.0)


@njit
def _restart(mode, seg, p, gap_off, t, y, f0, dy):
    """f0 = f(t, y) and the event function value g0 at a (re)start of the stepping."""
    return _g_start(mode, gap_off, y, rhs(mode, seg, p, t, y, f0))


@njit
def _start_segment(mode, seg, p, t, y, f0, dy, gap_off):
    """At a segment start: the switching rules (:func:`_make_consistent`), then f0 = f(t, y)
    in the resulting mode (computed once: it is also the first stage and gives the outputs at
    t). Returns (mode, event kind or 0, Fc at t)."""
    if p[P_MODEL] == MODEL_3DOF and mode == CONTACT:
        fc = rhs(CONTACT, seg, p, t, y, f0)
        if fc > 0.0:   # stays in contact (what _make_consistent finds): f0 is f(t, y) already
            return CONTACT, 0, fc
    mode, kind = _make_consistent(mode, seg, p, t, y, dy, gap_off)
    return mode, kind, rhs(mode, seg, p, t, y, f0)


# ------------------------------------------------------------------------ outer loop
@njit
def integrate(y, mode, tseg, om, dom, th, me, ks, cs, la, lc, p, atol, rtol, h0,
              tout, yout, aout, fcout, modeout, evt, evkind, evs, max_steps, gapbuf):
    """Integrate across all segments; y is updated in place to the final state.

    Outputs (state, accelerations [z̈d, z̈f, z̈s], Fc, mode) at the sorted times ``tout``
    (within [tseg[0], tseg[-1]]); events (time, kind EV_*) into ``evt``/``evkind`` up to their
    capacity, and into the rows of ``evs`` (up to its length; 0 rows: not kept) the drum
    velocity and the drum and frame accelerations just before and just after the switch,
    [vd, z̈d, z̈f] before, then after (:func:`_event_sides`; the velocity jump of a merge is
    an acceleration impulse the sensor chain filters). Returns (mode, n_events, status ST_*,
    h, n_steps, n_rejected). gapbuf[0] (in/out): the re-contact arming offset (0 armed, else
    gap_eps = 100·rtol·z0; see above).
    """
    K = np.empty((16, N_STATE))
    F = np.empty((7, N_STATE))
    ynew = np.empty(N_STATE)
    ytmp = np.empty(N_STATE)
    dy = np.empty(N_STATE)
    f0 = np.empty(N_STATE)
    gs = np.empty(NSUB + 1)
    io = nev = nsteps = nrej = 0
    h = h0
    check_events = p[P_MODEL] == MODEL_3DOF
    gap_eps = 100.0 * rtol * p[P_ZSCALE]
    gap_off = gapbuf[0]
    t = tseg[0]
    for i in range(om.shape[0]):
        seg = segment_inputs(tseg[i], i, om, dom, th, me, ks, cs, la, lc, p)
        t, tend = tseg[i], tseg[i + 1]
        mode, kind, fc0, gap_off, nev = _start_recorded(mode, seg, p, t, y, f0, dy, ytmp, gap_off, gap_eps,
                                                        evt, evkind, evs, nev)
        io = _emit_known(tout, yout, aout, fcout, modeout, io, t, mode, y, f0, fc0)
        g0 = _g_start(mode, gap_off, y, fc0)
        while t < tend:
            if nsteps >= max_steps:
                return mode, nev, ST_MAX_STEPS, h, nsteps, nrej
            status, hh, h, errn, clipped, rejected, fc1 = dop853_step(
                mode, seg, p, t, tend, y, f0, h, atol, rtol, K, ynew, ytmp, dy)
            nrej += rejected
            if status != ST_OK:
                return mode, nev, status, h, nsteps, nrej
            nsteps += 1
            g = EventFunction(mode, gap_off, p[P_FSCALE] if mode == CONTACT else p[P_ZSCALE])
            g1 = (fc1 if mode == CONTACT else ynew[Y_ZS] - ynew[Y_ZD] + gap_off) if check_events else 1.0
            x = -1.0
            have_dense = check_events and may_cross(g0, g1, g.scale, seg.om * hh)
            if have_dense:
                dense_coefficients(mode, seg, p, t, hh, y, ynew, K, F, ytmp, dy)
                x = locate_event(g, seg, p, t, hh, y, F, g0, g1, ytmp, dy, gs)
            if x > 0.0:   # a switch at t + x·hh: outputs before it, then the new mode from there
                io = _emit_dense(tout, yout, aout, fcout, modeout, io, t + x * hh, mode, seg, p, t, hh,
                                 y, ynew, K, F, True, ytmp, dy)
                if x < 1.0:
                    dense_state(x, y, F, ynew)
                _copy(ynew, y)
                t = tend if (x >= 1.0 and clipped) else t + x * hh
                mode, gap_off, nev = _switch_recorded(mode, seg, p, t, y, dy, gap_off, gap_eps, evt, evkind,
                                                      evs, nev)
                g0 = _restart(mode, seg, p, gap_off, t, y, f0, dy)
                if x < 1.0 and not clipped:
                    h = max(hh * x, hh * 0.25)
                continue
            if io < tout.shape[0] and tout[io] < t + hh:   # outputs inside this step
                io = _emit_dense(tout, yout, aout, fcout, modeout, io, t + hh, mode, seg, p, t, hh,
                                 y, ynew, K, F, have_dense, ytmp, dy)
            _copy(ynew, y)
            for k in range(N_STATE):
                f0[k] = K[12, k]
            g0 = g1
            if mode == SEPARATED and gap_off > 0.0 and y[Y_ZS] - y[Y_ZD] > gap_eps:
                gap_off = 0.0   # the gap has opened clearly: re-contact armed
                g0 = y[Y_ZS] - y[Y_ZD]
            t = tend if clipped else t + hh
            h = _next_step_size(h, hh, errn, clipped)
    if om.shape[0] > 0:
        seg = segment_inputs(tseg[om.shape[0] - 1], om.shape[0] - 1, om, dom, th, me, ks, cs, la, lc, p)
        io = _emit_state(tout, yout, aout, fcout, modeout, io, math.inf, mode, seg, p, t, y, dy)
    gapbuf[0] = gap_off
    return mode, nev, ST_OK, h, nsteps, nrej


@njit
def rk4_steps(y, mode, dt, om, dom, th, me, ks, cs, la, lc, p, yout, aout, fcout, modeout):
    """The paper's scheme: classical RK4 with fixed step dt, one step per input interval
    (inputs om = Ω at the step start, dom = Ω̇, th = θ at the step start, me, ks, cs, la, lc
    per step; Fe from :func:`eccentric_force`). Switching is tested only
    at step starts (lift-off when Fc ≤ 0; re-contact when zd ≥ zs, merged by Eqs. 7–8), so
    switching instants are quantised to dt. Output row k = state at the start of step k
    (len(om) rows); y is updated to the state after the last step. Returns the final mode."""
    n = om.shape[0]
    k1 = np.empty(N_STATE)
    k2 = np.empty(N_STATE)
    k3 = np.empty(N_STATE)
    k4 = np.empty(N_STATE)
    yt = np.empty(N_STATE)
    dy = np.empty(N_STATE)
    for step in range(n + 1):
        seg = segment_inputs(0.0, min(step, n - 1), om, dom, th, me, ks, cs, la, lc, p)
        if p[P_MODEL] == MODEL_3DOF:   # switching tested at the step start (after the last step: at dt)
            tau = 0.0 if step < n else dt
            if mode == CONTACT:
                if rhs(CONTACT, seg, p, tau, y, dy) <= 0.0:
                    mode = SEPARATED
                    _lift_off(y)
            elif y[Y_ZD] >= y[Y_ZS]:
                _merge(y, p)
                mode = CONTACT
        if step == n:
            break
        _write_output(yout, aout, fcout, modeout, step, mode, seg, p, 0.0, y, dy)
        rhs(mode, seg, p, 0.0, y, k1)
        for k in range(N_STATE):
            yt[k] = y[k] + 0.5 * dt * k1[k]
        rhs(mode, seg, p, 0.5 * dt, yt, k2)
        for k in range(N_STATE):
            yt[k] = y[k] + 0.5 * dt * k2[k]
        rhs(mode, seg, p, 0.5 * dt, yt, k3)
        for k in range(N_STATE):
            yt[k] = y[k] + dt * k3[k]
        rhs(mode, seg, p, dt, yt, k4)
        for k in range(N_STATE):
            y[k] += dt * (k1[k] + 2.0 * k2[k] + 2.0 * k3[k] + k4[k]) / 6.0
    return mode
