"""Steps 2-4 compiled together: the interval fit that every stiffness method works on.

harmonic fit of the channels (:mod:`.harmonic_fit`) -> drum displacement/velocity
(:mod:`.drum_motion`) -> frame term and contact force, re-contact impact restored, contact
state of the interval (:mod:`.contact_force`). One compiled call per interval (the steps are
small compiled functions; calling them one by one from Python would cost more than they do).
"""
from __future__ import annotations

from typing import NamedTuple

from ..model._jit import njit
from . import contact_force, drum_motion, harmonic_fit, numerics
from .contact_force import ContactState, FrameTerm, contact_state, correct_impact, frame_term
from .drum_motion import DrumMotion, interval_part
from .harmonic_fit import HarmonicFit, Spectrum, fit_channels
from .numerics import std

__all__ = ["FitSettings", "IntervalFit", "fit_interval"]
numerics.uses(__file__, numerics, harmonic_fit, drum_motion, contact_force)


class FitSettings(NamedTuple):
    """Constants of one interval fit (from the configuration, the machine and the mount model
    in force): trend order, RMV above which Omega/2 is integrated, frame harmonics kept, the
    measured frame in Fc, drum/frame mass (kg), static weight (N), mount kdf (N/m) and
    cdf = kdf eta / Omega (N*s/m), contact threshold (fraction of the weight); after
    :mod:`.impact` (else -1, NaN, NaN, 0): the impulse the samples miss - first sample after
    it, dv (m/s, down), angle (rad) - and the samples after it kept out of the contact mask."""

    trend_order: int
    subharmonic_rmv: float
    frame_harmonics: float
    measured_frame: bool
    md: float
    mf: float
    weight: float
    kdf: float
    cdf: float
    contact_threshold: float
    impact_at: int = -1
    impact_dv: float = float("nan")
    impact_theta: float = float("nan")
    impact_guard: int = 0


class IntervalFit(NamedTuple):
    """The fitted interval: drum spectrum, integration fit, drum motion over the interval
    (impact restored), frame term, contact state and the drum acceleration's standard
    deviation over the window (m/s^2)."""

    spectrum: Spectrum
    fit: HarmonicFit
    motion: DrumMotion
    frame: FrameTerm
    contact: ContactState
    drum_std: float


@njit(error_model="numpy")
def _fit_interval(drum, frame, freq, m0e0, th, has_frame, context, omega, m_mean, k_max, half,
                  s):
    """The compiled pipeline of :func:`fit_interval`; the window's channels come in as
    arrays, the step results leave it as plain tuples (numba takes and boxes a NamedTuple
    ~1-2 us slower than arrays or a tuple)."""
    spec, basis, fit = fit_channels(drum, frame, has_frame, th, k_max, half, s.trend_order,
                                    s.subharmonic_rmv)
    motion, harmonic_up = drum_motion.drum_motion(basis, fit, drum, omega)
    frame, frame_a = frame_term(basis, fit, has_frame, has_frame and s.measured_frame,
                                s.frame_harmonics, omega, s.kdf, s.cdf, s.mf)
    force = contact_force.contact_force(basis, fit, freq, m0e0, motion,
                                        harmonic_up, frame_a, s.md, s.mf, s.weight)
    motion, force, impact = correct_impact(motion, force, th, omega, s.md, s.weight, context,
                                           s.impact_at, s.impact_dv, s.impact_theta)
    contact = contact_state(force, impact, context, s.contact_threshold, s.weight, m_mean,
                            omega, s.impact_guard)
    return (spec[:], fit[:], interval_part(motion, context)[:], frame[:], contact[:],
            std(drum))


def fit_interval(window, th, has_frame: bool, context: int, omega: float, m_mean: float,
                 k_max: int, half: bool, s: FitSettings) -> IntervalFit:
    """:class:`IntervalFit` of a window (:class:`.buffer.Window`, ``context`` lead-in
    samples) with the unwrapped angle ``th``, omega = 2 pi f_mean (rad/s), the mean m0e0
    over the interval (kg*m), ``k_max`` harmonics, ``half`` (>= 2 revolutions) and
    settings ``s``."""
    spec, fit, motion, frame, contact, drum_std = _fit_interval(
        window.drum, window.frame, window.freq, window.m0e0, th, has_frame, context, omega,
        m_mean, k_max, half, s)
    return IntervalFit(Spectrum(*spec), HarmonicFit(*fit), DrumMotion(*motion),
                       FrameTerm(*frame), ContactState(*contact), drum_std)
