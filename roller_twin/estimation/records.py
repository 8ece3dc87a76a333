"""Typed records passed between the steps of the interval analysis (see :mod:`.interval`)."""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

if TYPE_CHECKING:   # annotations only
    from ..model.machine import MachineParams
    from .config import EstimatorConfig
    from .impact import ImpactFit, ImpactMemory
    from .interval_fit import IntervalFit

__all__ = ["IntervalPrior", "MethodContext", "MethodResult", "Diagnostics", "IntervalResult"]
NAN = math.nan


class IntervalPrior(NamedTuple):
    """What an interval's analysis takes from the stream before it."""

    soil_mass: float | None = None           # kg, ms identified earlier (None: the prior ratio)
    residual_reference: float | None = None  # running median of harmonic-fit residual ratios
    mount_impedance: complex | None = None   # N/m, Kc in force (None: configured constants)
    run_model_fit: bool = False              # run the 3DOF model fit on this interval
    impact: "ImpactMemory | None" = None     # re-contact impulses of the intervals before (.impact)


class MethodContext(NamedTuple):
    """Everything a stiffness method needs besides the interval fit."""

    cfg: "EstimatorConfig"
    machine: "MachineParams"
    omega: float            # rad/s, 2 pi f_mean
    f_mean: float           # Hz
    m_mean: float           # kg*m
    m_int: int              # samples in the interval
    has_frame: bool
    jump: bool              # JUMP_MODE decided from the motion
    loss_fraction: float    # contact-loss fraction (1 when airborne)
    ms_prior: float         # kg, the soil mass the regression starts from
    ms_carried: bool        # ms_prior was identified from data (earlier or by a method here)
    identify_ms: bool       # the regression may identify ms here
    run_model_fit: bool


class MethodResult(NamedTuple):
    """One method's stiffness of one interval (NaN where not computed).

    ``ks_std``: the standard error of ks from the data's noise alone; ``ks_uncertainty``: the
    full 1-sigma (noise, soil-mass prior, model error; see :mod:`.uncertainty`);
    ``identified_soil_mass``: an ms (kg) this method identified for the methods before it to
    be redone with (NaN: none)."""

    ks: float = NAN
    cs: float = NAN
    ks_std: float = NAN
    ks_uncertainty: float = NAN
    quality: float = NAN
    soil_mass: float = NAN
    soil_mass_identified: bool = False
    reason: str = ""
    identified_soil_mass: float = NAN


class Diagnostics(NamedTuple):
    """What the stream keeps from an interval besides its published fields."""

    residual_ratio: float = NAN             # harmonic-fit residual RMS / drum RMS
    ks_noise_std: float = NAN               # N/m, random part of ks_uncertainty (pooling weight)
    mount_calibrates: bool = False          # this interval's mount measurement is usable
    mount_impedance: complex = complex(NAN, NAN)   # N/m, Kc measured here
    mount_impedance_std: float = NAN        # N/m
    identified_soil_mass: float | None = None      # kg, ms for the following intervals
    ks_transient_std: float = 0.0           # N/m, sigma_transient of ks (part of ks_noise_std)
    not_periodic: bool = False              # the window's response is not periodic (FIT_POOR)
    impact: "ImpactFit | None" = None       # the re-contact impulse fitted here (.impact)


class IntervalResult(NamedTuple):
    """An analysed interval: its SoilStiffness fields (before pooling), what the stream keeps,
    and the interval fit (None when the analysis ended early)."""

    fields: dict
    diagnostics: Diagnostics
    fit: "IntervalFit | None" = None
