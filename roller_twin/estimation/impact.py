"""Step 1c, the re-contact impact through a declared drum filter (loss of contact only).

At re-contact the drum velocity jumps by dv (the momentum merge): an acceleration impulse
dv delta(t - t_e), which ideal samples miss and :func:`.contact_force.correct_impact` restores
from the flight plateau. A filter spreads it into dv h(t - t_e) over the samples, and smears
the acceleration's jump J and slope jump J1 there; dividing harmonics by R_k
(:mod:`.compensation`) cannot undo that (the impulse has every harmonic). So, on the time line
of the re-timed angle theta_e (filter lag tau_g, :mod:`.compensation`), s = time since the
impact in [0, T) (T = 2 pi / Omega, one impact per cycle), the drum window is modelled as

    y = trend(3) + sum_{k <= 6} harmonics + dv P_d(s) + J P_s(s) + J1 P_k(s) + noise,

P = the filter's periodic steady-state response (at s + tau_g) to the periodic impulse
delta_T, the sawtooth 1 - s/T (unit jump at the impact) and the kink s/2 - s^2/(2T) (unit slope
jump), each sum_j w_j Re xi_j(s) with xi(s) = e^{p s} xi(0+) + r sum_m c_m I_m(s),
I_m(s) = int_0^s e^{p (s - x)} x^m / m! dx, xi(0+) = r (sum_m c_m I_m(T) + impulse) /
(1 - e^{p T}). The impact instant comes from the filtered contact force
F_L = md y + L[Fe] + W - mf L[z''_f] (N; L[.] = through the drum's R_1; Fc = 0 in flight, so
F_L is flat up to t_e and rises with the filter's causal responses there): its first clear
rise (past 20 % of its range after a stretch below 10 %), a local least-squares fit of
[1, h, g0, g1, g2](t - t_e + tau_g) (the impulse, step, ramp and parabola responses) on the
samples from 2 tau_g + 2 ms before that rise to 2 ms after it places t_e (0.1 ms grid, from
2 tau_g + 1.5 ms before the rise to 0.5 ms after); the least-squares fit of the model above
over the window refines it (+-2 ms on a 0.1 ms grid, then +-0.1 ms on 0.025 ms) and gives
dv, J, J1 with their standard errors. One interval's (dv, J, J1) are noisy (the impulse shows
in the filter's high frequencies only): the interval uses them pooled with those of the
intervals before it (:class:`ImpactMemory`, ``compensation.impact_memory`` intervals,
restarted by a change). The ideal samples are then rebuilt: the harmonics of
y - (dv P_d + J P_s + J1 P_k) up to the 6th (the smooth rest of the motion; higher ones are
noise there, which dividing by R_k would amplify) divided by R_k, plus J (1 - s/T) +
J1 (s/2 - s^2/(2T)), plus the residual - no impulse, the samples an ideal accelerometer
gives; the pipeline then restores the impulse taken out (dv at the fitted instant,
:func:`.contact_force.correct_impact`) instead of estimating it from the flight plateau. The
first ``compensation.impact_guard`` seconds after the impact stay out of the loop regression
(what remains of errors in dv, J, J1 lies there).

The impact's harmonics reach k_max: an interval whose drum harmonics up to k_max are not all
above ``compensation.min_gain`` is invalid in loss of contact (the reason names the harmonic
and its gain), as is one whose impact is not found.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..model._jit import njit
from . import numerics
from .compensation import ChainModel
from .numerics import TWO_PI, base_angles, basis_from, cholesky, cholesky_solve, lstsq, regress

__all__ = ["ImpactFit", "ImpactMemory", "periodic_responses", "causal_responses", "filtered_contact_force",
           "onset", "fit_impact", "rebuilt_drum", "impact_reason", "impact_sample", "warm_up"]
numerics.uses(__file__, numerics)

_JOINT_HARMONICS = 6
CONSISTENT = 5.0   # combined sigmas within which an interval's impulse agrees with the pool
_ONSET_STEP, _REFINE_SPAN, _REFINE_COARSE, _REFINE_STEP = 1e-4, 2e-3, 1e-4, 2.5e-5   # s
_BEFORE, _AFTER = 2e-3, 2e-3   # s: the onset fit's samples around the first rise (before: + 2 tau_g)


class ImpactFit(NamedTuple):
    """The impact on theta_e (rad), its velocity jump dv (m/s, up), acceleration jump J
    (m/s^2) and slope jump J1 (m/s^3), and their standard errors (same units)."""

    phase: float
    dv: float
    jump: float
    kink: float
    dv_std: float = math.nan
    jump_std: float = math.nan
    kink_std: float = math.nan

    def values(self) -> np.ndarray:
        return np.array([self.dv, self.jump, self.kink])

    def stds(self) -> np.ndarray:
        return np.array([self.dv_std, self.jump_std, self.kink_std])


class ImpactMemory:
    """(dv, J, J1) of the recent intervals of a stream segment, pooled: inverse-variance
    weights w = 1/sigma^2 forgetting by (1 - 1/memory) per interval. What an interval is
    analysed with (:meth:`assess`), its own fit b against the pool p (sigmas combined):

    - dv within ``CONSISTENT`` sigmas: dv the inverse-variance mean of both; J and J1 the
      same where they agree too, else the pool's (J and J1 are seen through the filter's
      high frequencies only, their noise exceeds their least-squares sigmas; taken alone it
      would go into the interval's ks);
    - dv outside: a change (the soil, the excitation, contact coming and going) - the fit
      itself; two consecutive such intervals that agree with each other restart the pool
      (:meth:`update`)."""

    def __init__(self, memory: int):
        self.keep = 1.0 - 1.0 / max(int(memory), 1)
        self.w = np.zeros(3)
        self.wb = np.zeros(3)
        self.pending: ImpactFit | None = None

    def _pool(self):
        return self.wb / self.w, 1.0 / np.sqrt(self.w)

    @staticmethod
    def _agree(b, sd, pb, psd) -> np.ndarray:
        return np.abs(b - pb) <= CONSISTENT * np.sqrt(sd * sd + psd * psd)

    def assess(self, fit: ImpactFit) -> ImpactFit:
        """The impact to analyse an interval with (see the class docstring)."""
        b, sd = fit.values(), fit.stds()
        if not (self.w > 0).all() or not (np.isfinite(b).all() and np.isfinite(sd).all()):
            return fit
        pb, psd = self._pool()
        agree = self._agree(b, sd, pb, psd)
        if not agree[0]:
            return fit
        w = 1.0 / (sd * sd)
        m = np.where(agree, (w * b + self.w * pb) / (w + self.w), pb)
        return fit._replace(dv=float(m[0]), jump=float(m[1]), kink=float(m[2]))

    def update(self, fit: ImpactFit) -> None:
        """Add an interval's own fit (J, J1 beyond the pool's sigmas: not added)."""
        b, sd = fit.values(), fit.stds()
        if not (np.isfinite(b).all() and np.isfinite(sd).all() and (sd > 0).all()):
            return
        if (self.w > 0).all():
            agree = self._agree(b, sd, *self._pool())
            if not agree[0]:
                pend, self.pending = self.pending, fit
                if pend is None or not self._agree(b, sd, pend.values(), pend.stds())[0]:
                    return
                self.w[:], self.wb[:] = 0.0, 0.0   # a change: restart from the two
                self._add(pend.values(), pend.stds(), np.ones(3, bool))
                self._add(b, sd, np.ones(3, bool))
                self.pending = None
                return
            self.pending = None
            self._add(b, sd, agree)
            return
        self._add(b, sd, np.ones(3, bool))

    def _add(self, b, sd, use) -> None:
        w = np.where(use, 1.0 / (sd * sd), 0.0)
        self.w = self.keep * self.w + w
        self.wb = self.keep * self.wb + w * b


@njit(error_model="numpy")
def _ims(p, s):
    """(e^{p s}, I_0(s), I_1(s), I_2(s)) of the module docstring (s >= 0): by
    I_m = (I_{m-1} - s^m / m!) / p, or the series s^(m+1) sum_j (p s)^j / (j + m + 1)! for
    |p s| < 1/2 (where the recurrence would cancel)."""
    z = p * s
    e = np.exp(z)
    if abs(z) >= 0.5:
        i0 = (e - 1.0) / p
        i1 = (i0 - s) / p
        return e, i0, i1, (i1 - 0.5 * s * s) / p
    t0, t1, t2 = 1.0 + 0j, 0.5 + 0j, 1.0 / 6.0 + 0j   # terms j = 0 of sum z^j / (j + m + 1)!
    a0, a1, a2 = t0, t1, t2
    for j in range(1, 14):
        t0 = t0 * z / (j + 1)
        t1 = t1 * z / (j + 2)
        t2 = t2 * z / (j + 3)
        a0 += t0
        a1 += t1
        a2 += t2
    return e, s * a0, s * s * a1, s * s * s * a2


@njit(error_model="numpy")
def periodic_responses(p, r, w, s, T):
    """(n, 3): the steady-state responses P_d, P_s, P_k at s in [0, T) (module docstring:
    impulse 1; sawtooth c = (1, -1/T); kink c = (0, 1/2, -1/T))."""
    out = np.zeros((s.size, 3))
    for j in range(p.size):
        eT, i0T, i1T, i2T = _ims(p[j], T)
        den = r[j] / (1.0 - eT)
        x0d, x0s, x0k = den, den * (i0T - i1T / T), den * (0.5 * i1T - i2T / T)
        for i in range(s.size):
            e, i0, i1, i2 = _ims(p[j], s[i])
            out[i, 0] += w[j] * (e * x0d).real
            out[i, 1] += w[j] * (e * x0s + r[j] * (i0 - i1 / T)).real
            out[i, 2] += w[j] * (e * x0k + r[j] * (0.5 * i1 - i2 / T)).real
    return out


@njit(error_model="numpy")
def causal_responses(p, r, w, t):
    """(n, 4): responses from rest to an impulse, step, ramp and t^2/2 starting at t = 0
    (0 for t < 0)."""
    out = np.zeros((t.size, 4))
    for i in range(t.size):
        if t[i] < 0.0:
            continue
        for j in range(p.size):
            e, i0, i1, i2 = _ims(p[j], t[i])
            out[i, 0] += w[j] * (r[j] * e).real
            out[i, 1] += w[j] * (r[j] * i0).real
            out[i, 2] += w[j] * (r[j] * i1).real
            out[i, 3] += w[j] * (r[j] * i2).real
    return out


def filtered_contact_force(drum, theta, freq, m0e0, frame_a1, model: ChainModel, omega: float,
                           md: float, mf: float, weight: float) -> np.ndarray:
    """F_L (N) per sample: md y + L[Fe] + W - mf L[z''_f], the frame's first harmonic (down,
    complex, m/s^2) through R_1 (:mod:`.compensation`)."""
    r1 = complex(model.drum.response(np.array([omega]))[0] * np.exp(1j * omega * model.lag))
    e = np.exp(1j * theta)
    fe = (r1 * -1j * e).real * m0e0 * (TWO_PI * freq) ** 2
    return md * drum + fe + weight - mf * (r1 * frame_a1 * e).real


@njit(error_model="numpy")
def _first_rise(force, context, lo, hi):
    """The first sample of the interval where F_L passes 20 % of its range [lo, hi] after being
    below 10 % of it (-1: none)."""
    armed = False
    for i in range(context, force.size):
        if force[i] < lo + 0.1 * (hi - lo):
            armed = True
        elif armed and force[i] > lo + 0.2 * (hi - lo):
            return i
    return -1


@njit(error_model="numpy")
def _local_rss(force, t, te, lag, p, r, w):
    """Residual sum of squares of F_L on [1, causal responses at t - te + lag]."""
    C = causal_responses(p, r, w, t - te + lag)
    A = np.ones((t.size, 5))
    A[:, 1:] = C
    S = force.reshape(-1, 1).copy()
    coef = lstsq(A, S)
    res = S - A @ coef
    return (res * res).sum()


def onset(force: np.ndarray, t: np.ndarray, context: int, model: ChainModel) -> float:
    """t_e (s, on ``t``: sample times of theta_e) from the first rise of F_L; NaN: none."""
    seg = force[context:]
    i0 = _first_rise(force, context, np.percentile(seg, 10.0), seg.max())
    if i0 < 0:
        return math.nan
    lag = model.lag
    sel = (t >= t[i0] - 2.0 * lag - _BEFORE) & (t <= t[i0] + _AFTER)
    if sel.sum() < 8:
        return math.nan
    p, r, w = model.drum.modes()
    cands = t[i0] + np.arange(-(2.0 * lag + 1.5e-3), 5e-4, _ONSET_STEP)
    return float(_best_onset(force[sel], t[sel], cands, lag, p, r, w))


@njit(error_model="numpy")
def _best_onset(force, t, cands, lag, p, r, w):
    """The candidate t_e with the least local residual (:func:`_local_rss`)."""
    best, at = math.inf, cands[0]
    for c in cands:
        v = _local_rss(force, t, c, lag, p, r, w)
        if v < best:
            best, at = v, c
    return at


@njit(error_model="numpy")
def _joint_rss(y, X, L, th, phase, omega, lag, p, r, w):
    """(residual sum of squares, (dv, J, J1)) of y on [X, P_d, P_s, P_k] at the impact phase
    (rad), X projected out (L: Cholesky factor of X^T X)."""
    T = TWO_PI / omega
    s = np.empty(th.size)
    for i in range(th.size):
        s[i] = (((th[i] - phase) % TWO_PI) / omega + lag) % T
    C = periodic_responses(p, r, w, s, T)
    B = np.empty((th.size, 4))
    B[:, 0] = y
    B[:, 1:] = C
    Br = B - X @ cholesky_solve(L, X.T @ B)
    yr = Br[:, 0:1].copy()
    Cr = Br[:, 1:].copy()
    b = lstsq(Cr, yr)
    res = yr - Cr @ b
    return (res * res).sum(), b[:, 0]


@njit(error_model="numpy")
def _best_phase(y, X, L, th, cands, omega, lag, p, r, w):
    """The candidate impact phase with the least joint residual (:func:`_joint_rss`)."""
    best, at = math.inf, cands[0]
    for c in cands:
        v = _joint_rss(y, X, L, th, c, omega, lag, p, r, w)[0]
        if v < best:
            best, at = v, c
    return at


def fit_impact(y: np.ndarray, theta: np.ndarray, omega: float, t_e: float, model: ChainModel) -> ImpactFit:
    """:class:`ImpactFit` of the drum window y (m/s^2, up) on theta_e, refined around the
    onset t_e (s after the window's first sample)."""
    cb, sb = base_angles(theta, 1.0)
    X = basis_from(cb, sb, _JOINT_HARMONICS, 3)
    L, ok = cholesky(X.T @ X)
    if not ok:
        return ImpactFit(math.nan, math.nan, math.nan, math.nan)
    p, r, w = model.drum.modes()
    best = theta[0] + omega * t_e
    for span, step in ((_REFINE_SPAN, _REFINE_COARSE), (_REFINE_COARSE, _REFINE_STEP)):
        cands = best + omega * np.arange(-span, span + 1e-12, step)
        best = _best_phase(y, X, L, theta, cands, omega, model.lag, p, r, w)
    b, sd = _with_errors(y, X, L, theta, best, omega, model.lag, p, r, w)
    return ImpactFit(best, float(b[0]), float(b[1]), float(b[2]), float(sd[0]), float(sd[1]), float(sd[2]))


@njit(error_model="numpy")
def _with_errors(y, X, L, th, phase, omega, lag, p, r, w):
    """((dv, J, J1), their standard errors) at the impact phase: the regression of the
    residualised y on the residualised responses (X projected out; the degrees of freedom of
    X not counted)."""
    T = TWO_PI / omega
    s = np.empty(th.size)
    for i in range(th.size):
        s[i] = (((th[i] - phase) % TWO_PI) / omega + lag) % T
    C = periodic_responses(p, r, w, s, T)
    B = np.empty((th.size, 4))
    B[:, 0] = y
    B[:, 1:] = C
    Br = B - X @ cholesky_solve(L, X.T @ B)
    coef, sd, _ = regress(Br[:, 1:].copy(), Br[:, 0].copy())
    return coef, sd


def rebuilt_drum(y: np.ndarray, theta: np.ndarray, omega: float, imp: ImpactFit,
                 model: ChainModel) -> np.ndarray:
    """The drum samples an ideal accelerometer gives (module docstring)."""
    T = TWO_PI / omega
    p, r, w = model.drum.modes()
    s = ((theta - imp.phase) % TWO_PI) / omega
    P = periodic_responses(p, r, w, (s + model.lag) % T, T)
    b = np.array([imp.dv, imp.jump, imp.kink])
    y2 = y - P @ b
    cb, sb = base_angles(theta, 1.0)
    X = basis_from(cb, sb, _JOINT_HARMONICS, 3)
    coef = lstsq(X, y2.reshape(-1, 1))[:, 0]
    wk = omega * np.arange(1, _JOINT_HARMONICS + 1)
    inv = 1.0 / (model.drum.response(wk) * np.exp(1j * wk * model.lag))
    x = (coef[3::2] - 1j * coef[4::2]) * inv
    new = coef.copy()
    new[3::2], new[4::2] = x.real, -x.imag
    return y2 + X @ (new - coef) + imp.jump * (1.0 - s / T) + imp.kink * (0.5 * s - s * s / (2.0 * T))


def impact_reason(model: ChainModel, omega: float, k_max: int, min_gain: float) -> str:
    """Why a loss-of-contact interval cannot be compensated: the first drum harmonic <= k_max
    below the gain threshold."""
    k = np.arange(1, k_max + 1)
    gain = np.abs(model.drum.response(omega * k))
    j = int(np.flatnonzero(gain < min_gain)[0])
    return (f"sensor chain: loss of contact needs drum harmonics up to {k_max} "
            f"({k_max * omega / TWO_PI:.0f} Hz) for the re-contact impact; the declared drum filter "
            f"attenuates harmonic {k[j]} ({k[j] * omega / TWO_PI:.0f} Hz) to |H| = {gain[j]:.2g} "
            f"< compensation.min_gain {min_gain:g}")


def impact_sample(theta: np.ndarray, phase: float, context: int) -> int:
    """The first sample of the interval [context:] after an impact at ``phase`` (rad on the
    unwrapped theta_e, any cycle): where the pipeline restores the impulse (-1: none)."""
    at = phase + TWO_PI * math.ceil((theta[context] - phase) / TWO_PI)
    i = int(np.searchsorted(theta, at, side="right"))
    return i if i < theta.size else -1


def warm_up(model: ChainModel) -> None:
    """Load the compiled kernels of this step (a live estimator's first loss of contact does
    not pay it)."""
    p, r, w = model.drum.modes()
    theta = np.linspace(0.0, 4.0 * math.pi, 64)
    y = np.sin(3.0 * theta)
    periodic_responses(p, r, w, np.linspace(0.0, 0.03, 8), 0.04)
    _best_onset(y[:16], np.linspace(0.0, 0.005, 16), np.array([1e-3]), model.lag, p, r, w)
    cb, sb = base_angles(theta, 1.0)
    X = basis_from(cb, sb, _JOINT_HARMONICS, 3)
    L, _ = cholesky(X.T @ X)
    _best_phase(y, X, L, theta, np.array([1.0]), 150.0, model.lag, p, r, w)
    _with_errors(y, X, L, theta, 1.0, 150.0, model.lag, p, r, w)
    _first_rise(y, 4, -1.0, 1.0)
